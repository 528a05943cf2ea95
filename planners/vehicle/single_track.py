"""Single-track models of D4.2 section 5.3 in one state vector, and their blend.

State x = [X, Y, phi, v_x, v_y, r, theta, delta, F_x] (CoG position [m], yaw [rad], body-frame
velocities [m/s], yaw rate [rad/s], travelled distance [m], road-wheel angle [rad], total
longitudinal force [N]); input u = [delta_dot [rad/s], F_x_dot [N/s]] (the text: "the rate of
the steering angle and the longitudinal force"); parameter mu, the tyre-road friction [-].

- `f_dyn`: eq. 5.1 with the extended Fiala tyres on both axles. The printed matrix repeats the
  v_y row and lost the minus sign of the yaw row; we use r_dot = (F_yf l_f cos(delta) -
  F_yr l_r) / I_zz. F_x acts along the body axis as printed; it is shared between the axles
  (`front_share`) for each axle's combined slip and friction circle, and it moves load between
  them (`h_cg`). Drag: F_x,drag = C_d0 tanh(v_x / v_0) + rho C_d1 A_f v_x^2 / 2.
- `f_kin`: eq. 5.4, the kinematic model whose v_y = l_r r_tar and r = r_tar with
  r_tar = delta v_x / L (eq. 5.3) are differentiated in time.
- `f`: eq. 5.5, lambda f_dyn + (1 - lambda) f_kin with lambda = clip((v_x - 4) / (5 - 4), 0, 1).

All are `casadi.Function`s built once per parameter set; `step` is an RK4 integrator with a
given number of sub-steps, used by the MPCC's transcription and by the co-simulator's plant.
"""

from __future__ import annotations

import casadi as ca

from .params import G, SingleTrackParams, TyreParams
from .tyre import fiala_lateral_force, threshold_slip

STATE_NAMES = ("X", "Y", "phi", "vx", "vy", "r", "theta", "delta", "fx")
INPUT_NAMES = ("delta_dot", "fx_dot")
NX, NU = len(STATE_NAMES), len(INPUT_NAMES)


def blend_weight(vx, p: SingleTrackParams):
    """lambda(v_x) of eq. 5.5: 0 below v_x,min, 1 above v_x,max, linear between."""
    return ca.fmin(ca.fmax((vx - p.v_kin) / (p.v_dyn - p.v_kin), 0.0), 1.0)


def drag_force(vx, p: SingleTrackParams):
    """Rolling resistance plus aerodynamic drag [N] (Table 3)."""
    return p.c_d0 * ca.tanh(vx / p.rolling_speed) + 0.5 * p.rho * p.c_d1 * p.a_f * vx**2


