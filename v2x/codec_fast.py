"""Fast converters of the planning seam: PlanRequest and Trajectory to and from the wire structs
of either family (`v2x.codec_wire`), the same wire format and the same bytes as the reference
converters of `v2x.codec_convert`, at a fraction of their CPU time.

The reference converters spell every float through a per-value call and rebuild every array
through the dataclasses' ``__post_init__`` (a copy each). These take the common case in bulk:

- **encode**: the ego's and the objects' floats are read with one ``attrgetter`` each and
  checked with one type scan (every value a ``float``; for JSON one finite sum); arrays go out
  as ``tobytes()`` (msgpack) or ``tolist()`` (JSON, one finite sum per array). Anything else
  (an int or a NumPy scalar where a float goes, a non-finite float in JSON, a bad string or enum)
  is handed to the reference converter, which converts it or raises its `CodecError`: the
  result is always the reference converter's.
- **decode**: msgspec has already checked every type; the arrays become read-only float64 views
  of the decoded ``bytes`` (msgpack; immutable, never the caller's buffer) or one array per list
  (JSON), the sample counts are checked here, and the frozen dataclasses are filled without
  their ``__init__`` (what ``__post_init__`` would check is checked here, with the same
  messages as `CodecError`).

`use_reference(True)` switches `v2x.codec` back to the reference converters (the benchmarks'
"before", and the tests that compare both).
"""

from __future__ import annotations

from itertools import chain
from operator import attrgetter
from typing import Any

import msgspec
import numpy as np
from msgspec.structs import astuple

from . import codec_convert as conv
from .codec_errors import CodecError
from .plan import (
    WIRE_VERSION,
    Crossing,
    EgoState,
    ObjectClass,
    ObjectState,
    PlanRequest,
    ReferenceWindow,
    Trajectory,
    TrajectoryStatus,
)

_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1
_LE_F8 = np.dtype("<f8")
_FLOAT = float
_NP_F64 = np.float64
_new = object.__new__
_Delivery = conv._Delivery

_EGO_FIELDS = (
    "x",
    "y",
    "heading",
    "speed",
    "accel",
    "steer",
    "length",
    "width",
    "wheelbase",
    "rear_to_cog",
    "cog_to_front",
    "yaw_rate",
    "lateral_speed",
)
_EGO_GET = attrgetter(*_EGO_FIELDS)
_OBJ_FLOATS = ("x", "y", "heading", "speed", "accel", "length", "width", "pos_var")
_OBJ_GET = attrgetter("id", "cls", *_OBJ_FLOATS)
_OBJ_FIELDS = ("id", "cls", *_OBJ_FLOATS)
_REF_ARRAYS = ("s", "x", "y", "heading", "curvature", "b_left", "b_right", "speed_limit")
_REF_GET = attrgetter(*_REF_ARRAYS)
_TRAJ_ARRAYS = ("t", "x", "y", "heading", "speed", "accel", "curvature")
_TRAJ_GET = attrgetter(*_TRAJ_ARRAYS)


def _plain_floats(values) -> bool:
    """Is every value exactly a float (what the reference converters pass through as is)?"""
    for v in values:
        if v.__class__ is not _FLOAT:
            return False
    return True


def _finite_sum(values) -> bool:
    """For plain floats: are they all finite? (A finite sum has no inf or nan in it; an
    overflow of the sum only sends the values to the per-value path.)"""
    total = sum(values)
    return total - total == 0.0


def _int64(x: Any) -> bool:
    return x.__class__ is int and _INT64_MIN <= x <= _INT64_MAX


def _msgpack_array(arr: np.ndarray) -> bytes:
    if arr.__class__ is np.ndarray and arr.dtype == _LE_F8 and arr.ndim == 1:
        return arr.tobytes()
    return conv._array_to_bytes(arr)


def _json_array(arr: np.ndarray) -> list | msgspec.Raw:
    if arr.__class__ is np.ndarray and arr.dtype == _LE_F8 and arr.ndim == 1:
        values = arr.tolist()
    else:
        values = np.asarray(arr, dtype=np.float64).tolist()
    n = len(values)
    if n > 3:
        first = values[0]
        if values.count(first) == n and first - first == 0.0:
            # one finite value throughout (a speed limit, a corridor bound, zero curvature):
            # its JSON text once, repeated -- the bytes msgspec gives for the list
            if first != 0.0 or not np.signbit(arr).any():  # (0.0 == -0.0 for count)
                text = _JSON_FLOAT_TEXT.get(first)
                if text is None:
                    text = _JSON_FLOAT_TEXT[first] = _json_encode(first)
                    if len(_JSON_FLOAT_TEXT) > 4096:
                        _JSON_FLOAT_TEXT.clear()
                return msgspec.Raw(b"[" + b",".join([text] * n) + b"]")
    total = sum(values)
    if total - total == 0.0:
        return values
    return [conv._json_float(v) for v in values]


