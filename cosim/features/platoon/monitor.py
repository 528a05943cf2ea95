"""Platoon choreography and metrics of EXP2 (`[platoon]` in scenario.toml), on the feature
context's ego views.

The platoon members are egos sharing one route; the first is the leader. Every step the monitor
measures, from ground truth along the shared route, each follower's gap to its predecessor
(front bumper to rear bumper [m]) against the desired constant-time-gap distance r + h v, and
looks for outside road users between consecutive members (an intruder splits the platoon).

On the first split, if `reconnect_loops` > 0 and the leader has not yet left the roundabout,
the platoon's route gets that many extra loops of the roundabout (the leader "decides to drive
around once more"): every member's route changes at run time, so the leader circles while the
intruder leaves and the followers close up. The platoon has reconnected once no intruder is
between members and every follower's gap error stays within `reconnect_tolerance` for
`reconnect_hold` seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdmap.polyline import project_on_polyline


@dataclass(frozen=True)
class PlatoonSpec:
    """The `[platoon]` table."""

    members: tuple[str, ...]
    """Ego ids in platoon order, the leader first."""
    time_gap: float = 1.0
    """Desired time gap h [s]."""
    standstill: float = 4.0
    """Desired gap at standstill r [m]."""
    reconnect_loops: int = 1
    """Extra roundabout loops the platoon takes after a split (0: none)."""
    reconnect_tolerance: float = 3.0
    """|gap error| below which a follower counts as connected [m]."""
    reconnect_hold: float = 3.0
    """How long every follower must stay connected for a reconnection [s]."""
    intruder_band: float = 2.0
    """Lateral distance from the route within which a road user is between members [m]."""


class PlatoonMonitor:
    """Gap keeping, splits, the reconnection loop, and the platoon metrics."""

    def __init__(self, spec: PlatoonSpec, ctx) -> None:
        self.spec, self.ctx = spec, ctx
        self.rows: list[dict] = []
        self.t_split: float | None = None
        self.t_reconnect: float | None = None
        self.rerouted = False
        self._connected_since: float | None = None
        self._ring = ctx.network.roundabouts()
        self._exits: dict[str, float] = {}
        self._intruded_at_exit = False

    # -- roundabout geometry ----------------------------------------------------------------
    def _loop_route(self, route: tuple[str, ...]) -> tuple[tuple[str, ...], str] | None:
        for ring in self._ring:
            idx = [i for i, e in enumerate(route) if e in ring]
            if not idx:
                continue
            j = idx[-1]
            k = ring.index(route[j])
            loop = [ring[(k + 1 + i) % len(ring)] for i in range(len(ring))]
            loops = loop * self.spec.reconnect_loops
            return tuple(route[: j + 1]) + tuple(loops) + tuple(route[j + 1 :]), route[j]
        return None

    def _s_of_edge_end(self, ref, edge: str, near_s: float) -> float:
        lane = self.ctx.network.lanes.get(f"{edge}_0")
        if lane is None:
            return np.inf
        ex, ey = lane.centerline.coords[-1]
        agent_like = self.ctx.ego(self.spec.members[0])
        ss, xs, ys = agent_like.dense
        i0 = max(int((near_s - 40.0) / 0.5), 0)
        i1 = min(int((near_s + 200.0) / 0.5), ss.size)
        (s,), _ = project_on_polyline(xs[i0:i1], ys[i0:i1], ss[i0:i1], [ex], [ey])
        return float(s)

    # -- each step --------------------------------------------------------------------------
    def step(self, t: float, snap) -> None:
        egos = self.ctx.egos()
        members = [egos[m] for m in self.spec.members]
        if any(a.status != "active" for a in members):
            self._exit_bookkeeping(t, members)
            return
        lead = members[0]
        ss, xs, ys = lead.dense
        a = snap.actors
        member_ids = set(self.spec.members)
        others = [i for i, oid in enumerate(a.ids) if oid not in member_ids]
        intruders: list[tuple[str, float]] = []
        if others:
            s_min = min(m.s for m in members) - 5.0
            s_max = max(m.s for m in members) + 5.0
            i0, i1 = max(int(s_min / 0.5), 0), min(int(s_max / 0.5) + 2, ss.size)
            if i1 - i0 >= 2:
                ox, oy = a.x[others], a.y[others]
                so, do = project_on_polyline(xs[i0:i1], ys[i0:i1], ss[i0:i1], ox, oy)
                for j, i in enumerate(others):
                    if abs(do[j]) < self.spec.intruder_band and s_min < so[j] < s_max:
                        intruders.append((a.ids[i], float(so[j])))
        split_now = False
        errors = []
        for pred, fol in zip(members, members[1:]):
            p = fol.params
            gap = pred.s - fol.s - p.length
            desired = self.spec.standstill + self.spec.time_gap * fol.speed
            between = [oid for oid, so in intruders if fol.s < so < pred.s]
            split_now |= bool(between)
            errors.append(gap - desired)
            self.rows.append(
                {
                    "t": t,
                    "follower": fol.spec.id,
                    "predecessor": pred.spec.id,
                    "gap": gap,
                    "desired_gap": desired,
                    "gap_error": gap - desired,
                    "intruder": between[0] if between else "",
                }
            )
        if split_now and self.t_split is None:
            self.t_split = t
            self.ctx.emit(t, lead.spec.id, "platoon-split", ", ".join(o for o, _ in intruders))
            self._reconnect_loop(t, lead)
        if self.t_split is not None and self.t_reconnect is None:
            ok = not split_now and all(abs(e) <= self.spec.reconnect_tolerance for e in errors)
            if ok:
                self._connected_since = (
                    t if self._connected_since is None else self._connected_since
                )
                if t - self._connected_since >= self.spec.reconnect_hold - 1e-9:
                    self.t_reconnect = self._connected_since
                    self.ctx.emit(t, lead.spec.id, "platoon-reconnected")
            else:
                self._connected_since = None
        self._last_split = split_now
        self._exit_bookkeeping(t, members)

    def _reconnect_loop(self, t: float, lead) -> None:
        if self.spec.reconnect_loops <= 0 or self.rerouted:
            return
        got = self._loop_route(lead.spec.route if lead.route is None else lead.route)
        if got is None:
            return
        new_route, exit_edge = got
        s_exit = self._s_of_edge_end(lead.ref, exit_edge, lead.s)
        if lead.s > s_exit - 5.0:
            return  # the leader is already leaving the roundabout
        for m in self.spec.members:
            self.ctx.reroute(m, new_route, t)
        self.rerouted = True

    def _exit_bookkeeping(self, t: float, members) -> None:
        for m in members:
            if m.spec.id not in self._exits and m.status == "done":
                self._exits[m.spec.id] = t
                if getattr(self, "_last_split", False):
                    self._intruded_at_exit = True

    # -- results ----------------------------------------------------------------------------
    def metrics(self) -> dict:
        err = np.array([abs(r["gap_error"]) for r in self.rows]) if self.rows else np.zeros(0)
        reconnected = self.t_split is None or self.t_reconnect is not None
        return {
            "members": list(self.spec.members),
            "gap_error_mean": float(err.mean()) if err.size else None,
            "gap_error_max": float(err.max()) if err.size else None,
            "split": self.t_split is not None,
            "t_split": self.t_split,
            "t_reconnect": self.t_reconnect,
            "time_to_reconnect": (self.t_reconnect - self.t_split)
            if self.t_split is not None and self.t_reconnect is not None
            else None,
            "reconnected": reconnected,
            "rerouted": self.rerouted,
            "crossed_together": reconnected
            and not self._intruded_at_exit
            and len(self._exits) == len(self.spec.members),
        }
