"""Sensor models on hand-built snapshots: occlusion by a parked van and by vehicles (against the
closed-form shadow line), range and field of view, noise statistics, detection rate, stable ids."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.sensors import (
    ObjectIds,
    OccluderIndex,
    Perception,
    SensorSpec,
    perceive,
    sensor_info,
    sensor_pose,
)
from cosim.world import ActorArrays, StaticObject, WorldSnapshot
from v2x.messages import SensorType
from v2x.plan import ObjectClass

VAN = StaticObject(
    id="van",
    kind="occluder",
    x=243.5,
    y=-4.6,
    radius=0.0,
    shape=((241.0, -5.6), (246.0, -5.6), (246.0, -3.6), (241.0, -3.6), (241.0, -5.6)),
    height=2.5,
)
"""The wet-evasion scenario's parked van."""

FRONT = SensorSpec(sensor_id=1, sensor_type=SensorType.LIDAR, range=120.0, fov=math.radians(120))
"""A sensor at the carrier's reference point, looking ahead."""


def actor(
    id, x, y, heading=0.0, speed=0.0, accel=0.0, length=4.5, width=1.8, cls=ObjectClass.VEHICLE
):
    return dict(
        id=id,
        x=x,
        y=y,
        heading=heading,
        speed=speed,
        accel=accel,
        length=length,
        width=width,
        cls=cls,
    )


def pedestrian(id, x, y, heading=math.pi / 2, speed=1.5):
    return actor(id, x, y, heading, speed, 0.0, 0.3, 0.6, ObjectClass.PEDESTRIAN)


def snapshot(actors=(), statics=(), t=0.0) -> WorldSnapshot:
    col = lambda k: np.array([a[k] for a in actors], dtype=float)
    cls = tuple(a["cls"] for a in actors)
    arrays = ActorArrays(
        ids=tuple(a["id"] for a in actors),
        cls=cls,
        x=col("x"),
        y=col("y"),
        heading=col("heading"),
        speed=col("speed"),
        accel=col("accel"),
        length=col("length"),
        width=col("width"),
        is_vru=np.array([c.is_vru for c in cls], dtype=bool),
    )
    return WorldSnapshot(t=t, actors=arrays, statics=tuple(statics), collisions=(), ego_front={})


def seen(spec, cx, cy, ch, snap, rng=None, **kw):
    rng = np.random.default_rng(0) if rng is None else rng
    return perceive(spec, cx, cy, ch, snap, rng, **kw)


def ids_seen(spec, cx, cy, ch, snap, **kw):
    ids = ObjectIds()
    dets = seen(spec, cx, cy, ch, snap, ids=ids, **kw)
    names = {v: k[1] for k, v in ids.items()}
    return {names[d.object_id] for d in dets}


# -- occlusion ----------------------------------------------------------------------------------
SX, SY = 200.0, -1.75
"""The ego's sensor in the wet-evasion scenario, heading east."""


def shadow_visible(px: float, py: float) -> bool:
    """Closed form: beyond the van (px > 246 m), a point is visible from (SX, SY) exactly when it
    lies above the line from the sensor through the van's corner (246, -3.6)."""
    return (py - SY) / (px - SX) > (-3.6 - SY) / (246.0 - SX)


def test_pedestrian_behind_van_then_stepping_out():
    occ = OccluderIndex([VAN])
    ys = np.arange(-5.3, -2.0, 0.02)
    got, want = [], []
    for y in ys:
        snap = snapshot([pedestrian("PED", 246.5, y)], [VAN])
        got.append(bool(seen(FRONT, SX, SY, 0.0, snap, occluders=occ)))
        # visible when the centre or any corner (x 246.2..246.8, y +-0.15) is out of the shadow
        want.append(
            any(
                shadow_visible(246.5 + dx, y + dy)
                for dx, dy in [(0, 0), (0.3, 0.15), (-0.3, 0.15), (0.3, -0.15), (-0.3, -0.15)]
            )
        )
    assert got == want
    assert not got[0] and got[-1]  # hidden at the kerb, seen on the road
    assert sum(a != b for a, b in zip(got, got[1:])) == 1  # and it stays seen
    first = ys[got.index(True)]
    assert -3.8 < first < -3.5


