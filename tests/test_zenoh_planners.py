"""Planners over real Zenoh sessions on 127.0.0.1 (free ports, multicast scouting off)."""

import contextlib
import os
import signal
import threading
import time

import numpy as np
import pandas as pd
import pytest
from test_lane_follow import request as make_request

from cosim.loop import CoSimulation
from cosim.recorder import NONDETERMINISTIC_COLUMNS
from cosim.remote_planners import PlannerStartError, remote_planners
from cosim.scenario import custom_scenario, load_scenario
from cosim.zenoh_link import ZenohPlannerLink
from planners.lane_follow import LaneFollowPlanner
from planners.server import PlannerServer
from v2x.codec import encode
from v2x.plan import PlanRequest, Trajectory
from v2x.transport import (
    Keys,
    LivelinessMonitor,
    TransportError,
    ZenohSettings,
    free_tcp_endpoint,
    open_session,
)

pytestmark = [pytest.mark.usefixtures("planner_startup_guard"), pytest.mark.zenoh]

LOCKSTEP = 120.0
"""Deadline of the exact-log comparisons [s]: lockstep waits for every answer, so a loaded
machine cannot turn a slow answer into a fallback that changes the log."""


@pytest.fixture
def pair():
    """Two peer sessions: the co-simulator's (listening) and a planner's (connecting)."""
    ep = free_tcp_endpoint()
    a = open_session(ZenohSettings(listen=(ep,)))
    b = open_session(ZenohSettings(connect=(ep,)))
    yield a, b
    b.close()
    a.close()


@contextlib.contextmanager
def serving(pair, run: str, planner, deadline: float):
    """A PlannerServer for ego EGO on the planner session (in a thread), and the co-simulator's
    link to it once its liveliness token is seen."""
    cosim_session, planner_session = pair
    keys = Keys(run)
    server = PlannerServer(planner_session, keys, "EGO", planner)
    thread = threading.Thread(target=server.serve, daemon=True)
    thread.start()
    monitor = LivelinessMonitor(cosim_session, keys)
    try:
        assert not monitor.wait_for(["EGO"], timeout=5.0)
        link = ZenohPlannerLink(cosim_session, keys, "EGO", monitor, deadline=deadline)
        yield server, link, monitor, cosim_session, keys
        link.close()
    finally:
        server.stop()
        thread.join(timeout=2.0)
        monitor.close()
        server.close()


@pytest.fixture
def served(pair):
    # generous: these tests check what arrives, not how fast (a loaded CI machine is slow)
    with serving(pair, "test", LaneFollowPlanner(), deadline=10.0) as parts:
        yield parts


def test_the_server_reports_the_whole_plan_time(pair):
    """The answer's solve_time is the server's planner time (decoding to plan() returned), not
    the planner's own partial figure: it covers the planner's whole body (ordering, no duration)."""
    from test_planner_time import Reporting

    planner = Reporting()
    with serving(pair, "ptime", planner, deadline=60.0) as (server, link, *_):
        traj = link.request(make_request())
    assert traj is not None and traj.solve_time != 1e-9
    assert planner.body[0] <= traj.solve_time


class _Gated(LaneFollowPlanner):
    """A lane-follow planner whose plan() waits until the test opens its gate."""

    def __init__(self) -> None:
        super().__init__()
        self.gate, self.entered = threading.Event(), threading.Event()

    def plan(self, req):
        self.entered.set()
        self.gate.wait()
        return super().plan(req)


def test_lockstep_waits_for_an_answer_longer_than_a_second(pair):
    """The default lockstep deadline is a hang guard: an answer that takes 1.5 s (longer than the
    old 1 s default) is awaited and used, not a missed answer."""
    from cosim.zenoh_link import LOCKSTEP_DEADLINE

    planner = _Gated()
    with serving(pair, "slow", planner, deadline=LOCKSTEP_DEADLINE) as (_, link, *_):
        opener = threading.Timer(1.5, planner.gate.set)
        opener.start()
        traj = link.request(make_request())
        opener.join()
    assert isinstance(traj, Trajectory)
    assert link.stats.deadline_misses == 0 and link.stats.answered == 1


def test_a_planner_lost_while_its_answer_is_awaited_is_given_up(pair):
    """Liveliness is watched while an answer is awaited: a planner whose token goes away during
    plan() is reported down (planner-down), not waited for until the 60 s deadline."""
    planner = _Gated()
    with serving(pair, "lost", planner, deadline=60.0) as (server, link, *_):
        link.submit(make_request())
        assert planner.entered.wait(10.0)
        server._token.undeclare()  # what the planner process's death does to its token
        traj = link.result(make_request())
        planner.gate.set()
    assert traj is None and link.failure_kind == "planner-down"
    assert link.stats.deadline_misses == 0 and link.stats.planner_down == 1


