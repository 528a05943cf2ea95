"""`mpcc`: the Model Predictive Contouring Controller of EXP8 (D4.2 section 5).

Prediction model: the blended kinematic/dynamic single-track model with extended Fiala tyres
(`planners.vehicle`, eqs. 5.1-5.10), integrated with RK4 (`substeps` per stage). States
x = [X, Y, phi, v_x, v_y, r, theta, delta, F_x], inputs u = [delta_dot, F_x_dot] plus one slack
per stage that softens every inequality but the actuator bounds.

Cost per stage k = 1..N:

- contouring error e_c and lag error e_l to the reference path, with the path linearised at the
  stage's arc-length guess s_k (from the previous solution): e_c = n(s_k) . (P - p(s_k)),
  e_l = t(s_k) . (P - p(s_k)) - (theta_k - s_k), theta being the travelled distance (eq. 5.1);
- tracking of the *given* trajectory (the motion planner's, here `lane-follow`'s, as in the
  Autoware architecture of section 5.2): position at the stage's time and its speed;
- a progress reward -q_progress (theta_N - theta_0);
- input-rate penalties on delta_dot and F_x_dot, and a small one on delta;
- obstacles: a hinge penalty q_obs max(0, R + r_disc + d_safe - d)^2 on the distance d of each
  vehicle disc to each predicted obstacle circle of radius
  R = R_obs + sqrt(chi2_2(0.95) lambda_max(Sigma_xy)) (eq. 5.11);
- the slack, linearly and quadratically.

Constraints: the dynamics; actuator bounds (road-wheel angle and rate, force rate); and, softened
by the stage's slack, obstacle discs (d >= R + r_disc), the road corridor for the front and rear
bumper corners, each axle's friction circle |F_x,i| <= 0.95 mu F_z,i, and each axle's slip
angle |alpha_i| <= alpha_thr,i (the tyre stays below its peak: the vehicle stays stable).

Section 5.2's two modes share one solver (built once, with parameters): while the given
trajectory keeps clear of every predicted obstacle by `safe_distance` and is feasible for the
model (|a_lon| and v^2 kappa within `feasible_share * mu g`), the MPCC *tracks* it; otherwise it
*replans*: the trajectory-tracking weights go to zero, the speed reference becomes the target
speed and the corridor's left bound widens by `evasion_left` (the oncoming lane as escape room),
so contouring, progress and the obstacle terms decide the manoeuvre.

Solver: CasADi `nlpsol` with a stage-ordered NLP (x0, u0, x1, ..., x_N), warm started from the
shifted previous solution; the plug-in is a setting (`MpccSolver`). The default is a real-time
iteration: one Gauss-Newton SQP step per cycle with the hpipm QP solver (the NLP then carries
one dummy stage so that x_N's constraints have a slack), a fallback solve when the step is
rejected, and a symmetry break of guesses running through an obstacle's centre.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import casadi as ca
import numpy as np

from hdmap.npfast import all_true, any_true, clip, interp, max_reduce, min_reduce
from hdmap.polyline import project_on_polyline
from v2x.plan import ObjectClass, PlanRequest, Trajectory, TrajectoryStatus

from . import nlp_options
from .base import Planner
from .lane_follow import LaneFollowPlanner, LaneFollowSettings, ReferenceProjector
from .mpcc_settings import MpccSettings, MpccSolver
from .vehicle import SingleTrackModel, SingleTrackParams, TyreParams
from .vehicle.footprint import cog_to_centre, corner_offsets
from .vehicle.params import G
from .vehicle.single_track import NU, NX, drag_force

CHI2_2_95 = 5.991464547107979
"""chi-squared quantile, 2 degrees of freedom, p = 0.95 (eq. 5.11)."""


def obstacle_radius(length: float, width: float, var: float) -> float:
    """R_obs + sqrt(chi2_2(0.95) lambda_max(Sigma_xy)) of eq. 5.11 with Sigma = var I [m]."""
    return 0.5 * math.hypot(length, width) + math.sqrt(CHI2_2_95 * max(var, 0.0))


class MpccPlanner(Planner):
    """EXP8's MPCC; solver built once, parameters per request, warm-started."""

    name = "mpcc"

    def __init__(
        self,
        settings: MpccSettings | None = None,
        solver: MpccSolver | None = None,
        vehicle: SingleTrackParams | None = None,
        tyres: TyreParams | None = None,
        lane: LaneFollowSettings | None = None,
        legacy: bool = False,
    ) -> None:
        self.legacy = legacy
        """True: each cycle's work outside the solver as before issue #22's overhead work
        (per-stage Python loops on numpy scalars, every projection from scratch, the solver
        called through CasADi's dict interface, lane-follow's `legacy` path); the same plans
        bit for bit (tests/test_mpcc_speed.py), kept for bench_mpcc's before and after."""
        self.settings = s = settings or MpccSettings()
        if s.steps < 2 or s.dt <= 0.0 or s.substeps < 1:
            raise ValueError("MPCC needs steps >= 2, dt > 0 and substeps >= 1")
        self.solver_settings = sol = solver or MpccSolver()
        if (
            (sol.sqp_iterations is not None and sol.sqp_iterations < 1)
            or sol.qp_iter_max < 1
            or sol.rti_line_search < 0
            or sol.rti_extra_iterations < 0
            or not 0.0 <= sol.rti_tolerance <= sol.rti_max_violation
        ):
            raise ValueError(
                "MPCC solver needs sqp_iterations >= 1 (or None), qp_iter_max >= 1, "
                "rti_line_search >= 0, rti_extra_iterations >= 0 "
                "and 0 <= rti_tolerance <= rti_max_violation"
            )
        self.model = SingleTrackModel(vehicle, tyres)
        self.given = LaneFollowPlanner(
            replace(lane or LaneFollowSettings(), horizon=max(s.steps * s.dt + 0.5, 3.0)),
            legacy=legacy,
        )
        self._geometry: tuple | None = None
        self._solver = None
        self._x_scale = np.ones(NX)
        self._x_scale[8] = 1000.0
        self._u_scale = np.array([1.0, 1000.0, 1.0])
        self.mode = "track"
        """"track" or "replan": what the last cycle did."""
        self.stats = {
            "solves": 0,
            "failures": 0,
            "replans": 0,
            "iterations": 0,
            "fallbacks": 0,
            "symmetry_breaks": 0,
        }
        """Counters since construction: solver calls, unusable results (returned as `degraded`
        or `failed`), replanning cycles, solver iterations, RTI steps rejected and redone by
        the fallback solve, and guesses moved off an obstacle's centre."""
        self.reset()
        # build for the default car now (a planner process is ready before its first request);
        # a request with another footprint rebuilds once
        from .models import VehicleParams

        d = VehicleParams()
        self._build(d.length, d.width, d.cog_to_centre)

    def reset(self) -> None:
        self._warm: np.ndarray | None = None
        self._lam_g: np.ndarray | None = None
        self.given.reset()

    # -- the OCP, built once ----------------------------------------------------------------
    def _build(self, length: float, width: float, cog_to_centre: float) -> None:
        s, m = self.settings, self.model
        p = m.params
        N, K, D = s.steps, s.obstacles, s.discs
        F = self._F = self._F_num = m.step(s.substeps)
        nu = NU + 1  # + slack
        # per-stage parameters: xr yr cos sin s_ref bl br xg yg vref wtrack + K*(ox oy R)
        npk = 11 + 3 * K
        x0 = ca.SX.sym("x0", NX)
        mu = ca.SX.sym("mu")
        P = ca.SX.sym("P", npk, N)
        # decision variables are scaled (F_x and its rate in kN): x = SX * x_scaled
        sx, su = ca.DM(self._x_scale), ca.DM(self._u_scale)
        xsc = [ca.SX.sym(f"x{k}", NX) for k in range(N + 1)]
        usc = [ca.SX.sym(f"u{k}", nu) for k in range(N)]
        xs = [sx * v for v in xsc]
        us = [su * v for v in usc]
        w, lbw, ubw = [], [], []
        g, lbg, ubg = [], [], []
        J = 0
        res = []  # least-squares residuals: J = sum(res^2) + linear terms
        inf = ca.inf
        x_lb = [-inf] * NX
        x_ub = [inf] * NX
        x_lb[3], x_ub[3] = 0.0, 60.0
        x_lb[7], x_ub[7] = -s.max_steer, s.max_steer
        x_lb[8], x_ub[8] = -2.0 * p.m * G, p.m * s.max_accel
        u_lb = [-s.max_steer_rate, -p.m * s.max_jerk, 0.0]
        u_ub = [s.max_steer_rate, p.m * s.max_jerk, inf]
        r_disc = math.hypot(length / (2 * D), width / 2)
        offsets = [cog_to_centre + length * ((2 * j + 1) / (2 * D) - 0.5) for j in range(D)]
        fl, rl, rr, fr = corner_offsets(length, width, cog_to_centre)
        eq: list[bool] = []

        def stage(xk, sl, pk, constrained: bool) -> None:
            """Cost terms of state xk against stage parameters pk and, if `constrained`, its
            constraints softened by the slack sl (rows appended to g)."""
            nonlocal J
            X, Y, phi, vx, th, delta, fx = xk[0], xk[1], xk[2], xk[3], xk[6], xk[7], xk[8]
            xr, yr, c, sn, sref, bl, br, xg, yg, vref, wtr = (pk[i] for i in range(11))
            dxr, dyr = X - xr, Y - yr
            e_c = -sn * dxr + c * dyr
            e_l = c * dxr + sn * dyr - (th - sref)
            res.extend(
                [
                    math.sqrt(s.q_contour) * e_c,
                    math.sqrt(s.q_lag) * e_l,
                    wtr * math.sqrt(s.q_track) * (X - xg),
                    wtr * math.sqrt(s.q_track) * (Y - yg),
                    math.sqrt(s.q_speed) * (vx - vref),
                    math.sqrt(s.r_steer) * delta,
                ]
            )
            cph, sph = ca.cos(phi), ca.sin(phi)

            def row(expr, lo, hi):
                g.append(expr)
                lbg.append(lo)
                ubg.append(hi)
                eq.append(False)

            for i in range(K):
                ox, oy, R = pk[11 + 3 * i], pk[12 + 3 * i], pk[13 + 3 * i]
                for off in offsets:
                    dist = ca.sqrt((X + off * cph - ox) ** 2 + (Y + off * sph - oy) ** 2 + 1e-6)
                    res.append(math.sqrt(s.q_obstacle) * ca.fmax(0.0, R + r_disc + s.d_safe - dist))
                    if constrained:
                        row(dist - (R + r_disc) + sl, 0.0, inf)
            if not constrained:
                return
            J += s.q_slack * sl
            res.append(math.sqrt(s.q_slack2) * sl)
            # road corridor: the left corners against the left bound, the right ones against
            # the right bound (the other pairings cannot bind while |heading error| < 90 deg)
            for lon, lat in (fl, fr, rl, rr):
                d = -sn * (X + lon * cph - lat * sph - xr) + c * (Y + lon * sph + lat * cph - yr)
                row(
                    d - (bl - s.road_margin) - sl if lat > 0 else -(br - s.road_margin) - d - sl,
                    -inf,
                    0.0,
                )
            out = m.outputs(xk, [0.0, 0.0], mu)
            a_f, a_r, fz_f, fz_r, thr_f, thr_r = out[0], out[1], out[4], out[5], out[6], out[7]
            for share, fz in ((p.front_share, fz_f), (1.0 - p.front_share, fz_r)):
                for sign in (1.0, -1.0):  # |F_x,i| <= 0.95 mu F_z,i as two smooth rows
                    row((sign * share * fx - s.friction_share * mu * fz) / 1000.0 - sl, -inf, 0.0)
            for a, thr in ((a_f, thr_f), (a_r, thr_r)) if s.slip_limit > 0.0 else ():
                for sign in (1.0, -1.0):
                    row(sign * a - s.slip_limit * thr - 0.1 * sl, -inf, 0.0)

        # variables in stage order (x0, u0, x1, u1, ..., xN). With ipopt (and sqpmethod) the
        # rows after stage k's dynamics constrain x_{k+1}, softened by u_k's slack, so every
        # predicted state x_1..x_N is constrained. fatrop's structure detection needs stage-k
        # rows in x_k and u_k only: there they constrain x_k (x_0 is fixed and x_N carries
        # costs only), which leaves the horizon's last state unconstrained. In the full
        # wet-evasion run that difference mattered (the ego hit the pedestrian), so the
        # fatrop layout is not the default.
        staged = self.solver_settings.plugin == "fatrop"
        # hpipm (sqpmethod's QP solver) takes the OCP layout [x0 u0 | x1 u1 | ... | x_M] with
        # stage-k rows in x_k, u_k and rows on x_M without a control: to constrain x_N softened
        # by a slack, the hpipm layout appends one dummy stage, u_N = [0, 0, slack_N] and
        # x_{N+1} = x_N, so that stage k = 1..N constrains x_k with u_k's slack (every
        # predicted state, as with ipopt) and x_{N+1} carries nothing
        hp = self._hpipm_layout()
        if hp:
            xsc.append(ca.SX.sym(f"x{N + 1}", NX))
            usc.append(ca.SX.sym(f"u{N}", nu))
            xs.append(sx * xsc[-1])
            us.append(su * usc[-1])
        stage_rows = []
        for k in range(N + 1 if hp else N):
            w += [xsc[k], usc[k]]
            if k == 0:
                lbw += list(np.zeros(NX))
                ubw += list(np.zeros(NX))  # replaced by x0 below
            else:
                lbw += x_lb
                ubw += x_ub
            n_rows = len(g)
            if k < N:
                lbw += u_lb
                ubw += u_ub
                g.append((xs[k + 1] - F(xs[k], us[k][:NU], mu, s.dt)) / sx)
            else:  # the dummy stage: x_{N+1} = x_N
                lbw += [0.0, 0.0, 0.0]
                ubw += [0.0, 0.0, inf]
                g.append(xsc[k + 1] - xsc[k])
            lbg += [0.0] * NX
            ubg += [0.0] * NX
            eq += [True] * NX
            uk = us[k]
            if k < N:
                res.extend(
                    [math.sqrt(s.r_steer_rate) * uk[0], math.sqrt(s.r_force_rate) * uk[1] / 1000.0]
                )
            if hp:
                if k >= 1:
                    stage(xs[k], uk[NU], P[:, k - 1], True)
                else:
                    J += s.q_slack * uk[NU]
            elif not staged:
                stage(xs[k + 1], uk[NU], P[:, k], True)
            elif k >= 1:
                stage(xs[k], uk[NU], P[:, k - 1], True)
            else:
                J += s.q_slack * uk[NU]  # stage 0 is fixed: its slack has nothing to soften
            stage_rows.append(sum(int(e.numel()) for e in g[n_rows:]) - NX)
        if staged:
            stage(xs[N], None, P[:, N - 1], False)
        w.append(xsc[-1])
        lbw += [-inf] * NX if hp else x_lb
        ubw += [inf] * NX if hp else x_ub
        J -= s.q_progress * (xs[N][6] - xs[0][6])
        r_all = ca.vertcat(*res)
        J += ca.sumsqr(r_all)
        wv, pv = ca.vertcat(*w), ca.vertcat(x0, mu, ca.vec(P))
        nlp = {"x": wv, "f": J, "g": ca.vertcat(*g), "p": pv}
        self._nlp, self._residuals = nlp, r_all  # CasADi's own NLP (tests compare with it)
        # the initial state is fixed through bounds: x0 enters as parameter only for symmetry
        self.stagewise = None
        """The hpipm layout's NLP as one stage function with compiled derivatives
        (`planners.stagewise.StageDerivatives`, setting `MpccSolver.codegen`); None when not
        used (another layout, codegen off, or no working C compiler)."""
        if hp:

            def stage_function() -> tuple[ca.Function, ca.Function]:
                """(stage, terminal) of the hpipm layout, in the scaled variables: stage k =
                0..N (x_k, u_k, mu, q_k) -> (cost, x_{k+1}, rows of x_k, residuals), q_k =
                (stage k's parameter column P[:, k-1], first, last): stage 0 (first) has only
                its input-rate residuals and its slack's price, and no rows (the assembly
                drops them; its column is a copy of stage 1's); stage N (last) is the dummy
                one, x_{N+1} = x_N, without input-rate residuals, with theta's progress
                reward; the terminal x_{N+1} carries nothing. The same expressions as the
                NLP above (`stage`), collected from one call of it."""
                nonlocal J
                xsk, usk = ca.SX.sym("xs", NX), ca.SX.sym("us", nu)
                q = ca.SX.sym("q", npk + 2)
                first, last = q[npk], q[npk + 1]
                xk, uk = sx * xsk, su * usk
                saved = (J, len(res), len(g), len(lbg), len(ubg), len(eq))
                J = 0
                stage(xk, uk[NU], q[:npk], True)
                st_lin, st_res, st_rows = J, res[saved[1] :], g[saved[2] :]
                J = saved[0]
                del res[saved[1] :], g[saved[2] :], lbg[saved[3] :], ubg[saved[4] :]
                del eq[saved[5] :]
                rate = [
                    math.sqrt(s.r_steer_rate) * uk[0],
                    math.sqrt(s.r_force_rate) * uk[1] / 1000.0,
                ]
                r_k = ca.vertcat(
                    *[(1.0 - last) * e for e in rate], *[(1.0 - first) * e for e in st_res]
                )
                cost = (
                    ca.sumsqr(r_k)
                    + (1.0 - first) * st_lin
                    + first * s.q_slack * uk[NU]
                    - s.q_progress * (last - first) * xk[6]
                )
                nxt = (1.0 - last) * F(xk, uk[:NU], mu, s.dt) / sx + last * xsk
                stage_fn = ca.Function(
                    "mpcc_stage",
                    [xsk, usk, mu, q],
                    [cost, nxt, ca.vertcat(*st_rows), r_k],
                    ["x", "u", "mu", "q"],
                    ["cost", "next", "rows", "res"],
                )
                xt = ca.SX.sym("xt", NX)
                terminal = ca.Function(
                    "mpcc_terminal",
                    [xt, mu, q],
                    [ca.SX(1, 1), ca.SX(0, 1), ca.SX(0, 1)],
                    ["x", "mu", "q"],
                    ["cost", "rows", "res"],
                )
                return stage_fn, terminal

            self.stage, self.terminal = stage_function()
            if self.solver_settings.codegen and self.solver_settings.plugin == "sqpmethod":
                from .stagewise import StageDerivatives

                der = StageDerivatives(
                    self.stage, self.terminal, _StageLayout(N, npk), hessian="gauss-newton"
                )
                if der.compiled:  # else CasADi's own, which the virtual machine runs as fast
                    self.stagewise = der
                    from .stagewise import compiled

                    self._F_num = compiled(F)[0]  # the warm start's step
        sol = self.solver_settings
        n_g = int(nlp["g"].numel())

        def gn_hessian(triu: bool) -> ca.Function:
            """Gauss-Newton: the cost's residual Jacobian J_r, 2 sigma J_r' J_r; the
            constraints' curvature is left out (it is what makes the exact Hessian expensive
            here). ipopt wants the upper triangle, sqpmethod all of it."""
            jr = ca.jacobian(r_all, wv)
            sigma, lam = ca.SX.sym("sigma"), ca.SX.sym("lam", n_g)
            hess = 2.0 * sigma * ca.mtimes(jr.T, jr)
            return ca.Function(
                "hess_gn",
                [wv, pv, sigma, lam],
                [ca.triu(hess) if triu else hess],
                ["x", "p", "lam:f", "lam:g"],
                ["triu:hess:gamma:x:x" if triu else "hess:gamma:x:x"],
            )

        common: dict = {"expand": sol.expand, "calc_lam_p": False}
        if sol.jit:  # compiled by the machine's C compiler at build time (slow, optional)
            common.update(nlp_options.jit(["-O1"]))

        def ipopt_options(hessian: str) -> dict:
            o = common | nlp_options.ipopt(
                s.max_iter,
                1e-4,
                1e-2,
                3,
                mu_init=1e-2,
                **nlp_options.IPOPT_WARM_START,
                linear_solver="mumps",
                hessian_approximation="limited-memory" if hessian == "limited-memory" else "exact",
            )
            if hessian == "gauss-newton":
                o["hess_lag"] = gn_hessian(True)
            return o

        if sol.plugin == "fatrop":  # exact Hessian only
            opts = common | nlp_options.fatrop(s.max_iter, eq)
        elif sol.plugin == "ipopt":
            opts = ipopt_options(sol.hessian)
        else:
            max_iter = sol.sqp_iterations or s.max_iter
            if sol.qpsol == "hpipm":
                # one OCP-structured QP per SQP iteration (the structure given, not detected)
                qp = {
                    "N": N + 1,
                    "nx": [NX] * (N + 2),
                    "nu": [nu] * (N + 1) + [0],
                    "ng": stage_rows + [0],
                    "hpipm": {
                        "mode": sol.hpipm_mode
                        if sol.sqp_iterations is None
                        else sol.rti_hpipm_mode,
                        "warm_start": 1,
                        "iter_max": sol.qp_iter_max,
                    },
                }
                opts = common | nlp_options.sqpmethod(
                    "hpipm", qp, max_iter, tol_pr=1e-6, tol_du=1e-4
                )
            else:
                opts = common | nlp_options.sqpmethod("qrqp", nlp_options.QRQP_QUIET, max_iter)
            if sol.hessian == "gauss-newton":
                opts["hess_lag"] = gn_hessian(False)
            elif sol.hessian == "exact":
                opts["convexify_strategy"] = "eigen-clip"
            else:
                opts["hessian_approximation"] = "limited-memory"
            if sol.sqp_iterations is not None:
                # real-time iteration: sqp_iterations steps (damped by the merit line search
                # unless rti_line_search = 0), then up to rti_extra_iterations more while the
                # new point violates a row by more than rti_tolerance
                opts["max_iter_ls"] = sol.rti_line_search
                tolerances = {k: opts[k] for k in ("tol_pr", "tol_du") if k in opts}
                if sol.rti_extra_iterations:
                    opts.update(
                        min_iter=sol.sqp_iterations,
                        max_iter=sol.sqp_iterations + sol.rti_extra_iterations,
                        tol_pr=sol.rti_tolerance,
                        tol_du=1e20,
                    )
            if self.stagewise is not None and sol.hessian == "gauss-newton":
                # the compiled stage-wise derivatives (an external function cannot be expanded)
                opts.pop("expand", None)
                opts.update(hess_lag=self.stagewise.hess_lag, jac_fg=self.stagewise.jac_fg)
        nlp_main = nlp
        if "jac_fg" in opts:
            nlp_main = self.stagewise.fg
        self._solver = ca.nlpsol("mpcc", sol.plugin, nlp_main, opts)
        self._fallback = None
        if sol.plugin == "sqpmethod" and sol.sqp_iterations is not None and sol.fallback == "ipopt":
            # the same NLP solved by ipopt (Gauss-Newton) when an RTI step is rejected
            self._fallback = ca.nlpsol("mpcc_fallback", "ipopt", nlp, ipopt_options("gauss-newton"))
        elif sol.plugin == "sqpmethod" and sol.sqp_iterations is not None and sol.fallback == "sqp":
            # ... or by the same SQP with its line search, a few iterations from the same guess
            fb = dict(opts, max_iter=sol.fallback_iterations)
            for k in ("max_iter_ls", "min_iter", "tol_pr", "tol_du"):
                fb.pop(k, None)
            fb.update(tolerances)  # the fallback converges to the solver's own tolerances
            if sol.qpsol == "hpipm":  # ... with the converging SQPs' QP preset
                qp_fb = dict(fb["qpsol_options"])
                qp_fb["hpipm"] = dict(qp_fb["hpipm"], mode=sol.hpipm_mode)
                fb["qpsol_options"] = qp_fb
            self._fallback = ca.nlpsol("mpcc_fallback", "sqpmethod", nlp_main, fb)
        if nlp_main is nlp:
            self._g_fn = ca.Function("mpcc_g", [wv, pv], [nlp["g"]])
        else:  # the compiled NLP's rows (the same numbers up to rounding)
            Wm, Pm = ca.MX.sym("w", wv.numel()), ca.MX.sym("p", pv.numel())
            self._g_fn = ca.Function("mpcc_g", [Wm, Pm], [nlp_main(x=Wm, p=Pm)["g"]])
        self._stages = N + 1 if hp else N
        self._scale = np.concatenate(
            [np.tile(np.concatenate([self._x_scale, self._u_scale]), self._stages), self._x_scale]
        )
        self._lbw = np.array(lbw, dtype=float) / self._scale
        self._ubw = np.array(ubw, dtype=float) / self._scale
        self._lbg, self._ubg = np.array(lbg, dtype=float), np.array(ubg, dtype=float)
        self._nw = self._lbw.size
        self._stride = stride = NX + nu
        self._npk = npk
        self._r_disc = r_disc
        self._geometry = (length, width, cog_to_centre)
        self._call = _Buffered(self._solver)
        self._step = _Buffered(self._F_num)
        self._theta_idx = slice(stride + 6, N * stride + 7, stride)

    def solver_stats(self) -> dict:
        """The last cycle's main solver statistics (CasADi's `stats()`)."""
        return self._call.stats() if not self.legacy else self._solver.stats()

    def _hpipm_layout(self) -> bool:
        sol = self.solver_settings
        return sol.plugin == "sqpmethod" and sol.qpsol == "hpipm"

    # -- one cycle ----------------------------------------------------------------------------
    def plan(self, request: PlanRequest) -> Trajectory:
        if self.legacy:
            return self._plan_legacy(request)
        t0 = time.perf_counter()
        s, p = self.settings, self.model.params
        ego = request.ego
        geom = (ego.length, ego.width, cog_to_centre(ego.cog_to_front, ego.length))
        if self._solver is None or geom != self._geometry:
            self._build(*geom)
            self._warm = None
        N, stride = s.steps, self._stride
        ref = request.reference
        proj = ReferenceProjector.of(ref)  # shared with lane-follow's plan of this request
        vy = ego.lateral_speed
        vx = math.sqrt(max(ego.speed**2 - vy**2, 0.0))
        s0, _d0 = proj.point(ego.x, ego.y)
        fx0 = p.m * ego.accel + float(drag_force(vx, p))
        mu = request.friction
        x0 = np.array(
            [ego.x, ego.y, ego.heading, vx, vy, ego.yaw_rate, s0, ego.steer, fx0], dtype=float
        )
        x0[7] = min(max(x0[7], -s.max_steer), s.max_steer)
        x0[8] = min(max(x0[8], -2.0 * p.m * G), p.m * s.max_accel)
        given = self.given.plan(request)
        taus = request.t + s.dt * np.arange(1, N + 1)
        obstacles = self._obstacles(request, taus, proj)
        replan = self._needs_replan(request, given, obstacles, taus)
        self.mode = "replan" if replan else "track"
        self.stats["replans"] += int(replan)
        # arc-length guesses per stage from the warm start (or the given trajectory)
        if self._warm is not None:
            w0 = self._shifted_warm(x0, mu)
        else:
            w0 = self._initial_guess(x0, given, taus)
        theta = w0[self._theta_idx].copy()
        Pm = self._stage_params(request, given, taus, theta, obstacles, replan)
        plugin = self.solver_settings.plugin
        if replan and plugin == "sqpmethod":
            self._break_symmetry(w0, Pm)
        lbw, ubw = self._lbw.copy(), self._ubw.copy()
        w0[:NX] = x0
        w0 = w0 / self._scale
        lbw[:NX] = ubw[:NX] = w0[:NX]
        w0 = clip(w0, lbw, ubw)
        args = dict(
            x0=w0,
            lbx=lbw,
            ubx=ubw,
            lbg=self._lbg,
            ubg=self._ubg,
            p=np.concatenate([x0, [mu], Pm.reshape(-1, order="F")]),
        )
        if self._lam_g is not None and plugin in ("ipopt", "sqpmethod"):
            args["lam_g0"] = self._lam_g
        self._last_p = args["p"]
        sol = self._call(**args)  # numpy in and out (CasADi's dict call converts to DM)
        st = self._call.stats()
        self.stats["solves"] += 1
        self.stats["iterations"] += int(st.get("iter_count", 0))
        sset = self.solver_settings
        if plugin == "sqpmethod" and sset.sqp_iterations is not None:
            # a real-time iteration is not converged by construction: its step is `ok` when the
            # new point keeps every constraint within rti_tolerance, usable (degraded, the next
            # cycle continues from it) up to rti_max_violation, rejected beyond
            w_new = sol["x"]
            viol = self._step_violation(w_new, args["p"], sol["g"])
            slack = (
                float(max_reduce(w_new[NX + NU : self._stages * stride : stride]))
                * self._u_scale[NU]
            )
            ok = viol <= sset.rti_tolerance and slack <= sset.rti_max_slack
            reject = viol > sset.rti_max_violation or slack > sset.rti_max_slack
        else:
            ok = st["success"] or st.get("return_status") == "Solved_To_Acceptable_Level"
            reject = False
        if reject and self._fallback is not None:
            self.stats["fallbacks"] += 1
            fb = dict(args)
            if sset.fallback == "ipopt":
                fb.pop("lam_g0", None)  # the RTI's multipliers are no warm start for ipopt
            sol = {k: v.full().ravel() for k, v in self._fallback(**fb).items()}
            fst = self._fallback.stats()
            self.stats["iterations"] += int(fst.get("iter_count", 0))
            ok = fst["success"] or fst.get("return_status") == "Solved_To_Acceptable_Level"
            if sset.fallback == "sqp" and not ok:
                ok = self._step_violation(sol["x"], args["p"], sol["g"]) <= sset.rti_tolerance
        wopt = sol["x"] * self._scale
        if not all_true(np.isfinite(wopt)):
            self.stats["failures"] += 1
            self._warm = self._lam_g = None
            return self._failed(request, given, t0)
        if not ok:
            self.stats["failures"] += 1
        self._warm = wopt
        self._lam_g = sol["lam_g"]
        return self._trajectory(request, wopt, ok, t0)

    def _break_symmetry(self, w: np.ndarray, Pm: np.ndarray) -> None:
        """Guessed positions inside an obstacle's circle and laterally within `sym_band` of its
        centre move to the circle's left edge (the side the replanning corridor opens), in
        place. A Newton-type step linearises the distance at the guess: through the centre of
        an obstacle standing on the path the lateral gradient vanishes, and one SQP step brakes
        into the softened constraint rather than going round; off-centre guesses keep theirs.
        (In Python floats: the same IEEE operations as on numpy scalars, at a fraction of
        their cost.)"""
        s, band = self.settings, self.solver_settings.sym_band
        stride, need = self._stride, self._r_disc + s.d_safe
        cols = Pm.T.tolist()
        xy = list(zip(w[stride::stride][: s.steps].tolist(), w[stride + 1 :: stride].tolist()))
        moved = False
        for k in range(1, s.steps + 1):
            pk = cols[k - 1]
            xr, yr, c, sn, edge = pk[0], pk[1], pk[2], pk[3], pk[5] - s.road_margin
            X, Y = xy[k - 1]
            hit = False
            for i in range(s.obstacles):
                ox, oy, R = pk[11 + 3 * i], pk[12 + 3 * i], pk[13 + 3 * i]
                lat_o = -sn * (ox - xr) + c * (oy - yr)
                lat = -sn * (X - xr) + c * (Y - yr)
                if math.hypot(X - ox, Y - oy) >= R + need or abs(lat - lat_o) > band:
                    continue
                lat = min(lat_o + R + need, edge)
                lon = c * (X - xr) + sn * (Y - yr)
                X, Y = xr + lon * c - lat * sn, yr + lon * sn + lat * c
                hit = True
            if hit:
                i0 = k * stride
                w[i0], w[i0 + 1] = X, Y
                moved = True
        if moved:
            self.stats["symmetry_breaks"] += 1
        if self._stages > s.steps:
            j = (s.steps + 1) * stride
            w[j : j + 2] = w[s.steps * stride : s.steps * stride + 2]

    def _step_violation(self, w_scaled: np.ndarray, p: np.ndarray, g=None) -> float:
        """The largest constraint violation at the new point (the dynamics rows in state
        units: m, rad, m/s, kN); inf when the step is not finite. `g`: the rows at that
        point when known (sqpmethod returns them: they are evaluated at its last iterate)."""
        if not all_true(np.isfinite(w_scaled)):
            return math.inf
        gv = np.array(self._g_fn(w_scaled, p) if g is None else g).ravel()
        if not all_true(np.isfinite(gv)):
            return math.inf
        return float(max_reduce(np.maximum(self._lbg - gv, 0.0) + np.maximum(gv - self._ubg, 0.0)))

    # -- pieces -------------------------------------------------------------------------------
    def _obstacles(
        self, request: PlanRequest, taus: np.ndarray, proj: ReferenceProjector | None = None
    ) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """The nearest relevant objects as predicted circles (x_k, y_k, R) over the horizon
        (the candidates' first and last predicted centres projected in one call)."""
        s = self.settings
        ego, ref = request.ego, request.reference
        proj = proj or ReferenceProjector.of(ref)
        ch, sh = math.cos(ego.heading), math.sin(ego.heading)
        reach = max(ego.speed, 1.0) * s.steps * s.dt + 10.0
        dt_rel = taus - request.t
        cand = []
        for o in request.objects:
            dx, dy = o.x - ego.x, o.y - ego.y
            dist = math.hypot(dx, dy)
            if dist > reach + 20.0 or dx * ch + dy * sh < -ego.length:
                continue
            ox = o.x + o.speed * math.cos(o.heading) * dt_rel
            oy = o.y + o.speed * math.sin(o.heading) * dt_rel
            cand.append((o, dist, ox, oy))
        if not cand:
            return []
        # relevant when within the widened corridor somewhere along the horizon
        _, d_ends = proj.project(
            [float(e) for _, _, ox, _ in cand for e in (ox[0], ox[-1])],
            [float(e) for _, _, _, oy in cand for e in (oy[0], oy[-1])],
        )
        d_ends = d_ends.tolist()
        bl_max, br_max = float(max_reduce(ref.b_left)), float(max_reduce(ref.b_right))
        out = []
        for j, (o, dist, ox, oy) in enumerate(cand):
            d_min, d_end = d_ends[2 * j], d_ends[2 * j + 1]
            half = 0.5 * math.hypot(o.length, o.width)
            band_l = bl_max + s.evasion_left + half + 1.0
            band_r = br_max + half + 1.0
            in_min, in_end = -band_r <= d_min <= band_l, -band_r <= d_end <= band_l
            if o.cls is ObjectClass.STATIC and not (in_min or in_end):
                continue
            if not (in_min or in_end or (d_min < -band_r) != (d_end < -band_r)):
                continue
            var = o.pos_var if o.pos_var > 0.0 else s.pos_var + s.pos_var_per_m * dist
            out.append((dist, ox, oy, obstacle_radius(o.length, o.width, var)))
        out.sort(key=lambda e: e[0])
        return [(ox, oy, R) for _, ox, oy, R in out[: s.obstacles]]

    def _needs_replan(self, request: PlanRequest, given: Trajectory, obstacles, taus) -> bool:
        """Section 5.2: the given trajectory passes too close to an obstacle or is infeasible."""
        s = self.settings
        lim = s.feasible_share * request.friction * G
        k = min(given.t.size, int(s.steps * s.dt / 0.1) + 1)
        if any_true(np.abs(given.accel[:k]) > lim) or any_true(
            given.speed[:k] ** 2 * np.abs(given.curvature[:k]) > lim
        ):
            return True
        gx = interp(taus, given.t, given.x)
        gy = interp(taus, given.t, given.y)
        need = self._r_disc + s.safe_distance
        for ox, oy, R in obstacles:
            if any_true(np.hypot(gx - ox, gy - oy) - R < need + 0.5 * request.ego.length):
                return True
        return False

    def _initial_guess(self, x0: np.ndarray, given: Trajectory, taus: np.ndarray) -> np.ndarray:
        """Along the given trajectory, inputs zero."""
        s = self.settings
        N, stride = s.steps, self._stride
        w = np.zeros(self._nw)
        th = x0[6]
        prev = (x0[0], x0[1])
        for k in range(N + 1):
            xk = x0.copy()
            if k > 0:
                tk = taus[k - 1]
                xk[0] = np.interp(tk, given.t, given.x)
                xk[1] = np.interp(tk, given.t, given.y)
                xk[2] = np.interp(tk, given.t, np.unwrap(given.heading))
                xk[3] = np.interp(tk, given.t, given.speed)
                xk[4] = xk[5] = 0.0
                th += math.hypot(xk[0] - prev[0], xk[1] - prev[1])
                xk[6] = th
                prev = (xk[0], xk[1])
            w[k * stride : k * stride + NX] = xk
        if self._stages > N:
            w[(N + 1) * stride :] = w[N * stride : N * stride + NX]
        return w

    def _shifted_warm(self, x0: np.ndarray, mu: float) -> np.ndarray:
        """The previous solution one stage on: x_k <- x_{k+1}, u_k <- u_{k+1}, the last input
        held and the last state simulated one stage further with it (so the shifted guess
        keeps the dynamics but for x_0's prediction error); theta re-anchored to x0's."""
        s = self.settings
        N, stride = s.steps, self._stride
        old = self._warm
        w = old.copy()
        w[: (N - 1) * stride + NX] = old[stride : N * stride + NX]  # x_0..x_{N-1}, u_0..u_{N-2}
        u_last = old[(N - 1) * stride + NX : N * stride]
        w[(N - 1) * stride + NX : N * stride] = u_last
        x_n = old[N * stride : N * stride + NX]
        w[N * stride : N * stride + NX] = self._step(x_n, u_last[:NU], mu, s.dt)[0]
        if self._stages > N:  # the hpipm layout's dummy stage: u_N = [0, 0, slack], x_{N+1} = x_N
            w[(N + 1) * stride :] = w[N * stride : N * stride + NX]
        w[6::stride] += x0[6] - w[6]  # every stage's theta, x_0 .. the terminal state
        return w

    def _stage_params(self, request, given, taus, theta, obstacles, replan) -> np.ndarray:
        s = self.settings
        ref = request.reference
        N, K = s.steps, s.obstacles
        Pm = np.zeros((self._npk, N))
        sk = clip(theta, ref.s[0], ref.s[-1])
        hd = interp(sk, ref.s, ref.heading)
        Pm[0] = interp(sk, ref.s, ref.x)
        Pm[1] = interp(sk, ref.s, ref.y)
        Pm[2], Pm[3] = np.cos(hd), np.sin(hd)
        Pm[4] = sk
        Pm[5] = interp(sk, ref.s, ref.b_left) + (s.evasion_left if replan else 0.0)
        Pm[6] = interp(sk, ref.s, ref.b_right)
        Pm[7] = interp(taus, given.t, given.x)
        Pm[8] = interp(taus, given.t, given.y)
        v_target = min(request.target_speed, float(min_reduce(interp(sk, ref.s, ref.speed_limit))))
        Pm[9] = v_target if replan else interp(taus, given.t, given.speed)
        Pm[10] = 0.0 if replan else 1.0
        for i in range(K):
            if i < len(obstacles):
                ox, oy, R = obstacles[i]
                Pm[11 + 3 * i], Pm[12 + 3 * i], Pm[13 + 3 * i] = ox, oy, R
            else:
                Pm[11 + 3 * i] = request.ego.x + 1e4
                Pm[12 + 3 * i] = request.ego.y + 1e4
        return Pm

    def _trajectory(self, request: PlanRequest, w: np.ndarray, ok: bool, t0: float) -> Trajectory:
        s, p = self.settings, self.model.params
        N, stride = s.steps, self._stride
        stages = w[: N * stride].reshape(N, stride)
        X = np.vstack([stages[:, :NX], w[N * stride : N * stride + NX]])
        U = stages[:, NX : NX + NU]
        U = np.vstack([U, U[-1:]])
        drag = np.array([_drag(v, p) for v in X[:, 3].tolist()])
        return self._trajectory_of(request, X, U, drag, ok, t0)

    def _trajectory_of(
        self,
        request: PlanRequest,
        X: np.ndarray,
        U: np.ndarray,
        drag: np.ndarray,
        ok: bool,
        t0: float,
    ) -> Trajectory:
        """The Trajectory of the stage states X (N + 1, NX), inputs U (N + 1, NU: the last
        repeated) and the drag force at each state [N]."""
        s, p = self.settings, self.model.params
        N = s.steps
        speed = np.hypot(X[:, 3], X[:, 4])
        accel = (X[:, 8] - drag) / p.m
        curv = np.where(speed > 0.5, X[:, 5] / np.maximum(speed, 0.5), 0.0)
        return Trajectory(
            t=request.t + s.dt * np.arange(N + 1),
            x=X[:, 0],
            y=X[:, 1],
            heading=X[:, 2],
            speed=speed,
            accel=clip(accel, -9.5, 9.5),
            curvature=curv,
            controls={"steer": X[:, 7], "fx": X[:, 8], "steer_rate": U[:, 0], "fx_rate": U[:, 1]},
            planner_id=self.name,
            solve_time=time.perf_counter() - t0,
            status=TrajectoryStatus.OK if ok else TrajectoryStatus.DEGRADED,
            ego_id=request.ego_id,
            seq=request.seq,
        )

    def _failed(self, request: PlanRequest, given: Trajectory, t0: float) -> Trajectory:
        return Trajectory(
            t=given.t,
            x=given.x,
            y=given.y,
            heading=given.heading,
            speed=given.speed,
            accel=given.accel,
            curvature=given.curvature,
            planner_id=self.name,
            solve_time=time.perf_counter() - t0,
            status=TrajectoryStatus.FAILED,
            ego_id=request.ego_id,
            seq=request.seq,
        )

    # -- the cycle before issue #22's overhead work (legacy=True) ------------------------------
    # -- one cycle ----------------------------------------------------------------------------
    def _plan_legacy(self, request: PlanRequest) -> Trajectory:
        """`plan` as before issue #22's overhead work (`legacy=True`)."""
        t0 = time.perf_counter()
        s, p = self.settings, self.model.params
        ego = request.ego
        geom = (ego.length, ego.width, cog_to_centre(ego.cog_to_front, ego.length))
        if self._solver is None or geom != self._geometry:
            self._build(*geom)
            self._warm = None
        N, stride = s.steps, self._stride
        ref = request.reference
        vy = ego.lateral_speed
        vx = math.sqrt(max(ego.speed**2 - vy**2, 0.0))
        (s0,), (_d0,) = project_on_polyline(ref.x, ref.y, ref.s, [ego.x], [ego.y])
        fx0 = p.m * ego.accel + float(drag_force(vx, p))
        mu = request.friction
        x0 = np.array(
            [ego.x, ego.y, ego.heading, vx, vy, ego.yaw_rate, s0, ego.steer, fx0], dtype=float
        )
        x0[7] = min(max(x0[7], -s.max_steer), s.max_steer)
        x0[8] = min(max(x0[8], -2.0 * p.m * G), p.m * s.max_accel)
        given = self.given.plan(request)
        taus = request.t + s.dt * np.arange(1, N + 1)
        obstacles = self._obstacles_legacy(request, taus)
        replan = self._needs_replan(request, given, obstacles, taus)
        self.mode = "replan" if replan else "track"
        self.stats["replans"] += int(replan)
        # arc-length guesses per stage from the warm start (or the given trajectory)
        if self._warm is not None:
            w0 = self._shifted_warm_legacy(x0, mu)
        else:
            w0 = self._initial_guess(x0, given, taus)
        theta = w0[[(k + 1) * stride + 6 for k in range(N)]]
        Pm = self._stage_params(request, given, taus, theta, obstacles, replan)
        if replan and self.solver_settings.plugin == "sqpmethod":
            self._break_symmetry_legacy(w0, Pm)
        lbw, ubw = self._lbw.copy(), self._ubw.copy()
        w0[:NX] = x0
        w0 = w0 / self._scale
        lbw[:NX] = ubw[:NX] = w0[:NX]
        w0 = np.clip(w0, lbw, ubw)
        args = dict(
            x0=w0,
            lbx=lbw,
            ubx=ubw,
            lbg=self._lbg,
            ubg=self._ubg,
            p=np.concatenate([x0, [mu], Pm.reshape(-1, order="F")]),
        )
        plugin = self.solver_settings.plugin
        if self._lam_g is not None and plugin in ("ipopt", "sqpmethod"):
            args["lam_g0"] = self._lam_g
        self._last_p = args["p"]
        sol = self._solver(**args)
        st = self._solver.stats()
        self.stats["solves"] += 1
        self.stats["iterations"] += int(st.get("iter_count", 0))
        sset = self.solver_settings
        if plugin == "sqpmethod" and sset.sqp_iterations is not None:
            # a real-time iteration is not converged by construction: its step is `ok` when the
            # new point keeps every constraint within rti_tolerance, usable (degraded, the next
            # cycle continues from it) up to rti_max_violation, rejected beyond
            w_new = np.array(sol["x"]).ravel()
            viol = self._step_violation(w_new, args["p"], sol["g"])
            slack = (
                float(np.max(w_new[NX + NU : self._stages * stride : stride])) * self._u_scale[NU]
            )
            ok = viol <= sset.rti_tolerance and slack <= sset.rti_max_slack
            reject = viol > sset.rti_max_violation or slack > sset.rti_max_slack
        else:
            ok = st["success"] or st.get("return_status") == "Solved_To_Acceptable_Level"
            reject = False
        if reject and self._fallback is not None:
            self.stats["fallbacks"] += 1
            fb = dict(args)
            if sset.fallback == "ipopt":
                fb.pop("lam_g0", None)  # the RTI's multipliers are no warm start for ipopt
            sol = self._fallback(**fb)
            fst = self._fallback.stats()
            self.stats["iterations"] += int(fst.get("iter_count", 0))
            ok = fst["success"] or fst.get("return_status") == "Solved_To_Acceptable_Level"
            if sset.fallback == "sqp" and not ok:
                w_new = np.array(sol["x"]).ravel()
                ok = self._step_violation(w_new, args["p"], sol["g"]) <= sset.rti_tolerance
        wopt = np.array(sol["x"]).ravel() * self._scale
        if not np.all(np.isfinite(wopt)):
            self.stats["failures"] += 1
            self._warm = self._lam_g = None
            return self._failed(request, given, t0)
        if not ok:
            self.stats["failures"] += 1
        self._warm = wopt
        self._lam_g = np.array(sol["lam_g"]).ravel()
        return self._trajectory_legacy(request, wopt, ok, t0)

    def _break_symmetry_legacy(self, w: np.ndarray, Pm: np.ndarray) -> None:
        """Guessed positions inside an obstacle's circle and laterally within `sym_band` of its
        centre move to the circle's left edge (the side the replanning corridor opens), in
        place. A Newton-type step linearises the distance at the guess: through the centre of
        an obstacle standing on the path the lateral gradient vanishes, and one SQP step brakes
        into the softened constraint rather than going round; off-centre guesses keep theirs."""
        s, band = self.settings, self.solver_settings.sym_band
        stride, need = self._stride, self._r_disc + s.d_safe
        moved = False
        for k in range(1, s.steps + 1):
            pk = Pm[:, k - 1]
            c, sn = pk[2], pk[3]
            i0 = k * stride
            X, Y = w[i0], w[i0 + 1]
            for i in range(s.obstacles):
                ox, oy, R = pk[11 + 3 * i], pk[12 + 3 * i], pk[13 + 3 * i]
                lat_o = -sn * (ox - pk[0]) + c * (oy - pk[1])
                lat = -sn * (X - pk[0]) + c * (Y - pk[1])
                if math.hypot(X - ox, Y - oy) >= R + need or abs(lat - lat_o) > band:
                    continue
                lat = min(lat_o + R + need, pk[5] - s.road_margin)
                lon = c * (X - pk[0]) + sn * (Y - pk[1])
                X, Y = pk[0] + lon * c - lat * sn, pk[1] + lon * sn + lat * c
                moved = True
            w[i0], w[i0 + 1] = X, Y
        if moved:
            self.stats["symmetry_breaks"] += 1
        if self._stages > s.steps:
            j = (s.steps + 1) * stride
            w[j : j + 2] = w[s.steps * stride : s.steps * stride + 2]

    def _obstacles_legacy(
        self, request: PlanRequest, taus: np.ndarray
    ) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """The nearest relevant objects as predicted circles (x_k, y_k, R) over the horizon."""
        s = self.settings
        ego, ref = request.ego, request.reference
        out = []
        ch, sh = math.cos(ego.heading), math.sin(ego.heading)
        reach = max(ego.speed, 1.0) * s.steps * s.dt + 10.0
        dt_rel = taus - request.t
        for o in request.objects:
            dx, dy = o.x - ego.x, o.y - ego.y
            dist = math.hypot(dx, dy)
            if dist > reach + 20.0 or dx * ch + dy * sh < -ego.length:
                continue
            ox = o.x + o.speed * math.cos(o.heading) * dt_rel
            oy = o.y + o.speed * math.sin(o.heading) * dt_rel
            # relevant when within the widened corridor somewhere along the horizon
            _, (d_min, d_end) = project_on_polyline(
                ref.x, ref.y, ref.s, [float(ox[0]), float(ox[-1])], [float(oy[0]), float(oy[-1])]
            )
            half = 0.5 * math.hypot(o.length, o.width)
            band_l = float(np.max(ref.b_left)) + s.evasion_left + half + 1.0
            band_r = float(np.max(ref.b_right)) + half + 1.0
            inside = lambda d: -band_r <= d <= band_l
            if o.cls is ObjectClass.STATIC and not (inside(d_min) or inside(d_end)):
                continue
            if not (inside(d_min) or inside(d_end) or (d_min < -band_r) != (d_end < -band_r)):
                continue
            var = o.pos_var if o.pos_var > 0.0 else s.pos_var + s.pos_var_per_m * dist
            out.append((dist, ox, oy, obstacle_radius(o.length, o.width, var)))
        out.sort(key=lambda e: e[0])
        return [(ox, oy, R) for _, ox, oy, R in out[: s.obstacles]]

    def _shifted_warm_legacy(self, x0: np.ndarray, mu: float) -> np.ndarray:
        """The previous solution one stage on: x_k <- x_{k+1}, u_k <- u_{k+1}, the last input
        held and the last state simulated one stage further with it (so the shifted guess
        keeps the dynamics but for x_0's prediction error); theta re-anchored to x0's."""
        s = self.settings
        N, stride = s.steps, self._stride
        old = self._warm
        w = old.copy()
        w[: (N - 1) * stride + NX] = old[stride : N * stride + NX]  # x_0..x_{N-1}, u_0..u_{N-2}
        u_last = old[(N - 1) * stride + NX : N * stride]
        w[(N - 1) * stride + NX : N * stride] = u_last
        x_n = old[N * stride : N * stride + NX]
        w[N * stride : N * stride + NX] = np.array(self._F_num(x_n, u_last[:NU], mu, s.dt)).ravel()
        if self._stages > N:  # the hpipm layout's dummy stage: u_N = [0, 0, slack], x_{N+1} = x_N
            w[(N + 1) * stride :] = w[N * stride : N * stride + NX]
        shift = x0[6] - w[6]
        for k in range(self._stages + 1):
            w[k * stride + 6] += shift
        return w

    def _trajectory_legacy(
        self, request: PlanRequest, w: np.ndarray, ok: bool, t0: float
    ) -> Trajectory:
        s, p = self.settings, self.model.params
        N, stride = s.steps, self._stride
        X = np.array([w[k * stride : k * stride + NX] for k in range(N + 1)])
        U = np.array([w[k * stride + NX : k * stride + NX + NU] for k in range(N)])
        U = np.vstack([U, U[-1:]])
        drag = np.array([float(drag_force(v, p)) for v in X[:, 3]])
        return self._trajectory_of(request, X, U, drag, ok, t0)


