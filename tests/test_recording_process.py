"""The process recorder (cosim.recording.process): the same messages as the in-thread recorder,
its failures (a child that dies, a full disk, a hang at close, bad input before the run), no
child left behind, and the live server served from the child."""

import dataclasses
import json
import os
import re
import resource
import signal
import socket
import subprocess

import pytest
from live_helpers import check_channels, watch_live
from mcap.reader import make_reader

from cosim.recording import (
    MCAP_NAME,
    LiveServerError,
    ProcessRecorder,
    RecordingError,
    RunRecorder,
)
from cosim.recording import process as process_module

_SOLVE_TIME = re.compile(rb'"solve_time":[-+0-9.eE]+')
_SOLVER_TIMES = re.compile(rb'"solver_times":\[[-+0-9.eE,]*\]')


def _content(path):
    """The channels (topic -> schema name, schema encoding, schema data, message encoding,
    metadata) and every message in file order (topic, log time, bytes; a trajectory's
    `solve_time` and its cycle's `solver_times`, the planner's wall clock, blanked)."""
    with path.open("rb") as f:
        reader = make_reader(f)
        channels, messages = {}, []
        for schema, ch, m in reader.iter_messages(log_time_order=False):
            channels[ch.topic] = (
                schema.name if schema else None,
                schema.encoding if schema else None,
                schema.data if schema else None,
                ch.message_encoding,
                dict(ch.metadata),
            )
            data = m.data
            if ch.topic.endswith("/trajectory"):
                data = _SOLVE_TIME.sub(b'"solve_time":0', data)
                data = _SOLVER_TIMES.sub(b'"solver_times":[]', data)
            messages.append((ch.topic, m.log_time, data))
    return channels, messages


def _record(scen, recorder, path):
    from cosim.loop import CoSimulation

    rec = recorder(path, info={"scenario": scen.name})
    sim = CoSimulation(scen, observer=rec, run_id="same")
    rec.project = sim.v2x.project
    sim.run()
    rec.close()
    assert rec.failure is None
    return rec


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("name", ["roundabout-platoon", "urban-vru", "roadworks"])
def test_the_process_recorder_writes_the_in_thread_recorders_messages(tmp_path, name):
    """The same run recorded in this thread and in a child process: the same channels with the
    same schemas, and every message the same (topic, log time, bytes), in the same order."""
    from cosim.scenario import load_scenario

    scen = load_scenario(name).with_overrides(duration=4.0)
    a = _record(scen, RunRecorder, tmp_path / "thread.mcap")
    b = _record(scen, ProcessRecorder, tmp_path / "process.mcap")
    ca, ma = _content(tmp_path / "thread.mcap")
    cb, mb = _content(tmp_path / "process.mcap")
    assert ca == cb
    assert len(ma) == len(mb) > 100
    bad = [(x[0], x[1]) for x, y in zip(ma, mb) if x != y]
    assert not bad, bad[:5]
    assert a.counts == b.counts
    kinds = {t.split("/")[2] for t in ca if t.startswith("/v2x/")}
    assert "cam" in kinds
    assert {
        "roundabout-platoon": {"cam"},
        "urban-vru": {"cam", "cpm"},
        "roadworks": {"cam", "denm"},
    }[name] <= kinds
    assert b.child_cpu is not None and b.child_cpu > 0.0


class _Spawned:
    """The children ProcessRecorder starts (subprocess.Popen wrapped)."""

    def __init__(self, monkeypatch) -> None:
        self.procs = []
        real = subprocess.Popen
        spawned = self

        class Popen(real):
            def __init__(self, *args, **kwargs):
                super().__init__(*args, **kwargs)
                spawned.procs.append(self)

        monkeypatch.setattr(process_module.subprocess, "Popen", Popen)

    def all_reaped(self) -> bool:
        """Each child has exited and been waited for (no zombie: its pid is gone)."""
        for p in self.procs:
            if p.returncode is None:
                return False
            try:
                os.kill(p.pid, 0)
            except ProcessLookupError:
                continue
            return False
        return True


def _run_with(tmp_path, monkeypatch, at_step, duration=2.0):
    """roundabout-platoon through run_scenario, recorded in a child; `at_step(rec, t)` is
    called before each step's hook."""
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario

    real = ProcessRecorder.step

    def step(self, t, snap, active):
        at_step(self, t)
        return real(self, t, snap, active)

    monkeypatch.setattr(ProcessRecorder, "step", step)
    scen = load_scenario("roundabout-platoon").with_overrides(duration=duration)
    return run_scenario(scen, tmp_path, planners="in-process", mcap=True)


def _artefact_failed(result):
    return [e for e in result.events if e.kind == "artefact-failed"]


@pytest.mark.slow
@pytest.mark.sumo
def test_a_child_that_dies_mid_run_costs_no_run(tmp_path, monkeypatch):
    """The recording process killed at t = 1 s: the recording stops, its file is removed, the
    run goes on to its end with an artefact-failed event, and the child is reaped."""
    spawned = _Spawned(monkeypatch)
    killed = []

    def kill(rec, t):
        if t >= 1.0 and not killed:
            os.kill(rec._proc.pid, signal.SIGKILL)
            killed.append(t)

    run_dir, result, _ = _run_with(tmp_path, monkeypatch, kill)
    assert killed and result.t_end == pytest.approx(2.0)
    assert not (run_dir / MCAP_NAME).exists() and (run_dir / "log.parquet").is_file()
    (failed,) = _artefact_failed(result)
    assert "run.mcap" in failed.detail and "recording process died" in failed.detail
    assert str(-signal.SIGKILL) in failed.detail
    assert json.loads((run_dir / "settings.json").read_text())["mcap"] is False
    assert len(spawned.procs) == 1 and spawned.all_reaped()


