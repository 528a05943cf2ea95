"""`platoon-follower`: a platoon member that knows the platoon only through V2X (D4.2 EXP2).

Geometry: the leader's breadcrumb path. Every CAM from the station whose low-frequency
container says `platoon_role = leader` adds its reference position (and, when the buffer is
empty, its path history) to a breadcrumb buffer; the follower drives along those breadcrumbs.
Past the leader's newest position (where no breadcrumb exists yet) the path continues on the
follower's map route from the leader's place on it, or, when the leader is not on that route,
along an arc with the leader's CAM heading and curvature. Before the first leader CAM the
request's reference window is used.

Speed: a constant-time-gap law to the predecessor -- the nearest platoon member ahead along the
breadcrumbs, from its CAM (position, speed, longitudinal acceleration, extrapolated to the
request time):

    a = k_p (gap - (r + h v)) + k_d (v_pred - v) + k_a a_pred

with gap from the follower's front to the predecessor's rear [m], standstill distance r and time
gap h. Non-members in the follower's band (an outside car that cut in) are followed with the
lane-follow planner's IDM on top, and the lower acceleration wins.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from hdmap.polyline import project_on_polyline
from v2x.messages import Cam, PlatoonRole
from v2x.plan import PlanRequest, ReferenceWindow, Trajectory

from .lane_follow import LaneFollowPlanner, LaneFollowSettings


@dataclass(frozen=True)
class PlatoonSettings:
    time_gap: float = 1.0
    """Desired time gap h to the predecessor [s] (the scenario's [platoon] sets it)."""
    standstill: float = 4.0
    """Desired gap at standstill r [m]."""
    k_gap: float = 0.25
    """Gain on the gap error k_p [1/s^2]."""
    k_speed: float = 0.8
    """Gain on the speed difference k_d [1/s]."""
    k_accel: float = 0.5
    """Feed-forward of the predecessor's acceleration k_a [-]."""
    catch_up: float = 1.0
    """A follower may drive up to this factor above the target speed to close a gap [-]."""
    breadcrumb_spacing: float = 0.5
    """Minimum distance between breadcrumbs [m]."""
    breadcrumbs_behind: float = 15.0
    """Breadcrumbs kept behind the follower [m]."""
    search_ahead: float = 40.0
    """The follower is looked for this far beyond the kept breadcrumbs behind it [m]."""
    extrapolate: float = 45.0
    """Length of the arc beyond the leader's newest position [m]."""
    member_match: float = 2.5
    """An object within this distance of a member's CAM position is that member [m]."""


@dataclass
class _Member:
    station: int
    t: float
    x: float
    y: float
    heading: float
    speed: float
    accel: float
    curvature: float
    length: float
    role: PlatoonRole


class Breadcrumbs:
    """The leader's breadcrumb path and the platoon members' last CAMs, as a follower knows them."""

    def __init__(self, settings: PlatoonSettings | None = None) -> None:
        self.settings = settings or PlatoonSettings()
        self._crumbs: list[tuple[float, float]] = []
        self.members: dict[int, _Member] = {}
        """Station id -> the member's last CAM state."""
        self.leader: int | None = None
        """Station id of the platoon leader (from its CAM's platoon role)."""

    # -- V2X --------------------------------------------------------------------------------
    def ingest(self, req: PlanRequest) -> None:
        """Take the CAMs of platoon members from the request's V2X deliveries."""
        for d in req.v2x:
            cam = d.message
            if not isinstance(cam, Cam):
                continue
            lf = cam.low_frequency
            role = (
                self.members[cam.station_id].role
                if cam.station_id in self.members
                else PlatoonRole.NONE
            )
            if lf is not None:
                role = lf.platoon_role
            if role is PlatoonRole.NONE:
                continue
            self.members[cam.station_id] = _Member(
                cam.station_id,
                cam.generation_time,
                cam.x,
                cam.y,
                cam.heading,
                cam.speed,
                cam.longitudinal_acceleration,
                cam.curvature,
                cam.length,
                role,
            )
            if role is PlatoonRole.LEADER:
                self.leader = cam.station_id
                if not self._crumbs and lf is not None:
                    for p in reversed(lf.path_history):  # oldest first
                        self._add_crumb(cam.x + p.dx, cam.y + p.dy)
                self._add_crumb(cam.x, cam.y)

    def _add_crumb(self, x: float, y: float) -> None:
        if self._crumbs:
            px, py = self._crumbs[-1]
            if math.hypot(x - px, y - py) < self.settings.breadcrumb_spacing:
                return
        self._crumbs.append((x, y))

    # -- guide path -------------------------------------------------------------------------
    def _beyond_leader(self, req: PlanRequest, lead: "_Member") -> tuple[np.ndarray, np.ndarray]:
        """Where the path goes past the leader's newest position: the follower's own map route
        from the leader's place on it when the leader is on it (both share the road there), else
        an arc with the leader's CAM heading and curvature."""
        cfg, ref = self.settings, req.reference
        age = max(req.t - lead.t, 0.0)
        lx = lead.x + lead.speed * math.cos(lead.heading) * age
        ly = lead.y + lead.speed * math.sin(lead.heading) * age
        if ref.s.size >= 2:
            (s_l,), (d_l,) = project_on_polyline(ref.x, ref.y, ref.s, [lx], [ly])
            ahead = ref.s > s_l + 1.0
            if abs(d_l) < 2.0 and ahead.sum() >= 3 and s_l > ref.s[0] + 1e-6:
                return ref.x[ahead], ref.y[ahead]
        u = np.arange(1.0, cfg.extrapolate + 0.5, 1.0)
        kappa = float(np.clip(lead.curvature, -0.2, 0.2))
        heading = lead.heading + kappa * u
        if abs(kappa) > 1e-6:
            return (
                lead.x + (np.sin(heading) - math.sin(lead.heading)) / kappa,
                lead.y - (np.cos(heading) - math.cos(lead.heading)) / kappa,
            )
        return lead.x + u * math.cos(lead.heading), lead.y + u * math.sin(lead.heading)

    def window(self, req: PlanRequest) -> ReferenceWindow | None:
        """The breadcrumb path around the ego as a reference window (None: no leader yet)."""
        if self.leader is None or len(self._crumbs) < 2:
            return None
        cfg = self.settings
        pts = np.array(self._crumbs)
        seg = np.hypot(*np.diff(pts, axis=0).T)
        s = np.concatenate(([0.0], np.cumsum(seg)))
        # The follower sits near the start of the buffer (it is pruned to `breadcrumbs_behind`
        # behind it): project onto that stretch only, since on a loop the leader's later
        # breadcrumbs pass the same place again.
        near = int(np.searchsorted(s, cfg.breadcrumbs_behind + cfg.search_ahead)) + 1
        (s_ego,), _ = project_on_polyline(
            pts[:near, 0], pts[:near, 1], s[:near], [req.ego.x], [req.ego.y]
        )
        keep = s >= s_ego - cfg.breadcrumbs_behind
        first = max(int(np.argmax(keep)) - 1, 0)
        self._crumbs = self._crumbs[first:]
        pts, s = pts[first:], s[first:] - s[first]
        lead = self.members[self.leader]
        ax, ay = self._beyond_leader(req, lead)
        allp = np.vstack([pts, np.column_stack([ax, ay])])
        seg = np.hypot(*np.diff(allp, axis=0).T)
        good = np.concatenate(([True], seg > 1e-3))
        allp = allp[good]
        s_all = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(allp, axis=0).T))))
        # resample at 1 m with a light moving average, then heading / curvature by differences
        grid = np.arange(0.0, s_all[-1], 1.0)
        if grid.size < 4:
            return None
        gx = np.interp(grid, s_all, allp[:, 0])
        gy = np.interp(grid, s_all, allp[:, 1])
        kernel = np.array([1.0, 2.0, 3.0, 2.0, 1.0]) / 9.0
        if grid.size > 8:
            gx[2:-2] = np.convolve(gx, kernel, mode="valid")
            gy[2:-2] = np.convolve(gy, kernel, mode="valid")
        hx, hy = np.gradient(gx), np.gradient(gy)
        head = np.unwrap(np.arctan2(hy, hx))
        curv = np.gradient(head) / np.maximum(np.hypot(hx, hy), 1e-6)
        ref = req.reference
        n = grid.size
        limit = float(np.max(ref.speed_limit)) if ref.speed_limit.size else req.target_speed
        return ReferenceWindow(
            s=grid,
            x=gx,
            y=gy,
            heading=head,
            curvature=curv,
            b_left=np.full(n, float(np.median(ref.b_left))),
            b_right=np.full(n, float(np.median(ref.b_right))),
            speed_limit=np.full(n, limit * cfg.catch_up),
        )


