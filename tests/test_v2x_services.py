"""CAM, CPM and DENM generation rules against their closed forms (EN 302 637-2, TS 103 324,
EN 302 637-3)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from v2x.cam_service import CamService, CamSettings, StationState
from v2x.cpm_service import CpmService, CpmSettings, Detection
from v2x.denm_service import DenmService
from v2x.messages import CauseCode, PlatoonRole, SensorInfo, SensorType, StationType, Termination
from v2x.plan import ObjectClass

DT = 0.05
"""Simulation step [s]."""


def steps(duration: float, dt: float = DT):
    """Step times [0, duration) [s]."""
    return [k * dt for k in range(int(round(duration / dt)))]


def run_cam(state_at, duration: float, service: CamService | None = None):
    svc = service or CamService(7, StationType.PASSENGER_CAR)
    return [c for c in (svc.update(state_at(t)) for t in steps(duration)) if c is not None]


def straight(v: float, a: float = 0.0):
    """Driving east from the origin at speed v [m/s] with acceleration a [m/s^2]."""
    return lambda t: StationState(
        t=t,
        x=v * t + 0.5 * a * t * t,
        y=0.0,
        latitude=0.0,
        longitude=0.0,
        heading=0.0,
        speed=v + a * t,
        accel=a,
    )


def circle(r: float, v: float):
    """Counter-clockwise on a circle of radius r [m] around the origin at speed v [m/s]."""
    w = v / r

    def state(t):
        phi = w * t
        return StationState(
            t=t,
            x=r * math.cos(phi),
            y=r * math.sin(phi),
            latitude=0.0,
            longitude=0.0,
            heading=phi + math.pi / 2,
            speed=v,
            yaw_rate=w,
            curvature=1.0 / r,
        )

    return state


def intervals(cams):
    return [b.generation_time - a.generation_time for a, b in zip(cams, cams[1:])]


def next_check(threshold_time: float, t_check: float = 0.1) -> float:
    """First check time strictly after a threshold is crossed at threshold_time [s]."""
    return t_check * (math.floor(threshold_time / t_check) + 1)


# -- CAM ----------------------------------------------------------------------------------------
def test_constant_speed_straight_is_1hz():
    cams = run_cam(straight(3.0), 20.0)  # 3 m per second: below the 4 m rule
    assert len(cams) == 20
    assert [c.generation_time for c in cams] == pytest.approx(list(range(20)))


def test_stationary_is_1hz():
    cams = run_cam(straight(0.0), 20.0)
    assert len(cams) == 20


@pytest.mark.parametrize("v", [13.89, 6.0, 30.0])
def test_position_rule_period(v):
    period = next_check(4.0 / v)  # 13.89 m/s: 0.288 s -> 0.3 s
    cams = run_cam(straight(v), 20.0)
    assert intervals(cams) == pytest.approx([period] * (len(cams) - 1))
    assert len(cams) == math.ceil(20.0 / period - 1e-9)
    for a, b in zip(cams, cams[1:]):
        assert b.x - a.x > 4.0


def test_circle_of_roundabout_gives_5hz():
    r, v = 22.0, 8.3
    assert math.radians(4.0) * r / v == pytest.approx(0.185, abs=1e-3)  # time to turn 4 deg
    cams = run_cam(circle(r, v), 20.0)
    assert intervals(cams) == pytest.approx([0.2] * (len(cams) - 1))
    assert len(cams) / 20.0 == pytest.approx(5.0)
    for c in cams[1:]:
        assert c.yaw_rate == pytest.approx(v / r)
        assert c.curvature == pytest.approx(1 / r)


@pytest.mark.parametrize("a", [2.0, 3.0, 0.8, 1.5])
def test_speed_rule_period(a):
    period = next_check(0.5 / a)  # 2 m/s^2: 0.25 s -> 0.3 s
    cams = run_cam(straight(0.0, a), 3.0)
    assert intervals(cams) == pytest.approx([period] * (len(cams) - 1))
    for x, y in zip(cams, cams[1:]):
        assert y.speed - x.speed > 0.5
        assert y.x - x.x < 4.0  # not the position rule
        assert y.longitudinal_acceleration == a


def speed_step(t_jump: float, v0: float = 2.0, v1: float = 3.0):
    def state(t):
        x = v0 * t if t < t_jump else v0 * t_jump + v1 * (t - t_jump)
        return StationState(
            t=t,
            x=x,
            y=0.0,
            latitude=0.0,
            longitude=0.0,
            heading=0.0,
            speed=v0 if t < t_jump else v1,
        )

    return state


def test_dynamics_interval_kept_for_three_cams():
    svc = CamService(1, StationType.PASSENGER_CAR)
    times, t_gen = [], []
    for t in steps(8.0):
        if svc.update(speed_step(3.35)(t)) is not None:
            times.append(t)
            t_gen.append(svc.t_gen_cam)
    assert times == pytest.approx([0, 1, 2, 3, 3.4, 3.8, 4.2, 4.6, 5.6, 6.6, 7.6])
    assert t_gen == pytest.approx([1, 1, 1, 1, 0.4, 0.4, 0.4, 1, 1, 1, 1])


@settings(max_examples=40, deadline=None)
@given(jump=st.integers(min_value=21, max_value=39), n_gen=st.integers(min_value=0, max_value=5))
def test_dynamics_interval_property(jump, n_gen):
    """After a CAM at 1 s, a speed step at `jump` steps triggers a CAM at the next check; its
    interval T is kept for n_gen CAMs, then T_GenCamMax again."""
    t_jump = jump * DT
    svc = CamService(1, StationType.PASSENGER_CAR, CamSettings(n_gen_cam=n_gen))
    cams = run_cam(speed_step(t_jump), 12.0, svc)
    t_trig = next_check(t_jump - 1e-9)
    T = t_trig - 1.0
    expected = [0.0, 1.0, t_trig] + [t_trig + T * k for k in range(1, n_gen + 1)]
    while expected[-1] + 1.0 < 12.0 - 1e-9:
        expected.append(expected[-1] + 1.0)
    assert [c.generation_time for c in cams] == pytest.approx(expected)


def test_low_frequency_container_every_500ms():
    cams = run_cam(circle(22.0, 8.3), 20.0)
    assert cams[0].low_frequency is not None
    t_lf = cams[0].generation_time
    for c in cams[1:]:
        due = c.generation_time - t_lf >= 0.5 - 1e-9
        assert (c.low_frequency is not None) == due
        if due:
            t_lf = c.generation_time
    lf_times = [c.generation_time for c in cams if c.low_frequency is not None]
    assert intervals_of(lf_times) == pytest.approx([0.6] * (len(lf_times) - 1))  # 0.2 s CAMs


def intervals_of(times):
    return [b - a for a, b in zip(times, times[1:])]


def test_low_frequency_in_every_1hz_cam():
    cams = run_cam(straight(2.0), 10.0)
    assert all(c.low_frequency is not None for c in cams)


def test_path_history_straight_newest_first():
    v = 8.3
    cams = run_cam(straight(v), 10.0)
    ph = [c for c in cams if c.low_frequency][-1].low_frequency.path_history
    assert 0 < len(ph) <= 40
    ages = [p.dt for p in ph]
    assert all(a < b for a, b in zip(ages, ages[1:]))
    assert ages[0] > 0.0
    for p in ph:  # the past positions lie on the track behind: dx = -v dt
        assert p.dx == pytest.approx(-v * p.dt)
        assert p.dy == pytest.approx(0.0)
    gaps = [a.dx - b.dx for a, b in zip(ph, ph[1:])]
    assert min(gaps) >= 1.0  # spacing rule: a point per metre travelled (or 2 deg turned)
    assert len(ph) == 40  # 10 s at 8.3 m/s recorded more points than are kept


def test_path_history_on_the_circle():
    r, v = 22.0, 8.3
    cams = run_cam(circle(r, v), 6.0)
    last = [c for c in cams if c.low_frequency][-1]
    for p in last.low_frequency.path_history:
        assert math.hypot(last.x + p.dx, last.y + p.dy) == pytest.approx(r)
        phi = v / r * (last.generation_time - p.dt)
        assert last.x + p.dx == pytest.approx(r * math.cos(phi))


def test_path_history_ages_out():
    cams = run_cam(straight(0.0), 45.0)  # parked: one point at a time
    ages = [
        c.low_frequency.path_history[0].dt if c.low_frequency.path_history else None for c in cams
    ]
    assert ages[0] is None  # the first CAM has no past
    assert ages[1] == pytest.approx(1.0)
    assert ages[40] == pytest.approx(40.0)
    assert ages[41] == pytest.approx(0.95)  # aged out at 40.05 s and recorded anew


def test_platoon_role_in_low_frequency_container():
    svc = CamService(3, StationType.PASSENGER_CAR, role=PlatoonRole.FOLLOWER)
    first = svc.update(straight(1.0)(0.0))
    assert first.low_frequency.platoon_role is PlatoonRole.FOLLOWER
    svc.role = PlatoonRole.NONE
    cams = [svc.update(straight(1.0)(t)) for t in steps(2.0)[1:]]
    assert [c for c in cams if c][0].low_frequency.platoon_role is PlatoonRole.NONE


def test_cam_fields_are_the_state():
    c = CamService(42, StationType.BUS).update(
        StationState(
            t=1.5,
            x=3.0,
            y=4.0,
            latitude=50.1,
            longitude=8.6,
            heading=-0.5,
            speed=-2.0,
            accel=0.3,
            length=12.0,
            width=2.5,
        )
    )
    assert (c.station_id, c.station_type, c.generation_time) == (42, StationType.BUS, 1.5)
    assert c.heading == pytest.approx(2 * math.pi - 0.5)
    assert c.speed == 2.0 and c.drive_direction.name == "BACKWARD"
    assert (c.length, c.width, c.latitude, c.longitude) == (12.0, 2.5, 50.1, 8.6)


def test_cam_settings_rejected():
    with pytest.raises(ValueError, match="t_gen_min"):
        CamSettings(t_gen_min=2.0)
    with pytest.raises(ValueError, match="t_check"):
        CamSettings(t_check=0.2)


# -- CPM ----------------------------------------------------------------------------------------
def det(oid, t, x=0.0, y=0.0, vx=0.0, vy=0.0, heading=0.0, cls=ObjectClass.VEHICLE):
    return Detection(
        object_id=oid,
        t=t,
        x=x,
        y=y,
        vx=vx,
        vy=vy,
        ax=0.0,
        ay=0.0,
        heading=heading,
        length=4.5,
        width=1.8,
        cls=cls,
        pos_cov=(0.04, 0.04, 0.0),
    )


SENSOR = SensorInfo(
    sensor_id=1, sensor_type=SensorType.LIDAR, x=0.0, y=0.0, range=80.0, heading=0.0, fov=math.pi
)


def run_cpm(detections_at, duration, sensors=(), settings=CpmSettings()):
    svc = CpmService(9, StationType.ROAD_SIDE_UNIT, sensors, settings)
    out = []
    for t in steps(duration):
        cpm = svc.update(t, 0.0, 0.0, 50.0, 8.0, 0.0, detections_at(t))
        if cpm is not None:
            out.append(cpm)
    return out


def inclusions(cpms, oid):
    return [c.generation_time for c in cpms if any(o.object_id == oid for o in c.objects)]


def test_stationary_object_every_second_and_no_empty_cpm():
    cpms = run_cpm(lambda t: [det(5, t, 10.0, 2.0)], 10.0)
    assert [c.generation_time for c in cpms] == pytest.approx(list(range(10)))
    assert inclusions(cpms, 5) == pytest.approx(list(range(10)))


@pytest.mark.parametrize("v", [9.0, 15.0, 25.0])
def test_moving_object_each_4m(v):
    period = next_check(4.0 / v)
    cpms = run_cpm(lambda t: [det(1, t, v * t, 0.0, vx=v)], 5.0)
    times = inclusions(cpms, 1)
    assert intervals_of(times) == pytest.approx([period] * (len(times) - 1))
    xs = [c.objects[0].x for c in cpms]
    assert min(intervals_of(xs)) > 4.0


def test_speed_change_includes():
    a = 2.0
    cpms = run_cpm(lambda t: [det(1, t, t * t, 0.0, vx=a * t)], 3.0)
    assert intervals_of(inclusions(cpms, 1)) == pytest.approx([next_check(0.5 / a)] * 9)


def test_heading_change_includes():
    w = 0.3  # [rad/s]: 4 deg in 0.233 s
    cpms = run_cpm(lambda t: [det(1, t, heading=w * t)], 3.0)
    times = inclusions(cpms, 1)
    assert intervals_of(times) == pytest.approx(
        [next_check(math.radians(4) / w)] * (len(times) - 1)
    )


def test_new_object_at_next_event():
    cpms = run_cpm(lambda t: [det(1, t)] + ([det(2, t, 30.0)] if t >= 0.35 - 1e-9 else []), 3.0)
    assert inclusions(cpms, 2) == pytest.approx([0.4, 1.4, 2.4])
    assert inclusions(cpms, 1) == pytest.approx([0.0, 1.0, 2.0])
    assert [c.generation_time for c in cpms] == pytest.approx([0.0, 0.4, 1.0, 1.4, 2.0, 2.4])


@pytest.mark.parametrize("cls", [ObjectClass.PEDESTRIAN, ObjectClass.CYCLIST])
def test_vru_every_500ms_whatever_its_motion(cls):
    v = 10.0  # fast enough for the 4 m rule every 0.5 s, which VRUs do not use
    cpms = run_cpm(lambda t: [det(1, t, v * t, vx=v, cls=cls), det(2, t, 5.0, 5.0, cls=cls)], 3.0)
    assert inclusions(cpms, 1) == pytest.approx([0.5 * k for k in range(6)])
    assert inclusions(cpms, 2) == pytest.approx([0.5 * k for k in range(6)])


def test_vru_grouping_pulls_in_the_next_due():
    def dets(t):
        return [det(1, t, cls=ObjectClass.PEDESTRIAN)] + (
            [det(2, t, 3.0, cls=ObjectClass.PEDESTRIAN)] if t >= 0.1 - 1e-9 else []
        )

    plain = run_cpm(dets, 1.6)
    assert inclusions(plain, 2) == pytest.approx([0.1, 0.6, 1.1])
    grouped = run_cpm(dets, 1.6, settings=CpmSettings(vru_grouping=True))
    assert inclusions(grouped, 1) == pytest.approx([0.0, 0.5, 1.0, 1.5])
    assert inclusions(grouped, 2) == pytest.approx([0.1, 0.5, 1.0, 1.5])


def test_sensor_information_every_second():
    cpms = run_cpm(lambda t: [], 5.0, sensors=(SENSOR,))
    assert [c.generation_time for c in cpms] == pytest.approx([0, 1, 2, 3, 4])
    assert all(c.sensors == (SENSOR,) and c.objects == () for c in cpms)
    moving = run_cpm(lambda t: [det(1, t, 25.0 * t, vx=25.0)], 3.0, sensors=(SENSOR,))
    assert len(moving) == 15  # every 0.2 s for the object
    assert [c.generation_time for c in moving if c.sensors] == pytest.approx([0, 1, 2])


def test_nothing_due_no_cpm():
    assert run_cpm(lambda t: [], 5.0) == []


def test_forgotten_object_is_new_again():
    def dets(t):
        gone = 1.2 - 1e-9 <= t < 2.75 - 1e-9  # undetected for 1.55 s > track_memory
        blink = 0.3 - 1e-9 <= t < 0.6 - 1e-9  # a short miss is not forgotten
        return [] if gone or blink else [det(1, t)]

    cpms = run_cpm(dets, 4.0)
    assert inclusions(cpms, 1) == pytest.approx([0.0, 1.0, 2.8, 3.8])


def test_perceived_object_fields():
    svc = CpmService(9, StationType.PASSENGER_CAR)
    d = Detection(
        object_id=3,
        t=0.98,
        x=1.0,
        y=2.0,
        vx=3.0,
        vy=4.0,
        ax=0.5,
        ay=-0.5,
        heading=0.9,
        length=0.5,
        width=0.6,
        cls=ObjectClass.PEDESTRIAN,
        pos_cov=(0.1, 0.2, 0.01),
    )
    cpm = svc.update(1.0, 5.0, 6.0, 50.0, 8.0, 0.3, [d, d])
    assert (cpm.x, cpm.y, cpm.latitude, cpm.longitude, cpm.heading) == (5.0, 6.0, 50.0, 8.0, 0.3)
    (o,) = cpm.objects  # one per object id
    assert o.measurement_delta_time == pytest.approx(-0.02)
    assert (o.vx, o.vy, o.ax, o.ay, o.heading) == (3.0, 4.0, 0.5, -0.5, 0.9)
    assert o.classification is ObjectClass.PEDESTRIAN and o.pos_cov == (0.1, 0.2, 0.01)


# -- DENM ---------------------------------------------------------------------------------------
def roadworks(svc, t=0.0, validity=10.0):
    return svc.trigger(
        t,
        100.0,
        -1.6,
        50.0,
        8.0,
        CauseCode.ROADWORKS,
        validity_duration=validity,
        closed_lanes=("E0_0",),
        event_extent=60.0,
    )


def test_action_ids_unique_and_increasing():
    svc = DenmService(77)
    denms = [roadworks(svc, t=0.1 * k) for k in range(5)]
    assert [(d.originating_station, d.sequence_number) for d in denms] == [
        (77, k) for k in range(5)
    ]
    assert svc.active == tuple((77, k) for k in range(5))


def test_roadworks_cause_code_3():
    d = roadworks(DenmService(1))
    assert d.cause == 3 and CauseCode.ROADWORKS == 3
    assert d.station_type is StationType.ROAD_SIDE_UNIT
    assert d.termination is Termination.NONE
    assert (d.detection_time, d.reference_time, d.closed_lanes) == (0.0, 0.0, ("E0_0",))


def test_repetition_until_validity():
    svc = DenmService(1, repetition_interval=1.0)
    first = roadworks(svc, validity=10.0)
    reps = [(t, d) for t in steps(12.0)[1:] for d in svc.update(t)]
    assert [t for t, _ in reps] == pytest.approx(
        [1, 2, 3, 4, 5, 6, 7, 8, 9]
    )  # not at expiry (10 s)
    assert all(d == first for _, d in reps)
    assert svc.active == ()


def test_no_repetition_after_termination():
    svc = DenmService(1, repetition_interval=0.5)
    first = roadworks(svc)
    reps = []
    for t in steps(6.0)[1:]:
        reps += [t for _ in svc.update(t)]
        if abs(t - 2.2) < 1e-9:
            end = svc.terminate((1, 0), t)
    assert reps == pytest.approx([0.5, 1.0, 1.5, 2.0])
    assert end.termination is Termination.IS_CANCELLATION
    assert (end.originating_station, end.sequence_number) == (1, 0)
    assert end.reference_time == pytest.approx(2.2) and end.detection_time == first.detection_time
    with pytest.raises(KeyError):
        svc.terminate((1, 0), 3.0)


def test_negation():
    svc = DenmService(1)
    roadworks(svc)
    assert svc.terminate((1, 0), 1.0, negation=True).termination is Termination.IS_NEGATION


def test_update_restarts_repetition():
    svc = DenmService(1, repetition_interval=1.0)
    roadworks(svc, validity=20.0)
    reps = []
    for t in steps(6.0)[1:]:
        reps += [(t, d) for d in svc.update(t)]
        if abs(t - 2.3) < 1e-9:
            upd = svc.update_event((1, 0), t, closed_lanes=("E0_0", "E0_1"), event_extent=80.0)
    assert [t for t, _ in reps] == pytest.approx([1, 2, 3.3, 4.3, 5.3])
    assert all(d == upd for t, d in reps if t > 3)
    assert upd.closed_lanes == ("E0_0", "E0_1") and upd.reference_time == pytest.approx(2.3)
    assert upd.detection_time == 0.0 and upd.sequence_number == 0
    with pytest.raises(ValueError, match="colour"):
        svc.update_event((1, 0), 3.0, colour="red")


def test_expired_event_cannot_be_updated():
    svc = DenmService(1)
    roadworks(svc, validity=2.0)
    with pytest.raises(KeyError):
        svc.update_event((1, 0), 2.5, event_extent=5.0)