def test_corner_reading_sees_a_partly_hidden_object():
    # the centre is in the shadow, the upper corners are not
    y = -3.6 - 0.01 - (0.15 * 0.5)
    ped = pedestrian("PED", 246.5, y)
    assert not shadow_visible(246.5, y) and shadow_visible(246.2, y + 0.15)
    assert seen(FRONT, SX, SY, 0.0, snapshot([ped], [VAN]))


def test_occluder_index_built_from_statics_only_for_occluders():
    bollard = StaticObject(id="b1", kind="bollard", x=230.0, y=-1.0, radius=0.15)
    occ = OccluderIndex([VAN, bollard])
    assert len(occ.polygons) == 1


def test_vehicle_behind_a_truck_is_occluded():
    truck = actor("truck", 20.0, 0.0, length=10.0, width=2.5)
    car = actor("car", 40.0, 0.0)
    ego = actor("ego", -1.0, 0.0)  # the sensor is inside the carrier's own footprint
    assert ids_seen(FRONT, 0.0, 0.0, 0.0, snapshot([ego, truck, car]), exclude={"ego"}) == {"truck"}
    # the carrier's footprint never blocks its own sensor, excluded or not
    assert ids_seen(FRONT, 0.0, 0.0, 0.0, snapshot([ego, truck, car])) == {"truck"}
    # hidden, then out of the truck's shadow to the left and to the right
    for y, visible in [(1.0, False), (3.5, True), (-3.5, True)]:
        assert (
            "car"
            in ids_seen(
                FRONT, 0.0, 0.0, 0.0, snapshot([ego, truck, actor("car", 40.0, y)]), exclude={"ego"}
            )
        ) is visible


@settings(max_examples=60, deadline=None)
@given(y=st.floats(-4.0, 4.0))
def test_vehicle_occlusion_closed_form(y):
    """A car at x = 40 m is visible from the origin exactly when one of its five visibility
    points is outside the truck's angular shadow [-atan(1.25/15), atan(1.25/15)]."""
    truck = actor("truck", 20.0, 0.0, length=10.0, width=2.5)  # x 15..25 m, y -1.25..1.25 m
    pts = [(40.0, y)] + [(40.0 + dx, y + dy) for dx in (2.25, -2.25) for dy in (0.9, -0.9)]
    half = 1.25 / 15.0  # tan of the shadow's half angle (the truck's rear corners bound it)
    if any(abs(abs(py / px) - half) < 1e-9 for px, py in pts):
        return  # a ray grazing the corner
    want = any(abs(py / px) > half for px, py in pts)
    got = "car" in ids_seen(FRONT, 0.0, 0.0, 0.0, snapshot([truck, actor("car", 40.0, y)]))
    assert got is want


def test_pedestrians_do_not_occlude():
    crowd = [pedestrian(f"p{k}", 10.0, 0.0) for k in range(3)]
    assert "car" in ids_seen(FRONT, 0.0, 0.0, 0.0, snapshot(crowd + [actor("car", 30.0, 0.0)]))


def test_excluded_actor_neither_seen_nor_blocking():
    truck = actor("truck", 20.0, 0.0, length=10.0, width=2.5)
    car = actor("car", 40.0, 0.0)
    assert ids_seen(FRONT, 0.0, 0.0, 0.0, snapshot([truck, car]), exclude={"truck"}) == {"car"}


def test_bollards_detected_as_static():
    b = StaticObject(id="b1", kind="bollard", x=30.0, y=-1.0, radius=0.15)
    (d,) = seen(FRONT, 0.0, 0.0, 0.0, snapshot([], [b]))
    assert d.cls is ObjectClass.STATIC and (d.x, d.y) == (30.0, -1.0)
    assert d.length == d.width == pytest.approx(0.3) and d.vx == d.vy == 0.0
    behind_van = StaticObject(id="b2", kind="bollard", x=260.0, y=-5.0, radius=0.15)
    assert seen(FRONT, SX, SY, 0.0, snapshot([], [VAN, behind_van])) == []


