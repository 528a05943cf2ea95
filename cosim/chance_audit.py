"""Chance-constraint audit: how often the realised position of a road user fell
outside the region the ego's planner believed it kept clear, against the risk it declares.

The belief is the planner's own, rebuilt from the PlanRequests it was sent (after the features
shaped them) with the planner's own code (`planners.belief.chance_belief(name, options)`: the
planners package knows which planner believes what);
the core names no planner and no experiment.

Each request is checked AUDIT_TAUS ahead (the stages of the planner's horizon nearest to them,
within it), for the road users (not static objects) within AUDIT_RANGE of the ego. A track is
matched to the road user nearest to the reported position at the report's time (within
MATCH_GATE, of a matching class: VRU or vehicle), or to the road user it names; an unmatched
track is counted, not audited. Samples of one road user over consecutive requests are correlated, so
the binomial interval reported beside the rate is narrower than the truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

AUDIT_TAUS = (0.5, 1.0, 1.5, 2.0)
"""Prediction times checked [s] (the nearest stage of the planner's horizon, if within it)."""
AUDIT_RANGE = 60.0
"""Road users within this centre distance of the ego at the request are audited [m]."""
MATCH_GATE = 1.5
"""A track is the road user nearest to its reported position within this [m] (the merge gate
of the planners' trackers)."""
HISTORY = 5.0
"""Ground truth kept for matching reports to road users [s] (reports are younger than the
track timeout plus the V2X latency)."""


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial rate k / n (95 %)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(c - h, 0.0), min(c + h, 1.0))


@dataclass
class _Pending:
    ego: str
    other: str
    tau: float
    vru: bool
    mu: tuple[float, float]
    sigma: tuple[float, float, float]
    """(s_xx, s_xy, s_yy) [m^2]; an isotropic variance var as (var, 0, var)."""


@dataclass
class _Truth:
    ids: list
    x: np.ndarray
    y: np.ndarray
    vru: np.ndarray

    def find(self, oid: str):
        try:
            k = self.ids.index(oid)
        except ValueError:
            return None
        return float(self.x[k]), float(self.y[k])

    def nearest(self, x: float, y: float, vru: bool | None) -> str | None:
        if not self.ids:
            return None
        d = np.hypot(self.x - x, self.y - y)
        if vru is not None:
            d = np.where(self.vru == vru, d, np.inf)
        k = int(np.argmin(d))
        return self.ids[k] if d[k] <= MATCH_GATE else None


