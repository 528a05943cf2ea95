"""`mpc-q<Q>-r<R>`: trajectories from a kinematic Ackermann MPC (D4.2 section 3.2.3, eqs. 3.9,
3.10), at the fixed speed set-point, over a horizon covering the path length.

Problem. States X = (x, y, psi) of the reference point [m, m, rad], input the road-wheel angle
delta [rad], speed v fixed [m/s] (eq. 3.9 through `planners.models.kinematic_casadi` with a = 0).
The horizon is split into N stages of equal length ds = length / N [m], i.e. dt = ds / v [s].

    minimise    sum_{k=1..N} Q e_k^2 + sum_{k=0..N-1} R (delta_k - delta_{k-1})^2         (3.10)
    subject to  X_{k+1} = RK4(X_k, delta_k; v, dt),      X_0 = the follower's state
                |delta_k| <= max_steer,   |delta_k - delta_{k-1}| <= max_steer_rate dt
                -b_right_k + margin <= e_k <= b_left_k - margin   (road borders)

e_k = n_k . (p_k - g_k) [m] is the lateral distance of the stage's position p_k to the guide:
g_k, n_k are a guide point and its unit normal, found before the solve by projecting the initial
guess's position onto the guide (first-order exact; the guess is the previous solution shifted
by the follower's progress, or the guide itself on a cold start). delta_{-1} is the steering
that drives the follower's current curvature a_lat / v^2 (so the first step's change is
penalised too). Q [1/m^2] and R [1/rad^2] are per stage (ds = 2 m with the default N = 20): the
ratio Q/R sets how hard lateral error is traded against steering changes.

A follower already outside the corridor has its bounds widened to contain it, the widening
fading over `recover_distance` (`guide.corridor`), as in `bezier-opt`.

Transcription: multiple shooting, CasADi SX, variables in stage order (delta_0, X_1, delta_1,
X_2, ..., delta_{N-1}, X_N), built once per generator with (X_0, v, dt, delta_{-1}, Q, R, foot
points, normals) as parameters. Solver (from :class:`MpcSettings`): sqpmethod with qrqp and the
exact Hessian (default; 2-3 iterations, about 1 ms warm-started on the roundabout), or ipopt
(about 2.6 ms; osqp as sqpmethod's QP solver, 1.2 ms); all agree to 1e-8 m. Warm start: the
previous solution's primal, shifted by the follower's progress along it (no dual warm start);
if the warm-started solve fails, a cold start from the guide is tried (measured in closed loop:
sqpmethod occasionally stops warm-started with Search_Direction_Becomes_Too_Small where the
cold start converges). If both fail, the solver's steering sequence is rolled out through the
model and `last_info.status` is "fallback".

The returned path is the solution integrated in closed form between the stages (constant delta:
circular arcs), `substeps` points per stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from hdmap.geometry import turn_offset
from hdmap.polyline import closest_on_polyline

from .. import nlp_options
from ..models import VehicleParams, kinematic_casadi
from .base import TRAJECTORY_LENGTH, FollowerState, GenerationInfo, Generator, Guide
from .guide import GuideFrame, corridor


@dataclass(frozen=True)
class MpcSettings:
    """Settings of the kinematic MPC trajectory generator."""

    q: float = 1.0
    """Weight Q of the squared lateral error [1/m^2], per stage."""
    r: float = 1.0
    """Weight R of the squared steering change [1/rad^2], per stage."""
    n_stages: int = 20
    """Stages N over the path length (ds = length / N)."""
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    """Wheelbase, l_r and steering limits."""
    margin: float = 0.0
    """Shrinks the corridor on both sides [m]."""
    recover_distance: float = 20.0
    """A follower outside the corridor is allowed back in over this distance [m] (smoothstep)."""
    min_speed: float = 1.0
    """Below this speed the stage time uses it [m/s] (the path geometry does not depend on v)."""
    solver: Literal["ipopt", "sqpmethod"] = "sqpmethod"
    """NLP solver: sqpmethod (exact Hessian, 2-3 iterations warm, about 1 ms) or ipopt (4
    iterations, about 2.6 ms); both reach the same solution."""
    qpsol: Literal["qrqp", "osqp"] = "qrqp"
    """QP solver of sqpmethod (hpipm cannot take the steering-rate rows, which couple the
    inputs of consecutive stages)."""
    max_iter: int = 50
    """Iteration limit per solve."""
    tol: float = 1e-6
    """ipopt `tol` / sqpmethod `tol_du`."""
    warm_start: bool = True
    """Start from the previous solution shifted by the follower's progress."""
    substeps: int = 4
    """Output points per stage."""
    tangent_window: float = 1.0
    """Guide tangents are chords over +- this arc length [m]."""


