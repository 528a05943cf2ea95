"""Chance-constraint audit (EXP1, EXP8): how often the realised position of a road user fell
outside the region the ego's planner believed it kept clear, against the risk it declares.

The belief is the planner's own, rebuilt from the PlanRequests it was sent (after the features
shaped them) with the planner's own code:

- `ca-mpc` / `t-mpc` (D4.2 eq. 2.7, Table 1's epsilon = 0.05): the V2X-delivered objects of
  the requests (CPMs of roadside units and the ego's sensors, CAMs) go through a replica of the
  planner's `planners.ca_mpc.predict.ObstacleTracker` (same track timeout, same floor on the
  variance) and `predict` (constant velocity from the report's time, its growing covariance
  Sigma(tau)). The planner keeps the obstacle at least erfinv(1 - 2 epsilon) sqrt(2 a' Sigma a)
  (`planners.ca_mpc.chance.backoff`) beyond its predicted centre along the unit normal a
  towards the car: a realised position beyond that bound, a' (o - mu) > backoff, is outside.
  Under the belief o ~ N(mu, Sigma) that happens with probability epsilon exactly, for any a.
  a points from the prediction to the ego's footprint centre where the ego really was at
  t + tau (the planner's own normal points to its planned discs; they are close).
- `mpcc` (eq. 5.11, p = 0.95): the request's objects (ground truth at the request time, unless
  a feature reshapes them) moved at constant velocity, with the planner's variance
  (`ObjectState.pos_var`, else `pos_var + pos_var_per_m * distance`); the planner inflates the
  obstacle by sqrt(chi2_2(p) var) (`planners.mpcc.obstacle_radius` less the footprint's half
  diagonal): a realised centre further than that from the predicted one is outside. Under the
  belief (isotropic Gaussian) that happens with probability 1 - p.

Each request is checked AUDIT_TAUS ahead (the stages of the planner's horizon nearest to them,
within it), for the road users (not static objects) within AUDIT_RANGE of the ego. A CA-MPC
track is matched to the road user nearest to the reported position at the report's
measurement time (within MATCH_GATE, of a matching class: VRU or vehicle); an unmatched track
is counted, not audited. Samples of one road user over consecutive requests are correlated, so
the binomial interval reported beside the rate is narrower than the truth.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

AUDIT_TAUS = (0.5, 1.0, 1.5, 2.0)
"""Prediction times checked [s] (the nearest stage of the planner's horizon, if within it)."""
AUDIT_RANGE = 60.0
"""Road users within this centre distance of the ego at the request are audited [m]."""
MATCH_GATE = 1.5
"""A track is the road user nearest to its reported position within this [m] (the CA-MPC
tracker's own merge gate)."""
HISTORY = 5.0
"""Ground truth kept for matching reports to road users [s] (reports are younger than the
track timeout plus the V2X latency)."""
P_MPCC = 0.95
"""The MPCC's confidence level (eq. 5.11; planners.mpcc.CHI2_2_95 is its chi2_2 quantile)."""
AUDITED = ("ca-mpc", "t-mpc", "mpcc")
"""Planners that declare a risk."""


def outside_halfplane(err: np.ndarray, normal: np.ndarray, sigma: np.ndarray, epsilon: float):
    """CA-MPC (eq. 2.7): which errors `err` (n, 2) = realised - predicted [m] lie beyond the
    back-off along `normal` (n, 2, unit) for the covariances `sigma` (n, 3: s_xx, s_xy, s_yy)."""
    from planners.ca_mpc.chance import backoff

    err, normal, sigma = (np.asarray(v, dtype=float).reshape(-1, k) for v, k in
                          ((err, 2), (normal, 2), (sigma, 3)))  # fmt: skip
    bound = backoff(normal.T, sigma.T, epsilon, sqrt=np.sqrt)
    return np.einsum("ij,ij->i", normal, err) > bound


def outside_disc(err: np.ndarray, var: np.ndarray):
    """MPCC (eq. 5.11): which errors (n, 2) [m] lie beyond sqrt(chi2_2(0.95) var) of the
    prediction, var (n,) the per-axis variance [m^2]."""
    from planners.mpcc import obstacle_radius

    err = np.asarray(err, dtype=float).reshape(-1, 2)
    radius = np.array([obstacle_radius(0.0, 0.0, float(v)) for v in np.ravel(var)])
    return np.hypot(err[:, 0], err[:, 1]) > radius


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial rate k / n (95 %)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(c - h, 0.0), min(c + h, 1.0))


def _settings(cls, options: dict):
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in (options or {}).items() if k in names})


@dataclass
class _Pending:
    ego: str
    other: str
    tau: float
    vru: bool
    mu: tuple[float, float]
    sigma: tuple[float, float, float]
    """(s_xx, s_xy, s_yy) [m^2]; the MPCC's isotropic var as (var, 0, var)."""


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