class PlatoonFollowerPlanner(LaneFollowPlanner):
    """Follows the platoon leader's breadcrumbs, keeps a constant time gap to its predecessor."""

    name = "platoon-follower"

    def __init__(
        self,
        settings: PlatoonSettings | None = None,
        lane_settings: LaneFollowSettings | None = None,
    ) -> None:
        super().__init__(lane_settings)
        self.platoon = settings or PlatoonSettings()
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.crumbs = Breadcrumbs(self.platoon)
        self._predecessor: tuple[float, float, float] | None = None

    # -- planning ---------------------------------------------------------------------------
    def plan(self, request: PlanRequest) -> Trajectory:
        self.crumbs.ingest(request)
        guide = self.crumbs.window(request)
        self._predecessor = None
        if guide is None:
            return dataclasses.replace(super().plan(request), planner_id=self.name)
        members = list(self.crumbs.members.values())
        objects = tuple(
            o
            for o in request.objects
            if not any(
                math.hypot(
                    o.x - m.x - m.speed * math.cos(m.heading) * (request.t - m.t),
                    o.y - m.y - m.speed * math.sin(m.heading) * (request.t - m.t),
                )
                < self.platoon.member_match
                for m in members
            )
        )
        req = dataclasses.replace(
            request,
            reference=guide,
            objects=objects,
            target_speed=request.target_speed * self.platoon.catch_up,
        )
        self._predecessor = self._find_predecessor(req, guide)
        self._base_target = request.target_speed
        self._front = request.ego.cog_to_front
        traj = super().plan(req)
        return dataclasses.replace(traj, planner_id=self.name)

    def _find_predecessor(self, req: PlanRequest, guide: ReferenceWindow):
        """(s of its rear along the guide at the request time [m], speed [m/s], accel [m/s^2])."""
        near = (
            int(
                np.searchsorted(
                    guide.s, self.platoon.breadcrumbs_behind + self.platoon.search_ahead
                )
            )
            + 1
        )
        (s_ego,), _ = project_on_polyline(
            guide.x[:near], guide.y[:near], guide.s[:near], [req.ego.x], [req.ego.y]
        )
        best = None
        for m in self.crumbs.members.values():
            age = max(req.t - m.t, 0.0)
            mx = m.x + m.speed * math.cos(m.heading) * age
            my = m.y + m.speed * math.sin(m.heading) * age
            (s_m,), (d_m,) = project_on_polyline(guide.x, guide.y, guide.s, [mx], [my])
            if abs(d_m) > 2.0 or s_m <= s_ego + 0.5:
                continue
            rear = s_m - 0.5 * m.length
            if best is None or rear < best[0]:
                best = (rear, m.speed + m.accel * age, m.accel)
        return best

    def _accel(self, v0: float, s: float, v: float, tau: float, leaders) -> float:
        acc = super()._accel(v0, s, v, tau, leaders)
        if self._predecessor is None:
            return acc
        cfg = self.platoon
        rear, v_p, a_p = self._predecessor
        rear_t = rear + v_p * tau + 0.5 * a_p * min(tau, 1.0) ** 2
        gap = rear_t - s - self._front
        ctg = (
            cfg.k_gap * (gap - (cfg.standstill + cfg.time_gap * v))
            + cfg.k_speed * (v_p - v)
            + cfg.k_accel * a_p * (1.0 if tau < 1.0 else 0.0)
        )
        # alone in front (a gap far beyond the desired one) the follower drives at most the target
        if v >= self._base_target and ctg > 0.0 and gap > 3.0 * (cfg.standstill + cfg.time_gap * v):
            ctg = 0.0
        return max(min(acc, ctg), -self.settings.max_decel)