_JSON_FLOAT_TEXT: dict[float, bytes] = {}
"""float -> its JSON text (msgspec's), for the arrays of one value."""
_json_encode = msgspec.json.Encoder().encode


class _Family:
    """One family's fast converters (`msgpack`: float arrays as bytes; `json`: as lists)."""

    def __init__(self, W: Any, L: conv.Leaves, json: bool) -> None:
        self.W, self.L, self.json = W, L, json
        self.array = _json_array if json else _msgpack_array

    # -- encode -----------------------------------------------------------------------------
    def _floats_ok(self, values) -> bool:
        return _plain_floats(values) and (not self.json or _finite_sum(values))

    def _as_floats(self, values: tuple) -> tuple | None:
        """`values` as plain floats if each is a float or a NumPy float64 (which the reference
        converters turn into its float, as here), and for JSON finite; else None."""
        if not _plain_floats(values):
            for v in values:
                if v.__class__ is not _FLOAT and v.__class__ is not _NP_F64:
                    return None
            values = tuple(map(_FLOAT, values))
        if self.json and not _finite_sum(values):
            return None
        return values

    def plan_request_to_wire(self, r: PlanRequest) -> Any:
        try:
            return self._plan_request_to_wire(r)
        except CodecError:  # the reference converter's error, in its order of the fields
            return conv.plan_request_to_wire(r, self.W, self.L)

    def _plan_request_to_wire(self, r: PlanRequest) -> Any:
        W, L, a = self.W, self.L, self.array
        if r.__class__ is not PlanRequest or r.version != WIRE_VERSION:
            return conv.plan_request_to_wire(r, W, L)
        e, ref = r.ego, r.reference
        ego_values = self._as_floats(_EGO_GET(e))
        rows = [_OBJ_GET(o) for o in r.objects]
        if (
            ego_values is None
            or e.__class__ is not EgoState
            or ref.__class__ is not ReferenceWindow
            or not self._floats_ok(list(chain.from_iterable(row[2:] for row in rows)))
            or r.run.__class__ is not str
            or r.ego_id.__class__ is not str
            or not _int64(r.seq)
            or not _int64(r.map_version)
        ):
            return conv.plan_request_to_wire(r, W, L)
        for row in rows:
            if row[0].__class__ is not str or row[1].__class__ is not ObjectClass:
                return conv.plan_request_to_wire(r, W, L)
        f, WO = L.f, W.ObjectState
        s, x, y, heading, curvature, b_left, b_right, speed_limit = _REF_GET(ref)
        crossings = [W.Crossing(f(c.s_in), f(c.s_out), a(c.x), a(c.y)) for c in ref.crossings]
        v2x = [
            W.Delivery(
                conv._check_ident(d.sender, conv._SID, "Delivery.sender"),
                f(d.t_sent),
                f(d.t_received),
                conv.message_to_wire(d.message, W),
            )
            for d in r.v2x
        ]
        return W.PlanRequest(
            WIRE_VERSION,
            r.run,
            r.ego_id,
            r.seq,
            f(r.t),
            W.EgoState(*ego_values),
            f(r.target_speed),
            W.ReferenceWindow(
                a(s),
                a(x),
                a(y),
                a(heading),
                a(curvature),
                a(b_left),
                a(b_right),
                a(speed_limit),
                f(ref.route_length),
                crossings,
            ),
            [WO(*row) for row in rows],
            r.map_version,
            f(r.friction),
            v2x,
        )

    def trajectory_to_wire(self, tr: Trajectory) -> Any:
        try:
            return self._trajectory_to_wire(tr)
        except CodecError:
            return conv.trajectory_to_wire(tr, self.W, self.L)

    def _trajectory_to_wire(self, tr: Trajectory) -> Any:
        W, a = self.W, self.array
        if (
            tr.__class__ is not Trajectory
            or tr.version != WIRE_VERSION
            or tr.planner_id.__class__ is not str
            or tr.ego_id.__class__ is not str
            or tr.status.__class__ is not TrajectoryStatus
            or not _int64(tr.seq)
        ):
            return conv.trajectory_to_wire(tr, W, self.L)
        t, x, y, heading, speed, accel, curvature = _TRAJ_GET(tr)
        controls = {}
        for k, v in tr.controls.items():
            if k.__class__ is not str:
                return conv.trajectory_to_wire(tr, W, self.L)
            controls[k] = a(v)
        cycle = tr.cycle
        if cycle is not None:
            cycle = conv._cycle_to_wire(cycle, W, self.L)
        return W.Trajectory(
            WIRE_VERSION,
            a(t),
            a(x),
            a(y),
            a(heading),
            a(speed),
            a(accel),
            a(curvature),
            tr.planner_id,
            self.L.f(tr.solve_time),
            tr.status,
            tr.ego_id,
            tr.seq,
            controls,
            cycle,
        )

    # -- decode -----------------------------------------------------------------------------
    def _arrays(self, values) -> list[np.ndarray]:
        """Read-only float64 arrays of wire arrays (bytes or lists)."""
        if not self.json:
            out = []
            for data in values:
                if len(data) % 8:
                    raise CodecError(f"a float64 array of {len(data)} bytes (not a multiple of 8)")
                out.append(np.frombuffer(data, dtype=_LE_F8))  # read-only: a bytes object's
            return out
        out = []
        for v in values:
            arr = conv._array_from_json(v)
            arr.setflags(write=False)
            out.append(arr)
        return out

    def _floats(self, values) -> tuple:
        if self.json and not _plain_floats(values):
            return tuple(float(v) for v in values)  # "inf" / "-inf" / "nan", or JSON integers
        return values

    def plan_request_from_wire(self, w: Any) -> PlanRequest:
        ref, uf, ua = w.reference, self.L.uf, self.L.ua
        arrays = self._arrays(astuple(ref)[:8])
        n = arrays[0].size
        for name, arr in zip(_REF_ARRAYS, arrays):
            if arr.size != n:
                raise CodecError(f"ReferenceWindow.{name} has {arr.size} samples, s has {n}")
        if n < 2:
            raise CodecError("ReferenceWindow needs at least 2 samples")
        reference = _new(ReferenceWindow)
        d = reference.__dict__
        d.update(zip(_REF_ARRAYS, arrays))
        d["route_length"] = uf(ref.route_length)
        try:
            d["crossings"] = tuple(
                Crossing(s_in=uf(c.s_in), s_out=uf(c.s_out), x=ua(c.x), y=ua(c.y))
                for c in ref.crossings
            )
        except ValueError as exc:  # an outline of fewer than 3 vertices, ends out of order
            raise CodecError(str(exc)) from None
        ego = _new(EgoState)
        ego.__dict__.update(zip(_EGO_FIELDS, self._floats(astuple(w.ego))))
        objects = []
        if self.json:
            for o in w.objects:
                obj = _new(ObjectState)
                values = astuple(o)
                obj.__dict__.update(zip(_OBJ_FIELDS, values[:2] + self._floats(values[2:])))
                objects.append(obj)
        else:  # msgspec gave floats already
            for o in w.objects:
                obj = _new(ObjectState)
                obj.__dict__.update(zip(_OBJ_FIELDS, astuple(o)))
                objects.append(obj)
        req = _new(PlanRequest)
        req.__dict__.update(
            run=w.run,
            ego_id=w.ego_id,
            seq=w.seq,
            t=uf(w.t),
            ego=ego,
            target_speed=uf(w.target_speed),
            reference=reference,
            objects=tuple(objects),
            map_version=w.map_version,
            friction=uf(w.friction),
            v2x=tuple(
                _Delivery(
                    message=conv.message_from_wire(d.message),
                    sender=d.sender,
                    t_sent=uf(d.t_sent),
                    t_received=uf(d.t_received),
                )
                for d in w.v2x
            ),
            version=WIRE_VERSION,
        )
        return req

    def trajectory_from_wire(self, w: Any) -> Trajectory:
        arrays = self._arrays(astuple(w)[1:8])
        n = arrays[0].size
        for name, arr in zip(_TRAJ_ARRAYS, arrays):
            if arr.size != n:
                raise CodecError(f"Trajectory.{name} has {arr.size} samples, t has {n}")
        controls = {}
        if w.controls:
            for k, arr in zip(w.controls, self._arrays(w.controls.values())):
                if arr.size != n:
                    raise CodecError(
                        f"Trajectory.controls[{k!r}] has {arr.size} samples, t has {n}"
                    )
                controls[k] = arr
        tr = _new(Trajectory)
        d = tr.__dict__
        d.update(zip(_TRAJ_ARRAYS, arrays))
        d.update(
            planner_id=w.planner_id,
            solve_time=self.L.uf(w.solve_time),
            status=w.status,
            ego_id=w.ego_id,
            seq=w.seq,
            controls=controls,
            cycle=conv._cycle_from_wire(w.cycle, self.L),
            version=WIRE_VERSION,
        )
        return tr


def _check_float_names() -> None:
    """The field lists above are the dataclasses' (a field added there must be added here)."""
    import dataclasses

    for cls, names in (
        (EgoState, _EGO_FIELDS),
        (ObjectState, _OBJ_FIELDS),
        (ReferenceWindow, (*_REF_ARRAYS, "route_length", "crossings")),
        (PlanRequest, None),
        (Trajectory, (*_TRAJ_ARRAYS,)),
        (Crossing, None),
    ):
        fields = tuple(f.name for f in dataclasses.fields(cls))
        if names is not None and fields[: len(names)] != names:
            raise AssertionError(f"v2x.codec_fast's fields of {cls.__name__} are stale: {fields}")


_check_float_names()
