"""The 2.5-D occlusion model (`SensorSpec.mount_z`) against closed forms: a pole-mounted sensor
sees a walker over a car and not over a van, a low sensor does not; the 2-D model is unchanged;
SUMO's vType heights reach the snapshot; the scenario key is checked."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.sensors import VISIBLE_FRACTION, OccluderIndex, RayHeights, SensorSpec, perceive
from cosim.world import DEFAULT_HEIGHT, ActorArrays, StaticObject, WorldSnapshot, actor_heights
from v2x.messages import SensorType
from v2x.plan import ObjectClass

ALL_ROUND = dict(sensor_id=1, sensor_type=SensorType.LIDAR, range=60.0, fov=2 * math.pi)
CAR = dict(id="car", x=8.0, y=0.0, length=4.0, width=10.0, height=1.5, cls=ObjectClass.VEHICLE)
"""A wide car across every ray: x 6..10 m, y -5..5 m, 1.5 m high."""


def snapshot(actors, statics=(), with_heights=True) -> WorldSnapshot:
    col = lambda k: np.array([a[k] for a in actors], dtype=float)
    cls = tuple(a["cls"] for a in actors)
    n = len(actors)
    arrays = ActorArrays(
        ids=tuple(a["id"] for a in actors),
        cls=cls,
        x=col("x"),
        y=col("y"),
        heading=np.zeros(n),
        speed=np.zeros(n),
        accel=np.zeros(n),
        length=col("length"),
        width=col("width"),
        is_vru=np.array([c.is_vru for c in cls], dtype=bool),
        height=col("height") if with_heights else None,
    )
    return WorldSnapshot(t=0.0, actors=arrays, statics=tuple(statics), collisions=(), ego_front={})


def walker(x, y=0.0, height=1.7, size=0.02):
    return dict(
        id="ped", x=x, y=y, length=size, width=size, height=height, cls=ObjectClass.PEDESTRIAN
    )


def seen_ids(spec, snap, statics=()):
    dets = perceive(spec, 0.0, 0.0, 0.0, snap, np.random.default_rng(0))
    return {(d.cls, round(d.x, 6)) for d in dets}


def over(mount_z, near, far, dist, top, occluder_height):
    """Closed form: the ray from the sensor at `mount_z` to a point at `dist` and height
    `VISIBLE_FRACTION * top` passes over an occluder spanning [near, far] along it when its
    lowest height over the span (at one of the two ends: it is linear) is above the top."""
    z = VISIBLE_FRACTION * top
    low = min(mount_z + (z - mount_z) * near / dist, mount_z + (z - mount_z) * far / dist)
    return low > occluder_height


@settings(max_examples=80, deadline=None)
@given(mount_z=st.floats(0.3, 8.0), dist=st.floats(10.5, 40.0), top=st.floats(0.8, 2.2))
def test_walker_behind_a_car_closed_form(mount_z, dist, top):
    """A walker (a 2 cm footprint: her five points at one distance) beyond a car across the
    line of sight is seen exactly when the ray to her passes over the car's roof."""
    spec = SensorSpec(**ALL_ROUND, mount_z=mount_z)
    want = over(mount_z, 6.0, 10.0, dist, top, 1.5)
    low = min(mount_z + (VISIBLE_FRACTION * top - mount_z) * u for u in (6.0 / dist, 10.0 / dist))
    if abs(low - 1.5) < 0.02:  # grazing the roof (the footprint's 2 cm spread the distance)
        return
    got = ObjectClass.PEDESTRIAN in {
        c for c, _ in seen_ids(spec, snapshot([CAR, walker(dist, height=top)]))
    }
    assert got is want


def test_pole_sees_over_a_car_bumper_height_does_not():
    snap = snapshot([CAR, walker(12.0)])
    pole = SensorSpec(**ALL_ROUND, mount_z=5.0)
    low = SensorSpec(**ALL_ROUND, mount_z=0.5)
    flat = SensorSpec(**ALL_ROUND)
    ped = lambda spec: ObjectClass.PEDESTRIAN in {c for c, _ in seen_ids(spec, snap)}
    assert ped(pole) and not ped(low) and not ped(flat)
    # the car itself is seen by all three
    assert all(ObjectClass.VEHICLE in {c for c, _ in seen_ids(s, snap)} for s in (pole, low, flat))


def test_a_truck_hides_what_a_car_does_not():
    truck = dict(CAR, id="truck", height=3.5)
    pole = SensorSpec(**ALL_ROUND, mount_z=5.0)
    dets = seen_ids(pole, snapshot([truck, walker(12.0)]))
    assert ObjectClass.PEDESTRIAN not in {c for c, _ in dets}
    assert not over(5.0, 6.0, 10.0, 12.0, 1.7, 3.5)


def test_static_occluder_by_its_height():
    """An occluder polygon blocks up to its `height`: a 2.5 m van hides a walker from a 5 m pole
    close behind it; a 10 m mast sees over it; the 2-D model never does."""
    van = StaticObject(
        id="van",
        kind="occluder",
        x=8.0,
        y=0.0,
        radius=0.0,
        shape=((6.0, -5.0), (10.0, -5.0), (10.0, 5.0), (6.0, 5.0), (6.0, -5.0)),
        height=2.5,
    )
    snap = snapshot([walker(12.0)], [van])
    for mount_z, want in [(5.0, over(5.0, 6.0, 10.0, 12.0, 1.7, 2.5)), (10.0, True), (None, False)]:
        spec = SensorSpec(**ALL_ROUND, mount_z=mount_z)
        assert bool(seen_ids(spec, snap)) is want, mount_z
    assert not over(5.0, 6.0, 10.0, 12.0, 1.7, 2.5) and over(10.0, 6.0, 10.0, 12.0, 1.7, 2.5)


