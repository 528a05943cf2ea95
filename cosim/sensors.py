"""Sensor models: what a vehicle's or a roadside unit's sensors detect in a `WorldSnapshot`.

A sensor is a circular sector (range, field of view) at a mounting pose on its carrier. A road
user (any actor of the snapshot) or a static bollard is a candidate when its footprint centre is
within the range and the field of view. A candidate is visible when at least one of the rays from
the sensor to its visibility points -- the footprint centre and the four footprint corners (for a
bollard, the centre and four points on its rim) -- is not blocked. Rays are blocked by

- the occluder polygons of the snapshot (static objects of kind "occluder"), indexed once in an
  `OccluderIndex` (an STRtree), and
- the footprints (oriented rectangles) of the other actors that are not VRUs; the object itself,
  actors in `exclude`, and an actor whose footprint contains the sensor (its carrier) never
  block. Pedestrians and cyclists do not occlude; bollards neither.

By default the model is 2-D (heights are ignored). A sensor with a mounting height
(`SensorSpec.mount_z`) is 2.5-D: every occluder is a prism (an actor's footprint up to its
height, `ActorArrays.height`, or `world.DEFAULT_HEIGHT` of its class when the snapshot has none; an
occluder polygon up to its `height` parameter), the visibility points of a candidate are at
`VISIBLE_FRACTION` of its height (its top quarter must be in view), and a ray is blocked by a
prism only where it runs at or below the prism's top inside its outline. So a roadside unit on a
5 m pole sees a walker over a car that stands between them, but not over a van beside her;
a bumper-height sensor sees nothing over a car.

A visible candidate is detected with probability
`p_detect`; the detection's position and velocity carry independent Gaussian noise per axis
(`noise_std`, `velocity_noise_std`) and its `pos_cov` the matching covariance (std^2, std^2, 0).
Heading, size and acceleration are the ground truth. All randomness comes from the Generator
passed in; the draws are made in snapshot order, so the same seed and snapshot give the same
detections.

Object ids are small integers kept per SUMO id by an `ObjectIds` map (a `Perception` keeps one
for its carrier), so a CPM's objectId stays the same while an object is tracked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Hashable, Iterable, Sequence

import numpy as np
import shapely

from planners.vehicle.footprint import CORNERS
from v2x.angles import wrap_angle, wrap_angles
from v2x.cpm_service import Detection
from v2x.messages import SensorInfo, SensorType
from v2x.plan import ObjectClass

from .geometry import rectangles
from .world import StaticObject, WorldSnapshot, actor_heights

_UNIT_CORNERS = np.vstack(([0.0, 0.0], CORNERS))
"""Visibility points of a footprint in units of (length, width): centre, then the corners
(`planners.vehicle.footprint.CORNERS`)."""
_RIM = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
"""Visibility points of a bollard in units of its radius: centre, then four rim points."""
_N_POINTS = 5
VISIBLE_FRACTION = 0.75
"""2.5-D model: the visibility points are at this fraction of the candidate's height [-]."""


@dataclass(frozen=True)
class SensorSpec:
    """One sensor and its mounting on the carrier."""

    sensor_id: int
    """CPM sensorId (0..255)."""
    sensor_type: SensorType
    """CPM sensor type."""
    range: float
    """Detection range from the sensor [m]."""
    fov: float
    """Opening angle, centred on the boresight [rad] (2 pi: all around)."""
    mount_x: float = 0.0
    """Mounting position forward of the carrier's reference point [m]."""
    mount_y: float = 0.0
    """Mounting position left of the carrier's reference point [m]."""
    mount_yaw: float = 0.0
    """Boresight relative to the carrier's heading [rad], counter-clockwise."""
    noise_std: float = 0.0
    """Position noise, standard deviation per axis [m]."""
    velocity_noise_std: float = 0.0
    """Velocity noise, standard deviation per axis [m/s]."""
    p_detect: float = 1.0
    """Probability of detecting a visible object at one call [-]."""
    mount_z: float | None = None
    """Mounting height above the road [m]; None: the 2-D model (heights ignored)."""

    def __post_init__(self) -> None:
        if not 0 <= self.sensor_id <= 255:
            raise ValueError(f"sensor_id must be in [0, 255], got {self.sensor_id}")
        if not self.range > 0.0:
            raise ValueError(f"range must be > 0 m, got {self.range}")
        if not 0.0 < self.fov <= 2.0 * math.pi + 1e-9:
            raise ValueError(f"fov must be in (0, 2 pi] rad, got {self.fov}")
        if not (self.noise_std >= 0.0 and self.velocity_noise_std >= 0.0):
            raise ValueError("noise_std and velocity_noise_std must be >= 0")
        if not 0.0 <= self.p_detect <= 1.0:
            raise ValueError(f"p_detect must be in [0, 1], got {self.p_detect}")
        if self.mount_z is not None and not (math.isfinite(self.mount_z) and self.mount_z > 0.0):
            raise ValueError(f"mount_z must be a finite height > 0 m or None, got {self.mount_z}")