class KinematicMpc(Generator):
    """Path predicted by a kinematic MPC tracking the guide at the fixed speed."""

    def __init__(self, name: str = "mpc-q1-r1", settings: MpcSettings | None = None) -> None:
        self.name = name
        self.settings = settings or MpcSettings()
        self._solver = self._build()
        self._warm: dict | None = None
        self.last_info = GenerationInfo()

    # -- transcription ---------------------------------------------------------------------------
    def _build(self):
        import casadi as ca

        cfg = self.settings
        veh = cfg.vehicle
        n = cfg.n_stages
        f4 = kinematic_casadi(veh)
        xs = ca.SX.sym("x", 3)
        us = ca.SX.sym("delta")
        vs = ca.SX.sym("v")
        dts = ca.SX.sym("dt")

        def rhs(x, d):
            return f4(ca.vertcat(x, vs), ca.vertcat(0, d))[:3]

        k1 = rhs(xs, us)
        k2 = rhs(xs + 0.5 * dts * k1, us)
        k3 = rhs(xs + 0.5 * dts * k2, us)
        k4 = rhs(xs + dts * k3, us)
        step = ca.Function("rk4", [xs, us, vs, dts], [xs + dts / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])

        x0 = ca.SX.sym("x0", 3)
        v = ca.SX.sym("v")
        dt = ca.SX.sym("dt")
        d_prev = ca.SX.sym("delta_prev")
        q = ca.SX.sym("q")
        r = ca.SX.sym("r")
        foot = ca.SX.sym("foot", 2, n)
        normal = ca.SX.sym("normal", 2, n)
        w, g, cost = [], [], 0
        x_k, d_km1 = x0, d_prev
        for k in range(n):
            d_k = ca.SX.sym(f"delta_{k}")
            x_n = ca.SX.sym(f"X_{k + 1}", 3)
            w += [d_k, x_n]
            e = ca.dot(normal[:, k], x_n[:2] - foot[:, k])
            g += [x_n - step(x_k, d_k, v, dt), d_k - d_km1, e]
            cost += q * e**2 + r * (d_k - d_km1) ** 2
            x_k, d_km1 = x_n, d_k
        params = ca.vertcat(x0, v, dt, d_prev, q, r, ca.vec(foot), ca.vec(normal))
        nlp = {"x": ca.vertcat(*w), "p": params, "f": cost, "g": ca.vertcat(*g)}
        if cfg.solver == "ipopt":
            warm = {"mu_init": 1e-3} if cfg.warm_start else {}
            opts = nlp_options.ipopt(cfg.max_iter, cfg.tol, 1e-4, 3, **warm)
            return ca.nlpsol("mpc", "ipopt", nlp, opts)
        qp_opts: dict = {}
        if cfg.qpsol == "osqp":
            qp_opts["osqp"] = {
                "verbose": False,
                "eps_abs": 1e-8,
                "eps_rel": 1e-8,
                "max_iter": 4000,
                "polish": True,
            }
        elif cfg.qpsol == "qrqp":
            qp_opts.update(nlp_options.QRQP_QUIET, print_info=False)
        opts = nlp_options.sqpmethod(cfg.qpsol, qp_opts, cfg.max_iter, tol_du=cfg.tol, tol_pr=1e-6)
        return ca.nlpsol("mpc", "sqpmethod", nlp, opts)

    # -- per call -----------------------------------------------------------------------------------
    def _guess(
        self,
        state: FollowerState,
        frame: GuideFrame,
        s0: float,
        ds: float,
        d_prev: float,
        warm: dict | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Initial guess: (delta (N,), X (N, 3)) -- the previous solution shifted, or the guide.
        Headings are the follower's course there (close enough to the yaw for a guess)."""
        cfg = self.settings
        n = cfg.n_stages
        if warm is not None and abs(warm["ds"] - ds) < 1e-9:
            xp = warm["X"]  # (N + 1, 3)
            i, u, lateral = closest_on_polyline(xp[:, 0], xp[:, 1], state.x, state.y)
            if abs(lateral) < 2.0:
                shift = i + u
                ext = np.vstack((xp, 2 * xp[-1] - xp[-2]))
                grid = np.arange(1, n + 1) + shift
                X = np.column_stack(
                    [np.interp(grid, np.arange(n + 2), ext[:, j]) for j in range(3)]
                )
                delta = np.interp(np.arange(n) + shift, np.arange(n), warm["delta"])
                X[:, 2] += turn_offset(xp[0, 2], state.heading)
                return delta, X
        s = s0 + ds * np.arange(1, n + 1)
        gx, gy = frame.point(s)
        tx, ty = frame.tangent(s, cfg.tangent_window)
        psi = np.unwrap(np.concatenate(([state.heading], np.arctan2(ty, tx))))
        psi += turn_offset(psi[0], state.heading)
        delta = steer_for_curvature(np.diff(psi) / ds, cfg.vehicle)
        delta[0] = d_prev
        return delta, np.column_stack((gx, gy, psi[1:]))

    def generate(
        self, state: FollowerState, guide: Guide, length: float = TRAJECTORY_LENGTH
    ) -> np.ndarray:
        cfg = self.settings
        veh = cfg.vehicle
        n = cfg.n_stages
        frame = GuideFrame(guide)
        s0, d0 = frame.project_point(state.x, state.y)
        ds = length / n
        v = max(abs(state.speed), cfg.min_speed)
        dt = ds / v
        kappa0 = state.a_lat / v**2 if abs(state.speed) >= cfg.min_speed else 0.0
        d_prev = float(steer_for_curvature(kappa0, veh))
        # the follower's heading is its course; the model's psi is the yaw = course - beta
        psi0 = state.heading - math.atan(veh.l_r * math.tan(d_prev) / veh.wheelbase)
        rate = veh.max_steer_rate * dt
        lbx = np.tile([-veh.max_steer, -np.inf, -np.inf, -np.inf], n)
        ubx = np.tile([veh.max_steer, np.inf, np.inf, np.inf], n)
        warm = self._warm if cfg.warm_start else None
        starts = ([("warm", warm)] if warm is not None else []) + [("cold", None)]
        notes, iters = [], 0
        for label, start in starts:
            delta0, X0 = self._guess(state, frame, s0, ds, d_prev, start)
            # foot points, normals and corridor at the guess's stage positions
            s_k, _ = frame.project(X0[:, 0], X0[:, 1])
            gx, gy = frame.point(s_k)
            tx, ty = frame.tangent(s_k, cfg.tangent_window)
            lo, hi = corridor(frame, s_k, s0, d0, cfg.margin, cfg.recover_distance)
            # stage-ordered: variables (delta_k, X_k+1), constraints (dyn 3, rate 1, e 1)
            lbg = np.column_stack((np.zeros((n, 3)), np.full(n, -rate), lo)).ravel()
            ubg = np.column_stack((np.zeros((n, 3)), np.full(n, rate), hi)).ravel()
            params = np.concatenate(
                (
                    [state.x, state.y, psi0, v, dt, d_prev, cfg.q, cfg.r],
                    np.column_stack((gx, gy)).ravel(),
                    np.column_stack((-ty, tx)).ravel(),
                )
            )
            sol = self._solver(
                x0=np.column_stack((delta0, X0)).ravel(),
                p=params,
                lbx=lbx,
                ubx=ubx,
                lbg=lbg,
                ubg=ubg,
            )
            stats = self._solver.stats()
            z = np.asarray(sol["x"]).reshape(n, 4)
            status = str(stats.get("return_status", ""))
            iters += int(stats.get("iter_count", 0))
            if bool(stats.get("success", False)) and np.all(np.isfinite(z)):
                delta = z[:, 0]
                X = np.vstack(([state.x, state.y, psi0], z[:, 1:]))
                self._warm = {"X": X, "delta": delta, "ds": ds}
                e = np.asarray(sol["g"]).reshape(n, 5)[:, 4]
                self.last_info = GenerationInfo(
                    "ok",
                    "; ".join(notes + [status]),
                    iters,
                    float(sol["f"]),
                    {"e_rms": float(np.sqrt(np.mean(e**2))), "delta": delta.copy()},
                )
                return densify(X, delta, v, dt, veh, cfg.substeps)
            notes.append(f"{label} start: {status}")
        # the solver's steering if usable (else the guess's), driven through the model
        self._warm = None
        delta = z[:, 0] if np.all(np.isfinite(z[:, 0])) else delta0
        delta = np.clip(delta, -veh.max_steer, veh.max_steer)
        X = rollout((state.x, state.y, psi0), delta, v, dt, veh)
        self.last_info = GenerationInfo(
            "fallback",
            f"{cfg.solver}: {'; '.join(notes)}; the unconverged steering rolled out",
            iters,
        )
        return densify(X, delta, v, dt, veh, cfg.substeps)

    def reset(self) -> None:
        self._warm = None


def steer_for_curvature(kappa, veh: VehicleParams):
    """Road-wheel angle [rad] at which the reference point drives a path of curvature `kappa`
    [1/m] (eq. 3.9: kappa = cos(beta) tan(delta) / L, tan(beta) = l_r tan(delta) / L, so
    tan(delta) = kappa L / sqrt(1 - (kappa l_r)^2)), clipped to the steering limit."""
    k = np.clip(kappa, -0.99 / veh.l_r, 0.99 / veh.l_r)
    delta = np.arctan(k * veh.wheelbase / np.sqrt(1.0 - (k * veh.l_r) ** 2))
    return np.clip(delta, -veh.max_steer, veh.max_steer)


def _arc_steps(delta, v, dt, veh, tau):
    """Slip angle, yaw rate and chord length/turn of constant-delta motion for times tau."""
    beta = np.arctan(veh.l_r * np.tan(delta) / veh.wheelbase)
    omega = v * np.cos(beta) * np.tan(delta) / veh.wheelbase  # yaw rate [rad/s]
    half = 0.5 * np.multiply.outer(omega, tau)
    chord = v * tau * np.sinc(half / math.pi)
    return beta, omega, half, chord


def rollout(x0, delta: np.ndarray, v: float, dt: float, veh: VehicleParams) -> np.ndarray:
    """Stage states (N + 1, 3) of the kinematic model from x0 = (x, y, psi) under `delta`
    (held for dt [s] each), integrated exactly."""
    beta, omega, half, chord = _arc_steps(
        np.asarray(delta, dtype=float), v, dt, veh, np.array([dt])
    )
    X = np.empty((len(delta) + 1, 3))
    X[0] = x0
    for k in range(len(delta)):
        direction = X[k, 2] + beta[k] + half[k, 0]
        X[k + 1] = (
            X[k, 0] + chord[k, 0] * math.cos(direction),
            X[k, 1] + chord[k, 0] * math.sin(direction),
            X[k, 2] + omega[k] * dt,
        )
    return X


def densify(
    X: np.ndarray, delta: np.ndarray, v: float, dt: float, veh: VehicleParams, substeps: int
) -> np.ndarray:
    """Positions [m] along the kinematic model's exact motion from each stage state X_k
    (x, y, psi) under constant delta_k for dt [s], `substeps` per stage, then X_N."""
    tau = dt * np.arange(substeps) / substeps  # (S,)
    beta, _, half, chord = _arc_steps(delta, v, dt, veh, tau)  # (N,), (N, S)
    direction = X[:-1, 2:3] + beta[:, None] + half
    px = X[:-1, 0:1] + chord * np.cos(direction)
    py = X[:-1, 1:2] + chord * np.sin(direction)
    return np.vstack((np.column_stack((px.ravel(), py.ravel())), X[-1:, :2]))
