"""Yielding at zebra crossings: where the plan must stop for pedestrians on or about to step onto
a crossing of the route (`v2x.plan.Crossing`, sent in the request's reference window).

Pedestrians have priority on a zebra. Obstacle avoidance alone does not give way there: a
constant-velocity prediction of a walker on the kerb, about to turn onto the crossing, runs
along the kerb, and once the walker has turned the car is too close to stop comfortably; a car
that stops only as far back as the chance constraints demand stands with its bumper on the
stripes. So, as a driver does, the planner stops its front bumper `margin` before the crossing's
near edge while a pedestrian (from the V2X deliveries, as every obstacle) is

- on the crossing's surface (within `on_tolerance` of it), unless it has passed the car's path
  and walks away from it, or
- within `approach` of the surface, standing (waiting to cross) or walking towards it, or
  walking towards it and due to reach it within `approach_time`; with `clear_window` (off by
  default), a walker on the car's side of the road (within `approach` of its lane's edge) also
  while she reaches it within the time the car needs to clear it (its rear past the far edge)
  pulling away as quickly as its comfort limits allow from its current speed (`clear_accel`,
  `clear_jerk`), if that is longer: a driver does not drive onto a zebra that a walker on the
  pavement will reach before the car is off it, as she would stand at the kerb beside the
  car, which hides her from the roadside unit, until it has gone (issue 21).

The stop applies only where the car can still make it braking at no more than `decel_max`; a
car past the stop line that can still stop before the stripes (one creeping up to them) stops
where it is; a car already on the stripes, or too close to stop, drives on, protected by the
chance constraints. Only the first crossing ahead with a pedestrian to yield to counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from hdmap.polyline import project_on_polyline
from v2x.plan import Crossing, ObjectClass, PlanRequest

from .predict import Prediction
from .spline import interp, project_on_reference

CREEP_DECEL = 2.0
"""A car past the stop line but not yet on the stripes stops at this deceleration [m/s^2]."""
STAND_SPEED = 0.1
"""Below this speed the car stands [m/s] (the planner's `stand_speed`)."""


@dataclass(frozen=True)
class ZebraRule:
    """When and where the car yields at a crossing."""

    margin: float = 1.0
    """The front bumper stops this far before the crossing's near edge [m]."""
    approach: float = 2.0
    """A pedestrian this close to the crossing's surface, standing or walking towards it, is
    about to cross [m]."""
    on_tolerance: float = 0.3
    """A pedestrian this close to the surface counts as on it [m]."""
    toward_speed: float = 0.3
    """Walking towards the crossing: a velocity component towards it above this [m/s]; slower
    than this in total is standing [m/s]."""
    clear_offset: float = 1.0
    """A pedestrian on the crossing who walks away from the car's path and is this far beyond
    its half width from the path has passed it [m]."""
    decel_max: float = 4.0
    """The stop applies where braking at this deceleration still makes it [m/s^2]."""
    approach_time: float = 2.0
    """A pedestrian walking towards the surface who reaches it within this time is about to
    cross [s] ..."""
    clear_window: bool = False
    """... or before the car has cleared the crossing, if that takes longer (off by default:
    the planner setting `zebra_clear_window`)."""
    commit: bool = False
    """Commit to clear (the planner setting `zebra_commit`, off by default): the window of
    `clear_window` for every walker, on either side of the road; a car past the stop line that
    has not committed stops where it stands; a car that has committed (`commit_state`) and
    whose front is past the stop line no longer yields at that crossing."""
    sticky: bool = False
    """With `commit`: a committed car that has started moving keeps its commitment before the
    stop line too (the plain rule for walkers ahead, not the commit window, decides whether it
    stops), so that reports coming and going do not make it pull away and hold by turns."""
    stand_room: float = 3.0
    """With `commit`: a car standing less than this before the stop line while it yields stays
    where it stands rather than creeping up to the line (a walker it held for may still be
    beside it, unreported) [m]."""
    group_gap: float = 0.0
    """With `commit`: crossings this close after one another (the two zebras of a junction)
    are committed to together: the car leaves the first's stop line only while all of them are
    free for the time it needs to clear the last (the ones after the first: of walkers on the
    car's side of the road, as `clear_window`); a car slowed between them for the second
    would dawdle over the first beside its kerb ends (0: each on its own) [m]."""
    clear_accel: float = 2.5
    """The car's quickest comfortable acceleration when it clears a crossing [m/s^2] ..."""
    clear_jerk: float = 4.0
    """... and its jerk [m/s^3]."""


@dataclass(frozen=True)
class ZebraStop:
    """The stop a cycle plans for."""

    s_cog: float
    """Largest arc length of the car's reference point (its centre of gravity) [m]."""
    crossing: Crossing
    who: tuple
    """Keys of the tracks the car yields to."""


def zebra_stop(
    request: PlanRequest,
    predictions: list[Prediction],
    rule: ZebraRule,
    s0: float,
    committed: float | None = None,
    projected=None,
) -> ZebraStop | None:
    """The stop of this cycle, or None (no crossing ahead with a pedestrian to yield to, or too
    late to stop before it). `s0`: the car's arc length on the reference [m]; `committed` (with
    `rule.commit`): the near edge `s_in` of the crossing the car has committed to clear;
    `projected`: (s, d) of every prediction's first point on the reference, as
    `spline.project_on_reference` gave them (`cycle.prepare`), or None."""
    ref, ego = request.reference, request.ego
    walkers = [p for p in predictions if p.track.cls is ObjectClass.PEDESTRIAN]
    if not ref.crossings or not walkers:
        return None
    sd = None
    if projected is not None and not LEGACY3:  # a walker's projection by its prediction
        sd = {id(p): (s, d) for p, s, d in zip(predictions, *projected, strict=True)}
    s_front = s0 + ego.cog_to_front
    v = max(ego.speed, 0.0)
    # clearing a crossing it committed to, the car decides on the next one by the plain rule
    # (a walker on it or about to step on it): the commit window from there would slow it down
    # over the stripes it is clearing, beside their kerb ends
    busy = rule.commit and any(
        _same(c, committed) and s_front > c.s_in - rule.margin and s_front - ego.length <= c.s_out
        for c in ref.crossings
    )
    for c in ref.crossings:
        if s_front > c.s_in + rule.on_tolerance:
            continue  # on it or past it
        s_cog = c.s_in - rule.margin - ego.cog_to_front
        room = s_cog - s0
        # committed, front past the stop line: it clears the crossing, yielding by the plain
        # rule only to walkers ahead of its front bumper (not to one beside it at the kerb)
        cleared = (
            rule.commit
            and _same(c, committed)
            and (room < 0.0 or (rule.sticky and v > STAND_SPEED))
        )
        if room < 0.0:
            # past the stop line, not on the stripes: a car that can still stop before them
            # (one creeping up to the zebra) stops there, as close as it comfortably can
            edge = c.s_in - s_front
            if edge < 0.0 or v * v > 2.0 * rule.decel_max * edge:
                continue  # too late to stop before it: drive on (over it)
            s_cog = s0 + min(v * v / (2.0 * CREEP_DECEL), max(edge - 0.05, 0.0))
        elif v * v > 2.0 * rule.decel_max * room:
            continue  # too late to stop before it: drive on (over it)
        elif rule.commit and v < STAND_SPEED and room < rule.stand_room and not busy:
            # standing near the line (held short of it): no creeping up to it; but a car that
            # stands over the stripes of the crossing it clears creeps on to this line
            s_cog = s0
        commit = rule.commit and not busy and not cleared
        group = _group(ref.crossings, c, rule) if commit else [c]
        ahead = _ahead(walkers, ref, s_front) if cleared else walkers
        window = rule.approach_time
        if rule.clear_window or commit:
            clear = group[-1].s_out - s_front + ego.length
            window = max(window, clear_time(v, ego.accel, request.target_speed, clear, rule))
        who = tuple(
            sorted(
                {
                    k
                    for g in group
                    for k in _yield_to(
                        g, ahead, ref, ego.width, rule, window, commit and g is c, sd
                    )
                }
            )
        )
        if who:
            return ZebraStop(s_cog=s_cog, crossing=c, who=who)
    return None


def _ahead(walkers: list[Prediction], ref, s_front: float) -> list[Prediction]:
    """The walkers whose (predicted) position now lies ahead of the front bumper along the
    reference."""
    if not walkers:
        return walkers
    if not LEGACY:
        s, _ = project_on_reference(
            ref, [float(p.mu[0, 0]) for p in walkers], [float(p.mu[0, 1]) for p in walkers]
        )
        return [p for p, sk in zip(walkers, s, strict=True) if sk > s_front]
    s, _ = project_on_polyline(
        ref.x,
        ref.y,
        ref.s,
        [float(p.mu[0, 0]) for p in walkers],
        [float(p.mu[0, 1]) for p in walkers],
    )
    return [p for p, sk in zip(walkers, s, strict=True) if sk > s_front]


def _group(crossings, c: Crossing, rule: ZebraRule) -> list:
    """`c` and the crossings that follow it within `rule.group_gap` of each other (the two
    zebras of a junction): committing to clear `c` commits to clear them all."""
    out = [c]
    for c2 in crossings:
        if c2.s_in > out[-1].s_in and c2.s_in - out[-1].s_out <= rule.group_gap:
            out.append(c2)
    return out


def _same(c: Crossing, s_in: float | None) -> bool:
    return s_in is not None and abs(c.s_in - s_in) < 1e-6


def commit_state(
    request: PlanRequest, s0: float, stop: ZebraStop | None, committed: float | None
) -> float | None:
    """The crossing (its near edge `s_in`) the car is committed to clear after this cycle, or
    None: the first crossing of the route the car has not cleared yet (its rear bumper not
    past the far edge), unless this cycle's `stop` yields at it. A commitment made before the
    stop line is decided again every cycle; once the front is past the stop line,
    `zebra_stop` keeps it (it no longer yields there) until the car has cleared the crossing.
    `s0`: the car's arc length [m]."""
    ego = request.ego
    s_rear = s0 + ego.cog_to_front - ego.length
    for c in request.reference.crossings:
        if s_rear > c.s_out:
            continue  # cleared
        if stop is not None and _same(c, stop.crossing.s_in):
            return None  # yields at it
        return c.s_in  # free, or too late to stop before it: clear it
    return None


def committed_past_line(
    request: PlanRequest,
    s0: float,
    committed: float | None,
    rule: ZebraRule,
    before: float | None = None,
) -> bool:
    """The car has committed to a crossing and its front is past that crossing's stop line (its
    rear not yet past the far edge): it clears it. `before`: the line this far before the near
    edge (default `rule.margin`, the stop line; 0: the stripes) [m]."""
    before = rule.margin if before is None else before
    if committed is None or not rule.commit:
        return False
    ego = request.ego
    s_front = s0 + ego.cog_to_front
    for c in request.reference.crossings:
        if _same(c, committed):
            return s_front > c.s_in - before and s_front - ego.length <= c.s_out
    return False


def clear_time(v0: float, a0: float, v_cap: float, dist: float, rule: ZebraRule) -> float:
    """Time [s] the car needs to cover `dist` [m] pulling away from (v0, a0) as quickly as
    `rule.clear_accel` and `rule.clear_jerk` allow, up to `v_cap` (at least its speed)."""
    from .keepout import pull_away

    if dist <= 0.0:
        return 0.0
    dt, n = 0.1, 100
    _, d = pull_away(v0, a0, max(v_cap, v0, 1.0), n, dt, rule.clear_accel, rule.clear_jerk)
    k = int(np.searchsorted(d, dist))
    if k > n:
        return n * dt + (dist - d[-1]) / max(v_cap, v0, 1.0)
    return k * dt


def _window(ref, px: float, py: float, rule: ZebraRule, window: float) -> float:
    """The time window for a walker at (px, py): `window` on the car's side of the road, where
    its lane's edge is within `rule.approach` of her (she would wait at the kerb end beside
    the car's lane), else `rule.approach_time` (the far kerb: the other lane lies between)."""
    if window <= rule.approach_time:
        return rule.approach_time
    (s,), (d,) = project_on_polyline(ref.x, ref.y, ref.s, [px], [py])
    edge = float(np.interp(s, ref.s, ref.b_left if d > 0.0 else ref.b_right))
    return window if abs(d) <= edge + rule.approach else rule.approach_time


def _walked_past(d: float, vx: float, vy: float, heading: float, ego_width: float, rule) -> bool:
    """A walker on the stripes, `d` off the route (heading `heading` at the crossing), moving
    at (vx, vy): past the car's path (beyond half its width and `rule.clear_offset`) and
    walking away from it faster than `rule.toward_speed`."""
    v_lat = -vx * math.sin(heading) + vy * math.cos(heading)
    return (
        abs(d) > 0.5 * ego_width + rule.clear_offset
        and d * v_lat > 0.0
        and abs(v_lat) > rule.toward_speed
    )


def _yield_to(
    c: Crossing,
    walkers: list[Prediction],
    ref,
    ego_width: float,
    rule: ZebraRule,
    window: float | None = None,
    everywhere: bool = False,
    sd: dict | None = None,
) -> tuple:
    """Keys of the walkers the car yields to at `c`; `window`: the time within which a walker
    walking towards it who reaches it counts [s] (default `rule.approach_time`), on the car's
    side of the road only unless `everywhere`."""
    window = rule.approach_time if window is None else window
    if not LEGACY:
        return _yield_to_all(c, walkers, ref, ego_width, rule, window, everywhere, sd)

    def side(px: float, py: float) -> float:
        return window if everywhere else _window(ref, px, py, rule, window)

    poly = Polygon(np.column_stack([c.x, c.y]))
    out = []
    for p in walkers:
        px, py = float(p.mu[0, 0]), float(p.mu[0, 1])
        vx, vy = p.track.vx, p.track.vy
        speed = math.hypot(vx, vy)
        pt = Point(px, py)
        dist = poly.distance(pt)
        if dist <= rule.on_tolerance:
            (_,), (d,) = project_on_polyline(ref.x, ref.y, ref.s, [px], [py])
            heading = float(np.interp(c.s_in, ref.s, ref.heading))
            if not _walked_past(d, vx, vy, heading, ego_width, rule):
                out.append(p.track.key)
        elif dist <= max(rule.approach, speed * side(px, py)):
            if speed < rule.toward_speed:
                if dist <= rule.approach:
                    out.append(p.track.key)  # waiting at the kerb
                continue
            near = poly.exterior.interpolate(poly.exterior.project(pt))
            nx, ny = near.x - px, near.y - py
            norm = math.hypot(nx, ny)
            toward = (vx * nx + vy * ny) / norm if norm > 0.0 else 0.0
            if toward > rule.toward_speed and (
                dist <= rule.approach or dist <= toward * side(px, py)
            ):
                out.append(p.track.key)
    return tuple(sorted(out))


LEGACY3 = False
"""`_yield_to_all` and `pin_lost_walkers` as before issue 22's third round outside the solver
(the walkers' points from two coordinate lists, projected again, a new point and the outline's
ring twice for each walker walking towards the crossing, `np.interp` through its wrapper; a
lost walker's path, its kerb stage and its pinned copy made every cycle): the benchmark's
baseline, the same answers."""

LEGACY = False
"""`_yield_to` and `pin_lost_walkers` as before issue 22's work outside the solver (a walker
at a time, the crossing's polygon built at every call): the benchmark's baseline; the same
answers."""


@dataclass(frozen=True, eq=False)
class _Outline:
    """What the zebra rules use of a crossing's outline, made once per outline: its polygon
    and bounding box."""

    poly: Polygon
    box: tuple[float, float, float, float]
    """(x min, x max, y min, y max) [m]."""
    paths: dict = field(default_factory=dict)
    """`pin_lost_walkers`: a walker's straight path (its report's numbers and the time grid)
    -> the distances of its points to this outline (a report stays the same for several
    cycles: measured once)."""
    kerbs: dict = field(default_factory=dict)
    """Not `LEGACY3`: as `paths`, the path -> (its distances, the stage at which it reaches
    the kerb (`_kerb_stage` at `approach`), `approach`)."""


_OUTLINES: dict = {}
OUTLINE_CACHE = 64
"""Outlines kept (a route has a few crossings; every request sends them anew)."""


def _outline(c: Crossing) -> _Outline:
    """The crossing's polygon and box, by its outline's coordinates (bit for bit)."""
    key = (c.x.tobytes(), c.y.tobytes())
    got = _OUTLINES.get(key)
    if got is None:
        if len(_OUTLINES) >= OUTLINE_CACHE:
            _OUTLINES.clear()
        box = (float(np.min(c.x)), float(np.max(c.x)), float(np.min(c.y)), float(np.max(c.y)))
        got = _OUTLINES[key] = _Outline(Polygon(np.column_stack([c.x, c.y])), box)
    return got


def _yield_to_all(c, walkers, ref, ego_width, rule, window, everywhere, sd=None) -> tuple:
    """`_yield_to` with the crossing's polygon made once (`_outline`) and every walker's
    distance to it, and projection onto the reference, in one call each (point by point the
    same numbers as one walker at a time); `sd`: id of a prediction -> its (s, d) on the
    reference from `spline.project_on_reference` (the same numbers as projecting it here)."""
    if not walkers:
        return ()
    poly = _outline(c).poly
    if LEGACY3:
        px = np.array([float(p.mu[0, 0]) for p in walkers])
        py = np.array([float(p.mu[0, 1]) for p in walkers])
        pts = shapely.points(px, py)
    else:  # the same points from one (walkers, 2) array, kept for the projections below
        xy = np.array([(float(p.mu[0, 0]), float(p.mu[0, 1])) for p in walkers])
        px, py = xy[:, 0], xy[:, 1]
        pts = shapely.points(xy)
    dist = shapely.distance(poly, pts)
    speeds = [math.hypot(p.track.vx, p.track.vy) for p in walkers]
    # the largest time window a walker's side of the road can give it; beyond what a walker
    # covers in it (a standing one: beyond `approach`), it is not yielded to
    widest = window if everywhere else max(window, rule.approach_time)
    reach = [
        rule.approach if sp < rule.toward_speed else max(rule.approach, sp * widest)
        for sp in speeds
    ]
    on = dist <= rule.on_tolerance
    near = ~on & (dist <= np.array(reach))
    if not (np.any(on | near) if LEGACY3 else (on | near).any()):
        return ()
    proj = np.flatnonzero(on | (near if not everywhere and window > rule.approach_time else on))
    s_all = d_all = None
    if proj.size:
        s_all, d_all = np.empty(px.size), np.empty(px.size)
        if sd is None:
            s_all[proj], d_all[proj] = project_on_reference(ref, px[proj], py[proj])
        else:
            for i in proj.tolist():
                s_all[i], d_all[i] = sd[id(walkers[i])]
    heading = None
    out = []
    for i, p in enumerate(walkers):
        if not (on[i] or near[i]):
            continue
        vx, vy = p.track.vx, p.track.vy
        speed = speeds[i]
        if on[i]:
            d = float(d_all[i])
            if heading is None:
                heading = float(_interp()(c.s_in, ref.s, ref.heading))
            if not _walked_past(d, vx, vy, heading, ego_width, rule):
                out.append(p.track.key)
            continue
        if everywhere or window <= rule.approach_time:
            side = rule.approach_time if not everywhere and window <= rule.approach_time else window
        else:
            d = float(d_all[i])
            edge = float(_interp()(s_all[i], ref.s, ref.b_left if d > 0.0 else ref.b_right))
            side = window if abs(d) <= edge + rule.approach else rule.approach_time
        if not dist[i] <= max(rule.approach, speed * side):
            continue
        if speed < rule.toward_speed:
            if dist[i] <= rule.approach:
                out.append(p.track.key)  # waiting at the kerb
            continue
        if LEGACY3:
            pt = Point(px[i], py[i])
            near_pt = poly.exterior.interpolate(poly.exterior.project(pt))
        else:  # the point made above; the outline's ring taken once
            ring = poly.exterior
            near_pt = ring.interpolate(ring.project(pts[i]))
        nx, ny = near_pt.x - px[i], near_pt.y - py[i]
        norm = math.hypot(nx, ny)
        toward = (vx * nx + vy * ny) / norm if norm > 0.0 else 0.0
        if toward > rule.toward_speed and (dist[i] <= rule.approach or dist[i] <= toward * side):
            out.append(p.track.key)
    return tuple(sorted(out))


def _interp():
    """np.interp (`LEGACY3`), or the C function it calls for real values (`spline.interp`)."""
    return np.interp if LEGACY3 else interp


def _kerb_stage(dist: np.ndarray, approach: float) -> int | None:
    """The stage of a walker's straight path (its distances to a crossing, stage by stage) at
    which she reaches the kerb: the first within `approach`, then on to where the path comes
    closest; None when it never comes within `approach`."""
    near = np.flatnonzero(dist <= approach)
    if near.size == 0:
        return None
    k = int(near[0])
    while k + 1 < dist.size and dist[k + 1] < dist[k]:
        k += 1
    return k


def pin_lost_walkers(
    tracks: list, request: PlanRequest, timeout: float, memory: float, rule: ZebraRule
) -> list:
    """The tracks with the walkers a driver remembers at a crossing: a pedestrian last seen off
    the crossings of the route, walking, whose straight path brings it within `approach` of
    one within `memory` seconds of its report, is taken to walk up to the crossing and stand
    at the kerb where its path comes closest to it (the car itself may hide it from the
    roadside unit, and its own sensor may not look there), where a constant-velocity
    prediction would walk it on along the pavement. Such a walker is kept until `memory`
    seconds after its last report; any other pedestrian or cyclist unreported for more than
    `timeout` seconds is dropped."""
    crossings = request.reference.crossings
    if not LEGACY:
        return _pin_all(tracks, request, timeout, memory, rule)
    out = []
    for tr in tracks:
        age = request.t - tr.t
        if tr.cls is ObjectClass.PEDESTRIAN and crossings and age > 0.0:
            got = _kerb(tr, age, memory, crossings, rule)
            if got is not None:
                out.append(got)
                continue
        if tr.cls in (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST) and age > timeout:
            continue
        out.append(tr)
    return out


def _kerb(tr, age: float, memory: float, crossings, rule: ZebraRule):
    """`tr` as remembered at `age` (see `pin_lost_walkers`): standing at the kerb once its
    path has reached it, the report as it is before; None: not walking towards a crossing."""
    import dataclasses

    speed = math.hypot(tr.vx, tr.vy)
    if speed < rule.toward_speed:
        return None
    n = max(int(math.ceil(memory * speed / 0.2)), 1)
    h = np.linspace(0.0, memory, n + 1)
    px, py = tr.x + tr.vx * h, tr.y + tr.vy * h
    for c in crossings:
        x0, x1, y0, y1 = (
            float(np.min(c.x)),
            float(np.max(c.x)),
            float(np.min(c.y)),
            float(np.max(c.y)),
        )
        a = rule.approach
        if max(px.min(), x0 - a) > min(px.max(), x1 + a) or max(py.min(), y0 - a) > min(
            py.max(), y1 + a
        ):
            continue  # its path never comes near this crossing's box
        poly = Polygon(np.column_stack([c.x, c.y]))
        dist = shapely.distance(poly, shapely.points(px, py))
        if dist[0] <= rule.approach:
            continue  # already at or on it: the zebra rule sees it as reported
        k = _kerb_stage(dist, rule.approach)
        if k is None:
            continue
        if age < h[k]:
            return tr  # still walking up to it
        return dataclasses.replace(
            tr, x=float(px[k]), y=float(py[k]), vx=0.0, vy=0.0, t=tr.t + float(h[k])
        )
    return None


PATHS_LEGACY = False
"""`pin_lost_walkers` measuring every walker's path anew each cycle (before issue 22's second
round outside the solver; the same distances): set with `LEGACY` by the benchmark."""
PATH_CACHE = 1024
"""Walker paths kept per outline (`_Outline.paths`)."""


def _path_key(tr, memory: float, n: int) -> tuple:
    """A walker's straight path by its report's numbers (the signs of zeros too: -0.0 and 0.0
    may give points that differ in the last bit) and its time grid."""
    v = (tr.x, tr.y, tr.vx, tr.vy)
    return v + tuple(math.copysign(1.0, q) for q in v) + (memory, n)


def _point_distances(poly, xs: list, ys: list) -> list:
    """The distances to `poly` of each path's points (`xs[k]`, `ys[k]`), in one shapely call,
    split back per path (views of one array)."""
    got = shapely.distance(poly, shapely.points(np.concatenate(xs), np.concatenate(ys)))
    return np.split(got, np.cumsum([len(x) for x in xs])[:-1])


def _distances(ol: "_Outline", paths: dict, near: list) -> dict:
    """Track index -> its path's points' distances to the outline, in one shapely call."""
    if not near:
        return {}
    got = _point_distances(ol.poly, [paths[i][2] for i in near], [paths[i][3] for i in near])
    return dict(zip(near, got))


@lru_cache(maxsize=64)
def _times(memory: float, n: int) -> np.ndarray:
    """`np.linspace(0, memory, n + 1)`, made once (read-only)."""
    h = np.linspace(0.0, memory, n + 1)
    h.flags.writeable = False
    return h


def _pin_all(tracks: list, request: PlanRequest, timeout: float, memory: float, rule: ZebraRule):
    """`pin_lost_walkers` with every walking pedestrian's straight path measured against a
    crossing in one call (the paths whose box comes near its box), the crossings' polygons and
    boxes from `_outline`: point by point the same distances, so the same tracks."""
    import dataclasses

    crossings = request.reference.crossings
    a = rule.approach
    if not (LEGACY3 or PATHS_LEGACY):
        return _pin_all_memo(tracks, request, timeout, memory, rule)
    paths = {}  # track index -> (age, h, px, py, path box)
    if crossings:
        for i, tr in enumerate(tracks):
            age = request.t - tr.t
            if tr.cls is not ObjectClass.PEDESTRIAN or not age > 0.0:
                continue
            speed = math.hypot(tr.vx, tr.vy)
            if speed < rule.toward_speed:
                continue  # `_kerb`: not walking towards a crossing
            h = _times(memory, max(int(math.ceil(memory * speed / 0.2)), 1))
            px, py = tr.x + tr.vx * h, tr.y + tr.vy * h
            # h rises from 0: x + vx h is monotone (rounding is), its extremes are its ends
            xa, xb, ya, yb = float(px[0]), float(px[-1]), float(py[0]), float(py[-1])
            paths[i] = (age, h, px, py, (min(xa, xb), max(xa, xb), min(ya, yb), max(ya, yb)))
    dist = {}  # (track index, crossing index) -> distances of the path's points
    for j, c in enumerate(crossings):
        if not paths:
            break
        ol = _outline(c)
        x0, x1, y0, y1 = ol.box
        near = [
            i
            for i, (_, _, _, _, (p0, p1, q0, q1)) in paths.items()
            if not (max(p0, x0 - a) > min(p1, x1 + a) or max(q0, y0 - a) > min(q1, y1 + a))
        ]
        if not near:
            continue
        if not PATHS_LEGACY:  # the paths measured in an earlier cycle: their distances again
            keys = {i: _path_key(tracks[i], memory, paths[i][1].size) for i in near}
            todo = []
            for i in near:
                got = ol.paths.get(keys[i])
                if got is None:
                    todo.append(i)
                else:
                    dist[i, j] = got
            if len(ol.paths) > PATH_CACHE:
                ol.paths.clear()
            for i, dj in _distances(ol, paths, todo).items():
                dj.flags.writeable = False
                dist[i, j] = ol.paths[keys[i]] = dj
            continue
        for i, dj in _distances(ol, paths, near).items():
            dist[i, j] = dj
    out = []
    for i, tr in enumerate(tracks):
        if i in paths:
            age, h, px, py, _ = paths[i]
            kept = None
            for j in range(len(crossings)):
                dj = dist.get((i, j))
                if dj is None or dj[0] <= rule.approach:
                    continue  # never near its box; or already at or on it (seen as reported)
                k = _kerb_stage(dj, rule.approach)
                if k is None:
                    continue
                if age < h[k]:
                    kept = tr  # still walking up to it
                else:
                    kept = dataclasses.replace(
                        tr, x=float(px[k]), y=float(py[k]), vx=0.0, vy=0.0, t=tr.t + float(h[k])
                    )
                break
            if kept is not None:
                out.append(kept)
                continue
        if tr.cls in (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST) and request.t - tr.t > timeout:
            continue
        out.append(tr)
    return out


_PATHS: dict = {}
"""`_pin_all_memo`: a walker's path key (`_path_key`) -> (h, px, py, its box), made once."""
_PINNED: dict = {}
"""`_pin_all_memo`: id of a track -> (the track, (its kerb stage, its path key), the pinned
copy)."""


def _pin_all_memo(tracks: list, request: PlanRequest, timeout: float, memory: float, rule):
    """`_pin_all` with each walker's path (its points and box), its distances to a crossing
    and the stage where it reaches the kerb made once per report (`_PATHS`, `_Outline.kerbs`),
    and a pinned walker's copy once per track and stage (`_PINNED`): the same numbers, so the
    same tracks (a track is immutable: an equal copy)."""
    import dataclasses

    crossings = request.reference.crossings
    a = rule.approach
    paths = {}  # track index -> (age, path key, h, px, py, path box)
    if crossings:
        if len(_PATHS) > PATH_CACHE:
            _PATHS.clear()
        for i, tr in enumerate(tracks):
            age = request.t - tr.t
            if tr.cls is not ObjectClass.PEDESTRIAN or not age > 0.0:
                continue
            speed = math.hypot(tr.vx, tr.vy)
            if speed < rule.toward_speed:
                continue  # `_kerb`: not walking towards a crossing
            n = max(int(math.ceil(memory * speed / 0.2)), 1)
            key = _path_key(tr, memory, n)
            got = _PATHS.get(key)
            if got is None:
                h = _times(memory, n)
                px, py = tr.x + tr.vx * h, tr.y + tr.vy * h
                # h rises from 0: x + vx h is monotone (rounding is), its extremes are its ends
                xa, xb, ya, yb = float(px[0]), float(px[-1]), float(py[0]), float(py[-1])
                got = _PATHS[key] = (
                    h,
                    px,
                    py,
                    (min(xa, xb), max(xa, xb), min(ya, yb), max(ya, yb)),
                )
            paths[i] = (age, key) + got
    kerb = {}  # (track index, crossing index) -> (distances, kerb stage)
    for j, c in enumerate(crossings):
        if not paths:
            break
        ol = _outline(c)
        x0, x1, y0, y1 = ol.box
        near = [
            i
            for i, (_, _, _, _, _, (p0, p1, q0, q1)) in paths.items()
            if not (max(p0, x0 - a) > min(p1, x1 + a) or max(q0, y0 - a) > min(q1, y1 + a))
        ]
        if not near:
            continue
        todo = []
        for i in near:
            got = ol.kerbs.get(paths[i][1])
            if got is None or got[2] != a:
                todo.append(i)
            else:
                kerb[i, j] = got
        if len(ol.kerbs) > PATH_CACHE:
            ol.kerbs.clear()
        if todo:
            got = _point_distances(
                ol.poly, [paths[i][3] for i in todo], [paths[i][4] for i in todo]
            )
            for i, dj in zip(todo, got):
                dj.flags.writeable = False
                k = None if dj[0] <= a else _kerb_stage(dj, a)
                kerb[i, j] = ol.kerbs[paths[i][1]] = (dj, k, a)
    if len(_PINNED) > PATH_CACHE:
        _PINNED.clear()
    out = []
    for i, tr in enumerate(tracks):
        if i in paths:
            age, key, h, px, py, _ = paths[i]
            kept = None
            for j in range(len(crossings)):
                got = kerb.get((i, j))
                if got is None or got[0][0] <= rule.approach:
                    continue  # never near its box; or already at or on it (seen as reported)
                k = got[1]
                if k is None:
                    continue
                if age < h[k]:
                    kept = tr  # still walking up to it
                else:
                    pin = _PINNED.get(id(tr))
                    if pin is None or pin[0] is not tr or pin[1] != (k, key):
                        new = dataclasses.replace(
                            tr, x=float(px[k]), y=float(py[k]), vx=0.0, vy=0.0, t=tr.t + float(h[k])
                        )
                        pin = _PINNED[id(tr)] = (tr, (k, key), new)  # tr kept: id not reused
                    kept = pin[2]
                break
            if kept is not None:
                out.append(kept)
                continue
        if tr.cls in (ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST) and request.t - tr.t > timeout:
            continue
        out.append(tr)
    return out