def test_request_trajectory_round_trip(served):
    server, link, *_ = served
    for seq in range(5):
        req = make_request()
        req = PlanRequest(**{**req.__dict__, "seq": seq})
        traj = link.request(req)
        assert isinstance(traj, Trajectory) and traj.seq == seq
        local = LaneFollowPlanner().plan(req)
        assert np.array_equal(traj.x, local.x) and np.array_equal(traj.speed, local.speed)
    assert link.stats.answered == 5 and link.stats.deadline_misses == 0
    assert server.stats.answered == 5 and server.stats.dropped_malformed == 0


def test_garbage_and_unknown_versions_are_dropped_and_counted(served):
    server, link, monitor, session, keys = served
    pub = session.declare_publisher(keys.request("EGO"))
    pub.put(b"\x00\x01garbage")
    pub.put(b"")
    pub.put(encode(make_request())[:-7])  # truncated
    deadline = time.monotonic() + 3.0
    while server.stats.dropped_malformed < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert server.stats.dropped_malformed == 3
    assert server.stats.answered == 0
    # still serving
    assert link.request(make_request()) is not None
    pub.undeclare()


def test_liveliness_sees_a_planner_go(pair):
    a, b = pair
    keys = Keys("live")
    mon = LivelinessMonitor(a, keys)
    token = b.liveliness().declare_token(keys.planner("P1"))
    assert not mon.wait_for(["P1"], timeout=3.0)
    token.undeclare()
    end = time.monotonic() + 3.0
    while mon.alive("P1") and time.monotonic() < end:
        time.sleep(0.01)
    assert not mon.alive("P1")
    mon.close()


def test_bad_endpoint_and_run_id():
    with pytest.raises(TransportError, match="malformed Zenoh endpoint"):
        ZenohSettings(connect=("localhost:7447",))
    with pytest.raises(TransportError, match="key-expression chunk"):
        Keys("a/b")


def straight_scenario(duration=10.0):
    base = load_scenario("wet-evasion")
    return custom_scenario(base.net_file, base.egos[0].route, duration=duration, target_speed=8.3)


@pytest.mark.slow
@pytest.mark.sumo
def test_process_planners_give_the_same_log_as_in_process(tmp_path):
    scen = straight_scenario(8.0)
    local = CoSimulation(scen).run().log.drop(columns=list(NONDETERMINISTIC_COLUMNS))
    with remote_planners(scen, "same-log", tmp_path, deadline=LOCKSTEP) as (factory, *_):
        remote = CoSimulation(scen, link_factory=factory, run_id="same-log").run()
    remote_log = remote.log.drop(columns=list(NONDETERMINISTIC_COLUMNS))
    pd.testing.assert_frame_equal(local, remote_log, check_exact=True)
    assert not [e for e in remote.events if e.kind == "invalid-trajectory"]


def run_with_signal(tmp_path, sig, at, deadline, duration=12.0):
    scen = straight_scenario(duration)
    with remote_planners(scen, f"sig{sig}", tmp_path, deadline=deadline) as (factory, _, _, procs):
        proc = procs.procs["EGO"]
        sent = []

        def progress(t):
            if t >= at and not sent:
                os.kill(proc.pid, sig)
                sent.append(t)

        result = CoSimulation(scen, link_factory=factory, run_id=f"sig{sig}").run(progress=progress)
    assert proc.poll() is not None  # stopped and reaped
    return result


@pytest.mark.slow
@pytest.mark.sumo
def test_sigkill_planner_is_detected_and_the_ego_stops(tmp_path):
    # the last valid trajectory (6 s) is followed, then a 2.4 m/s^2 stop (3.5 s from 8.3 m/s)
    res = run_with_signal(tmp_path, signal.SIGKILL, at=4.0, deadline=1.0, duration=15.0)
    assert any(e.kind == "fallback-last-valid" for e in res.events)
    down = [e.detail for e in res.events if e.kind == "planner-down"]
    assert down and all("planner down" in p for p in down)
    assert not [e for e in res.events if e.kind == "invalid-trajectory"]
    assert any(e.kind == "fallback-stop" for e in res.events)
    assert res.log["speed"].iloc[-1] == pytest.approx(0.0, abs=1e-6)
    assert not [e for e in res.events if e.kind.startswith("collision")]


@pytest.mark.slow
@pytest.mark.sumo
def test_sigstop_planner_trips_the_deadline(tmp_path):
    res = run_with_signal(tmp_path, signal.SIGSTOP, at=4.0, deadline=0.1, duration=15.0)
    # a stopped process keeps its socket open: the deadline catches it at once (missed
    # answers), liveliness only when the link lease (~10 s) expires (cycles with it down);
    # neither is an invalid trajectory, and metrics.json counts each by its own name
    from cosim.metrics import run_metrics

    missed = [e for e in res.events if e.kind == "missed-answer"]
    down = [e for e in res.events if e.kind == "planner-down"]
    assert missed and all("deadline" in e.detail for e in missed)
    assert all(e.t > missed[0].t for e in down)
    assert not [e for e in res.events if e.kind == "invalid-trajectory"]
    m = run_metrics(res)["egos"]["EGO"]
    assert m["invalid_trajectories"] == 0
    assert m["missed_answers"] == len(missed) == res.links["EGO"]["deadline_misses"]
    assert m["planner_down_cycles"] == len(down) == res.links["EGO"]["planner_down"]
    assert any(e.kind == "fallback-stop" for e in res.events)
    assert res.log["speed"].iloc[-1] == pytest.approx(0.0, abs=1e-6)


