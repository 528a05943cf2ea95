"""The local planner's optimal control problem (D4.2 eq. 2.1), transcribed once as a
stage-ordered NLP with parameters, and its solver.

Variables in stage order w = (x_0, u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, x_N), x_0 fixed by its
bounds; one `model.step` per stage (multiple shooting: RK4 for the bicycle, Euler for s). Constraint rows in stage
order: stage k's dynamics x_{k+1} - F(x_k, u_k), then stage k's path constraints (k >= 1, on x_k
and u_k only), last the terminal stage's (on x_N only): this is the layout fatrop's and hpipm's
structure detection needs. Every stage
is one stage function (`LocalSolver.stage`, plus `terminal`) inlined; sqp-hpipm's Hessian and
Jacobian are assembled from compiled derivatives of it (`stagewise`, setting `codegen`).

Stage cost (k = 0 .. N-1), eqs. 2.3-2.6:

    q_s H_v(s'_k - s_t(s_k)) + q_c H_c(e_c,k) + q_r sum_j 1 / (dx_kj^2 + dy_kj^2 + gamma)
    + q_a a_k^2 + q_omega omega_k^2 + q_j j_k^2 + q_slack d_k

with H the pseudo-Huber loss delta^2 (sqrt(1 + (r / delta)^2) - 1) (quadratic r^2 / 2 near 0,
linear beyond delta; doubled so that it equals r^2 near 0) and s_t the adaptive reference
velocity. Terminal cost: q_c,T e_c,N^2 + q_psi,T 2 (1 - cos(psi_N - psi_p(s_N))).

Path constraints (k = 1 .. N; eq. 2.1 puts g(x_k) <= 0 on every stage), softened by the stage's
slack 0 <= d_k <= d_max:
- road boundaries (eq. 2.8) on the contouring error, with the half width and a margin:
  -b_r(s_k) + w/2 - d_k <= e_c,k <= b_l(s_k) - w/2 + d_k;
- chance constraints (eq. 2.7) per vehicle disc i and obstacle j:
  |p_ik - mu_jk| - r_j - backoff(a_ijk, Sigma_jk) + d_k >= 0, a_ijk the unit vector from the
  obstacle to the disc, r_j the obstacle's radius plus the disc's;
- homotopy half-spaces (section 2.3) per obstacle: n_jk . p_k - c_jk + d_k >= 0 (inactive:
  n = 0, c = -1).
The terminal stage has no input, so no slack variable: its rows take d_N = d_max, unpriced. As
d_k <= d_max, that is the feasible set of every other stage (row >= -d_max); only the slack's
cost q_slack d_k is missing at k = N. Setting `terminal_constraints = false`: the terminal stage
carries only its cost (the code before issue 20).

Parameters: the spline window (`spline.SplineWindow.vector`), (l_r, L, w/2), the disc offsets
along the heading, the weights, and per stage and obstacle (mu_x, mu_y, r, s_xx, s_xy, s_yy)
and (n_x, n_y, c). An unused obstacle slot sits 1 km away with zero radius.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from hdmap.npfast import clip as _clip
from hdmap.npfast import max_reduce as _max_reduce

from .. import nlp_options
from ..mpcc import _Buffered
from ..stagewise import StageDerivatives
from . import model, spline
from .chance import erfinv_factor
from .rollout import StageRollout, build_sampler
from .settings import WEIGHT_NAMES, CaMpcSettings

OBS_FIELDS = 6
HOM_FIELDS = 3
FAR = 1.0e3
"""Where an unused obstacle slot sits, relative to nothing in particular [m]."""

HPIPM_OPTIONS: dict = {"mode": "speed", "warm_start": 1, "iter_max": 30}
"""hpipm's options in sqp-hpipm. Issue 22 measured lower caps and kept 30. Replaying 184
problems of EXP1 (347 QPs) with the cap at 30: 5-23 interior-point iterations when a QP
converges (median 11); 49 converged in 15-23, 13 stopped at 30 without converging and 25 at
hpipm's minimum step length (at a stop line the linearised bounds can be infeasible). A cap of
15 cut the replayed solve p99 from 10.9 to 7.2 ms and left 90 % of the plans the same to 5e-6,
but on the stress space (`cosim batch urban-vru --space stress`, seed 0) it, and a cap of 20,
turned variant 46's pass of the mid-block walker (0.371 m) into a collision; 25 gave variant 46
the run of 30 but, with `local.DROP_DIVERGED`, variant 39 collided (50 variants of seed 0 and 50
of seed 1: 1 collision and 11 variants below the 0.5 m margin, against 0 and 8 with these
options). So the caps stay selectable here and the shipped options are the ones before."""
HPIPM_OPTIONS_BEFORE: dict = {"mode": "speed", "warm_start": 1, "iter_max": 30}
"""hpipm's options before issue 22 (`QP_LEGACY`)."""
QP_LEGACY = False
"""Module switch, read when a `LocalSolver` is built: hpipm's options before issue 22
(`HPIPM_OPTIONS_BEFORE`); the benchmarks' baseline."""
LEGACY = False
"""`LocalSolver.rollout_violation` as before issue 22's second round outside the solver (the
whole row vector assembled, its inequality rows picked out again): the benchmark's baseline,
the same violation."""