def _drag(vx: float, p: SingleTrackParams) -> float:
    """`drag_force` for one float: the same expression with math.tanh (CasADi's tanh of a
    float is the C library's, as math's; tests/test_mpcc_speed.py compares them)."""
    return p.c_d0 * math.tanh(vx / p.rolling_speed) + 0.5 * p.rho * p.c_d1 * p.a_f * vx**2


class _Buffered:
    """A CasADi Function called through its zero-copy buffer (`Function.buffer`): the numpy
    inputs are copied into fixed arrays, nothing is converted to DM; the same function on the
    same numbers (its own memory: `stats()` here, not the Function's). Inputs not given take
    the Function's defaults; outputs are copies. The buffer's memory does not reset CasADi's
    call counters and timers between calls (`n_call_*`, `t_proc_*`, `t_wall_*` add up):
    `stats()` gives the last call's increments, as a dict call's stats would."""

    _CUMULATIVE = ("n_call_", "t_proc_", "t_wall_")

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self._names_in = fn.name_in()
        self._names_out = fn.name_out()
        self._in = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._out = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._defaults = [float(fn.default_in(i)) for i in range(fn.n_in())]
        self._buf, self._trigger = fn.buffer()
        self._total: dict = {}
        self._last: dict = {}
        for i, a in enumerate(self._in):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._out):
            self._buf.set_res(i, memoryview(a))

    def __call__(self, *args, **kwargs):
        """Positional arguments: the outputs as a list; keyword ones: as a name -> array dict."""
        for i, name in enumerate(self._names_in):
            v = args[i] if args else kwargs.get(name)
            self._in[i][:] = self._defaults[i] if v is None else v
        self._trigger()
        out = [a.copy() for a in self._out]
        if kwargs:  # an nlpsol: its statistics (a plain Function keeps none)
            st = dict(self._buf.stats())
            for k, v in st.items():
                if k.startswith(self._CUMULATIVE):
                    before = self._total.get(k, 0)
                    self._total[k] = v
                    st[k] = v - before if v >= before else v
            self._last = st
        return out if args else dict(zip(self._names_out, out))

    def stats(self) -> dict:
        """The last call's statistics (CasADi's `stats()`, counters and timers per call)."""
        return self._last


class _StageLayout:
    """The hpipm layout's parameters p = (x0, mu, vec(P)) as `StageDerivatives` takes them:
    N + 1 stages (the last the dummy one), mu shared, and per stage k = 0..N+1 the column
    (P[:, k-1], first, last); stage 0 and the terminal x_{N+1} get copies of a neighbour's
    column (their terms do not use it)."""

    def __init__(self, steps: int, npk: int) -> None:
        self.steps, self.npk = steps, npk
        self.stages = steps + 1
        self.np = NX + 1 + npk * steps

    def stage_params(self, p):
        N = self.steps
        cols = ca.reshape(p[NX + 1 :], self.npk, N)
        flags = np.zeros((2, N + 2))
        flags[0, 0] = 1.0
        flags[1, N] = 1.0
        q = ca.vertcat(ca.horzcat(cols[:, 0], cols, cols[:, N - 1]), ca.DM(flags))
        return p[NX], q