@dataclass
class ChanceAudit:
    """The audit of every ego whose planner declares a risk.

    :param planners: ego id -> (planner name, planner options)
    """

    planners: dict[str, tuple[str, dict]] = field(default_factory=dict)
    samples: dict[str, list[tuple]] = field(default_factory=dict)
    """ego -> (tau [s], vru, ex, ey [m] realised - predicted, ax, ay unit normal to the ego,
    s_xx, s_xy, s_yy [m^2]) per checked prediction."""
    unmatched: dict[str, int] = field(default_factory=dict)
    """ego -> predicted tracks that matched no road user."""

    def __post_init__(self) -> None:
        from planners.belief import chance_belief

        self._beliefs = {}
        for ego, (name, options) in self.planners.items():
            belief = chance_belief(name, options)
            if belief is not None:
                self._beliefs[ego] = belief
        self._pending: dict[float, list[_Pending]] = {}
        self._truth: dict[float, _Truth] = {}

    def _match(self, t: float, x: float, y: float, vru: bool, known: str | None) -> str | None:
        """The road user a belief's track stands for: `known` if it is one at t, else the one
        nearest to (x, y) at t (None: none within MATCH_GATE, or no truth at t)."""
        truth = self._truth.get(round(t, 6))
        if truth is None or known in truth.ids:
            return known
        return truth.nearest(x, y, vru)

    def request(self, request, snap) -> None:
        """Take in a PlanRequest as sent to the ego's planner at the time of `snap`: its
        belief, checked later."""
        belief = self._beliefs.get(request.ego_id)
        if belief is None:
            return
        self.observe_truth(request.t, snap)
        for oid, vru, stages in belief.beliefs(request, AUDIT_TAUS, AUDIT_RANGE, self._match):
            if oid is None:
                self.unmatched[request.ego_id] = self.unmatched.get(request.ego_id, 0) + 1
                continue
            for tau, mu, sigma in stages:
                key = round(request.t + tau, 6)
                self._pending.setdefault(key, []).append(
                    _Pending(request.ego_id, oid, tau, vru, mu, sigma)
                )

    def observe_truth(self, t: float, snap) -> None:
        """The road users' positions at time t (once per step, before the requests)."""
        key = round(t, 6)
        if key in self._truth:
            return
        a = snap.actors
        self._truth[key] = _Truth(list(a.ids), np.asarray(a.x), np.asarray(a.y),
                                  np.asarray(a.is_vru, dtype=bool))  # fmt: skip
        for old in [k for k in self._truth if k < t - HISTORY]:
            del self._truth[old]

    def observe_ego(self, ego: str, t: float, cx: float, cy: float, snap) -> None:
        """The ego's footprint centre at time t [m]: checks the predictions due now."""
        self.observe_truth(t, snap)
        key = round(t, 6)
        due = self._pending.get(key)
        if not due:
            return
        truth = self._truth[key]
        rest = []
        for p in due:
            if p.ego != ego:
                rest.append(p)
                continue
            real = truth.find(p.other)
            if real is None:
                continue
            d = np.array([cx - p.mu[0], cy - p.mu[1]])
            n = float(np.hypot(*d))
            ax, ay = (d / n) if n > 1e-9 else (1.0, 0.0)
            self.samples.setdefault(ego, []).append(
                (p.tau, p.vru, real[0] - p.mu[0], real[1] - p.mu[1], ax, ay, *p.sigma)
            )
        if rest:
            self._pending[key] = rest
        else:
            del self._pending[key]

    def result(self, ego: str) -> dict | None:
        """metrics.json's chance_audit of one ego; None for a planner that declares no risk."""
        belief = self._beliefs.get(ego)
        if belief is None:
            return None
        return summarise(
            self.planners[ego][0], belief, self.samples.get(ego, []), self.unmatched.get(ego, 0)
        )


def summarise(planner: str, belief, samples, unmatched: int = 0) -> dict:
    """{"planner", "declared_risk", "samples", "outside", "outside_rate", "interval95",
    "by_tau", "by_class", "unmatched_tracks"} of one ego's samples (ChanceAudit.samples rows),
    judged by the planner's `belief` (`planners.belief`: `declared`, `outside`)."""
    declared = belief.declared
    out = {"planner": planner, "declared_risk": declared, "samples": len(samples)}
    if not samples:
        return {**out, "outside": 0, "outside_rate": None, "interval95": None, "by_tau": {},
                "by_class": {}, "unmatched_tracks": unmatched}  # fmt: skip
    s = np.asarray(samples, dtype=float)
    bad = belief.outside(s[:, 2:4], s[:, 4:6], s[:, 6:9])
    k = int(bad.sum())
    by_tau = {f"{tau:g}": float(bad[s[:, 0] == tau].mean()) for tau in sorted(set(s[:, 0]))}
    by_class = {
        name: {"samples": int(m.sum()), "outside_rate": float(bad[m].mean())}
        for name, m in (("vru", s[:, 1] > 0), ("vehicle", s[:, 1] == 0))
        if m.any()
    }
    lo, hi = wilson(k, len(s))
    return {
        **out,
        "outside": k,
        "outside_rate": k / len(s),
        "interval95": [lo, hi],
        "by_tau": by_tau,
        "by_class": by_class,
        "unmatched_tracks": unmatched,
    }
