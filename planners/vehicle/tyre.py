"""The extended Fiala tyre of D4.2 eqs. 5.6-5.10, for one axle of the single-track model.

Every function takes CasADi expressions (SX or MX) or floats and builds CasADi expressions, so
the planner's OCP and the plant evaluate the very same formulas (`tyre_function` wraps them in a
`casadi.Function` for float evaluation). Forces of an axle are the sums over its two tyres; the
stiffness law (5.7) is per tyre, so an axle's stiffness is 2 C_y(F_z / 2). Eqs. 5.8-5.10 are
homogeneous of degree one in the forces, so they hold for axle totals unchanged.

Readings of the garbled text (notes/seed-ambiguities.md), each pinned by a test:

- Eq. 5.7: `sin(2 tan(.))` is `sin(2 atan(F_z / (c_2 F_z0)))`.
- Eq. 5.9: `tan(alpha_thr) = 3 F_y,max / C_ym`, the only reading under which the two branches of
  5.6 meet at -F_y,max with zero slope (the continuity and differentiability the text claims).
  With u = C_ym |tan alpha| / (3 F_y,max) the first branch is
  F_y = -sign(alpha) F_y,max (1 - (1 - u)^3), the classic Fiala cubic.
- Eq. 5.6, second branch: as printed it equals -sign(alpha) F_y,max (1 - (1 - zeta)(u - 1)^2),
  which would cross zero at large slip; it is used up to u = 2 (where it is zeta F_y,max), and
  beyond it the force decays exponentially towards zeta_slide F_y,max with the slope the printed
  branch has at u = 2 (C1 there). So |F_y| <= F_y,max everywhere, the force never changes sign,
  and its gradient never vanishes (a flat tail would leave the optimiser without a gradient in
  the saturated region, which is what the text's negative gradient is for).
- Eq. 5.8, printed as `1/2 (mu F_z - F_x) + (1 - (|F_x| / (mu F_z))^c3)^(-c3) (C_y - mu F_z / 2)`.
  Read literally a braking force raises the stiffness and the bracket blows up at the friction
  limit. The cited sources (Subosits and Gerdes 2021, Bertipaglia et al. 2024) were not in the
  searchable corpus, so we take the reading that keeps the printed structure and is physical:
  `C_ym = 1/2 (mu F_z - |F_x|) + (1 - (|F_x| / (mu F_z))^c3)^(1/c3) (C_y - mu F_z / 2)`
  (the damaged `-` read as the fraction bar of `1/c3`, `F_x` as `|F_x|`): C_ym = C_y at F_x = 0,
  it falls monotonically with |F_x|, is even in F_x and reaches 0 at |F_x| = mu F_z.
- Eq. 5.10: F_y,max = sqrt((mu F_z)^2 - F_x^2).
"""

from __future__ import annotations

import casadi as ca

from .params import TyreParams


def cornering_stiffness(fz, tp: TyreParams, tyres: int = 2):
    """C_y(F_z) of eq. 5.7 for an axle of `tyres` tyres carrying F_z [N] in total [N/rad]."""
    fz_t = fz / tyres
    return tyres * tp.c1 * tp.fz0 * ca.sin(2.0 * ca.atan(fz_t / (tp.c2 * tp.fz0)))


def _fx_ratio(fx, fz, mu, tp: TyreParams):
    """|F_x| / (mu F_z), clipped just below 1."""
    return ca.fmin(ca.fabs(fx) / (mu * fz), 1.0 - tp.fx_margin)


def combined_stiffness(fx, fz, mu, tp: TyreParams, tyres: int = 2):
    """C_ym(F_x, F_z) of eq. 5.8 (reading in the module docstring) [N/rad]."""
    q = _fx_ratio(fx, fz, mu, tp)
    half = 0.5 * mu * fz
    return half * (1.0 - q) + (1.0 - q**tp.c3) ** (1.0 / tp.c3) * (
        cornering_stiffness(fz, tp, tyres) - half
    )


def max_lateral_force(fx, fz, mu, tp: TyreParams):
    """F_y,max of eq. 5.10, the friction circle [N]."""
    q = _fx_ratio(fx, fz, mu, tp)
    return mu * fz * ca.sqrt(1.0 - q**2)


def threshold_slip(fx, fz, mu, tp: TyreParams, tyres: int = 2):
    """alpha_thr of eq. 5.9 as atan(3 F_y,max / C_ym) [rad]."""
    return ca.atan(
        3.0 * max_lateral_force(fx, fz, mu, tp) / combined_stiffness(fx, fz, mu, tp, tyres)
    )


def tail_rate(tp: TyreParams) -> float:
    """Decay rate k of the tail past u = 2 that continues the printed branch's slope there."""
    if tp.zeta_slide >= tp.zeta:
        return 0.0
    return 2.0 * (1.0 - tp.zeta) / (tp.zeta - tp.zeta_slide)


def fiala_lateral_force(alpha, fx, fz, mu, tp: TyreParams, tyres: int = 2):
    """F_y(alpha, F_x, F_z) of eq. 5.6 [N]; positive alpha gives a negative force."""
    f_max = max_lateral_force(fx, fz, mu, tp)
    c = combined_stiffness(fx, fz, mu, tp, tyres)
    t = ca.tan(alpha)
    us = c * t / (3.0 * f_max)  # signed u
    u = ca.fabs(us)
    # below the peak in signed form (sign(t) (1 - (1 - u)^3) = 3 us - 3 us |us| + us^3), so
    # that automatic differentiation gives the slope -C_ym at alpha = 0 (sign() has none)
    cubic = 3.0 * us - 3.0 * us * u + us**3
    sat = ca.if_else(
        u <= 2.0,
        1.0 - (1.0 - tp.zeta) * (u - 1.0) ** 2,
        tp.zeta_slide + (tp.zeta - tp.zeta_slide) * ca.exp(-tail_rate(tp) * (u - 2.0)),
    )
    return -f_max * ca.if_else(u <= 1.0, cubic, ca.sign(t) * sat)


def tyre_function(tp: TyreParams, tyres: int = 2) -> ca.Function:
    """`fy(alpha, fx, fz, mu) -> (F_y, C_ym, alpha_thr, F_y,max)` for float evaluation."""
    a, fx, fz, mu = (ca.SX.sym(n) for n in ("alpha", "fx", "fz", "mu"))
    return ca.Function(
        "fiala",
        [a, fx, fz, mu],
        [
            fiala_lateral_force(a, fx, fz, mu, tp, tyres),
            combined_stiffness(fx, fz, mu, tp, tyres),
            threshold_slip(fx, fz, mu, tp, tyres),
            max_lateral_force(fx, fz, mu, tp),
        ],
        ["alpha", "fx", "fz", "mu"],
        ["fy", "c_ym", "alpha_thr", "fy_max"],
    )