class _CaMpcBelief:
    """The CA-MPC's tracks and predictions, rebuilt from its requests."""

    def __init__(self, options: dict) -> None:
        from planners.ca_mpc.predict import ObstacleTracker
        from planners.ca_mpc.settings import CaMpcSettings

        self.cfg = _settings(CaMpcSettings, options)
        self.tracker = ObstacleTracker(self.cfg.track_timeout, self.cfg.sigma_pos_min)
        self.declared = float(self.cfg.epsilon)

    def beliefs(self, request, truth_at):
        """(road user id or None, vru, [(tau, mu, sigma)]) per predicted track."""
        from planners.ca_mpc.predict import predict
        from v2x.plan import ObjectClass

        cfg = self.cfg
        preds = predict(
            self.tracker.update(request), request.t, cfg.horizon_steps, cfg.dt,
            cfg.sigma_speed, cfg.sigma_max, cfg.sigma_along, cfg.sigma_along_max,
        )  # fmt: skip
        ego = request.ego
        out = []
        for pr in preds:
            tr = pr.track
            if tr.cls is ObjectClass.STATIC:
                continue
            if math.hypot(pr.mu[0, 0] - ego.x, pr.mu[0, 1] - ego.y) > AUDIT_RANGE:
                continue
            vru = tr.cls in (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST)
            truth = truth_at(tr.t)
            oid = None if truth is None else truth.nearest(tr.x, tr.y, vru)
            stages = []
            for tau in AUDIT_TAUS:
                k = int(round(tau / cfg.dt))
                if k <= cfg.horizon_steps:
                    stages.append((k * cfg.dt, tuple(pr.mu[k]), tuple(pr.sigma[k])))
            out.append((oid, vru, stages))
        return out


class _MpccBelief:
    """The MPCC's constant-velocity circles from its requests' objects."""

    def __init__(self, options: dict) -> None:
        from planners.mpcc_settings import MpccSettings

        self.cfg = _settings(MpccSettings, options)
        self.declared = round(1.0 - P_MPCC, 12)

    def beliefs(self, request, truth_at):
        from v2x.plan import ObjectClass

        s, ego = self.cfg, request.ego
        truth = truth_at(request.t)
        out = []
        for o in request.objects:
            if o.cls is ObjectClass.STATIC:
                continue
            dist = math.hypot(o.x - ego.x, o.y - ego.y)
            if dist > AUDIT_RANGE:
                continue
            var = o.pos_var if o.pos_var > 0.0 else s.pos_var + s.pos_var_per_m * dist
            vru = o.cls in (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST)
            oid = o.id if truth is None or o.id in truth.ids else truth.nearest(o.x, o.y, vru)
            vx, vy = o.speed * math.cos(o.heading), o.speed * math.sin(o.heading)
            stages = []
            for tau in AUDIT_TAUS:
                k = int(round(tau / s.dt))
                if 1 <= k <= s.steps:
                    h = k * s.dt
                    stages.append((h, (o.x + vx * h, o.y + vy * h), (var, 0.0, var)))
            out.append((oid, vru, stages))
        return out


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
        self._beliefs = {}
        for ego, (name, options) in self.planners.items():
            if name in ("ca-mpc", "t-mpc"):
                self._beliefs[ego] = _CaMpcBelief(dict(options or {}))
            elif name == "mpcc":
                self._beliefs[ego] = _MpccBelief(dict(options or {}))
        self._pending: dict[float, list[_Pending]] = {}
        self._truth: dict[float, _Truth] = {}

    def _truth_at(self, t: float) -> _Truth | None:
        return self._truth.get(round(t, 6))

    def request(self, request, snap) -> None:
        """Take in a PlanRequest as sent to the ego's planner at the time of `snap`: its
        belief, checked later."""
        belief = self._beliefs.get(request.ego_id)
        if belief is None:
            return
        self.observe_truth(request.t, snap)
        for oid, vru, stages in belief.beliefs(request, self._truth_at):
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
            self.planners[ego][0], belief.declared, self.samples.get(ego, []),
            self.unmatched.get(ego, 0),
        )  # fmt: skip


def outside_of(planner: str, declared: float, s: np.ndarray) -> np.ndarray:
    """Which sample rows (ChanceAudit.samples) lie outside the kept-clear region."""
    if planner == "mpcc":
        return outside_disc(s[:, 2:4], s[:, 6])
    return outside_halfplane(s[:, 2:4], s[:, 4:6], s[:, 6:9], declared)


def summarise(planner: str, declared: float, samples, unmatched: int = 0) -> dict:
    """{"planner", "declared_risk", "samples", "outside", "outside_rate", "interval95",
    "by_tau", "by_class", "unmatched_tracks"} of one ego's samples."""
    out = {"planner": planner, "declared_risk": declared, "samples": len(samples)}
    if not samples:
        return {**out, "outside": 0, "outside_rate": None, "interval95": None, "by_tau": {},
                "by_class": {}, "unmatched_tracks": unmatched}  # fmt: skip
    s = np.asarray(samples, dtype=float)
    bad = outside_of(planner, declared, s)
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