@pytest.mark.slow
@pytest.mark.sumo
def test_a_full_disk_in_the_child_costs_no_run(tmp_path, monkeypatch):
    """The child may write no more than 64 kB (RLIMIT_FSIZE: its writes fail as on a full
    disk): the recording fails, the unfinished file is removed, the run goes on."""
    spawned = _Spawned(monkeypatch)
    limited = []

    def limit(rec, t):
        if not limited:
            resource.prlimit(rec._proc.pid, resource.RLIMIT_FSIZE, (65536, 65536))
            limited.append(t)

    run_dir, result, _ = _run_with(tmp_path, monkeypatch, limit, duration=4.0)
    assert result.t_end == pytest.approx(4.0)
    assert not (run_dir / MCAP_NAME).exists()
    (failed,) = _artefact_failed(result)
    assert "run.mcap" in failed.detail and "MCAP error" in failed.detail, failed.detail
    assert len(spawned.procs) == 1 and spawned.all_reaped()


@pytest.mark.slow
@pytest.mark.sumo
def test_a_child_that_hangs_at_close_is_killed_and_its_file_removed(tmp_path, monkeypatch):
    """A child stopped (SIGSTOP) before the close: `close` waits `close_timeout`, kills it,
    removes the unfinished file and says why."""
    from cosim.loop import CoSimulation
    from cosim.scenario import load_scenario

    spawned = _Spawned(monkeypatch)
    scen = load_scenario("roundabout-platoon").with_overrides(duration=1.0)
    path = tmp_path / MCAP_NAME
    rec = ProcessRecorder(path)
    rec.close_timeout = 1.0
    sim = CoSimulation(scen, observer=rec)
    rec.project = sim.v2x.project
    sim.run()
    os.kill(rec._proc.pid, signal.SIGSTOP)
    rec.close()
    assert rec.failure is not None and "did not finish the file in 1 s" in rec.failure
    assert not path.exists()
    assert spawned.all_reaped()


def test_bad_input_fails_when_the_recorder_is_made(tmp_path, monkeypatch):
    """An unwritable path, an existing file (left as it was) and a port in use are typed errors
    of the constructor, before any simulation; each child is reaped."""
    spawned = _Spawned(monkeypatch)
    with pytest.raises(RecordingError, match="cannot write the recording"):
        ProcessRecorder(tmp_path / "no" / "such" / MCAP_NAME)
    there = tmp_path / MCAP_NAME
    there.write_bytes(b"someone's")
    with pytest.raises(RecordingError, match="cannot write the recording"):
        ProcessRecorder(there)
    assert there.read_bytes() == b"someone's"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(
            LiveServerError, match=f"cannot serve Foxglove on 127.0.0.1:{port}: in use"
        ):
            ProcessRecorder(None, live=("127.0.0.1", port))
    assert len(spawned.procs) == 3 and spawned.all_reaped()


def test_a_recorder_closed_without_a_run_leaves_an_empty_recording_and_no_child(
    tmp_path, monkeypatch
):
    """Made and closed at once (a run that fails before it starts): a valid file, no child."""
    spawned = _Spawned(monkeypatch)
    with ProcessRecorder(tmp_path / MCAP_NAME) as rec:
        pass
    assert rec.failure is None and rec.counts == {}
    _, messages = _content(tmp_path / MCAP_NAME)
    assert messages == []
    with pytest.raises(RuntimeError):
        with ProcessRecorder(tmp_path / "b.mcap"):
            raise RuntimeError("the run failed")
    assert not (tmp_path / "b.mcap").exists()  # not kept: the run failed
    assert len(spawned.procs) == 2 and spawned.all_reaped()


@pytest.mark.sumo
@pytest.mark.slow
def test_the_live_server_served_by_the_child_advertises_and_sends():
    """A Foxglove WebSocket client connected to the child's server before the run gets the
    channel advertisements and the messages, the map again on its late subscription."""
    from websockets.sync.client import connect

    from cosim.loop import CoSimulation
    from cosim.scenario import load_scenario

    scen = load_scenario("roundabout-platoon")
    scen = dataclasses.replace(
        scen.with_overrides(duration=3.0),
        sim=dataclasses.replace(scen.sim, end_when_egos_done=False),
    )
    rec = ProcessRecorder(None, live=("127.0.0.1", 0))
    assert rec.port
    protocols = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
    with connect(f"ws://127.0.0.1:{rec.port}", subprotocols=protocols) as ws, rec:
        assert ws.subprotocol in protocols
        assert json.loads(ws.recv(timeout=10))["op"] == "serverInfo"
        sim = CoSimulation(scen, observer=rec, sync="realtime")  # 3 s of wall time
        rec.project = sim.v2x.project
        channels, got, channel_of = watch_live(ws, sim)
    assert rec.failure is None
    check_channels(channels, got, channel_of)