LEGACY3 = False
"""`LocalSolver.solve`, its rollout check and `Layout.join` as before issue 22's third round
outside the solver (`np.clip` / `ndarray.clip`, `np.max`, `np.all`, `np.hstack` and
`np.concatenate` through numpy's wrappers): the benchmark's baseline, the same numbers (the
wrappers call the same ufuncs and copies)."""


def pseudo_huber(r, delta):
    """2 delta^2 (sqrt(1 + (r / delta)^2) - 1): r^2 near 0, 2 delta |r| far out."""
    return 2.0 * delta**2 * (ca.sqrt(1.0 + (r / delta) ** 2) - 1.0)


@dataclass
class SolveResult:
    w: np.ndarray
    """Primal solution (stage-ordered)."""
    lam_g: np.ndarray
    lam_x: np.ndarray
    cost: float
    status: str
    """The solver's return status."""
    success: bool
    """Converged (or, for one RTI step, a solution within the constraint tolerance)."""
    violation: float
    """Largest constraint / bound violation of the returned point (sqp-hpipm: of the
    inequality rows along the rolled-out inputs, in metres)."""
    iterations: int
    solve_time: float
    """Wall clock of the solver call [s]."""
    converged: bool = False
    """The solver reported success (not merely an acceptable point)."""
    solve_cpu: float = 0.0
    """This process's CPU time of the solver call [s] (without the waits for a core)."""


