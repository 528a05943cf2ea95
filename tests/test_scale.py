"""Issue 17: the array paths give what the per-station / per-actor paths gave, bit for bit.

- `CamFleet` (all stations' CAM rules as array operations) against one `CamService` per station,
  on random motion (straight, turning, stopping, reversing, stations that come and go);
- `SumoWorld.snapshot` (columns from the getters) against `snapshot_per_actor` (one actor after
  the other, from subscription results), and the getters' state against the subscriptions';
- a run with `V2xLayer(vectorised=True)` against the per-station path: the same messages, the
  same channel draws (the generator's state at the end), deliveries and log.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from v2x.cam_service import CamFleet, CamService, CamSettings, StationState
from v2x.messages import StationType


def _fleet_cams(fleet, t, slots, st):
    """What the fleet generates at t: {slot: (low, path points)}."""
    x, y, h, v = (np.array(c, dtype=float) for c in zip(*st))
    due, low = fleet.check(t, slots, x, y, h, v)
    out = {}
    for j in np.flatnonzero(due):
        pts = fleet.path_points(int(slots[j]), t, float(x[j]), float(y[j])) if low[j] else None
        out[int(slots[j])] = pts
    fleet.record(t, slots, x, y, h)
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize(
    "settings", [CamSettings(), CamSettings(n_gen_cam=0, path_history_length=5)]
)
def test_cam_fleet_decides_as_cam_services(seed, settings):
    rng = np.random.default_rng(seed)
    n, steps, dt = 40, 900, 0.05
    fleet = CamFleet(settings)
    slots = fleet.add(n)
    services = [CamService(100 + i, StationType.PASSENGER_CAR, settings) for i in range(n)]
    x, y = rng.uniform(-200, 200, n), rng.uniform(-200, 200, n)
    h, v = rng.uniform(-math.pi, math.pi, n), rng.uniform(-2, 20, n)
    mode = rng.integers(0, 4, n)  # 0 straight, 1 turning, 2 stop-and-go, 3 reversing
    present = np.ones(n, dtype=bool)
    compared = 0
    for k in range(steps):
        t = round(k * dt, 9)
        present ^= rng.random(n) < 0.01  # stations leave and come back
        turn = np.where(mode == 1, rng.normal(0.3, 0.2, n), rng.normal(0, 0.01, n))
        h = h + turn * dt
        acc = np.where(mode == 2, 3.0 * np.sin(0.3 * t + np.arange(n)), rng.normal(0, 0.2, n))
        v = np.where(mode == 3, -np.abs(v), v + acc * dt)
        v = np.where(mode == 2, np.maximum(v, 0.0), v)
        x, y = x + v * np.cos(h) * dt, y + v * np.sin(h) * dt
        idx = np.flatnonzero(present)
        st = [(x[i], y[i], h[i], v[i]) for i in idx]
        got = _fleet_cams(fleet, t, slots[idx], st) if len(idx) else {}
        want = {}
        for i in idx:
            s = StationState(
                t=t, x=float(x[i]), y=float(y[i]), latitude=0.0, longitude=0.0,
                heading=float(h[i]), speed=float(v[i]),
            )  # fmt: skip
            cam = services[i].update(s)
            if cam is not None:
                lf = cam.low_frequency
                want[int(i)] = None if lf is None else lf.path_history
        assert got == want, f"t={t}"
        compared += len(want)
    assert compared > 2000  # the rules fired, often
    assert all(fleet.t_gen_cam[i] == services[i].t_gen_cam for i in range(n))


def _grid_scenario(folder: Path):
    """A 5 x 5 grid of 150 m blocks with generated traffic, every car a V2X station (most of
    them out of the ego's range: CAMs never built on the vectorised path)."""
    import sumo

    from cosim.routes import random_route, read_sumo_net
    from cosim.scenario import custom_scenario
    from cosim.traffic import generate_traffic

    net_file = folder / "grid.net.xml"
    subprocess.run(
        [
            str(Path(sumo.SUMO_HOME) / "bin" / "netgenerate"),
            "--grid",
            "--grid.number=5",
            "--grid.length=150",
            "--default.lanenumber=2",
            "-o",
            str(net_file),
        ],
        check=True,
        capture_output=True,
    )
    net = read_sumo_net(net_file)
    route = random_route(net, 3, 400.0)
    files, _ = generate_traffic(
        net_file, net, folder / "traffic", period=0.25, seed=3, end=10.0, connected_share=1.0,
        keep_clear=(route[0],),
    )  # fmt: skip
    return custom_scenario(net_file, route, files, duration=12.0, seed=3, net=net)


def _run(scen, vectorised: bool, tap: bool):
    from cosim.loop import CoSimulation
    from cosim.v2x_layer import V2xLayer

    seen: list = []
    sim = CoSimulation(scen)
    rng = np.random.default_rng([scen.info.seed, 1])
    sim.v2x = V2xLayer(
        scen,
        sim.network,
        rng,
        tap=(lambda *m: seen.append(m)) if tap else None,
        vectorised=vectorised,
    )
    got: list = []
    collect = sim.v2x.collect

    def collecting(ego, t):
        out = collect(ego, t)
        got.append((ego, t, out))
        return out

    sim.v2x.collect = collecting
    result = sim.run()
    return result, rng.bit_generator.state, got, seen


@pytest.mark.sumo
@pytest.mark.parametrize(
    "name, loss",
    [
        pytest.param("roundabout-platoon", None, marks=pytest.mark.slow),
        pytest.param("roundabout-platoon", 0.4, marks=pytest.mark.slow),
        pytest.param("grid", 0.2, marks=pytest.mark.slow),
    ],
)
def test_vectorised_v2x_is_the_per_station_path(name, loss, tmp_path):
    """Same messages, draws, deliveries and log on the scenario's seed; with a tap (which sees
    every message, so every CAM is built) and without (a CAM built only where it arrives)."""
    from cosim.scenario import load_scenario

    scen = _grid_scenario(tmp_path) if name == "grid" else load_scenario(name)
    scen = scen.with_overrides(duration=12.0, v2x_loss=loss)
    ref, ref_state, ref_got, ref_seen = _run(scen, False, True)
    assert ref.v2x["sent"].get("cam", 0) > 100 and ref.v2x["delivered"] > 50
    for tap in (True, False):
        res, state, got, seen = _run(scen, True, tap)
        assert state == ref_state  # the channel drew the same variates, in the same order
        assert res.v2x == ref.v2x
        assert got == ref_got  # every delivery, message and arrival time
        if tap:
            assert seen == ref_seen
        cols = [c for c in ref.log.columns if c not in ("solve_time", "solver_time")]
        assert ref.log[cols].equals(res.log[cols])
        assert ref.traffic.equals(res.traffic)


@pytest.mark.parametrize("receivers", [1, 3])
@pytest.mark.parametrize("jitter", [0.0, 0.002])
def test_fleet_draws_are_channel_deliver_message_after_message(receivers, jitter):
    """`V2xLayer._draw` (scalar draws for one receiver, rows for several) gives the arrivals
    that `Channel.deliver` gives message after message, and leaves the generator where it
    leaves it."""
    from types import SimpleNamespace

    from cosim.v2x_layer import V2xLayer, V2xStats
    from v2x.channel import Channel, ChannelSettings

    cs = ChannelSettings(range=120.0, loss=0.3, loss_at_range=0.6, latency_jitter=jitter)
    rng = np.random.default_rng(11)
    sx, sy = rng.uniform(-150, 150, 40), rng.uniform(-150, 150, 40)
    egos = {
        f"e{k}": (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)))
        for k in range(receivers)
    }
    layer = SimpleNamespace(channel=Channel(cs, np.random.default_rng(5)), stats=V2xStats())
    got = V2xLayer._draw(layer, 2.0, sx, sy, egos, list(egos))
    ref_channel = Channel(cs, np.random.default_rng(5))
    pts = np.array(list(egos.values()))
    want = np.array([ref_channel.deliver(2.0, (x, y), pts) for x, y in zip(sx, sy)])
    assert got.shape == want.shape == (40, receivers)
    np.testing.assert_array_equal(got, want)  # NaN where lost, bit for bit elsewhere
    assert np.isfinite(got).any() and np.isnan(got).any()
    assert layer.channel.rng.bit_generator.state == ref_channel.rng.bit_generator.state