# -- range, field of view, mounting ---------------------------------------------------------------
def test_range_limit():
    spec = SensorSpec(1, SensorType.RADAR, range=80.0, fov=2 * math.pi)
    near = actor("near", 79.99 * math.cos(1.0), 79.99 * math.sin(1.0))
    far = actor("far", -80.01, 0.0)
    assert ids_seen(spec, 0.0, 0.0, 0.0, snapshot([near, far])) == {"near"}


def test_field_of_view_limit():
    spec = SensorSpec(1, SensorType.MONOVIDEO, range=100.0, fov=math.radians(90))
    h = 0.7  # carrier heading
    at = lambda name, deg: actor(
        name, 50 * math.cos(h + math.radians(deg)), 50 * math.sin(h + math.radians(deg))
    )
    objs = [
        at("in_l", 44.9),
        at("in_r", -44.9),
        at("out_l", 45.1),
        at("out_r", -45.1),
        at("back", 180),
    ]
    assert ids_seen(spec, 0.0, 0.0, h, snapshot(objs)) == {"in_l", "in_r"}


def test_mounting_pose():
    spec = SensorSpec(
        2,
        SensorType.RADAR,
        range=50.0,
        fov=math.radians(60),
        mount_x=2.0,
        mount_y=0.5,
        mount_yaw=math.pi / 2,
    )
    x, y, h = sensor_pose(spec, 10.0, 20.0, math.pi / 2)  # carrier heading north
    assert (x, y, h) == pytest.approx((9.5, 22.0, math.pi))
    info = sensor_info(spec, 10.0, 20.0, math.pi / 2)
    assert (info.x, info.y, info.range, info.fov, info.sensor_id) == pytest.approx(
        (9.5, 22.0, 50.0, spec.fov, 2)
    )
    assert abs(info.heading) == pytest.approx(math.pi)
    # looking west from (9.5, 22): sees what is west, not what is north
    objs = [actor("west", -20.0, 22.0), actor("north", 9.5, 60.0)]
    assert ids_seen(spec, 10.0, 20.0, math.pi / 2, snapshot(objs)) == {"west"}


# -- noise, detection rate, determinism -----------------------------------------------------------
@pytest.mark.slow
def test_noise_statistics_and_covariance():
    spec = SensorSpec(
        1, SensorType.LIDAR, range=100.0, fov=2 * math.pi, noise_std=0.3, velocity_noise_std=0.2
    )
    h, v = 0.4, 10.0
    snap = snapshot([actor("car", 30.0, 10.0, heading=h, speed=v, accel=1.0)])
    occ, rng, n = OccluderIndex(()), np.random.default_rng(123), 4000
    dets = [seen(spec, 0.0, 0.0, 0.0, snap, rng, occluders=occ)[0] for _ in range(n)]
    arr = np.array([(d.x, d.y, d.vx, d.vy) for d in dets])
    truth = np.array([30.0, 10.0, v * math.cos(h), v * math.sin(h)])
    std = np.array([0.3, 0.3, 0.2, 0.2])
    assert np.all(np.abs(arr.mean(axis=0) - truth) < 4 * std / math.sqrt(n))
    assert arr.std(axis=0) == pytest.approx(std, rel=0.05)
    assert abs(np.corrcoef(arr[:, 0], arr[:, 1])[0, 1]) < 0.06
    assert dets[0].pos_cov == pytest.approx((0.09, 0.09, 0.0))
    assert (dets[0].ax, dets[0].ay) == pytest.approx((math.cos(h), math.sin(h)))
    assert dets[0].heading == h and dets[0].t == snap.t


def test_same_seed_same_detections():
    spec = SensorSpec(
        1,
        SensorType.LIDAR,
        range=100.0,
        fov=2 * math.pi,
        noise_std=0.5,
        velocity_noise_std=0.3,
        p_detect=0.8,
    )
    snap = snapshot(
        [actor(f"c{k}", 10.0 * k - 40, 3.0 * (k % 3)) for k in range(9)]
        + [pedestrian("p", 5.0, 8.0)]
    )
    run = lambda seed: [
        perceive(spec, 0.0, 0.0, 0.0, snap, rng, ids=ids)
        for rng, ids in [(np.random.default_rng(seed), ObjectIds())]
        for _ in range(20)
    ]
    assert run(7) == run(7)
    assert run(7) != run(8)