class Layout:
    """Parameter and variable layout of a problem with given settings."""

    def __init__(self, cfg: CaMpcSettings) -> None:
        self.cfg = cfg
        n, m = cfg.horizon_steps, cfg.n_obstacles
        self.n_spline = spline.SplineWindow.size(cfg.n_segments)
        self.n_vehicle = 3 + cfg.n_discs
        self.n_weights = len(WEIGHT_NAMES)
        self.n_obs = (n + 1) * m * OBS_FIELDS
        self.n_hom = (n + 1) * m * HOM_FIELDS
        self.n_common = self.n_spline + self.n_vehicle + self.n_weights
        self.np = self.n_common + self.n_obs + self.n_hom
        self.nw = (n + 1) * model.NX + n * model.NU

    def pack(
        self,
        window: spline.SplineWindow,
        l_r: float,
        wheelbase: float,
        half_width: float,
        disc_offsets,
        weights,
        obstacles: np.ndarray,
        homotopy: np.ndarray,
    ) -> np.ndarray:
        """The parameter vector. obstacles: (N+1, n_obs, 6), homotopy: (N+1, n_obs, 3)."""
        p = np.concatenate(
            [
                window.vector(),
                [l_r, wheelbase, half_width],
                np.asarray(disc_offsets),
                self._weights(weights),
                np.asarray(obstacles).ravel(),
                np.asarray(homotopy).ravel(),
            ]
        )
        if p.size != self.np:
            raise ValueError(f"parameter vector has {p.size} entries, the problem {self.np}")
        return p

    def _weights(self, weights) -> np.ndarray:
        """`weights.vector()` as an array, kept for the last weights object (frozen)."""
        if LEGACY:
            return np.asarray(weights.vector())
        got = getattr(self, "_w", None)
        if got is None or got[0] is not weights:
            vec = np.asarray(weights.vector())
            vec.flags.writeable = False
            got = self._w = (weights, vec)
        return got[1]

    def _frozen_once(self, attr: str, make) -> np.ndarray:
        """`make()`, made once and kept read-only under `attr` (copy it to fill it)."""
        got = getattr(self, attr, None)
        if got is None:
            got = make()
            got.flags.writeable = False
            setattr(self, attr, got)
        return got

    def empty_homotopy_template(self) -> np.ndarray:
        """`empty_homotopy`, made once (read-only: copy it to fill it)."""
        return self._frozen_once("_empty_hom", self.empty_homotopy)

    def stage_params(self, p):
        """(p_c, obs, hom) of a parameter vector (symbols or numbers): the parameters every
        stage shares, and per stage k column k of obs (6 n_obs) and hom (3 n_obs)."""
        n, m = self.cfg.horizon_steps, self.cfg.n_obstacles
        c, o = self.n_common, self.n_common + self.n_obs
        return (
            p[:c],
            ca.reshape(p[c:o], OBS_FIELDS * m, n + 1),
            ca.reshape(p[o : o + self.n_hom], HOM_FIELDS * m, n + 1),
        )

    def empty_obstacles(self) -> np.ndarray:
        o = np.zeros((self.cfg.horizon_steps + 1, self.cfg.n_obstacles, OBS_FIELDS))
        o[:, :, 0] = FAR
        o[:, :, 1] = FAR
        return o

    def empty_obstacles_template(self) -> np.ndarray:
        """`empty_obstacles`, made once (read-only: copy it to fill it)."""
        return self._frozen_once("_empty_obs", self.empty_obstacles)

    def empty_homotopy(self) -> np.ndarray:
        h = np.zeros((self.cfg.horizon_steps + 1, self.cfg.n_obstacles, HOM_FIELDS))
        h[:, :, 2] = -1.0
        return h

    def split(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(states (N+1, 7), inputs (N, 3)) of a stage-ordered variable vector."""
        n, nx, nu = self.cfg.horizon_steps, model.NX, model.NU
        body = np.asarray(w[: n * (nx + nu)]).reshape(n, nx + nu)
        if LEGACY:
            xs = np.vstack([body[:, :nx], np.asarray(w[n * (nx + nu) :]).reshape(1, nx)])
        else:  # the same rows, copied in place
            xs = np.empty((n + 1, nx), np.result_type(body))
            xs[:n] = body[:, :nx]
            xs[n] = np.asarray(w[n * (nx + nu) :]).reshape(nx)
        return xs, body[:, nx:]

    def join(self, xs: np.ndarray, us: np.ndarray) -> np.ndarray:
        n = self.cfg.horizon_steps
        if LEGACY3:
            return np.concatenate([np.hstack([xs[:n], us]).ravel(), xs[n]])
        # the same numbers copied in place (np.hstack / np.concatenate without their wrappers)
        xs, us = np.asarray(xs), np.asarray(us)
        nx, nu = xs.shape[1], us.shape[1]
        w = np.empty(n * (nx + nu) + nx, np.result_type(xs, us))
        body = w[: n * (nx + nu)].reshape(n, nx + nu)
        body[:, :nx] = xs[:n]
        body[:, nx:] = us
        w[n * (nx + nu) :] = xs[n]
        return w


class LocalSolver:
    """One stage-ordered NLP, built once; `solve` runs it from a parameter vector and guess."""

    def __init__(self, cfg: CaMpcSettings) -> None:
        self.cfg = cfg
        self.layout = Layout(cfg)
        self.cpu_total = 0.0
        """CPU time of every solver call so far [s] (`SolveResult.solve_cpu` summed)."""
        self.legacy = False
        """The code before issue 22 (`CaMpcPlanner(legacy=True)`, the benchmark's baseline):
        the rollout check rolls the inputs out twice, the solver is called with a dict of
        arguments (converted to and from CasADi's DM on every call)."""
        self.qp_legacy = QP_LEGACY
        """Built with hpipm's options before issue 22 (`QP_LEGACY`)."""
        self._buf: _Buffered | None = None
        """The solver's zero-copy call, made on the first buffered solve."""
        self._rows_buf: _Buffered | None = None
        """`row_violation`'s zero-copy call of the rows, made on first use."""
        self._ineq: tuple | None = None
        self._u_bounds: tuple | None = None
        """The inputs' bounds (views of lbx / ubx) of the rollout check, sliced once."""
        t0 = time.perf_counter()
        self._build()
        self.build_time = time.perf_counter() - t0

    def _stage_functions(self) -> tuple[ca.Function, ca.Function]:
        """(stage, terminal): stage (x_k, u_k, p_c, obs_k, hom_k) -> (stage cost, F(x_k, u_k),
        path rows of stage k) and terminal (x_N, p_c, obs_N, hom_N) -> (terminal cost, path rows
        of stage N with d_N = d_max; none with `terminal_constraints` off); p_c the parameters
        every stage shares (spline window, vehicle, weights), obs_k / hom_k stage k's
        obstacle and half-space columns. The NLP is these functions inlined stage by stage."""
        cfg, lay = self.cfg, self.layout
        m, nd = cfg.n_obstacles, cfg.n_discs
        nx, nu = model.NX, model.NU
        pc = ca.SX.sym("pc", lay.n_common)
        i = 0
        nk = cfg.n_segments + 1
        knots = [pc[i + j] for j in range(nk)]
        i += nk
        coeffs = {}
        for c in spline.CHANNELS:
            coeffs[c] = [[pc[i + 4 * r + q] for q in range(4)] for r in range(cfg.n_segments)]
            i += 4 * cfg.n_segments
        l_r, wheelbase, half_w = pc[i], pc[i + 1], pc[i + 2]
        i += 3
        offsets = [pc[i + j] for j in range(nd)]
        i += nd
        W = {name: pc[i + j] for j, name in enumerate(WEIGHT_NAMES)}
        i += len(WEIGHT_NAMES)
        if i != lay.n_common:
            raise RuntimeError(f"parameter layout mismatch: {i} != {lay.n_common}")
        ob_in = ca.SX.sym("obs", OBS_FIELDS * m)
        hm_in = ca.SX.sym("hom", HOM_FIELDS * m)
        obs = ca.reshape(ob_in, OBS_FIELDS, m)  # column j: slot j
        hom = ca.reshape(hm_in, HOM_FIELDS, m)
        kfac = erfinv_factor(cfg.epsilon)

        xk, uk = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        px, py, psi, v, a, delta, s = (xk[q] for q in range(nx))
        jerk, omega, d = uk[0], uk[1], uk[2]
        xp, yp, psi_p, kappa, e_c = model.path_frame(knots, coeffs, s, px, py, ca)
        beta = ca.atan(l_r / wheelbase * ca.tan(delta))
        s_dot = v * ca.cos(psi + beta - psi_p) / ca.fmax(1.0 - kappa * e_c, 0.2)
        v_ref = spline.evaluate(knots, coeffs["v_ref"], s, 0, "hold", ca)
        cost = W["q_s"] * pseudo_huber(s_dot - v_ref, cfg.huber_speed)
        cost += W["q_c"] * pseudo_huber(e_c, cfg.huber_contour)
        for j in range(m):
            dx, dy = px - obs[0, j], py - obs[1, j]
            cost += W["q_r"] / (dx * dx + dy * dy + cfg.gamma)
        cost += W["q_a"] * a**2 + W["q_omega"] * omega**2 + W["q_j"] * jerk**2
        cost += W["q_slack"] * d
        nxt = ca.vertcat(
            *model.vehicle_step(
                [xk[q] for q in range(nx - 1)], [jerk, omega], cfg.dt, l_r, wheelbase, ca
            ),
            s + cfg.dt * s_dot,
        )

        def path_rows(px, py, psi, s, e_c, d, psi_p) -> list:
            """Road (eq. 2.8), chance (eq. 2.7) and half-space rows at one stage, slack d."""
            b_l = spline.evaluate(knots, coeffs["b_left"], s, 0, "hold", ca)
            b_r = spline.evaluate(knots, coeffs["b_right"], s, 0, "hold", ca)
            rows = [b_l - half_w - e_c + d, e_c + b_r - half_w + d]
            if cfg.road_corners:  # the footprint's corners (front and rear bumper)
                seg = offsets[1] - offsets[0] if nd > 1 else 0.0
                sin_e, cos_e = ca.sin(psi - psi_p), ca.cos(psi - psi_p)
                for ell in (offsets[nd - 1] + 0.5 * seg, offsets[0] - 0.5 * seg):
                    b_lc = spline.evaluate(knots, coeffs["b_left"], s + ell, 0, "hold", ca)
                    b_rc = spline.evaluate(knots, coeffs["b_right"], s + ell, 0, "hold", ca)
                    lat = e_c + ell * sin_e
                    half = half_w * cos_e + cfg.road_corner_margin
                    rows += [b_lc - half - lat + d, lat + b_rc - half + d]
            cos_psi, sin_psi = ca.cos(psi), ca.sin(psi)  # once per stage, not per disc/obstacle
            centres = [(px + offsets[q] * cos_psi, py + offsets[q] * sin_psi) for q in range(nd)]
            for j in range(m):
                mx, my, r = obs[0, j], obs[1, j], obs[2, j]
                sxx, sxy, syy = obs[3, j], obs[4, j], obs[5, j]
                for q in range(nd):
                    qx = centres[q][0] - mx
                    qy = centres[q][1] - my
                    dist2 = qx * qx + qy * qy + 1e-6
                    dist = ca.sqrt(dist2)
                    # a' Sigma a with a = q / dist, as one quotient (a smaller derivative graph)
                    quad = (qx * qx * sxx + 2.0 * qx * qy * sxy + qy * qy * syy) / dist2
                    rows.append(dist - r - kfac * ca.sqrt(2.0 * quad + 1e-8) + d)
            for j in range(m):
                rows.append(hom[0, j] * px + hom[1, j] * py - hom[2, j] + d)
            return rows

        # path constraints (x_k, u_k only)
        rows = path_rows(px, py, psi, s, e_c, d, psi_p)
        stage = ca.Function(
            "ca_mpc_stage",
            [xk, uk, pc, ob_in, hm_in],
            [cost, nxt, ca.vertcat(*rows)],
            ["x", "u", "pc", "obs", "hom"],
            ["cost", "next", "rows"],
        )
        xn = ca.SX.sym("xN", nx)
        _, _, psi_p, _, e_c = model.path_frame(knots, coeffs, xn[6], xn[0], xn[1], ca)
        term = W["q_c_terminal"] * e_c**2 + W["q_heading_terminal"] * 2.0 * (
            1.0 - ca.cos(xn[2] - psi_p)
        )
        term_rows = (
            ca.vertcat(*path_rows(xn[0], xn[1], xn[2], xn[6], e_c, cfg.slack_max, psi_p))
            if cfg.terminal_constraints
            else ca.SX(0, 1)
        )
        terminal = ca.Function(
            "ca_mpc_terminal",
            [xn, pc, ob_in, hm_in],
            [term, term_rows],
            ["x", "pc", "obs", "hom"],
            ["cost", "rows"],
        )
        return stage, terminal

    def _build(self) -> None:
        cfg, lay = self.cfg, self.layout
        n = cfg.horizon_steps
        nx, nu = model.NX, model.NU
        stage, terminal = self._stage_functions()
        self.stage, self.terminal = stage, terminal
        P = ca.SX.sym("p", lay.np)
        pc, obs, hom = lay.stage_params(P)

        X = [ca.SX.sym(f"x{k}", nx) for k in range(n + 1)]
        U = [ca.SX.sym(f"u{k}", nu) for k in range(n)]
        w, g, lbg, ubg, equality = [], [], [], [], []
        cost = 0
        for k in range(n):
            xk, uk = X[k], U[k]
            w += [xk, uk]
            cost_k, nxt, rows = stage(xk, uk, pc, obs[:, k], hom[:, k])
            cost += cost_k
            # dynamics of stage k
            g.append(X[k + 1] - nxt)
            if k == 0:
                self._step = ca.Function("ca_mpc_step", [xk, uk, P], [nxt])
            lbg += [0.0] * nx
            ubg += [0.0] * nx
            equality += [True] * nx
            if k == 0:
                continue
            # path constraints of stage k (x_k, u_k only)
            g.append(rows)
            lbg += [0.0] * rows.numel()
            ubg += [ca.inf] * rows.numel()
            equality += [False] * rows.numel()
        w.append(X[n])
        term_cost, term_rows = terminal(X[n], pc, obs[:, n], hom[:, n])
        cost += term_cost
        if term_rows.numel():  # the terminal stage's path constraints (x_N only)
            g.append(term_rows)
            lbg += [0.0] * term_rows.numel()
            ubg += [ca.inf] * term_rows.numel()
            equality += [False] * term_rows.numel()

        self.equality = np.array(equality, dtype=bool)
        self.lbg = np.array(lbg)
        self.ubg = np.array([np.inf if not np.isfinite(float(u)) else float(u) for u in ubg])
        self._p_dm: tuple | None = None
        self._nlp = {"x": ca.vertcat(*w), "p": P, "f": cost, "g": ca.vertcat(*g)}
        self._rows = ca.Function("ca_mpc_rows", [self._nlp["x"], P], [self._nlp["g"]])
        self._rollout = StageRollout(
            self._step, n, self._rows, stage, lay, compile=cfg.codegen, terminal=terminal
        )
        build_sampler(cfg)  # the returned trajectory's rollout, compiled with the planner
        opts = self._solver_options(equality)
        self.compiled = False
        """The NLP and its derivatives come from compiled stage functions (`stagewise`)."""
        nlp = self._nlp
        if cfg.solver == "sqp-hpipm" and not cfg.jit:
            der = StageDerivatives(stage, terminal, lay, compile=cfg.codegen)
            self.compiled = der.compiled
            if der.compiled:  # else CasADi's own, which the virtual machine runs as fast
                opts.update({"hess_lag": der.hess_lag, "jac_fg": der.jac_fg})
                nlp = der.fg
        plugin = {"ipopt": "ipopt", "fatrop": "fatrop", "sqp-hpipm": "sqpmethod"}[cfg.solver]
        self.solver = ca.nlpsol("ca_mpc_" + cfg.solver.replace("-", "_"), plugin, nlp, opts)
        # bounds
        lbx_s = [-np.inf, -np.inf, -np.inf, 0.0, cfg.a_min, -cfg.steer_max, -np.inf]
        ubx_s = [np.inf, np.inf, np.inf, cfg.v_max, cfg.a_max, cfg.steer_max, np.inf]
        lbu = [-cfg.jerk_max, -cfg.steer_rate_max, 0.0]
        ubu = [cfg.jerk_max, cfg.steer_rate_max, cfg.slack_max]
        self.lbx = np.array((lbx_s + lbu) * n + lbx_s, dtype=float)
        self.ubx = np.array((ubx_s + ubu) * n + ubx_s, dtype=float)

    def _solver_options(self, equality: list[bool]) -> dict:
        cfg = self.cfg
        opts: dict = nlp_options.jit(["-O3", "-march=native"]) if cfg.jit else {}
        if cfg.solver == "ipopt":
            opts |= nlp_options.ipopt(
                cfg.max_iter,
                1e-4,
                1e-2,
                5,
                **nlp_options.IPOPT_WARM_START,
                mu_init=1e-2,
                linear_solver="mumps",
            )
        elif cfg.solver == "fatrop":
            opts |= nlp_options.fatrop(cfg.max_iter, equality, debug=False)
        else:  # sqp-hpipm: a few SQP iterations (merit line search) per cycle
            hpipm = HPIPM_OPTIONS_BEFORE if self.qp_legacy else HPIPM_OPTIONS
            opts |= nlp_options.sqpmethod(
                "hpipm",
                {"hpipm": dict(hpipm)},
                cfg.sqp_iters,
                max_iter_ls=3 if cfg.sqp_iters > 1 else 0,
                tol_pr=1e-4,
                tol_du=1e-3,
                equality=equality,
                # eigen-clip made every hpipm QP fail (an "inf" error; the step was dropped and
                # the guess returned unchanged): regularize converges
                convexify_strategy="regularize",
            )
        return opts

    def solve(
        self,
        p: np.ndarray,
        x_init: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
        lam_x0: np.ndarray | None = None,
        s_max: float = np.inf,
        v_min: np.ndarray | None = None,
    ) -> SolveResult:
        """Solve from the initial state `x_init` (7) with guess `w0`; the progress s stays
        below `s_max` (the end of the route) at every stage and, with `v_min` (N+1), the speed
        of stage k at least v_min[k] (k >= 1: the pull-away)."""
        nx = model.NX
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        ubx[nx - 1 :: nx + model.NU] = s_max
        ubx[-1] = s_max
        if v_min is not None:
            lbx[3 :: nx + model.NU] = np.maximum(lbx[3 :: nx + model.NU], v_min)
        lbx[:nx] = x_init
        ubx[:nx] = x_init
        w0 = (np.clip if LEGACY3 else _clip)(np.asarray(w0, dtype=float), lbx, ubx)
        if self.legacy:
            args = {"x0": w0, "p": p, "lbx": lbx, "ubx": ubx, "lbg": self.lbg, "ubg": self.ubg}
        else:
            args = {"x0": w0, "p": p, "lbx": lbx, "ubx": ubx}
        if self.cfg.solver != "fatrop":
            if lam_g0 is not None:
                args["lam_g0"] = lam_g0
            if lam_x0 is not None:
                args["lam_x0"] = lam_x0
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            sol, stats = self._call(args)
            failed_hard = False
        except RuntimeError as exc:  # a solver that raises instead of returning a status
            failed_hard = True
            err = str(exc)
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        self.cpu_total += cpu
        if failed_hard:
            return SolveResult(
                w=w0,
                lam_g=np.zeros(self.lbg.size),
                lam_x=np.zeros(w0.size),
                cost=float("inf"),
                status=f"error: {err.splitlines()[0][:80]}",
                success=False,
                violation=float("inf"),
                iterations=0,
                solve_time=dt,
                solve_cpu=cpu,
            )
        w = sol["x"]
        gv = sol["g"]
        status = str(stats.get("return_status", "unknown"))
        ok = bool(stats.get("success", False))
        finite = bool(np.all(np.isfinite(w)) if LEGACY3 else np.isfinite(w).all())
        rti = self.cfg.solver == "sqp-hpipm"
        # sqp-hpipm judges the rollout instead (below): the returned point's violation is
        # not needed there (before issue 22 it was computed and dropped)
        viol = self._point_violation(gv, w, lbx, ubx) if self.legacy or not rti else 0.0
        if rti:
            # a few SQP iterations leave dynamics defects, and the softened rows are priced,
            # not fatal: judge what the car would do, the inputs rolled out from x_init,
            # on the collision, road and half-space rows after the slack, in metres
            viol = self.rollout_violation(w, p, x_init, s_max) if finite else float("inf")
            ok = finite and viol <= self.cfg.feas_tol
        elif not ok and status in (
            "Solved_To_Acceptable_Level",
            "Maximum_Iterations_Exceeded",
            "Maximum_Iterations_Reached",
            "acceptable",
        ):
            ok = finite and viol < 1e-3
        return SolveResult(
            w=w,
            lam_g=sol["lam_g"],
            lam_x=sol["lam_x"],
            cost=float(sol["f"][0]),
            status=status,
            success=ok and finite,
            violation=viol,
            iterations=_iterations(stats),
            solve_time=dt,
            converged=bool(stats.get("success", False)),
            solve_cpu=cpu,
        )

    def _point_violation(self, gv, w, lbx, ubx) -> float:
        """Largest constraint / bound violation of the returned point."""
        return float(
            max(
                np.max(np.maximum(self.lbg - gv, 0.0)),
                np.max(np.maximum(gv - self.ubg, 0.0)),
                np.max(np.maximum(lbx - w, 0.0)),
                np.max(np.maximum(w - ubx, 0.0)),
            )
        )

    def _call(self, args: dict) -> tuple[dict, dict]:
        """One call of the nlpsol: (its outputs x, f, g, lam_x, lam_g as new 1-d numpy arrays,
        the call's stats). `args` as for the nlpsol, numpy arrays (lbg / ubg the problem's
        own); a missing lam_x0 / lam_g0 is zero (the nlpsol's default).

        Not `legacy`: through the solver's zero-copy buffer (`mpcc._Buffered`, the MPCC's): the
        inputs copied into arrays the solver reads in place and its outputs taken from arrays
        it writes, so that nothing is converted to or from CasADi's DM (about 0.1 us a number;
        a call passes some 2300 numbers in and 3800 out, lam_p included). The same numbers as
        the dict call (a test)."""
        full = {"lbg": self.lbg, "ubg": self.ubg} | args
        if self.legacy:
            sol = self.solver(**full)
            try:
                stats = self.solver.stats()
            except RuntimeError:  # sqpmethod + hpipm: an unset status string
                stats = self._no_stats()
            return {k: np.asarray(sol[k]).ravel() for k in _OUTPUTS}, stats
        if self._buf is None:
            self._buf = _Buffered(self.solver)
        try:
            out = self._buf(**full)
            stats = self._buf.stats()
        except RuntimeError:
            out, stats = self._buf_out(), self._no_stats()
        return {k: out[k].ravel() for k in _OUTPUTS}, stats

    def _buf_out(self) -> dict:
        return dict(zip(self._buf._names_out, (a.copy() for a in self._buf._out)))

    def _no_stats(self) -> dict:
        return {"return_status": "rti" if self.cfg.solver == "sqp-hpipm" else "unknown"}

    def _params(self, p: np.ndarray):
        """The parameter vector as a CasADi DM, converted once for the calls of one cycle (the
        solve, its rollout check, the guesses' row checks): numpy -> DM costs 0.1 us a number,
        p has over a thousand. The last one is kept with a copy to compare with."""
        if self.legacy:
            return p
        key = np.asarray(p, dtype=float).tobytes()  # bit for bit (a -0.0 is not a 0.0)
        got = self._p_dm
        if got is not None and got[0] == key:
            return got[1]
        dm = ca.DM(p)
        self._p_dm = (key, dm)
        return dm

    def rollout(self, w: np.ndarray, p: np.ndarray, x_init: np.ndarray) -> np.ndarray:
        """The variable vector with its states replaced by the inputs of `w` rolled out from
        `x_init` through the problem's own stage dynamics (no defects)."""
        us = self.layout.split(w)[1]
        return self.layout.join(self._rollout(x_init, us, p), us)

    def rollout_violation(
        self, w: np.ndarray, p: np.ndarray, x_init: np.ndarray, s_max: float = np.inf
    ) -> float:
        """Largest violation of the inequality rows (collision discs, road bounds, homotopy
        half-spaces, each with its stage's slack, which the bounds keep in [0, d_max]) and of
        the progress bound `s_max` (a stop line) along the rolled-out inputs [m]; inf when the
        rollout is not finite."""
        if not (LEGACY or self.legacy) and self._rollout.compiled and self._plain_rows():
            return self._fast_rollout_violation(w, p, x_init, s_max)
        us = self.layout.split(w)[1]
        us = np.clip(
            us, self.lbx[model.NX : model.NX + model.NU], self.ubx[model.NX : model.NX + model.NU]
        )
        if self.legacy:
            g, states = self._rollout.rows_states(x_init, us, self._params(p))
        else:  # numpy in and out through the functions' buffers (no DM)
            g, states = self._rollout.fast_rows_states(x_init, us, np.asarray(p, dtype=float))
        viol = self._inequality_violation(g)
        if np.isfinite(viol) and s_max < x_init[model.NX - 1] + self.cfg.v_max * self.cfg.horizon:
            # a stop line within reach: the progress of the same rollout
            if self.legacy:
                states = self._rollout(x_init, us, p)
            else:
                states = np.vstack([np.asarray(x_init, dtype=float).reshape(1, -1), states])
            s_roll = states[:, model.NX - 1]
            viol = (
                max(viol, float(np.max(s_roll)) - s_max)
                if np.all(np.isfinite(s_roll))
                else float("inf")
            )
        return viol

    def _plain_rows(self) -> bool:
        """Every inequality row is `g >= 0` (lbg 0, ubg inf), as many as the compiled rollout's
        path rows: then `_fast_rollout_violation` gives `rollout_violation`'s number."""
        got = getattr(self, "_plain", None)
        if got is None:
            ineq = ~self.equality
            eq = self._rollout._eq
            got = self._plain = bool(
                np.all(self.lbg[ineq] == 0.0)
                and np.all(self.ubg[ineq] == np.inf)
                and np.array_equal(eq, self.equality)
            )
        return got

    def _fast_rollout_violation(self, w, p, x_init, s_max: float) -> float:
        """`rollout_violation` straight from the compiled rollout's states and path rows (no row
        vector assembled: its dynamics rows are states - states, not finite exactly when the
        states are not; its inequality rows are the path rows, bounded below by 0 only): the
        same number."""
        n, nx, nu = self.cfg.horizon_steps, model.NX, model.NU
        w = np.asarray(w, dtype=float)
        us = w[: n * (nx + nu)].reshape(n, nx + nu)[:, nx:]
        if LEGACY3:
            us = us.clip(self.lbx[nx : nx + nu], self.ubx[nx : nx + nu])
        else:  # the same ufunc without ndarray.clip's wrapper; its bounds sliced once
            bounds = self._u_bounds
            if bounds is None:
                bounds = self._u_bounds = (self.lbx[nx : nx + nu], self.ubx[nx : nx + nu])
            us = _clip(us, *bounds)
        x_init = np.asarray(x_init, dtype=float)
        states, path = self._rollout.fast_states_path(x_init, us, np.asarray(p, dtype=float))
        if not (np.isfinite(states).all() and np.isfinite(path).all()):
            return float("inf")
        if LEGACY3:
            viol = float(max(np.max(np.maximum(0.0 - path, 0.0), initial=0.0), 0.0))
        else:  # np.max's reduction without its wrapper (axis None: every element)
            viol = float(max(_max_reduce(np.maximum(0.0 - path, 0.0), None, initial=0.0), 0.0))
        if s_max < x_init[nx - 1] + self.cfg.v_max * self.cfg.horizon:
            # a stop line within reach: the progress of the same rollout
            s_roll = states.reshape(n, nx)[:, nx - 1]
            top = np.max(s_roll) if LEGACY3 else _max_reduce(s_roll, None)
            viol = max(viol, float(max(x_init[nx - 1], top)) - s_max)
        return viol

    def row_violation(self, w: np.ndarray, p: np.ndarray) -> float:
        """Largest violation of the inequality rows at the variable vector `w` as it is (its
        slacks included) [m]; inf when not finite."""
        if self.legacy:
            return self._inequality_violation(np.asarray(self._rows(w, self._params(p))).ravel())
        if self._rows_buf is None:
            self._rows_buf = _Buffered(self._rows)
        w = np.asarray(w, dtype=float)
        return self._inequality_violation(self._rows_buf(w, np.asarray(p, dtype=float))[0])

    def _inequality_violation(self, g: np.ndarray) -> float:
        if not np.all(np.isfinite(g)):
            return float("inf")
        if self._ineq is None:  # the inequality rows' bounds, taken once
            ineq = ~self.equality
            self._ineq = (ineq, self.lbg[ineq], self.ubg[ineq])
        ineq, lb, ub = self._ineq
        gi = g[ineq]
        return float(
            max(
                np.max(np.maximum(lb - gi, 0.0), initial=0.0),
                np.max(np.maximum(gi - ub, 0.0), initial=0.0),
            )
        )


_OUTPUTS = ("x", "f", "g", "lam_x", "lam_g")
"""The nlpsol outputs a solve uses (not lam_p)."""


def _iterations(stats: dict) -> int:
    """Iteration count from a solver's stats (ipopt / fatrop: iter_count; sqpmethod: 1 RTI)."""
    if "iter_count" in stats:
        return int(stats["iter_count"])
    its = stats.get("iterations")
    if isinstance(its, dict) and its.get("iter"):
        return int(its["iter"][-1])
    return 0
