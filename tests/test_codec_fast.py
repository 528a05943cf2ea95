"""v2x.codec_fast, the fast PlanRequest / Trajectory converters: the same bytes and the same
objects as the reference converters of v2x.codec_convert (`use_reference_converters`), for any
request and trajectory, and the same errors for what the wire cannot carry."""

import dataclasses
import math

import msgspec
import numpy as np
import pytest
from hypothesis import given
from test_v2x_codec import (
    assert_same_request,
    assert_same_trajectory,
    plan_requests,
    slow,
    small_request,
    trajectories,
)

from v2x import codec
from v2x.codec import CODECS, CodecError, decode, encode
from v2x.plan import PlanRequest, Trajectory

codecs = pytest.mark.parametrize("codec_name", CODECS)


def both(fn):
    """(reference result, fast result) of fn(); an exception is a result too."""
    out = []
    for reference in (True, False):
        codec.use_reference_converters(reference)
        try:
            out.append(fn())
        except CodecError as exc:
            out.append(("CodecError", str(exc)))
        finally:
            codec.use_reference_converters(False)
    return out


def traj(**changes):
    fields = dict(
        t=[0.0, 0.1, 0.2],
        x=[0.0, 1.0, 2.0],
        y=[0.0, 0.0, 0.1],
        heading=[0.0, 0.0, 0.1],
        speed=[10.0, 10.0, 10.0],
        accel=[0.0, 0.0, 0.0],
        curvature=[0.0, 0.0, 0.0],
        planner_id="p",
        ego_id="EGO",
        seq=3,
    )
    return Trajectory(**{**fields, **changes})


@pytest.mark.slow
@codecs
@slow
@given(req=plan_requests)
def test_plan_requests_give_the_reference_bytes_and_objects(req, codec_name):
    ref_bytes, fast_bytes = both(lambda: encode(req, codec_name))
    assert fast_bytes == ref_bytes
    ref_obj, fast_obj = both(lambda: decode(ref_bytes, codec_name, expect=PlanRequest))
    assert_same_request(fast_obj, ref_obj)


@pytest.mark.slow
@codecs
@slow
@given(tr=trajectories())
def test_trajectories_give_the_reference_bytes_and_objects(tr, codec_name):
    ref_bytes, fast_bytes = both(lambda: encode(tr, codec_name))
    assert fast_bytes == ref_bytes
    ref_obj, fast_obj = both(lambda: decode(ref_bytes, codec_name, expect=Trajectory))
    assert_same_trajectory(fast_obj, ref_obj)


@codecs
def test_the_common_request_takes_the_fast_path_and_matches(codec_name):
    req = small_request()
    ref_bytes, fast_bytes = both(lambda: encode(req, codec_name))
    assert fast_bytes == ref_bytes
    back = decode(fast_bytes, codec_name, expect=PlanRequest)
    assert_same_request(back, both(lambda: decode(ref_bytes, codec_name, expect=PlanRequest))[0])
    # the fast decoder filled the dataclasses without __init__: the same as building them
    assert vars(dataclasses.replace(back.ego)) == vars(back.ego)
    assert vars(dataclasses.replace(back.objects[0])) == vars(back.objects[0])
    assert all(not getattr(back.reference, n).flags.writeable for n in ("s", "x", "speed_limit"))


@codecs
@pytest.mark.parametrize(
    "change",
    [
        lambda r: dataclasses.replace(r, ego=dataclasses.replace(r.ego, speed=8)),  # an int
        lambda r: dataclasses.replace(r, ego=dataclasses.replace(r.ego, steer=np.float64(0.1))),
        lambda r: dataclasses.replace(r, ego=dataclasses.replace(r.ego, yaw_rate=math.nan)),
        lambda r: dataclasses.replace(
            r, objects=(dataclasses.replace(r.objects[0], cls="pedestrian"),)
        ),
        lambda r: dataclasses.replace(r, t=np.float32(10.0)),
    ],
)
def test_unusual_values_give_the_reference_bytes(codec_name, change):
    req = change(small_request())
    ref_bytes, fast_bytes = both(lambda: encode(req, codec_name))
    assert fast_bytes == ref_bytes


