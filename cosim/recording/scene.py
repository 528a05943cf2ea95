"""Foxglove scene messages (the SDK's `foxglove.messages`) from the run's objects: the map, the
road users, the egos, a trajectory or a reference window as line strips. Pure functions of
their inputs; times are simulation seconds."""

from __future__ import annotations

import math
import struct
from functools import lru_cache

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

from ..world import actor_heights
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
CLASS_RGBA = {
    ObjectClass.VEHICLE: (0.75, 0.75, 0.8, 1.0),
    ObjectClass.PEDESTRIAN: (1.0, 0.85, 0.1, 1.0),
    ObjectClass.CYCLIST: (0.95, 0.4, 0.8, 1.0),
}
CLASS_COLOUR = {k: Color(r=r, g=g, b=b, a=a) for k, (r, g, b, a) in CLASS_RGBA.items()}
EGO_RGBA = ((0.1, 0.6, 1.0, 1.0), (0.0, 0.8, 0.7, 1.0), (0.6, 0.4, 1.0, 1.0), (0.2, 0.9, 0.3, 1.0))
EGO_COLOURS = tuple(Color(r=r, g=g, b=b, a=a) for r, g, b, a in EGO_RGBA)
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


@lru_cache(maxsize=64)
def _thin_index(n: int):
    """The samples a line of n samples is drawn with (None: all); read-only, shared."""
    if n <= MAX_LINE_POINTS:
        return None
    k = -(-n // (MAX_LINE_POINTS - 1))
    idx = np.r_[np.arange(0, n - 1, k), n - 1]
    idx.flags.writeable = False
    return idx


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
    xs, ys, psis = actors.x.tolist(), actors.y.tolist(), actors.heading.tolist()
    speeds, lengths, widths = actors.speed.tolist(), actors.length.tolist(), actors.width.tolist()
    hs = actor_heights(actors).tolist()
    for i, oid in enumerate(actors.ids):
        if oid in skip:
            continue
        cls = actors.cls[i]
        h = hs[i]
        entities.append(
            SceneEntity(
                timestamp=ts,
                frame_id=FRAME,
                id=oid,
                metadata=[
                    _class_pair(cls),
                    KeyValuePair(key="speed", value=f"{speeds[i]:.2f}"),
                ],
                cubes=[
                    CubePrimitive(
                        pose=_pose(xs[i], ys[i], 0.5 * h, psis[i]),
                        size=Vector3(x=lengths[i], y=widths[i], z=h),
                        color=CLASS_COLOUR.get(cls, CLASS_COLOUR[ObjectClass.VEHICLE]),
                    )
                ],
            )
        )
    return SceneUpdate(deletions=[_CLEAR], entities=entities)


@lru_cache(maxsize=None)
def _class_pair(cls) -> KeyValuePair:
    return KeyValuePair(key="class", value=cls.value)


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


def _reference_lines(ref: ReferenceWindow):
    """The drawn samples (`_thin_index`) of a reference window's centre line and its drivable
    corridor's left and right edges: (cx, cy, lx, ly, rx, ry), float arrays."""
    idx = _thin_index(ref.x.size)
    x, y, h, bl, br = (
        (ref.x, ref.y, ref.heading, ref.b_left, ref.b_right)
        if idx is None
        else (ref.x[idx], ref.y[idx], ref.heading[idx], ref.b_left[idx], ref.b_right[idx])
    )
    nx, ny = -np.sin(h), np.cos(h)  # left normal
    return x, y, x + bl * nx, y + bl * ny, x - br * nx, y - br * ny


def reference_update(t: float, ego: str, ref: ReferenceWindow) -> SceneUpdate:
    """A request's reference window: its centre line and the drivable corridor's two edges."""
    cx, cy, lx, ly, rx, ry = (a.tolist() for a in _reference_lines(ref))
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


# -- the same line-strip updates as protobuf bytes ----------------------------------------------
# A planned path or a reference window goes out at every planner cycle of every ego: building
# its points as SDK objects (`Point3`, about 1 us each) costs more than everything else of such
# an update. These functions give the protobuf encoding of the very SceneUpdate the functions
# above build, logged on a channel of the SDK's own schema (`SceneUpdate.get_schema()`): the
# SDK encodes each line's fixed part and the entity's head (`encode()`), numpy the points
# (repeated Point3, all three coordinates written: a decoder reads an explicit 0.0 as the
# default). Protobuf concatenation appends repeated fields, so a line is its SDK-encoded head
# plus its points; tests/test_recording.py compares the decoded messages with the SDK's.

_POINT3 = np.dtype(
    [
        ("tag", "u1"),
        ("len", "u1"),
        ("tx", "u1"),
        ("x", "<f8"),
        ("ty", "u1"),
        ("y", "<f8"),
        ("tz", "u1"),
        ("z", "<f8"),
    ]
)
"""LinePrimitive.points (field 5, length-delimited) of one Point3 {x: 1, y: 2, z: 3 doubles}."""
assert _POINT3.itemsize == 29
_TAG_ENTITIES = b"\x12"  # SceneUpdate.entities: field 2, length-delimited
_TAG_LINES = b"\x5a"  # SceneEntity.lines: field 11, length-delimited


def _varint_of(n: int) -> bytes:
    out = bytearray()
    while n > 0x7F:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


_VARINTS = tuple(_varint_of(n) for n in range(1 << 14))
"""The varints of 0 .. 16383 (one or two bytes): every length of these messages' fields."""


def _varint(n: int) -> bytes:
    return _VARINTS[n] if n < 16384 else _varint_of(n)


def _delimited(tag: bytes, payload: bytes) -> bytes:
    n = len(payload)
    return tag + (_VARINTS[n] if n < 16384 else _varint_of(n)) + payload


@lru_cache(maxsize=64)
def _points_template(n: int, z: float) -> np.ndarray:
    """n Point3 with their tags and z filled in; read-only (`_points` copies it)."""
    a = np.empty(n, _POINT3)
    a["tag"], a["len"], a["tx"], a["ty"], a["tz"] = 0x2A, 27, 0x09, 0x11, 0x19
    a["x"], a["y"], a["z"] = 0.0, 0.0, z
    a.flags.writeable = False
    return a


def _points(xs, ys, z: float) -> bytes:
    a = _points_template(len(xs), z).copy()
    a["x"], a["y"] = xs, ys
    return a.tobytes()


_LINE_HEADS: dict = {}


def _line_bytes(xs, ys, z: float, colour: Color, thickness: float) -> bytes:
    """`_line(xs, ys, z, colour, thickness)` encoded (a line strip)."""
    key = (id(colour), thickness)
    head = _LINE_HEADS.get(key)
    if head is None:
        head = _LINE_HEADS[key] = (
            colour,  # held: its id stays its own
            LinePrimitive(
                type=LinePrimitiveLineType.LineStrip,
                pose=_origin(),
                thickness=thickness,
                scale_invariant=False,
                color=colour,
            ).encode(),
        )
    return head[1] + _points(xs, ys, z)


def _entity_bytes(t: float, eid: str, lines: list[bytes], metadata=()) -> bytes:
    """A SceneUpdate's entity {timestamp: 1, frame_id: 2, id: 3, metadata: 6, lines: 11}."""
    head = _stamp_field(t) + _FRAME_FIELD + _str_field(b"\x1a", eid)
    head += b"".join(_pair(k, v) for k, v in metadata)
    body = b"".join(_delimited(_TAG_LINES, line) for line in lines)
    return _delimited(_TAG_ENTITIES, head + body)


def trajectory_update_bytes(t: float, ego: str, traj: Trajectory, fallback: bool) -> bytes:
    """`trajectory_update(t, ego, traj, fallback).encode()`, decoded alike."""
    xs, ys = np.asarray(traj.x, dtype=float), np.asarray(traj.y, dtype=float)
    idx = _thin_index(xs.size)
    if idx is not None:
        xs, ys = xs[idx], ys[idx]
    line = _line_bytes(xs, ys, 0.15, FALLBACK if fallback else PLAN, 0.25)
    meta = (("planner", traj.planner_id), ("seq", str(traj.seq)))
    return _entity_bytes(t, f"{ego}/planned_path", [line], meta)


def reference_update_bytes(t: float, ego: str, ref: ReferenceWindow) -> bytes:
    """`reference_update(t, ego, ref).encode()`, decoded alike."""
    cx, cy, lx, ly, rx, ry = _reference_lines(ref)
    return _entity_bytes(
        t,
        f"{ego}/reference_window",
        [
            _line_bytes(cx, cy, 0.1, REFERENCE, 0.12),
            _line_bytes(lx, ly, 0.1, CORRIDOR, 0.08),
            _line_bytes(rx, ry, 0.1, CORRIDOR, 0.08),
        ],
    )


# -- the per-step updates as protobuf bytes -----------------------------------------------------
# The road users, the egos and each ego's LocationFix go out at every step; their fixed parts
# (colours, the deletion, frame, labels) are encoded once, their numbers with `struct` (every
# double written, as for the points above). tests/test_recording.py compares the decoded
# messages with the SDK's on every step of a run.

_D3 = struct.Struct("<BdBdBd")
_D4 = struct.Struct("<BdBdBdBd")
_D1 = struct.Struct("<Bd")


def _vec3(x: float, y: float, z: float) -> bytes:
    return _D3.pack(0x09, x, 0x11, y, 0x19, z)


def _rgba(rgba) -> bytes:
    r, g, b, a = rgba
    return _D4.pack(0x09, r, 0x11, g, 0x19, b, 0x21, a)


def _pose_bytes(x: float, y: float, z: float, psi: float) -> bytes:
    """Pose {position: 1, orientation: 2} as `_pose` builds it."""
    q = _D4.pack(0x09, 0.0, 0x11, 0.0, 0x19, math.sin(0.5 * psi), 0x21, math.cos(0.5 * psi))
    return b"\x0a\x1b" + _vec3(x, y, z) + b"\x12\x24" + q


def _cube_bytes(x, y, z, psi, length, width, height, colour: bytes) -> bytes:
    """CubePrimitive {pose: 1, size: 2, color: 3}; `colour` its encoded field 3."""
    return (
        b"\x0a\x43"
        + _pose_bytes(x, y, z, psi)
        + b"\x12\x1b"
        + _vec3(length, width, height)
        + colour
    )


@lru_cache(maxsize=16)
def _stamp_bytes(t: float) -> bytes:
    """Timestamp {seconds: 1, nanos: 2} of `stamp(t)` (cached: a step's messages share it)."""
    ns = nanoseconds(t)
    return b"\x08" + _varint(ns // 1_000_000_000) + b"\x10" + _varint(ns % 1_000_000_000)


@lru_cache(maxsize=16)
def _stamp_field(t: float) -> bytes:
    """SceneEntity.timestamp (field 1) of `stamp(t)`."""
    return _delimited(b"\x0a", _stamp_bytes(t))


@lru_cache(maxsize=4096)
def _str_field(tag: bytes, text: str) -> bytes:
    """A string field (cached: ids, labels and keys repeat from step to step)."""
    return _delimited(tag, text.encode())


def _pair(key: str, value: str) -> bytes:
    """SceneEntity.metadata (field 6): KeyValuePair {key: 1, value: 2}."""
    return _delimited(b"\x32", _str_field(b"\x0a", key) + _str_field(b"\x12", value))


def _speed_pair(value: str) -> bytes:
    """`_pair("speed", value)`, its key encoded once."""
    v = value.encode()
    inner = _SPEED_KEY + b"\x12" + _varint(len(v)) + v
    return b"\x32" + _varint(len(inner)) + inner


_FRAME_FIELD = _str_field(b"\x12", FRAME)  # SceneEntity.frame_id
_SPEED_KEY = _str_field(b"\x0a", "speed")
_CLEARED = SceneUpdate(deletions=[SceneEntityDeletion(type=SceneEntityDeletionType.All)]).encode()
_CLASS_COLOUR_FIELD = {k: b"\x1a\x24" + _rgba(v) for k, v in CLASS_RGBA.items()}
_CLASS_PAIR = {k: _pair("class", k.value) for k in CLASS_RGBA}
_EGO_COLOUR_FIELD = tuple(b"\x1a\x24" + _rgba(v) for v in EGO_RGBA)


_CUBE_FIELD = struct.Struct("<7sBdBdBd2sBdBdBdBd2sBdBdBd")
"""SceneEntity.cubes (field 8) of `_cube_bytes`, but its colour: tag, length 136, the pose's tag
and length, the position's, three doubles, the orientation's tag and length, four doubles,
the size's tag and length, three doubles; each double behind its tag."""
_CUBE_HEAD = b"\x42" + _varint(136) + b"\x0a\x43\x0a\x1b"
assert len(_CUBE_HEAD) == 7


def _cube_field(x, y, z, psi, length, width, height, colour: bytes) -> bytes:
    """`_delimited(b"\\x42", _cube_bytes(...))` in one `struct` call (then the colour)."""
    a = 0.5 * psi
    return (
        _CUBE_FIELD.pack(
            _CUBE_HEAD,
            0x09,
            x,
            0x11,
            y,
            0x19,
            z,
            b"\x12\x24",
            0x09,
            0.0,
            0x11,
            0.0,
            0x19,
            math.sin(a),
            0x21,
            math.cos(a),
            b"\x12\x1b",
            0x09,
            length,
            0x11,
            width,
            0x19,
            height,
        )  # fmt: skip
        + colour
    )


def road_users_update_bytes(t: float, actors, skip) -> bytes:
    """`road_users_update(t, actors, skip).encode()`, decoded alike."""
    ts = _stamp_field(t)
    xs, ys, psis = actors.x.tolist(), actors.y.tolist(), actors.heading.tolist()
    speeds, lengths, widths = actors.speed.tolist(), actors.length.tolist(), actors.width.tolist()
    vehicle = ObjectClass.VEHICLE
    hs = actor_heights(actors).tolist()
    parts = [_CLEARED]
    for i, oid in enumerate(actors.ids):
        if oid in skip:
            continue
        cls = actors.cls[i]
        h = hs[i]
        colour = _CLASS_COLOUR_FIELD.get(cls, _CLASS_COLOUR_FIELD[vehicle])
        cube = _cube_field(xs[i], ys[i], 0.5 * h, psis[i], lengths[i], widths[i], h, colour)
        entity = (
            ts
            + _FRAME_FIELD
            + _str_field(b"\x1a", oid)
            + (_CLASS_PAIR[cls] if cls in _CLASS_PAIR else _pair("class", cls.value))
            + _speed_pair(f"{speeds[i]:.2f}")
            + cube
        )
        parts.append(_delimited(_TAG_ENTITIES, entity))
    return b"".join(parts)


_EGO_TEXT_HEAD: dict = {}


def egos_update_bytes(t: float, egos) -> bytes:
    """`egos_update(t, egos).encode()`, decoded alike."""
    ts = _stamp_field(t)
    parts = [_CLEARED]
    for ego, index, cx, cy, psi, v, length, width in egos:
        k = index % len(EGO_RGBA)
        colour = _EGO_COLOUR_FIELD[k]
        cube = _cube_field(cx, cy, 0.5 * EGO_HEIGHT, psi, length, width, EGO_HEIGHT, colour)
        tail = _EGO_TEXT_HEAD.get((ego, k))
        if tail is None:  # TextPrimitive {billboard: 2, font_size: 3, scale_invariant: 4, color: 5,
            # text: 6} after its pose
            tail = _EGO_TEXT_HEAD[(ego, k)] = (
                b"\x10\x01" + _D1.pack(0x19, 14.0) + b"\x20\x01" + b"\x2a\x24" + _rgba(EGO_RGBA[k])
            ) + _str_field(b"\x32", ego)
        text = b"\x0a\x43" + _pose_bytes(cx, cy, EGO_HEIGHT + 0.5, 0.0) + tail
        entity = (
            ts
            + _FRAME_FIELD
            + _str_field(b"\x1a", ego)
            + _speed_pair(f"{v:.2f}")
            + cube
            + _delimited(b"\x6a", text)
        )
        parts.append(_delimited(_TAG_ENTITIES, entity))
    return b"".join(parts)


_LOCATION_FRAME = _str_field(b"\x3a", FRAME)  # LocationFix.frame_id: field 7


def location_fix_bytes(t: float, latitude: float, longitude: float, heading: float) -> bytes:
    """The LocationFix {timestamp: 6, frame_id: 7, latitude: 1, longitude: 2, altitude: 3,
    position_covariance_type: 5 (Unknown, the default), heading: 10} the recording writes of
    an ego, encoded."""
    return (
        _D3.pack(0x09, latitude, 0x11, longitude, 0x19, 0.0)
        + _delimited(b"\x32", _stamp_bytes(t))
        + _LOCATION_FRAME
        + _D1.pack(0x51, heading)
    )