def test_near_areas_is_an_exact_prefilter_of_the_occupancy():
    """Observing only the road users the raster keeps records the same intervals as observing
    every road user (random cars, buses and walkers over urban-vru's conflict areas)."""
    from cosim.area_filter import NearAreas
    from cosim.criticality import Occupancy, conflict_areas
    from cosim.geometry import bounding_radius, rectangles
    from cosim.scenario import load_scenario
    from hdmap.network import RoadNetwork

    areas = conflict_areas(RoadNetwork.from_file(load_scenario("urban-vru").net_file))
    assert len(areas) > 5
    near = NearAreas(g for _, g in areas)
    full, part = Occupancy(list(areas)), Occupancy(list(areas))
    rng = np.random.default_rng(5)
    x0, y0, x1, y1 = np.array([g.bounds for _, g in areas]).T
    n = 400
    x = rng.uniform(x0.min() - 40, x1.max() + 40, n)
    y = rng.uniform(y0.min() - 40, y1.max() + 40, n)
    ids = [f"v{i}" for i in range(n)]
    kept = 0
    for k in range(60):
        t = round(k * 0.05, 9)
        x, y = x + rng.normal(0, 1.0, n), y + rng.normal(0, 1.0, n)
        h = rng.uniform(-np.pi, np.pi, n)
        length = rng.choice([0.5, 4.5, 12.0, 18.0], n)
        width = np.where(length < 1, 0.5, 2.5)
        full.observe(t, ids, rectangles(x, y, h, length, width))
        sel = np.flatnonzero(near(x, y, bounding_radius(length, width)))
        kept += len(sel)
        part.observe(
            t, [ids[i] for i in sel], rectangles(x[sel], y[sel], h[sel], length[sel], width[sel])
        )
    assert full.intervals and list(full.intervals.items()) == list(part.intervals.items())
    assert kept < 0.8 * 60 * n  # it does filter