def test_lowest_over_is_the_minimum_along_the_ray():
    """`RayHeights.lowest_over` against a dense sampling of the ray inside the outline."""
    import shapely

    rng = np.random.default_rng(3)
    for _ in range(50):
        tx, ty = rng.uniform(5, 30, 2)
        ray = shapely.linestrings([[0.0, 0.0], [tx, ty]])
        poly = shapely.Point(*rng.uniform(2, 20, 2)).buffer(rng.uniform(0.5, 4.0), quad_segs=8)
        if not shapely.intersects(ray, poly):
            continue
        h = RayHeights(float(rng.uniform(0.5, 6)), np.array([rng.uniform(0, 3)]), np.empty(0))
        (low,) = h.lowest_over(np.array([ray]), np.array([0]), np.array([poly]))
        u = np.linspace(0.0, 1.0, 20001)
        inside = shapely.contains_xy(poly, u * tx, u * ty) | shapely.intersects_xy(
            poly.boundary.buffer(1e-9), u * tx, u * ty
        )
        z = h.sensor_z + (h.target_z[0] - h.sensor_z) * u[inside]
        assert low == pytest.approx(z.min(), abs=2e-3)


def test_heights_by_class_when_the_snapshot_has_none():
    snap = snapshot([CAR, walker(12.0)], with_heights=False)
    assert actor_heights(snap.actors).tolist() == [
        DEFAULT_HEIGHT[ObjectClass.VEHICLE],
        DEFAULT_HEIGHT[ObjectClass.PEDESTRIAN],
    ]
    # the defaults (car 1.5, walker 1.7) give the same verdicts as the explicit heights
    pole = SensorSpec(**ALL_ROUND, mount_z=5.0)
    assert seen_ids(pole, snap) == seen_ids(pole, snapshot([CAR, walker(12.0)]))


def test_two_d_model_ignores_heights():
    """Without a mounting height, heights do not matter: a 0.1 m 'car' still hides the walker."""
    flat = SensorSpec(**ALL_ROUND)
    low_car = dict(CAR, height=0.1)
    assert ObjectClass.PEDESTRIAN not in {
        c for c, _ in seen_ids(flat, snapshot([low_car, walker(12.0)]))
    }
    assert OccluderIndex([]).blocked(np.array([]), None).size == 0


def test_mount_z_rejected():
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="mount_z"):
            SensorSpec(**ALL_ROUND, mount_z=bad)


@pytest.mark.sumo
def test_snapshot_carries_sumo_heights(tmp_path):
    """SumoWorld's snapshot has each road user's vType height (urban-vru: cars, bicycles,
    pedestrians), the same as libsumo reports for it."""
    from cosim.scenario import load_scenario
    from cosim.world import SumoWorld

    scen = load_scenario("urban-vru")
    ego = scen.egos[0]
    with SumoWorld(scen.net_file, scen.route_files, scen.additional_files, seed=1) as world:
        world.add_ego(ego.id, ego.route, scen.vehicle)
        for _ in range(400):
            world.step()
        a = world.snapshot().actors
        assert a.height is not None and a.height.shape == a.x.shape and len(a.ids) > 5
        s = world.sumo
        for oid, h, c in zip(a.ids, a.height, a.cls):
            dom = s.person if c is ObjectClass.PEDESTRIAN else s.vehicle
            assert h == dom.getHeight(oid)
        assert {ObjectClass.PEDESTRIAN, ObjectClass.VEHICLE} <= set(a.cls)
        assert a.height[a.ids.index(ego.id)] == 1.5  # SUMO's default passenger car


def test_scenario_sensor_height_checked(tmp_path):
    """`[[rsu]] sensor_height` and `[v2x] sensor_height` reach the sensors; a height that is
    not a finite positive number fails the load naming the key."""
    import re
    import shutil

    from cosim.errors import ScenarioError
    from cosim.scenario import load_scenario
    from cosim.v2x_layer import V2xLayer
    from hdmap import RoadNetwork
    from sumo_nets import scenario_dir

    src = (scenario_dir("urban-vru") / "scenario.toml").read_text()
    src = re.sub(r"(?m)^sensor_height = .*\n", "", src)
    assert "sensor_height" not in src

    def load(rsu_height, ego_height=None):
        folder = tmp_path / f"urban-vru-{rsu_height}-{ego_height}"
        shutil.copytree(scenario_dir("urban-vru"), folder)
        text = src.replace("sensor_fov = 6.283185307179586\n", "sensor_fov = 6.283185307179586\n"
                           f"sensor_height = {rsu_height}\n", 1)  # fmt: skip
        if ego_height is not None:
            text = text.replace("[v2x]\n", f"[v2x]\nsensor_height = {ego_height}\n", 1)
        (folder / "scenario.toml").write_text(text)
        return load_scenario(str(folder))

    scen = load(4.5, 1.4)
    assert scen.rsus[0].sensor_height == 4.5 and scen.v2x.sensor_height == 1.4
    layer = V2xLayer(scen, RoadNetwork.from_file(scen.net_file), np.random.default_rng(0))
    assert layer.rsu_sensor[scen.rsus[0].id].mount_z == 4.5 and layer.sensor.mount_z == 1.4
    for bad in ("-2.0", "0.0", "inf"):
        with pytest.raises(ScenarioError, match="sensor_height"):
            load(bad)
        with pytest.raises(ScenarioError, match="sensor_height"):
            load(5.0, bad)
