"""The CA-MPC's belief for the chance-constraint audit (`planners.belief`; D4.2 eq. 2.7,
Table 1's epsilon = 0.05).

The V2X-delivered objects of the requests (CPMs of roadside units and the ego's sensors, CAMs)
go through the planner's own `ObstacleTracker` (same track timeout, same floor on the
variance) and `predict` (constant velocity from the report's time, its growing covariance
Sigma(tau)). The planner keeps the obstacle at least erfinv(1 - 2 epsilon) sqrt(2 a' Sigma a)
(`chance.backoff`) beyond its predicted centre along the unit normal a towards the car: a
realised position beyond that bound, a' (o - mu) > backoff, is outside. Under the belief
o ~ N(mu, Sigma) that happens with probability epsilon exactly, for any a. A track is the road
user nearest to its reported position at the report's measurement time.
"""

from __future__ import annotations

import math

import numpy as np

from v2x.plan import ObjectClass

from ..belief import settings_from
from .chance import backoff
from .predict import ObstacleTracker, predict_for
from .settings import CaMpcSettings

VRU = (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST)


def outside_halfplane(err, normal, sigma, epsilon: float) -> np.ndarray:
    """Which errors `err` (n, 2) = realised - predicted [m] lie beyond the back-off along
    `normal` (n, 2, unit) for the covariances `sigma` (n, 3: s_xx, s_xy, s_yy)."""
    err, normal, sigma = (np.asarray(v, dtype=float).reshape(-1, k) for v, k in
                          ((err, 2), (normal, 2), (sigma, 3)))  # fmt: skip
    bound = backoff(normal.T, sigma.T, epsilon, sqrt=np.sqrt)
    return np.einsum("ij,ij->i", normal, err) > bound


class CaMpcBelief:
    """The CA-MPC's tracks and predictions, rebuilt from its requests."""

    def __init__(self, options: dict) -> None:
        self.cfg = settings_from(CaMpcSettings, options)
        self.tracker = ObstacleTracker(self.cfg.track_timeout, self.cfg.sigma_pos_min)
        self.declared = float(self.cfg.epsilon)

    def beliefs(self, request, taus, max_range: float, match):
        cfg, ego = self.cfg, request.ego
        preds = predict_for(cfg, self.tracker.update(request), request.t)
        out = []
        for pr in preds:
            tr = pr.track
            if tr.cls is ObjectClass.STATIC:
                continue
            if math.hypot(pr.mu[0, 0] - ego.x, pr.mu[0, 1] - ego.y) > max_range:
                continue
            vru = tr.cls in VRU
            stages = []
            for tau in taus:
                k = int(round(tau / cfg.dt))
                if k <= cfg.horizon_steps:
                    stages.append((k * cfg.dt, tuple(pr.mu[k]), tuple(pr.sigma[k])))
            out.append((match(tr.t, tr.x, tr.y, vru, None), vru, stages))
        return out

    def outside(self, err, normal, sigma) -> np.ndarray:
        return outside_halfplane(err, normal, sigma, self.declared)