def sensor_pose(
    spec: SensorSpec, carrier_x: float, carrier_y: float, carrier_heading: float
) -> tuple[float, float, float]:
    """The sensor's position [m] and boresight [rad] in the net frame."""
    c, s = math.cos(carrier_heading), math.sin(carrier_heading)
    return (
        carrier_x + c * spec.mount_x - s * spec.mount_y,
        carrier_y + s * spec.mount_x + c * spec.mount_y,
        carrier_heading + spec.mount_yaw,
    )


def sensor_info(
    spec: SensorSpec, carrier_x: float, carrier_y: float, carrier_heading: float
) -> SensorInfo:
    """The CPM SensorInformation of a sensor on a carrier at this pose ([m], [rad])."""
    x, y, h = sensor_pose(spec, carrier_x, carrier_y, carrier_heading)
    return SensorInfo(
        sensor_id=spec.sensor_id,
        sensor_type=spec.sensor_type,
        x=x,
        y=y,
        range=spec.range,
        heading=wrap_angle(h),
        fov=spec.fov,
    )


class OccluderIndex:
    """The static occluder polygons of a world, with an STRtree built once."""

    def __init__(self, statics: Iterable[StaticObject]) -> None:
        occ = [o for o in statics if o.kind == "occluder" and o.shape]
        self.polygons = np.array([shapely.Polygon(o.shape) for o in occ], dtype=object)
        """Occluder outlines [m]."""
        self.heights = np.array([o.height for o in occ], dtype=float)
        """Occluder heights (the polygons' `height` parameter) [m]; used by the 2.5-D model."""
        self.tree = shapely.STRtree(self.polygons)

    def blocked(self, rays: np.ndarray, heights: RayHeights | None = None) -> np.ndarray:
        """Whether each ray (LineString) crosses or touches an occluder (2.5-D with `heights`:
        at or below its top)."""
        out = np.zeros(len(rays), dtype=bool)
        if len(rays) and len(self.polygons):
            ray_i, poly_j = self.tree.query(rays, predicate="intersects")
            if heights is not None and ray_i.size:
                low = heights.lowest_over(rays, ray_i, self.polygons[poly_j])
                keep = low <= self.heights[poly_j]
                ray_i = ray_i[keep]
            out[ray_i] = True
        return out


@dataclass(frozen=True)
class RayHeights:
    """The heights along rays of the 2.5-D model: from the sensor at `sensor_z` at the start of
    every ray to its target point at `target_z[i]` at its end, linear in between [m]; and the
    heights of the snapshot's actors as occluders, `actor_z` [m]."""

    sensor_z: float
    target_z: np.ndarray
    actor_z: np.ndarray

    def lowest_over(self, rays: np.ndarray, ray_i: np.ndarray, geoms: np.ndarray) -> np.ndarray:
        """The lowest height of ray `ray_i[k]` where it runs over `geoms[k]` (they intersect) [m].

        The height is linear along a ray, so its lowest over an outline is at one of the points
        where the ray enters, leaves or touches it: the coordinates of their intersection."""
        if ray_i.size == 0:
            return np.empty(0)
        pieces = shapely.intersection(rays[ray_i], geoms)
        pts, k = shapely.get_coordinates(pieces, return_index=True)
        ends = shapely.get_coordinates(rays[ray_i]).reshape(-1, 2, 2)
        a, d = ends[:, 0], ends[:, 1] - ends[:, 0]
        dd = np.einsum("ij,ij->i", d, d)
        u = np.einsum("ij,ij->i", pts - a[k], d[k]) / np.where(dd[k] > 0.0, dd[k], 1.0)
        z = self.sensor_z + (self.target_z[ray_i][k] - self.sensor_z) * np.clip(u, 0.0, 1.0)
        low = np.full(ray_i.size, np.inf)
        np.minimum.at(low, k, z)
        # an intersection without coordinates (numerically empty): the 2-D verdict, blocked
        return np.where(np.isfinite(low), low, -np.inf)


class ObjectIds:
    """Stable integer ids (0..65535) for object keys, handed out in first-seen order."""

    def __init__(self) -> None:
        self._ids: dict[Hashable, int] = {}

    def __len__(self) -> int:
        return len(self._ids)

    def items(self):
        """(key, id) pairs handed out so far; keys are ("actor", SUMO id) or ("static", POI id)."""
        return self._ids.items()

    def get(self, key: Hashable) -> int:
        """The id of `key` (a new one the first time; wraps after 65536 keys)."""
        oid = self._ids.get(key)
        if oid is None:
            oid = self._ids[key] = len(self._ids) % 65536
        return oid