def test_a_planner_that_never_comes_up_is_reported(tmp_path):
    scen = straight_scenario(2.0)
    with pytest.raises(PlannerStartError, match="EGO"):
        with remote_planners(scen, "nobody", tmp_path, attach=True, startup_timeout=0.5):
            pass


class Slow(LaneFollowPlanner):
    def plan(self, req):
        time.sleep(0.25)
        return super().plan(req)


@pytest.mark.slow
def test_a_late_answer_is_a_deadline_miss_and_a_stale_one_is_ignored(pair):
    with serving(pair, "slow", Slow(), deadline=0.1) as (server, link, *_):
        req0 = make_request()
        assert link.request(req0) is None and "deadline" in link.last_error
        # the order of events, not a time: the late answer to seq 0 is out before seq 1 goes
        while server.stats.answered < 1:
            time.sleep(0.01)
        link.deadline = 60.0  # an answer is taken as soon as it arrives
        req1 = PlanRequest(**{**req0.__dict__, "seq": 1})
        traj = link.request(req1)
        assert traj is not None and traj.seq == 1
        assert link.stats.deadline_misses == 1 and link.stats.stale_answers == 1


def test_unknown_wire_version_is_rejected_with_a_log_line(served, caplog):
    server, link, monitor, session, keys = served
    from v2x.transport import ENCODINGS

    payload = encode(make_request(), "json").replace(b'"version":1', b'"version":99', 1)
    pub = session.declare_publisher(keys.request("EGO"))
    with caplog.at_level("WARNING", logger="planners.server"):
        pub.put(payload, encoding=ENCODINGS["json"])
        end = time.monotonic() + 3.0
        while server.stats.rejected_version < 1 and time.monotonic() < end:
            time.sleep(0.01)
    assert server.stats.rejected_version == 1 and server.stats.answered == 0
    assert any("version 99" in r.getMessage() for r in caplog.records)
    pub.undeclare()


@pytest.mark.slow
@pytest.mark.sumo
def test_attach_waits_for_a_planner_started_elsewhere(tmp_path):
    import subprocess
    import sys

    scen = straight_scenario(4.0)
    ep = free_tcp_endpoint()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cosim.cli",
            "planner",
            "serve",
            "--planner",
            "lane-follow",
            "--ego",
            "EGO",
            "--run",
            "attached",
            "--connect",
            ep,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        with remote_planners(
            scen,
            "attached",
            tmp_path,
            attach=True,
            zenoh_settings=ZenohSettings(listen=(ep,)),
            startup_timeout=30.0,
        ) as (factory, *_):
            res = CoSimulation(scen, link_factory=factory, run_id="attached").run()
        assert not [e for e in res.events if e.kind == "invalid-trajectory"]
        assert res.links["EGO"]["answered"] == res.links["EGO"]["requests"] > 30
    finally:
        proc.terminate()
        proc.wait(5)


@pytest.mark.slow
@pytest.mark.sumo
def test_realtime_mode_is_paced_to_the_wall_clock(tmp_path):
    """Ordering and counts, no duration asserted: in realtime mode no step ends before its
    simulated time has passed on the wall clock (the loop sleeps until then, however loaded the
    machine), every request is answered or counted as a miss against the planner period, and
    each miss is an event the ego answered with a fallback."""
    scen = straight_scenario(3.0)
    ticks = []
    with remote_planners(scen, "rt", tmp_path, deadline=scen.sim.planner_period) as (factory, *_):
        start = time.perf_counter()
        res = CoSimulation(scen, link_factory=factory, run_id="rt", sync="realtime").run(
            progress=lambda t: ticks.append((t, time.perf_counter() - start))
        )
    assert len(ticks) == round(3.0 / scen.sim.step_length)
    assert all(wall >= t for t, wall in ticks)  # never ahead of the wall clock
    link = res.links["EGO"]
    assert link["requests"] == link["answered"] + link["deadline_misses"] > 0
    missed = [e for e in res.events if e.kind == "missed-answer"]
    assert len(missed) == link["deadline_misses"]
    assert not [e for e in res.events if e.kind == "invalid-trajectory"]


@pytest.mark.slow
@pytest.mark.sumo
def test_v2x_consuming_planners_give_the_same_log_across_the_transport(tmp_path):
    """The platoon followers plan on received CAMs: in-process or behind Zenoh, the same log."""
    scen = load_scenario("roundabout-platoon").with_overrides(duration=20.0)
    local = CoSimulation(scen).run().log.drop(columns=list(NONDETERMINISTIC_COLUMNS))
    with remote_planners(scen, "platoon-same", tmp_path, deadline=LOCKSTEP) as (factory, *_):
        remote = CoSimulation(scen, link_factory=factory, run_id="platoon-same").run()
    pd.testing.assert_frame_equal(
        local, remote.log.drop(columns=list(NONDETERMINISTIC_COLUMNS)), check_exact=True
    )