@codecs
@pytest.mark.parametrize(
    "change",
    [
        lambda r: dataclasses.replace(r, ego=dataclasses.replace(r.ego, speed="fast")),
        lambda r: dataclasses.replace(r, objects=(dataclasses.replace(r.objects[0], id=7),)),
        lambda r: dataclasses.replace(r, objects=(dataclasses.replace(r.objects[0], cls="tram"),)),
        lambda r: dataclasses.replace(r, seq=2**64),
        lambda r: dataclasses.replace(r, run=None),
        lambda r: dataclasses.replace(r, t="now", friction=None),
        lambda r: dataclasses.replace(r, version=7),
    ],
)
def test_values_the_wire_cannot_carry_give_the_reference_error(codec_name, change):
    req = change(small_request())
    ref, fast = both(lambda: encode(req, codec_name))
    assert ref[0] == "CodecError" and fast == ref


@codecs
def test_trajectory_fields_the_wire_cannot_carry_give_the_reference_error(codec_name):
    for tr in (
        traj(planner_id=3),
        traj(seq=2**70),
        traj(status="lost"),
        traj(solve_time="slow"),
        traj(controls={1: [0.0, 0.0, 0.0]}),
    ):
        ref, fast = both(lambda: encode(tr, codec_name))
        assert ref[0] == "CodecError" and fast == ref


def test_mismatched_sample_counts_are_codec_errors_as_before():
    w = msgspec.msgpack.decode(encode(small_request()))
    w[8][2] = w[8][2][:-8]  # reference.y one sample short
    data = msgspec.msgpack.encode(w)
    ref, fast = both(lambda: decode(data, expect=PlanRequest))
    assert ref == fast == ("CodecError", "ReferenceWindow.y has 4 samples, s has 5")
    w = msgspec.msgpack.decode(encode(traj(controls={"steer": [0.0, 0.1, 0.2]})))
    w[14]["steer"] = w[14]["steer"][:8]
    data = msgspec.msgpack.encode(w)
    ref, fast = both(lambda: decode(data, expect=Trajectory))
    assert ref == fast == ("CodecError", "Trajectory.controls['steer'] has 1 samples, t has 3")
    w = msgspec.msgpack.decode(encode(traj()))
    w[2] = w[2][:-3]  # a length no float64 array has
    ref, fast = both(lambda: decode(msgspec.msgpack.encode(w), expect=Trajectory))
    assert fast == ref and fast[0] == "CodecError" and "multiple of 8" in fast[1]


def test_decoded_arrays_do_not_share_the_callers_buffer():
    buf = bytearray(encode(traj()))
    back = decode(buf, expect=Trajectory)
    x = back.x.copy()
    buf[:] = bytes(len(buf))  # the caller reuses its buffer
    assert np.array_equal(back.x, x) and not back.x.flags.writeable
    with pytest.raises(ValueError):
        back.x.setflags(write=True)


@pytest.mark.parametrize(
    "values",
    [
        [13.89] * 77,
        [0.0] * 6,
        [-0.0] * 5,
        [0.0, -0.0, 0.0, 0.0],
        [-0.0, 0.0, 0.0, 0.0],
        [math.inf] * 5,
        [math.nan] * 5,
        [1e300] * 4,
        [5e-324] * 4,
        [1.0, 1.0, 1.0, 2.0],
    ],
)
def test_json_arrays_of_one_value_give_the_reference_bytes(values):
    """The JSON text of an array of one finite value is written once and repeated."""
    tr = traj(**{k: values for k in ("t", "x", "y", "heading", "speed", "accel", "curvature")})
    ref, fast = both(lambda: encode(tr, "json"))
    assert fast == ref
    back = decode(fast, "json", expect=Trajectory)
    assert np.array_equal(back.accel, values, equal_nan=True)
    assert list(np.signbit(back.accel)) == list(np.signbit(values))