class SingleTrackModel:
    """The EXP8 vehicle model with its CasADi functions.

    :param params: Table 3 vehicle parameters
    :param tyres: Table 4 tyre parameters
    """

    def __init__(self, params: SingleTrackParams | None = None, tyres: TyreParams | None = None):
        self.params = params or SingleTrackParams()
        self.tyres = tyres or TyreParams()
        x = ca.SX.sym("x", NX)
        u = ca.SX.sym("u", NU)
        mu = ca.SX.sym("mu")
        self._x, self._u, self._mu = x, u, mu
        out = self._forces(x, mu)
        self.f_dyn = ca.Function(
            "f_dyn", [x, u, mu], [self._dyn(x, u, out)], ["x", "u", "mu"], ["xdot"]
        )
        self.f_kin = ca.Function("f_kin", [x, u, mu], [self._kin(x, u)], ["x", "u", "mu"], ["xdot"])
        lam = blend_weight(x[3], self.params)
        xdot = lam * self.f_dyn(x, u, mu) + (1.0 - lam) * self.f_kin(x, u, mu)
        self.f = ca.Function("f_blend", [x, u, mu], [xdot], ["x", "u", "mu"], ["xdot"])
        self.outputs = ca.Function(
            "outputs",
            [x, u, mu],
            [
                out["alpha_f"],
                out["alpha_r"],
                out["fy_f"],
                out["fy_r"],
                out["fz_f"],
                out["fz_r"],
                out["thr_f"],
                out["thr_r"],
                xdot[4] + x[3] * x[5],
                ca.atan2(x[4], x[3]),
                lam,
            ],
            ["x", "u", "mu"],
            [
                "alpha_f",
                "alpha_r",
                "fy_f",
                "fy_r",
                "fz_f",
                "fz_r",
                "alpha_thr_f",
                "alpha_thr_r",
                "a_lat",
                "beta",
                "lam",
            ],
        )
        self._steps: dict[int, ca.Function] = {}

    # -- the pieces ------------------------------------------------------------------------
    def _forces(self, x, mu) -> dict:
        p, tp = self.params, self.tyres
        vx, vy, r, delta, fx = x[3], x[4], x[5], x[7], x[8]
        L = p.wheelbase
        fz_f = (p.m * G * p.l_r - fx * p.h_cg) / L
        fz_r = (p.m * G * p.l_f + fx * p.h_cg) / L
        fx_f, fx_r = p.front_share * fx, (1.0 - p.front_share) * fx
        vxs = ca.fmax(vx, p.v_slip_min)
        alpha_f = ca.atan((vy + p.l_f * r) / vxs) - delta
        alpha_r = ca.atan((vy - p.l_r * r) / vxs)
        return {
            "fz_f": fz_f,
            "fz_r": fz_r,
            "alpha_f": alpha_f,
            "alpha_r": alpha_r,
            "fy_f": fiala_lateral_force(alpha_f, fx_f, fz_f, mu, tp),
            "fy_r": fiala_lateral_force(alpha_r, fx_r, fz_r, mu, tp),
            "thr_f": threshold_slip(fx_f, fz_f, mu, tp),
            "thr_r": threshold_slip(fx_r, fz_r, mu, tp),
        }

    def _common(self, x):
        phi, vx, vy = x[2], x[3], x[4]
        return (
            vx * ca.cos(phi) - vy * ca.sin(phi),
            vx * ca.sin(phi) + vy * ca.cos(phi),
            ca.sqrt(vx**2 + vy**2 + 1e-8),
        )

    def _dyn(self, x, u, f):
        p = self.params
        vx, vy, r, delta, fx = x[3], x[4], x[5], x[7], x[8]
        xd, yd, thd = self._common(x)
        fyf, fyr = f["fy_f"], f["fy_r"]
        vxd = (fx - fyf * ca.sin(delta) - drag_force(vx, p)) / p.m + vy * r
        vyd = (fyr + fyf * ca.cos(delta)) / p.m - vx * r
        rd = (fyf * p.l_f * ca.cos(delta) - fyr * p.l_r) / p.izz
        return ca.vertcat(xd, yd, r, vxd, vyd, rd, thd, u[0], u[1])

    def _kin(self, x, u):
        p = self.params
        vx, delta, fx = x[3], x[7], x[8]
        xd, yd, thd = self._common(x)
        vxd = (fx - drag_force(vx, p)) / p.m
        rd = (u[0] * vx + delta * vxd) / p.wheelbase
        return ca.vertcat(xd, yd, x[5], vxd, p.l_r * rd, rd, thd, u[0], u[1])

    # -- integration -----------------------------------------------------------------------
    def step(self, substeps: int = 1) -> ca.Function:
        """RK4 over h with `substeps` equal sub-steps and u held: `F(x, u, mu, h) -> x+`."""
        if substeps not in self._steps:
            x, u, mu = self._x, self._u, self._mu
            h = ca.SX.sym("h")
            dt = h / substeps
            xk = x
            for _ in range(substeps):
                k1 = self.f(xk, u, mu)
                k2 = self.f(xk + 0.5 * dt * k1, u, mu)
                k3 = self.f(xk + 0.5 * dt * k2, u, mu)
                k4 = self.f(xk + dt * k3, u, mu)
                xk = xk + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            self._steps[substeps] = ca.Function(
                f"rk4_{substeps}", [x, u, mu, h], [xk], ["x", "u", "mu", "h"], ["x_next"]
            )
        return self._steps[substeps]