def _random_cam(rng, with_lf: bool):
    from v2x.messages import Cam, CamLowFrequency, DriveDirection, PathPoint, PlatoonRole

    def val(lo, hi):
        r = rng.random()
        if r < 0.03:
            return math.nan
        if r < 0.06:
            return hi * 10.0  # beyond the element's range: saturates
        if r < 0.09:
            return lo * 10.0 - 1.0
        return float(rng.uniform(lo, hi))

    lf = None
    if with_lf:
        k = int(rng.integers(0, 41))
        pts = tuple(
            PathPoint(dx=float(dx), dy=float(dy), dt=float(dt))
            for dx, dy, dt in zip(
                rng.normal(0, 30, k) * rng.choice([1, 100], k),
                rng.normal(0, 30, k),
                np.sort(rng.uniform(0.01, 40, k)),
            )
        )
        lf = CamLowFrequency(
            path_history=pts, platoon_role=list(PlatoonRole)[int(rng.integers(0, len(PlatoonRole)))]
        )
    return Cam(
        station_id=int(rng.integers(0, 2**32)),
        station_type=StationType.PASSENGER_CAR,
        generation_time=float(rng.uniform(0, 1e4)),
        x=float(rng.uniform(-1e4, 1e4)),
        y=float(rng.uniform(-1e4, 1e4)),
        latitude=val(-90, 90) if rng.random() < 0.5 else float(rng.uniform(40, 60)),
        longitude=val(-180, 180),
        heading=val(-10, 10),
        speed=val(0, 200),
        drive_direction=DriveDirection(int(rng.integers(0, 2))),
        length=val(0, 50),
        width=val(0, 5),
        longitudinal_acceleration=val(-20, 20),
        curvature=val(-1, 1),
        yaw_rate=val(-5, 5),
        low_frequency=lf,
    )


