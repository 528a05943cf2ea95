"""The MPCC's belief for the chance-constraint audit (`planners.belief`; D4.2 eq. 5.11,
p = 0.95).

The request's objects (ground truth at the request time, unless a feature reshapes them) move
at constant velocity with the planner's variance (`ObjectState.pos_var`, else `pos_var +
pos_var_per_m * distance`); the planner inflates the obstacle by sqrt(chi2_2(p) var)
(`planners.mpcc.obstacle_radius` less the footprint's half diagonal): a realised centre further
than that from the predicted one is outside. Under the belief (isotropic Gaussian) that happens
with probability 1 - p.
"""

from __future__ import annotations

import math

import numpy as np

from v2x.plan import ObjectClass

from .belief import settings_from
from .mpcc_settings import MpccSettings

P_MPCC = 0.95
"""The MPCC's confidence level (eq. 5.11; planners.mpcc.CHI2_2_95 is its chi2_2 quantile)."""
VRU = (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST)


def outside_disc(err, var) -> np.ndarray:
    """Which errors (n, 2) [m] lie beyond sqrt(chi2_2(0.95) var) of the prediction, var (n,)
    the per-axis variance [m^2]."""
    from .mpcc import obstacle_radius

    err = np.asarray(err, dtype=float).reshape(-1, 2)
    radius = np.array([obstacle_radius(0.0, 0.0, float(v)) for v in np.ravel(var)])
    return np.hypot(err[:, 0], err[:, 1]) > radius


class MpccBelief:
    """The MPCC's constant-velocity circles from its requests' objects."""

    def __init__(self, options: dict) -> None:
        self.cfg = settings_from(MpccSettings, options)
        self.declared = round(1.0 - P_MPCC, 12)

    def beliefs(self, request, taus, max_range: float, match):
        s, ego = self.cfg, request.ego
        out = []
        for o in request.objects:
            if o.cls is ObjectClass.STATIC:
                continue
            dist = math.hypot(o.x - ego.x, o.y - ego.y)
            if dist > max_range:
                continue
            var = o.pos_var if o.pos_var > 0.0 else s.pos_var + s.pos_var_per_m * dist
            vru = o.cls in VRU
            vx, vy = o.speed * math.cos(o.heading), o.speed * math.sin(o.heading)
            stages = []
            for tau in taus:
                k = int(round(tau / s.dt))
                if 1 <= k <= s.steps:
                    h = k * s.dt
                    stages.append((h, (o.x + vx * h, o.y + vy * h), (var, 0.0, var)))
            out.append((match(request.t, o.x, o.y, vru, o.id), vru, stages))
        return out

    def outside(self, err, normal, sigma) -> np.ndarray:
        return outside_disc(err, np.asarray(sigma, dtype=float).reshape(-1, 3)[:, 0])