def perceive(
    spec: SensorSpec,
    carrier_x: float,
    carrier_y: float,
    carrier_heading: float,
    snapshot: WorldSnapshot,
    rng: np.random.Generator,
    exclude: frozenset[str] | set[str] = frozenset(),
    occluders: OccluderIndex | None = None,
    ids: ObjectIds | None = None,
) -> list[Detection]:
    """The detections of one sensor on a carrier at a pose ([m], [rad]) in a snapshot.

    :param exclude: SUMO ids never reported (the carrier itself, typically)
    :param occluders: the world's occluder index (built from `snapshot.statics` when None;
        build it once per run instead)
    :param ids: the carrier's object id map (without one, ids are only consistent within the call)
    :return: the detections in snapshot order (actors, then bollards)
    """
    occluders = OccluderIndex(snapshot.statics) if occluders is None else occluders
    ids = ObjectIds() if ids is None else ids
    sx, sy, sh = sensor_pose(spec, carrier_x, carrier_y, carrier_heading)
    a = snapshot.actors
    n_act = len(a.ids)
    bollards = [o for o in snapshot.statics if o.kind == "bollard" and o.id not in exclude]

    tx = np.concatenate([a.x, [b.x for b in bollards]])
    ty = np.concatenate([a.y, [b.y for b in bollards]])
    keep = np.ones(tx.size, dtype=bool)
    if exclude:
        for oid in exclude:  # ids are unique in a snapshot: one position each at most
            try:
                keep[a.ids.index(oid)] = False
            except ValueError:
                pass
    dx, dy = tx - sx, ty - sy
    dist = np.hypot(dx, dy)
    keep &= dist <= spec.range
    if spec.fov < 2.0 * math.pi:
        bearing = wrap_angles(np.arctan2(dy, dx) - sh)
        keep &= np.abs(bearing) <= 0.5 * spec.fov
    cand = np.flatnonzero(keep)
    if cand.size == 0:
        return []

    points = _visibility_points(a, bollards, cand, n_act)  # (m, 5, 2)
    m = cand.size
    starts = np.broadcast_to(np.array([sx, sy]), (m, _N_POINTS, 2))
    rays = shapely.linestrings(np.stack([starts, points], axis=2).reshape(-1, 2, 2))
    heights = None
    if spec.mount_z is not None:
        actor_z = actor_heights(a)
        tops = np.concatenate([actor_z, [b.height for b in bollards]])
        target_z = np.repeat(VISIBLE_FRACTION * tops[cand], _N_POINTS)
        heights = RayHeights(spec.mount_z, target_z, actor_z)
    blocked = occluders.blocked(rays, heights)
    blocked |= _blocked_by_actors(
        a, rays, np.repeat(cand, _N_POINTS), sx, sy, spec.range, exclude, heights
    )
    visible = cand[~blocked.reshape(m, _N_POINTS).all(axis=1)]
    if visible.size == 0:
        return []

    detected = visible[rng.random(visible.size) < spec.p_detect]
    k = detected.size
    pos_noise = rng.normal(0.0, spec.noise_std, size=(k, 2))
    vel_noise = rng.normal(0.0, spec.velocity_noise_std, size=(k, 2))
    var = spec.noise_std**2
    out = []
    for j, idx in enumerate(detected):
        if idx < n_act:
            h, v, acc = float(a.heading[idx]), float(a.speed[idx]), float(a.accel[idx])
            c, s = math.cos(h), math.sin(h)
            length, width, cls = float(a.length[idx]), float(a.width[idx]), a.cls[idx]
        else:
            b = bollards[idx - n_act]
            h = v = acc = 0.0
            c, s = 1.0, 0.0
            length = width = 2.0 * b.radius
            cls = ObjectClass.STATIC
        out.append(
            Detection(
                object_id=ids.get(
                    ("actor", a.ids[idx]) if idx < n_act else ("static", bollards[idx - n_act].id)
                ),
                t=snapshot.t,
                x=float(tx[idx] + pos_noise[j, 0]),
                y=float(ty[idx] + pos_noise[j, 1]),
                vx=v * c + float(vel_noise[j, 0]),
                vy=v * s + float(vel_noise[j, 1]),
                ax=acc * c,
                ay=acc * s,
                heading=h,
                length=length,
                width=width,
                cls=cls,
                pos_cov=(var, var, 0.0),
            )
        )
    return out