def test_quantize_cam_is_the_codecs_quantize():
    """The fused quantiser gives what the wire round trip gives (or the same error)."""
    from v2x.codec import CodecError, quantize
    from v2x.codec_convert import quantize_cam
    from v2x.messages import PathPoint

    rng = np.random.default_rng(11)
    same = errors = 0
    for i in range(3000):
        cam = _random_cam(rng, with_lf=i % 3 != 0)
        try:
            want = quantize(cam)
        except CodecError as exc:
            with pytest.raises(CodecError) as got:
                quantize_cam(cam)
            assert type(got.value) is type(exc)
            errors += 1
            continue
        got = quantize_cam(cam)
        # NaN != NaN: compare the reprs (every float spelled exactly)
        assert repr(got) == repr(want)
        lf = cam.low_frequency
        if lf is not None:  # the path history given as (dx, dy, dt) tuples (the fleet's way)
            bare = dataclasses.replace(cam, low_frequency=dataclasses.replace(lf, path_history=()))
            path = [(p.dx, p.dy, p.dt) for p in lf.path_history]
            assert repr(quantize_cam(bare, path)) == repr(want)
        same += 1
    assert same == 3000 and errors == 0
    with pytest.raises(ValueError, match="without a low-frequency container"):
        quantize_cam(_random_cam(rng, with_lf=False), [(0.0, 0.0, 0.1)])
    cam = _random_cam(rng, with_lf=True)
    lf = cam.low_frequency
    for bad in (
        dataclasses.replace(cam, station_id=2**32),
        dataclasses.replace(cam, generation_time=math.nan),
        dataclasses.replace(lf, path_history=lf.path_history[:1] * 41),
        dataclasses.replace(lf, path_history=(PathPoint(dx=math.nan, dy=0.0, dt=1.0),)),
    ):
        if not isinstance(bad, type(cam)):
            bad = dataclasses.replace(cam, low_frequency=bad)
        with pytest.raises(CodecError):
            quantize(bad)
        with pytest.raises(CodecError):
            quantize_cam(bad)


@pytest.mark.sumo
def test_snapshot_columns_are_the_per_actor_snapshot():
    """urban-vru (cars, cyclists, walkers; an ego placed by moveToXY, then taken out): every
    step's snapshot from columns equals the per-actor one, bit for bit, and the state read by
    getters (the world's way) is the one read by subscription (the test subscribes every road
    user itself): the same ids in the same order, the same values.

    In a child process: with libsumo 1.28, a simulation with walkers and a moveToXY ego, closed,
    makes the next moveToXY simulation of the same process crash in simulationStep (measured:
    urban-vru then urban-vru or wet-evasion, exit 139), and this test's worker would take its
    next module's tests down with it. The batch runs each variant in its own process anyway."""
    done = subprocess.run(
        [sys.executable, __file__, "snapshot"], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip() == "snapshots equal", done.stdout


def _compare_snapshots() -> None:
    from cosim.scenario import load_scenario
    from cosim.world import SumoWorld

    scen = load_scenario("urban-vru")
    ego = scen.egos[0]
    fields = ("x", "y", "heading", "speed", "accel", "length", "width", "is_vru")
    with SumoWorld(scen.net_file, scen.route_files, scen.additional_files, seed=3) as w:
        assert not w._subscribed  # libsumo: the world reads by getters
        s = w.sumo
        c = s.constants
        wanted = (c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED, c.VAR_ACCELERATION)
        w.add_ego(ego.id, ego.route, scen.vehicle)
        kinds = set()
        removed = False
        for k in range(400):
            w.step()
            for vid in s.simulation.getDepartedIDList():
                s.vehicle.subscribe(vid, wanted)
            for pid in s.simulation.getDepartedPersonIDList():
                s.person.subscribe(pid, wanted[:3])
            if k == 300 and ego.id in w.snapshot().ego_front:
                s.vehicle.unsubscribe(ego.id)  # this test's subscription (SUMO fails on it)
                w.remove_ego(ego.id)  # in neither state from now on
                removed = True
            got, want = w.read_state(subscribed=False), w.read_state(subscribed=True)
            assert got == want, k
            a, b = w.snapshot(), w.snapshot_per_actor()
            assert a.actors.ids == b.actors.ids and a.actors.cls == b.actors.cls
            for f in fields:
                assert np.array_equal(getattr(a.actors, f), getattr(b.actors, f)), (k, f)
            assert a.ego_front == b.ego_front and a.t == b.t
            assert len(set(a.actors.uid.tolist())) == len(a.actors.ids)
            kinds |= set(a.actors.cls)
            if ego.id in a.ego_front:
                fx, fy = a.ego_front[ego.id]
                w.move_ego(ego.id, fx + 0.4, fy, 0.0, 8.0)
    assert len(kinds) >= 2  # vehicles and VRUs were compared
    assert removed and ego.id not in a.actors.ids
    print("snapshots equal")


if __name__ == "__main__" and sys.argv[1:] == ["snapshot"]:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    _compare_snapshots()
