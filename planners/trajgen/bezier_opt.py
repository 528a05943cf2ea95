"""`bezier-opt`: quintic Bezier whose inner control points minimise the curvature rate
(D4.2 section 3.2.1.2, eqs. 3.7, 3.8), in one optimisation stage as the seed chose.

Problem. End points fixed (P0 at the follower, P5 on the guide `length` metres of arc ahead) and
end tangent directions fixed (the follower's course h0, the guide's tangent h5). The decision
variables are the inner control points in the end frames,

    P1 = P0 + a1 h0,            P2 = P0 + a2 h0 + b2 n0,
    P4 = P5 - a4 h5,            P3 = P5 - a3 h5 + b3 n5,      (n = h rotated by +90 deg)

so w = (a1, a2, b2, a3, b3, a4) [m]; P2 and P3 are free in the plane, which lets the curve start
and end with the curvature of the road (the equidistant rule forces zero curvature there).
a1, a4 >= d_fix keep the end tangents defined.

    minimise    J(w) = L^3 * integral_0^1 (dkappa/ds)^2 |B'(t)| dt          (eq. 3.8, scaled)
    subject to  -b_right_j + margin <= n_j . (B(t_j) - g_j) <= b_left_j - margin,  j = 1..m

J is made dimensionless by L^3 (L = `length`) so that solver tolerances mean the same for any
length. The integral is a Gauss-Legendre quadrature in t. The lateral-distance constraint of
sample j uses a foot point g_j on the guide with unit normal n_j, found before the solve by
projecting the initial guess's sample onto the guide: exact to first order in the sample's
motion along the guide, which is what the curve's samples do little of.

Transcription: CasADi SX (already expanded), built once per generator; parameters
(P0, h0, P5, h5, foot points, normals, L); bounds and the initial guess per call. Solver: nlpsol
ipopt with exact Hessian, warm-started with the previous primal-dual solution (w is in the end
frames, so it carries over as the follower moves): 3 iterations and about 2 ms a call on the
roundabout (16 iterations, 6-13 ms cold). sqpmethod (qrqp; exact Hessian with every convexify
strategy, or limited-memory) was measured and rejected: it stopped at J L^3 = 80-130 where
ipopt reaches 3e-5, or failed on the search direction. If the warm-started solve fails, a cold
start is tried; if that fails too, the path is the equidistant Bezier and `last_info.status` is
"fallback" (the planner marks the trajectory DEGRADED).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import nlp_options
from .base import TRAJECTORY_LENGTH, FollowerState, GenerationInfo, Generator, Guide
from .bezier import (
    SPEED_RULE,
    BezierBasis,
    EquidistantSettings,
    bernstein,
    end_geometry,
    equidistant_points,
    gauss_legendre_01,
    spacing,
)
from .guide import GuideFrame, corridor

N_VARS = 6
"""Decision variables: a1, a2, b2, a3, b3, a4."""


@dataclass(frozen=True)
class BezierOptSettings:
    """Settings of the curvature-optimised Bezier."""

    n_quad: int = 24
    """Gauss-Legendre nodes of the cost integral."""
    n_constraints: int = 20
    """Curve samples whose lateral offset is bounded (t_j = j / (m + 1), j = 1..m)."""
    d_fix: float = 0.2
    """Smallest a1, a4 [m]."""
    margin: float = 0.0
    """Shrinks the corridor on both sides [m] (0: the reference point may reach the edge, as the
    seed's constraint reads; half the vehicle width keeps the body inside)."""
    recover_distance: float = 20.0
    """A follower already outside the corridor is allowed back in over this arc length [m]
    (the bounds are widened to contain its offset, the widening fading by a smoothstep)."""
    max_iter: int = 60
    """Iteration limit per solve."""
    tol: float = 1e-6
    """ipopt's convergence tolerance `tol` (on the scaled, dimensionless J)."""
    warm_start: bool = True
    """Start from the previous solution (primal and dual)."""
    samples: int = 81
    """Points of the returned path (uniform in t)."""
    tangent_window: float = 1.0
    """The guide's end tangent is the chord over +- this arc length [m]."""
    initial: EquidistantSettings = field(default_factory=lambda: SPEED_RULE)
    """Equidistant rule for the cold-start guess and for the fallback."""


def _curvature_rate_sq_speed(d1, d2, d3):
    """(dkappa/ds)^2 |B'| from the derivatives (CasADi or numpy), one quadrature integrand."""
    import casadi as ca

    speed2 = d1[0] ** 2 + d1[1] ** 2
    cross12 = d1[0] * d2[1] - d1[1] * d2[0]
    cross13 = d1[0] * d3[1] - d1[1] * d3[0]
    dot12 = d1[0] * d2[0] + d1[1] * d2[1]
    # dkappa/dt = cross13 / |B'|^3 - 3 cross12 dot12 / |B'|^5; dkappa/ds = dkappa/dt / |B'|
    # (dkappa/ds)^2 |B'| = (cross13 speed2 - 3 cross12 dot12)^2 / |B'|^11
    num = cross13 * speed2 - 3.0 * cross12 * dot12
    return num**2 / (speed2**5 * ca.sqrt(speed2))


class CurvatureOptimalBezier(Generator):
    """Quintic Bezier minimising the integral of (dkappa/ds)^2 inside the road."""

    def __init__(self, name: str = "bezier-opt", settings: BezierOptSettings | None = None) -> None:
        self.name = name
        self.settings = cfg = settings or BezierOptSettings()
        self._t_c = np.arange(1, cfg.n_constraints + 1) / (cfg.n_constraints + 1.0)
        self._basis_c = bernstein(5, self._t_c)
        self._basis_out = bernstein(5, np.linspace(0.0, 1.0, cfg.samples))
        self._solver = self._build()
        self._warm: dict | None = None
        self.last_info = GenerationInfo()

    # -- transcription ---------------------------------------------------------------------------
    def _build(self):
        import casadi as ca

        cfg = self.settings
        w = ca.SX.sym("w", N_VARS)
        p0, h0, p5, h5 = (ca.SX.sym(n, 2) for n in ("p0", "h0", "p5", "h5"))
        m = cfg.n_constraints
        foot = ca.SX.sym("foot", 2, m)
        normal = ca.SX.sym("normal", 2, m)
        length = ca.SX.sym("length")
        n0 = ca.vertcat(-h0[1], h0[0])
        n5 = ca.vertcat(-h5[1], h5[0])
        a1, a2, b2, a3, b3, a4 = (w[i] for i in range(N_VARS))
        pts = ca.horzcat(
            p0, p0 + a1 * h0, p0 + a2 * h0 + b2 * n0, p5 - a3 * h5 + b3 * n5, p5 - a4 * h5, p5
        ).T  # (6, 2)
        t_q, w_q = gauss_legendre_01(cfg.n_quad)
        basis = BezierBasis(5, t_q)
        d1, d2, d3 = (ca.mtimes(ca.DM(basis.curve[k]), pts) for k in (1, 2, 3))
        cost = 0
        for q in range(cfg.n_quad):
            cost += w_q[q] * _curvature_rate_sq_speed(d1[q, :], d2[q, :], d3[q, :])
        cost = cost * length**3
        samples = ca.mtimes(ca.DM(self._basis_c), pts)  # (m, 2)
        lateral = ca.sum2((samples - foot.T) * normal.T)  # (m, 1)
        params = ca.vertcat(p0, h0, p5, h5, ca.vec(foot), ca.vec(normal), length)
        nlp = {"x": w, "p": params, "f": cost, "g": lateral}
        warm = dict(nlp_options.IPOPT_WARM_START, mu_init=1e-4) if cfg.warm_start else {}
        opts = nlp_options.ipopt(cfg.max_iter, cfg.tol, 1e-4, 3, **warm)
        return ca.nlpsol("bezier_opt", "ipopt", nlp, opts)

    # -- per call -----------------------------------------------------------------------------------
    @staticmethod
    def points_from(w: np.ndarray, p0, h0, p5, h5) -> np.ndarray:
        """Control points (6, 2) [m] from the decision variables and end geometry."""
        a1, a2, b2, a3, b3, a4 = (float(v) for v in w)
        n0 = (-h0[1], h0[0])
        n5 = (-h5[1], h5[0])
        return np.array(
            [
                p0,
                (p0[0] + a1 * h0[0], p0[1] + a1 * h0[1]),
                (p0[0] + a2 * h0[0] + b2 * n0[0], p0[1] + a2 * h0[1] + b2 * n0[1]),
                (p5[0] - a3 * h5[0] + b3 * n5[0], p5[1] - a3 * h5[1] + b3 * n5[1]),
                (p5[0] - a4 * h5[0], p5[1] - a4 * h5[1]),
                p5,
            ]
        )

    def control_points(
        self, state: FollowerState, guide: Guide, length: float = TRAJECTORY_LENGTH
    ) -> np.ndarray:
        """Solve and return the (6, 2) control points [m] (the fallback's when it fails)."""
        cfg = self.settings
        frame = GuideFrame(guide)
        s0, x5, y5, tx, ty = end_geometry(state, frame, length, cfg.tangent_window)
        p0 = (state.x, state.y)
        h0 = (math.cos(state.heading), math.sin(state.heading))
        p5, h5 = (x5, y5), (tx, ty)
        chord = math.hypot(x5 - state.x, y5 - state.y)
        d_s = spacing(cfg.initial, state, chord)
        cold = np.array([d_s, 2 * d_s, 0.0, 2 * d_s, 0.0, d_s])
        warm = self._warm if cfg.warm_start else None
        w0 = warm["x"] if warm is not None else cold
        lbx = np.array(
            [min(cfg.d_fix, chord / 4), 0.0, -chord / 2, 0.0, -chord / 2, min(cfg.d_fix, chord / 4)]
        )
        ubx = np.array([chord / 2, chord, chord / 2, chord, chord / 2, chord / 2])
        w0 = np.clip(w0, lbx, ubx)
        # foot points of the constraint samples: projections of the initial guess's samples
        guess = self._basis_c @ self.points_from(w0, p0, h0, p5, h5)
        s_c, _ = frame.project(guess[:, 0], guess[:, 1])
        gx, gy = frame.point(s_c)
        nx, ny = frame.tangent(s_c, cfg.tangent_window)
        nx, ny = -ny, nx
        _, d0 = frame.project_point(state.x, state.y)
        lbg, ubg = corridor(frame, s_c, s0, d0, cfg.margin, cfg.recover_distance)
        params = np.concatenate(
            (
                p0,
                h0,
                p5,
                h5,
                np.column_stack((gx, gy)).ravel(),
                np.column_stack((nx, ny)).ravel(),
                [length],
            )
        )
        args = {"p": params, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
        attempts = (
            [("warm", {"x0": w0, "lam_x0": warm["lam_x"], "lam_g0": warm["lam_g"]})]
            if warm is not None
            else []
        )
        attempts.append(("cold", {"x0": np.clip(cold, lbx, ubx)}))
        notes, iters = [], 0
        for label, start in attempts:
            sol = self._solver(**args, **start)
            stats = self._solver.stats()
            w = np.asarray(sol["x"]).ravel()
            status = str(stats.get("return_status", ""))
            iters += int(stats.get("iter_count", 0))
            if bool(stats.get("success", False)) and np.all(np.isfinite(w)):
                self._warm = {
                    "x": w,
                    "lam_x": np.asarray(sol["lam_x"]).ravel(),
                    "lam_g": np.asarray(sol["lam_g"]).ravel(),
                }
                message = "; ".join(notes + [status])
                self.last_info = GenerationInfo("ok", message, iters, float(sol["f"]))
                return self.points_from(w, p0, h0, p5, h5)
            notes.append(f"{label} start: {status}")
        self._warm = None
        self.last_info = GenerationInfo(
            "fallback",
            f"ipopt: {'; '.join(notes)}; equidistant Bezier (d_s = {d_s:.2f} m) instead",
            iters,
        )
        return equidistant_points(state, p5, h5, d_s)

    def generate(
        self, state: FollowerState, guide: Guide, length: float = TRAJECTORY_LENGTH
    ) -> np.ndarray:
        return self._basis_out @ self.control_points(state, guide, length)

    def reset(self) -> None:
        self._warm = None
