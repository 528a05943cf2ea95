"""Foxglove scene messages (the SDK's `foxglove.messages`) from the run's objects: the map, the
road users, the egos, a trajectory or a reference window as line strips. Pure functions of
their inputs; times are simulation seconds."""

from __future__ import annotations

import math

import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    KeyValuePair,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    SceneEntityDeletionType,
    SceneUpdate,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from v2x.plan import ObjectClass, ReferenceWindow, Trajectory

from .topics import FRAME

LANE = Color(r=0.55, g=0.55, b=0.6, a=1.0)
INTERNAL_LANE = Color(r=0.4, g=0.4, b=0.45, a=0.6)
CROSSING = Color(r=1.0, g=1.0, b=1.0, a=1.0)
WALKING_AREA = Color(r=0.5, g=0.45, b=0.35, a=0.6)
STATIC = Color(r=0.9, g=0.5, b=0.1, a=1.0)
PLAN = Color(r=0.1, g=0.9, b=0.2, a=1.0)
FALLBACK = Color(r=1.0, g=0.2, b=0.2, a=1.0)
REFERENCE = Color(r=0.2, g=0.5, b=1.0, a=0.9)
CORRIDOR = Color(r=0.2, g=0.5, b=1.0, a=0.4)
CLASS_COLOUR = {
    ObjectClass.VEHICLE: Color(r=0.75, g=0.75, b=0.8, a=1.0),
    ObjectClass.PEDESTRIAN: Color(r=1.0, g=0.85, b=0.1, a=1.0),
    ObjectClass.CYCLIST: Color(r=0.95, g=0.4, b=0.8, a=1.0),
}
CLASS_HEIGHT = {ObjectClass.VEHICLE: 1.5, ObjectClass.PEDESTRIAN: 1.8, ObjectClass.CYCLIST: 1.7}
EGO_COLOURS = (
    Color(r=0.1, g=0.6, b=1.0, a=1.0),
    Color(r=0.0, g=0.8, b=0.7, a=1.0),
    Color(r=0.6, g=0.4, b=1.0, a=1.0),
    Color(r=0.2, g=0.9, b=0.3, a=1.0),
)
EGO_HEIGHT = 1.5


def stamp(t: float) -> Timestamp:
    """Simulation time [s] as a Timestamp (from t = 0)."""
    ns = nanoseconds(t)
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def nanoseconds(t: float) -> int:
    """Simulation time [s] in integer nanoseconds (the MCAP log time)."""
    return int(round(t * 1e9))


def _yaw(psi: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * psi), w=math.cos(0.5 * psi))


def _pose(x: float, y: float, z: float, psi: float) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw(psi))


MAX_LINE_POINTS = 25
"""A planned path or reference line drawn with at most this many points (every k-th sample and
the last): a drawing, not the data (the data is on the plan_request / trajectory topics)."""