def _visibility_points(
    a, bollards: Sequence[StaticObject], cand: np.ndarray, n_act: int
) -> np.ndarray:
    """Centre and corner (rim) points of each candidate, shape (m, 5, 2) [m]."""
    m = cand.size
    pts = np.empty((m, _N_POINTS, 2))
    is_act = cand < n_act
    ia = cand[is_act]
    if ia.size:
        c, s = np.cos(a.heading[ia])[:, None], np.sin(a.heading[ia])[:, None]
        lx = _UNIT_CORNERS[None, :, 0] * a.length[ia][:, None]
        ly = _UNIT_CORNERS[None, :, 1] * a.width[ia][:, None]
        pts[is_act, :, 0] = a.x[ia][:, None] + lx * c - ly * s
        pts[is_act, :, 1] = a.y[ia][:, None] + lx * s + ly * c
    ib = cand[~is_act] - n_act
    if ib.size:
        bx = np.array([bollards[i].x for i in ib])[:, None]
        by = np.array([bollards[i].y for i in ib])[:, None]
        br = np.array([bollards[i].radius for i in ib])[:, None]
        pts[~is_act, :, 0] = bx + _RIM[None, :, 0] * br
        pts[~is_act, :, 1] = by + _RIM[None, :, 1] * br
    return pts


def _blocked_by_actors(
    a,
    rays: np.ndarray,
    ray_target: np.ndarray,
    sx: float,
    sy: float,
    max_range: float,
    exclude,
    heights: RayHeights | None = None,
) -> np.ndarray:
    """Whether each ray crosses the footprint of an actor other than its target (2.5-D with
    `heights`: at or below the actor's top)."""
    out = np.zeros(len(rays), dtype=bool)
    if len(a.ids) == 0:
        return out
    reach = np.hypot(a.x - sx, a.y - sy) - 0.5 * np.hypot(a.length, a.width)
    mask = (~a.is_vru) & (reach <= max_range)
    if exclude:
        mask &= np.array([i not in exclude for i in a.ids], dtype=bool)
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return out
    rects = rectangles(a.x[idx], a.y[idx], a.heading[idx], a.length[idx], a.width[idx])
    carrier = shapely.dwithin(rects, shapely.Point(sx, sy), 1e-6)  # boundary mounts included
    idx, rects = idx[~carrier], rects[~carrier]
    if idx.size == 0:
        return out
    ray_i, rect_j = shapely.STRtree(rects).query(rays, predicate="intersects")
    hits = idx[rect_j] != ray_target[ray_i]
    ray_i, rect_j = ray_i[hits], rect_j[hits]
    if heights is not None and ray_i.size:
        low = heights.lowest_over(rays, ray_i, rects[rect_j])
        ray_i = ray_i[low <= heights.actor_z[idx[rect_j]]]
    out[ray_i] = True
    return out


class Perception:
    """The sensors of one carrier (vehicle or roadside unit), with its object ids kept across
    calls and the world's occluder index built once.

    :param specs: the carrier's sensors
    """

    def __init__(self, specs: Sequence[SensorSpec]) -> None:
        self.specs = tuple(specs)
        ids = [s.sensor_id for s in self.specs]
        if len(set(ids)) != len(ids):
            raise ValueError(f"sensor ids must be unique, got {ids}")
        self.ids = ObjectIds()
        """SUMO id -> CPM objectId of this carrier."""
        self._statics: tuple[StaticObject, ...] | None = None
        self._occluders: OccluderIndex | None = None

    def sensor_infos(
        self, carrier_x: float, carrier_y: float, carrier_heading: float
    ) -> tuple[SensorInfo, ...]:
        """The CPM sensor information container at this carrier pose ([m], [rad])."""
        return tuple(sensor_info(s, carrier_x, carrier_y, carrier_heading) for s in self.specs)

    def perceive(
        self,
        carrier_x: float,
        carrier_y: float,
        carrier_heading: float,
        snapshot: WorldSnapshot,
        rng: np.random.Generator,
        exclude: frozenset[str] | set[str] = frozenset(),
    ) -> list[Detection]:
        """One detection per object any sensor detects now; when several do, the one with the
        smallest position variance (the first sensor on a tie). Ordered by object id."""
        if self._statics is not snapshot.statics:
            self._statics = snapshot.statics
            self._occluders = OccluderIndex(snapshot.statics)
        best: dict[int, Detection] = {}
        for spec in self.specs:
            for d in perceive(
                spec,
                carrier_x,
                carrier_y,
                carrier_heading,
                snapshot,
                rng,
                exclude,
                self._occluders,
                self.ids,
            ):
                prev = best.get(d.object_id)
                if prev is None or d.pos_cov[0] + d.pos_cov[1] < prev.pos_cov[0] + prev.pos_cov[1]:
                    best[d.object_id] = d
        return [best[k] for k in sorted(best)]
