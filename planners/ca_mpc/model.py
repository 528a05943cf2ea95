"""The jerk-controlled kinematic bicycle of D4.2 eq. 2.2, with the path progress s as a state.

State x = (x, y, psi, v, a, delta, s) [m, m, rad, m/s, m/s^2, rad, m]; input u = (j, omega, d):
jerk [m/s^3], road-wheel angle rate [rad/s] and the slack d [m] of the soft constraints (no
effect on the motion). Parameters: l_r (rear axle to the reference point) and L = l_f + l_r.

    beta = atan(l_r / L tan(delta))
    x' = v cos(psi + beta),  y' = v sin(psi + beta),  psi' = v / l_r sin(beta)
    v' = a,  a' = j,  delta' = omega
    s' = v cos(psi + beta - psi_p(s)) / (1 - kappa_p(s) e_c)

(eq. 2.2 writes the heading as both psi and theta: one state.) The last line is the
curvature-aware progress of CA-MPC: the speed of the vehicle's projection onto the path, with
psi_p the path's heading, kappa_p its curvature and e_c the contouring error (positive left) at
s. Integrated exactly, s stays the projection of the vehicle, so no lag error is needed (eq. 2.3
has none), and s' is "the velocity in the direction of the path" that eq. 2.3 tracks. The
denominator is kept above 0.2 (a vehicle beyond the centre of curvature).

`path_frame` gives (x_p, y_p, psi_p, kappa_p, e_c) from the spline window; the same functions
work on floats (numpy) for rolling out solutions.
"""

from __future__ import annotations

import numpy as np

from . import spline

NX = 7
NU = 3
STATE_NAMES = ("x", "y", "psi", "v", "a", "delta", "s")
INPUT_NAMES = ("jerk", "omega", "slack")


def path_frame(knots, coeffs: dict, s, x, y, lib=np):
    """(x_p, y_p, psi_p, kappa_p, e_c) of the window's path at s for a point (x, y)."""
    xp, dx, ddx = spline.evaluate_many(knots, coeffs["x"], s, (0, 1, 2), "linear", lib)
    yp, dy, ddy = spline.evaluate_many(knots, coeffs["y"], s, (0, 1, 2), "linear", lib)
    speed = lib.sqrt(dx * dx + dy * dy + 1e-12)
    psi_p = lib.arctan2(dy, dx) if lib is np else lib.atan2(dy, dx)
    kappa = (dx * ddy - dy * ddx) / speed**3
    e_c = (-dy * (x - xp) + dx * (y - yp)) / speed
    return xp, yp, psi_p, kappa, e_c


def rhs(state, u, l_r, wheelbase, knots, coeffs, lib=np):
    """Time derivative of the state (a list of 7 expressions)."""
    x, y, psi, v, a, delta, s = (state[i] for i in range(NX))
    jerk, omega = u[0], u[1]
    atan = np.arctan if lib is np else lib.atan
    beta = atan(l_r / wheelbase * lib.tan(delta))
    _, _, psi_p, kappa, e_c = path_frame(knots, coeffs, s, x, y, lib)
    fmax = np.maximum if lib is np else lib.fmax
    s_dot = v * lib.cos(psi + beta - psi_p) / fmax(1.0 - kappa * e_c, 0.2)
    return [
        v * lib.cos(psi + beta),
        v * lib.sin(psi + beta),
        v / l_r * lib.sin(beta),
        a,
        jerk,
        omega,
        s_dot,
    ]


def vehicle_rhs(z, u, l_r, wheelbase, lib=np):
    """Time derivative of the first six states (the bicycle without the progress)."""
    _, _, psi, v, a, delta = z
    atan = np.arctan if lib is np else lib.atan
    beta = atan(l_r / wheelbase * lib.tan(delta))
    return [
        v * lib.cos(psi + beta),
        v * lib.sin(psi + beta),
        v / l_r * lib.sin(beta),
        a,
        u[0],
        u[1],
    ]


def step(state, u, dt, l_r, wheelbase, knots, coeffs, lib=np):
    """One stage: RK4 for the bicycle states, explicit Euler for s with the rate at the stage's
    start.

    The progress rate is the only place the path enters the dynamics; evaluating the path once
    per stage instead of four times (and sharing it with the stage's cost and constraints)
    makes the exact Hessian several times cheaper. The Euler error in s is second order in dt
    and does not accumulate across cycles: each cycle starts from the ego's projection.
    """
    nz = vehicle_step([state[i] for i in range(NX - 1)], u, dt, l_r, wheelbase, lib)
    s_dot = rhs(state, u, l_r, wheelbase, knots, coeffs, lib)[6]
    return nz + [state[6] + dt * s_dot]


def vehicle_step(z, u, dt, l_r, wheelbase, lib=np):
    """One RK4 step of `vehicle_rhs` with u held over dt."""

    def add(a, k, h):
        return [ai + h * ki for ai, ki in zip(a, k)]

    k1 = vehicle_rhs(z, u, l_r, wheelbase, lib)
    k2 = vehicle_rhs(add(z, k1, dt / 2), u, l_r, wheelbase, lib)
    k3 = vehicle_rhs(add(z, k2, dt / 2), u, l_r, wheelbase, lib)
    k4 = vehicle_rhs(add(z, k3, dt), u, l_r, wheelbase, lib)
    return [zi + dt / 6.0 * (p + 2 * q + 2 * r + w) for zi, p, q, r, w in zip(z, k1, k2, k3, k4)]


def rollout(x0, inputs, dt, substeps, l_r, wheelbase, knots, coeffs) -> np.ndarray:
    """States at every dt / substeps of the inputs (N, >= 2) held per stage: (N substeps + 1, 7)."""
    h = dt / substeps
    out = [np.asarray(x0, dtype=float)]
    z = [float(v) for v in x0]
    for u in inputs:
        for _ in range(substeps):
            z = [float(v) for v in step(z, u, h, l_r, wheelbase, knots, coeffs)]
            out.append(np.array(z))
    return np.array(out)