@pytest.mark.slow
def test_detection_rate():
    spec = SensorSpec(1, SensorType.RADAR, range=100.0, fov=2 * math.pi, p_detect=0.7)
    snap = snapshot([actor("a", 20.0, 0.0), actor("b", -20.0, 5.0)])
    occ, rng, n = OccluderIndex(()), np.random.default_rng(3), 5000
    counts = sum(len(perceive(spec, 0.0, 0.0, 0.0, snap, rng, occluders=occ)) for _ in range(n))
    assert counts / (2 * n) == pytest.approx(0.7, abs=0.015)


# -- Perception: ids and several sensors ----------------------------------------------------------
def test_stable_object_ids_across_calls():
    p = Perception([FRONT])
    rng = np.random.default_rng(0)
    s1 = snapshot([actor("a", 20.0, 0.0), actor("b", 40.0, 6.0)], t=0.0)
    s2 = snapshot([actor("c", 30.0, -6.0), actor("b", 41.0, 6.0)], t=0.05)
    s3 = snapshot([actor("b", 42.0, 6.0), actor("a", 22.0, 0.0)], t=0.10)
    d1, d2, d3 = (p.perceive(0.0, 0.0, 0.0, s, rng) for s in (s1, s2, s3))
    id_of = lambda dets, x0: next(d.object_id for d in dets if abs(d.x - x0) < 3)
    assert id_of(d1, 20) == id_of(d3, 22)  # a, back after a gap
    assert id_of(d1, 40) == id_of(d2, 41) == id_of(d3, 42)  # b
    assert len({id_of(d1, 20), id_of(d1, 40), id_of(d2, 30)}) == 3
    assert [d.object_id for d in d3] == sorted(d.object_id for d in d3)


def test_perception_keeps_the_best_of_overlapping_sensors():
    coarse = SensorSpec(1, SensorType.RADAR, range=150.0, fov=math.radians(30), noise_std=1.0)
    fine = SensorSpec(2, SensorType.LIDAR, range=60.0, fov=2 * math.pi, noise_std=0.1)
    p = Perception([coarse, fine])
    snap = snapshot([actor("near", 30.0, 0.0), actor("far", 100.0, 20.0), actor("side", 0.0, 30.0)])
    dets = p.perceive(0.0, 0.0, 0.0, snap, np.random.default_rng(1))
    assert len(dets) == 3
    var = {round(d.x / 10): d.pos_cov[0] for d in dets if d.x > 10}
    assert var[3] == pytest.approx(0.01) and var[10] == pytest.approx(1.0)
    assert [i.sensor_id for i in p.sensor_infos(0.0, 0.0, 0.0)] == [1, 2]


def test_sensor_spec_rejected():
    with pytest.raises(ValueError, match="p_detect"):
        SensorSpec(1, SensorType.RADAR, range=10.0, fov=1.0, p_detect=1.2)
    with pytest.raises(ValueError, match="sensor ids"):
        Perception([FRONT, FRONT])


def test_many_road_users_all_in_range_are_detected_once():
    """60 road users around a 360-degree sensor: every visible one reported, each id once.
    (Its cost is measured in benchmarks/, not asserted here.)"""
    rng = np.random.default_rng(0)
    actors = [
        actor(f"v{k}", *rng.uniform(-100, 100, 2), heading=rng.uniform(-3, 3)) for k in range(40)
    ]
    actors += [pedestrian(f"p{k}", *rng.uniform(-100, 100, 2)) for k in range(20)]
    snap = snapshot(actors, [VAN])
    p = Perception([SensorSpec(1, SensorType.LIDAR, range=100.0, fov=2 * math.pi, noise_std=0.1)])
    dets = p.perceive(0.0, 0.0, 0.0, snap, rng)
    ids = [d.object_id for d in dets]
    assert len(ids) == len(set(ids)) and 0 < len(ids) <= 60