def _thin_index(n: int):
    """The samples a line of n samples is drawn with (None: all)."""
    if n <= MAX_LINE_POINTS:
        return None
    k = -(-n // (MAX_LINE_POINTS - 1))
    return np.r_[np.arange(0, n - 1, k), n - 1]


def _thin(xs, ys):
    xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    idx = _thin_index(xs.size)
    if idx is None:
        return xs, ys
    return xs[idx], ys[idx]


_ORIGIN = None


def _origin() -> Pose:
    global _ORIGIN
    if _ORIGIN is None:
        _ORIGIN = _pose(0.0, 0.0, 0.0, 0.0)
    return _ORIGIN


def _line(xs: list, ys: list, z: float, colour: Color, thickness: float, loop: bool = False):
    """A line primitive through the points (xs[i], ys[i], z); xs, ys Python float lists."""
    return LinePrimitive(
        type=LinePrimitiveLineType.LineLoop if loop else LinePrimitiveLineType.LineStrip,
        pose=_origin(),
        thickness=thickness,
        scale_invariant=False,
        points=[Point3(x=x, y=y, z=z) for x, y in zip(xs, ys)],
        color=colour,
    )


def _strip(
    xs, ys, z: float, colour: Color, thickness: float, loop: bool = False, thin: bool = True
) -> LinePrimitive:
    if thin:
        xs, ys = _thin(xs, ys)
    xs, ys = np.asarray(xs, float).tolist(), np.asarray(ys, float).tolist()
    return _line(xs, ys, z, colour, thickness, loop)


def map_update(network, statics) -> SceneUpdate:
    """The map at t = 0: one entity per lane function (outlines), one for the static objects."""
    groups: dict[str, list[LinePrimitive]] = {}
    style = {
        "normal": (LANE, 0.08),
        "internal": (INTERNAL_LANE, 0.05),
        "crossing": (CROSSING, 0.12),
        "walkingarea": (WALKING_AREA, 0.05),
    }
    for lane_id in sorted(network.lanes):
        lane = network.lanes[lane_id]
        colour, thick = style.get(lane.function, (INTERNAL_LANE, 0.05))
        geom = lane.polygon
        polys = list(geom.geoms) if hasattr(geom, "geoms") else [geom]
        for poly in polys:
            if poly.is_empty or not hasattr(poly, "exterior"):
                continue
            xs, ys = poly.exterior.xy
            groups.setdefault(lane.function, []).append(
                _strip(xs, ys, 0.0, colour, thick, loop=True, thin=False)
            )
    t0 = stamp(0.0)
    entities = [
        SceneEntity(timestamp=t0, frame_id=FRAME, id=f"lanes/{name}", lines=lines)
        for name, lines in sorted(groups.items())
    ]
    cylinders, outlines, texts = [], [], []
    for s in statics:
        if s.radius > 0.0:
            d = 2.0 * s.radius
            cylinders.append(
                CylinderPrimitive(
                    pose=_pose(s.x, s.y, 0.5 * s.height, 0.0),
                    size=Vector3(x=d, y=d, z=s.height),
                    bottom_scale=1.0,
                    top_scale=1.0,
                    color=STATIC,
                )
            )
        if s.shape:
            xs, ys = zip(*s.shape)
            outlines.append(_strip(xs, ys, 0.05, STATIC, 0.1, loop=True, thin=False))
        texts.append(
            TextPrimitive(
                pose=_pose(s.x, s.y, s.height + 0.3, 0.0),
                billboard=True,
                font_size=12.0,
                scale_invariant=True,
                color=STATIC,
                text=f"{s.kind} {s.id}",
            )
        )
    if statics:
        entities.append(
            SceneEntity(
                timestamp=t0,
                frame_id=FRAME,
                id="statics",
                cylinders=cylinders,
                lines=outlines,
                texts=texts,
            )
        )
    return SceneUpdate(entities=entities)


_CLEAR = SceneEntityDeletion(type=SceneEntityDeletionType.All)


def road_users_update(t: float, actors, skip) -> SceneUpdate:
    """The road users at t (all but the ids in `skip`) as cubes; the previous ones deleted."""
    ts = stamp(t)
    entities = []
    for i, oid in enumerate(actors.ids):
        if oid in skip:
            continue
        cls = actors.cls[i]
        h = CLASS_HEIGHT.get(cls, 1.5)
        entities.append(
            SceneEntity(
                timestamp=ts,
                frame_id=FRAME,
                id=oid,
                metadata=[
                    KeyValuePair(key="class", value=cls.value),
                    KeyValuePair(key="speed", value=f"{float(actors.speed[i]):.2f}"),
                ],
                cubes=[
                    CubePrimitive(
                        pose=_pose(
                            float(actors.x[i]),
                            float(actors.y[i]),
                            0.5 * h,
                            float(actors.heading[i]),
                        ),
                        size=Vector3(x=float(actors.length[i]), y=float(actors.width[i]), z=h),
                        color=CLASS_COLOUR.get(cls, CLASS_COLOUR[ObjectClass.VEHICLE]),
                    )
                ],
            )
        )
    return SceneUpdate(deletions=[_CLEAR], entities=entities)


def egos_update(t: float, egos: list[tuple[str, int, float, float, float, float, float, float]]):
    """The egos at t: (id, index, centre x, centre y, heading, speed, length, width) each."""
    ts = stamp(t)
    entities = []
    for ego, index, cx, cy, psi, v, length, width in egos:
        colour = EGO_COLOURS[index % len(EGO_COLOURS)]
        entities.append(
            SceneEntity(
                timestamp=ts,
                frame_id=FRAME,
                id=ego,
                metadata=[KeyValuePair(key="speed", value=f"{v:.2f}")],
                cubes=[
                    CubePrimitive(
                        pose=_pose(cx, cy, 0.5 * EGO_HEIGHT, psi),
                        size=Vector3(x=length, y=width, z=EGO_HEIGHT),
                        color=colour,
                    )
                ],
                texts=[
                    TextPrimitive(
                        pose=_pose(cx, cy, EGO_HEIGHT + 0.5, 0.0),
                        billboard=True,
                        font_size=14.0,
                        scale_invariant=True,
                        color=colour,
                        text=ego,
                    )
                ],
            )
        )
    return SceneUpdate(deletions=[_CLEAR], entities=entities)


def trajectory_update(t: float, ego: str, traj: Trajectory, fallback: bool) -> SceneUpdate:
    """The trajectory an ego follows from t, as a line strip (red when it is a fallback)."""
    line = _strip(traj.x, traj.y, 0.15, FALLBACK if fallback else PLAN, 0.25)
    return SceneUpdate(
        entities=[
            SceneEntity(
                timestamp=stamp(t),
                frame_id=FRAME,
                id=f"{ego}/planned_path",
                metadata=[
                    KeyValuePair(key="planner", value=traj.planner_id),
                    KeyValuePair(key="seq", value=str(traj.seq)),
                ],
                lines=[line],
            )
        ]
    )


def reference_update(t: float, ego: str, ref: ReferenceWindow) -> SceneUpdate:
    """A request's reference window: its centre line and the drivable corridor's two edges."""
    nx, ny = -np.sin(ref.heading), np.cos(ref.heading)  # left normal
    x, y, bl, br = ref.x, ref.y, ref.b_left, ref.b_right
    lines = np.stack((x, y, x + bl * nx, y + bl * ny, x - br * nx, y - br * ny))
    idx = _thin_index(lines.shape[1])
    cx, cy, lx, ly, rx, ry = (lines if idx is None else lines[:, idx]).tolist()
    return SceneUpdate(
        entities=[
            SceneEntity(
                timestamp=stamp(t),
                frame_id=FRAME,
                id=f"{ego}/reference_window",
                lines=[
                    _line(cx, cy, 0.1, REFERENCE, 0.12),
                    _line(lx, ly, 0.1, CORRIDOR, 0.08),
                    _line(rx, ry, 0.1, CORRIDOR, 0.08),
                ],
            )
        ]
    )