class PlatoonLeaderPlanner(LaneFollowPlanner):
    """`platoon-leader`: lane-follow that waits for its platoon.

    From its followers' CAMs it knows how far behind each one is; while the i-th nearest is more
    than `slack` further back than i desired gaps (r + h v) and car lengths, it lowers its own
    cruise speed (at most to `min_factor` of the target), so that a platoon split by an outside
    car can close up again.
    """

    name = "platoon-leader"

    def __init__(
        self,
        settings: PlatoonSettings | None = None,
        lane_settings: LaneFollowSettings | None = None,
        slack: float = 2.0,
        gain: float = 0.03,
        min_factor: float = 0.6,
    ) -> None:
        super().__init__(lane_settings)
        self.platoon = settings or PlatoonSettings()
        self.slack, self.gain, self.min_factor = slack, gain, min_factor
        self._followers: dict[int, _Member] = {}

    def reset(self) -> None:
        super().reset()
        self._followers = {}

    def plan(self, request: PlanRequest) -> Trajectory:
        for d in request.v2x:
            cam = d.message
            if (
                isinstance(cam, Cam)
                and cam.low_frequency is not None
                and cam.low_frequency.platoon_role is PlatoonRole.FOLLOWER
            ):
                self._followers[cam.station_id] = _Member(
                    cam.station_id,
                    cam.generation_time,
                    cam.x,
                    cam.y,
                    cam.heading,
                    cam.speed,
                    cam.longitudinal_acceleration,
                    cam.curvature,
                    cam.length,
                    PlatoonRole.FOLLOWER,
                )
            elif isinstance(cam, Cam) and cam.station_id in self._followers:
                m = self._followers[cam.station_id]
                self._followers[cam.station_id] = dataclasses.replace(
                    m,
                    t=cam.generation_time,
                    x=cam.x,
                    y=cam.y,
                    heading=cam.heading,
                    speed=cam.speed,
                    accel=cam.longitudinal_acceleration,
                )
        e, cfg = request.ego, self.platoon
        factor = 1.0
        gaps = []
        for m in self._followers.values():
            age = max(request.t - m.t, 0.0)
            dist = math.hypot(
                m.x + m.speed * math.cos(m.heading) * age - e.x,
                m.y + m.speed * math.sin(m.heading) * age - e.y,
            )
            behind = math.cos(math.atan2(m.y - e.y, m.x - e.x) - e.heading) < 0.3
            if behind and dist < 120.0:
                gaps.append(dist - 0.5 * (e.length + m.length))
        if gaps:
            # the i-th follower behind should be i desired gaps (and i car lengths) back
            spacing = cfg.standstill + cfg.time_gap * e.speed + e.length
            excess = (
                max(
                    g + 0.5 * e.length - (i + 1) * spacing + e.length
                    for i, g in enumerate(sorted(gaps))
                )
                - self.slack
            )
            if excess > 0.0:
                factor = max(self.min_factor, 1.0 - self.gain * excess)
        req = dataclasses.replace(request, target_speed=request.target_speed * factor)
        return dataclasses.replace(super().plan(req), planner_id=self.name)
