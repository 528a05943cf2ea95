"""The MCAP recording (cosim.recording) read back with the `mcap` reader, the live Foxglove
WebSocket server seen by a protocol client, and the recording's bad input."""

import dataclasses
import json
import socket
import subprocess
import sys
from collections import Counter
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from live_helpers import check_channels, watch_live
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from cosim.observer import RunObserver
from cosim.recording import MCAP_NAME, LiveServer, LiveServerError, RunRecorder, parse_address
from cosim.recording import topics as T


class _Passthrough:
    """mcap decoder factory for the JSON and the planner wire's channels (bytes as they are)."""

    def decoder_for(self, message_encoding, schema):
        return (lambda data: data) if message_encoding in ("json", "msgpack") else None


def _reader(f):
    return make_reader(f, decoder_factories=[DecoderFactory(), _Passthrough()])


def _read(path: Path):
    """(summary, [(channel, message)]) of an MCAP file."""
    with path.open("rb") as f:
        reader = _reader(f)
        summary = reader.get_summary()
        messages = [(ch, m) for _, ch, m in reader.iter_messages()]
    return summary, messages


@pytest.fixture(scope="module")
def process_run(tmp_path_factory):
    """roundabout-platoon for 6 s, its planners in-process, recorded (the default)."""
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario

    scen = load_scenario("roundabout-platoon").with_overrides(duration=6.0)
    return run_scenario(scen, tmp_path_factory.mktemp("rec"), planners="in-process", mcap=True)


@pytest.mark.sumo
@pytest.mark.slow
def test_recording_counts_match_the_runs_own_logs(process_run):
    run_dir, result, metrics = process_run
    summary, messages = _read(run_dir / MCAP_NAME)
    topics = Counter(ch.topic for ch, _ in messages)
    # one channel per topic, and every topic a channel
    assert sorted(ch.topic for ch in summary.channels.values()) == sorted(topics)
    per_kind = Counter()
    for topic, n in topics.items():
        if topic.startswith("/v2x/"):
            per_kind[topic.split("/")[2]] += n
    assert dict(per_kind) == metrics["run"]["v2x"]["sent"]
    unanswered = Counter(e.ego for e in result.events if e.kind == "no-trajectory")
    for ego, agent in result.egos.items():
        requests = agent.seq  # the ego's request sequence number counts its requests
        assert topics[T.plan_request(ego)] == requests > 0
        answered = requests - unanswered[ego]
        assert topics[T.trajectory(ego)] == answered > 0
        assert topics[T.ego_reference(ego)] == requests
    log = result.log
    for ego, rows in log.groupby("ego"):
        assert topics[T.ego_location(ego)] == len(rows)  # one fix per logged step
    assert topics[T.MAP] == 1 and topics[T.RUN_INFO] == 1
    steps = round(result.t_end / 0.05)  # one scene per step planned (the last one is not)
    assert topics[T.EGOS] == topics[T.ROAD_USERS] == steps
    events = json.loads((run_dir / "events.json").read_text())
    assert topics[T.EVENTS] == len([e for e in events if e["kind"] != "artefact-failed"])


@pytest.mark.sumo
@pytest.mark.slow
def test_recording_times_are_simulation_time_and_schemas_hold(process_run):
    run_dir, result, _ = process_run
    summary, messages = _read(run_dir / MCAP_NAME)
    step_ns = 50_000_000
    t_end_ns = round(result.t_end * 1e9)
    validators = {}
    for ch, m in messages:
        assert m.log_time == m.publish_time
        assert 0 <= m.log_time <= t_end_ns and m.log_time % step_ns == 0, (ch.topic, m.log_time)
        schema = summary.schemas.get(ch.schema_id)
        if ch.message_encoding == "json" and schema is not None and schema.data:
            assert schema.encoding == "jsonschema"
            if schema.id not in validators:
                doc = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(doc)
                validators[schema.id] = jsonschema.Draft202012Validator(doc)
            validators[schema.id].validate(json.loads(m.data))
    names = {summary.schemas[ch.schema_id].name for ch in summary.channels.values() if ch.schema_id}
    assert {"foxglove.SceneUpdate", "foxglove.LocationFix", "foxglove.Log"} <= names
    assert {"events.cam", "events.plan_request", "events.trajectory"} <= names
    # the requests and trajectories once each, in the JSON codec with its schema
    seam = [ch for ch in summary.channels.values() if ch.topic.startswith("/ego/")]
    seam = [ch for ch in seam if ch.topic.endswith(("/plan_request", "/trajectory"))]
    assert seam and all(ch.message_encoding == "json" and ch.schema_id != 0 for ch in seam)
    assert not [ch for ch in summary.channels.values() if ch.topic.endswith("/wire")]


@pytest.mark.sumo
@pytest.mark.slow
def test_recorded_foxglove_messages_decode_with_their_protobuf_schemas(process_run):
    run_dir, result, _ = process_run
    with (run_dir / MCAP_NAME).open("rb") as f:
        reader = _reader(f)
        seen = Counter()
        for schema, ch, m, proto in reader.iter_decoded_messages():
            if schema is None or schema.encoding != "protobuf":
                continue
            seen[schema.name] += 1
            if ch.topic == T.MAP:
                ids = {e.id for e in proto.entities}
                assert {"lanes/normal", "lanes/internal"} <= ids
            elif ch.topic == T.EGOS:
                assert all(e.frame_id == T.FRAME for e in proto.entities)
                assert proto.entities  # an ego is always on the road in this run
                st = proto.entities[0].timestamp
                assert st.seconds * 1_000_000_000 + st.nanos == m.log_time
            elif ch.topic.endswith("/location"):
                assert 0.0 <= proto.heading < 360.0
    assert seen["foxglove.SceneUpdate"] > 0 and seen["foxglove.LocationFix"] > 0
    assert seen["foxglove.Log"] >= 3  # the egos' departs


@pytest.mark.sumo
@pytest.mark.slow
def test_location_fixes_are_where_the_egos_cams_say(process_run):
    """The net has no geo-projection: the fixes use the scenario's [v2x] origin projection, the
    one the CAMs carry; at each CAM of the first ego (station 1) both agree to the CAM's
    resolution (1e-7 deg)."""
    from v2x.codec import decode
    from v2x.messages import Cam

    run_dir, _, _ = process_run
    with (run_dir / MCAP_NAME).open("rb") as f:
        reader = _reader(f)
        fixes = {
            m.log_time: (p.latitude, p.longitude)
            for _, _, m, p in reader.iter_decoded_messages(topics=[T.ego_location("P1")])
        }
    _, messages = _read(run_dir / MCAP_NAME)
    cams = [
        (m.log_time, decode(m.data, "json", Cam)) for ch, m in messages if ch.topic == "/v2x/cam/1"
    ]
    assert len(cams) >= 3
    last = max(fixes)
    for log_time, cam in cams:
        assert cam.station_id == 1
        if log_time > last:  # the V2X layer's last step, t_end, is planned no more
            continue
        lat, lon = fixes[log_time]
        assert abs(lat - cam.latitude) < 2e-7 and abs(lon - cam.longitude) < 2e-7
    run_info = [json.loads(m.data) for ch, m in messages if ch.topic == T.RUN_INFO][0]
    assert run_info["projection"].startswith("equirectangular")


@pytest.mark.sumo
@pytest.mark.slow
def test_recording_leaves_the_log_unchanged(tmp_path):
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario

    scen = load_scenario("roundabout-platoon").with_overrides(duration=3.0)
    a, ra, _ = run_scenario(scen, tmp_path / "a", planners="in-process", mcap=True)
    b, rb, _ = run_scenario(scen, tmp_path / "b", planners="in-process", mcap=False)
    assert (a / MCAP_NAME).is_file() and not (b / MCAP_NAME).exists()
    wall = ["solve_time"]  # the planners' wall-clock time is the log's only non-simulated column
    assert ra.log.drop(columns=wall).equals(rb.log.drop(columns=wall))
    assert ra.traffic.equals(rb.traffic)
    assert [e.__dict__ for e in ra.events] == [e.__dict__ for e in rb.events]
    # the content is a function of the run: the same run, the same messages, but for the
    # trajectories' solve_time (the planner's wall clock) and the run id (by default the
    # directory's wall-clock name)
    c, _, _ = run_scenario(scen, tmp_path / "c", planners="in-process", run_id="same", mcap=True)
    d, _, _ = run_scenario(scen, tmp_path / "d", planners="in-process", run_id="same", mcap=True)

    def content(run_dir):
        out = []
        for ch, m in _read(run_dir / MCAP_NAME)[1]:
            data = m.data
            if ch.topic.endswith("/trajectory"):
                data = {k: v for k, v in json.loads(data).items() if k != "solve_time"}
            out.append((ch.topic, m.log_time, data))
        return out

    ma, mb = content(c), content(d)
    assert len(ma) > 300 and ma == mb


def _message_class(name: str):
    """The protobuf class of foxglove.NAME, from the SDK's own schema."""
    from foxglove import messages
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    data = bytes(getattr(messages, name).get_schema().data)
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(data).file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(f"foxglove.{name}"))


class _EncoderCheck(RunObserver):
    """A run observer comparing `WireEncoder` with `v2x.codec.encode` on every V2X message sent,
    every PlanRequest and every Trajectory of the run, both codecs, in the recorder's order
    (a message when sent, then the requests that deliver it); and `scene`'s per-step bytes
    (road users, egos, location fixes) with the SDK's messages, decoded, at every step."""

    def __init__(self):
        from cosim.recording.encode import WireEncoder

        self.enc = WireEncoder()
        self.seen = Counter()
        self.bad = []
        self.requests = []
        self.trajectories = []
        self.spliced = 0

    def _same(self, what, ours, obj, codec):
        from v2x.codec import encode

        self.seen[what, codec] += 1
        if ours != encode(obj, codec):
            self.bad.append((what, codec, getattr(obj, "t", None)))

    def start(self, network, statics, egos):
        self.index = {e: i for i, e in enumerate(egos)}
        self.protos = {c: _message_class(c) for c in ("SceneUpdate", "LocationFix")}
        self.steps = 0

    def step(self, t, snap, active):
        """The per-step messages as `scene`'s bytes and as the SDK's objects, decoded."""
        from foxglove.messages import LocationFix, LocationFixPositionCovarianceType

        from cosim.recording import scene

        su, fix = self.protos["SceneUpdate"], self.protos["LocationFix"]
        self.steps += 1
        ours = su.FromString(scene.road_users_update_bytes(t, snap.actors, self.index))
        sdk = su.FromString(scene.road_users_update(t, snap.actors, self.index).encode())
        if ours != sdk or len(ours.entities) != len(snap.actors.ids) - len(
            set(snap.actors.ids) & set(self.index)
        ):
            self.bad.append(("road_users", t))
        rows = []
        for agent in active:
            st, p = agent.plant.state, agent.plant.params
            cx, cy = agent.plant.footprint_centre()
            i = self.index[agent.spec.id]
            rows.append((agent.spec.id, i, cx, cy, st.psi, st.v, p.length, p.width))
            lat, lon, heading = 48.0 + st.y * 1e-5, 11.0 + st.x * 1e-5, (90.0 - st.psi) % 360.0
            ours = fix.FromString(scene.location_fix_bytes(t, lat, lon, heading))
            sdk = LocationFix(
                timestamp=scene.stamp(t),
                frame_id="map",
                latitude=lat,
                longitude=lon,
                altitude=0.0,
                position_covariance_type=LocationFixPositionCovarianceType.Unknown,
                heading=heading,
            )
            if ours != fix.FromString(sdk.encode()) or ours.timestamp.seconds != int(t):
                self.bad.append(("location", t))
        ours = su.FromString(scene.egos_update_bytes(t, rows))
        sdk = su.FromString(scene.egos_update(t, rows).encode())
        if ours != sdk or len(ours.entities) != len(rows) or not ours.entities[0].texts:
            self.bad.append(("egos", t))

    def v2x(self, t, kind, station, msg, latitude, longitude):
        for codec in ("json", "msgpack"):
            self._same(kind, self.enc.message(t, msg, codec), msg, codec)

    def request(self, ego, req):
        self.requests.append(req)
        self.spliced += sum(id(d.message) in self.enc._sent for d in req.v2x)
        for codec in ("json", "msgpack"):
            self._same("plan_request", self.enc.request(req, codec), req, codec)

    def answer(self, ego, req, traj):
        if traj is not None:
            self.trajectories.append(traj)
            for codec in ("json", "msgpack"):
                self._same("trajectory", self.enc.trajectory(traj, codec), traj, codec)


@pytest.fixture(scope="module")
def checked_run():
    """roundabout-platoon for 4 s, its planners in-process, seen by an `_EncoderCheck`."""
    from cosim.loop import CoSimulation
    from cosim.scenario import load_scenario

    scen = load_scenario("roundabout-platoon").with_overrides(duration=4.0)
    check = _EncoderCheck()
    result = CoSimulation(scen, observer=check).run()
    return check, result


@pytest.mark.sumo
def test_the_recordings_encoder_gives_the_codecs_bytes(checked_run):
    """The recording's `WireEncoder` (V2X messages encoded once, spliced into the requests
    that deliver them) writes exactly `v2x.codec.encode`'s bytes: every message, request and
    trajectory of a run, json and msgpack; and a request with non-finite values too."""
    from cosim.recording.encode import WireEncoder
    from v2x.codec import encode

    check, result = checked_run
    assert not check.bad, check.bad[:5]
    assert check.steps == round(result.t_end / 0.05)  # every step's scene compared too
    requests = sum(a.seq for a in result.egos.values())
    answered = requests - sum(e.kind == "no-trajectory" for e in result.events)
    for codec in ("json", "msgpack"):
        assert check.seen["plan_request", codec] == requests > 0
        assert check.seen["trajectory", codec] == answered > 0
        assert check.seen["cam", codec] > 0
    assert check.spliced > 0  # the requests delivered V2X messages the encoder had kept
    # the non-finite path: inf / nan in a request's arrays and scalars, a fresh encoder (no
    # kept messages: every delivery encoded afresh)
    req = next(r for r in check.requests if r.v2x)
    ref = req.reference
    odd = dataclasses.replace(
        req,
        reference=dataclasses.replace(
            ref,
            speed_limit=np.where(np.arange(ref.s.size) % 3 == 0, np.inf, ref.speed_limit),
            b_left=np.where(np.arange(ref.s.size) == 1, np.nan, ref.b_left),
        ),
    )
    for codec in ("json", "msgpack"):
        assert WireEncoder().request(odd, codec) == encode(odd, codec)
        assert WireEncoder().request(req, codec) == encode(req, codec)


@pytest.mark.sumo
def test_the_line_strip_bytes_decode_as_the_sdks_scene_updates(checked_run):
    """The planned path and the reference window, encoded with numpy (`*_update_bytes`), decode
    to the very SceneUpdate the SDK encodes from its objects: every request's reference window
    and every trajectory of a run (plan and fallback colours), and a short, unthinned line."""
    from cosim.recording import scene

    cls = _message_class("SceneUpdate")
    check, _ = checked_run
    assert check.requests and check.trajectories
    for req in check.requests:
        ours = cls.FromString(scene.reference_update_bytes(req.t, req.ego_id, req.reference))
        sdk = cls.FromString(scene.reference_update(req.t, req.ego_id, req.reference).encode())
        assert ours == sdk and len(ours.entities[0].lines) == 3
        assert ours.entities[0].lines[0].points  # not two empty messages compared
    for i, traj in enumerate(check.trajectories):
        fb = i % 2 == 1
        t = float(traj.t[0]) + 0.05 * i
        ours = cls.FromString(scene.trajectory_update_bytes(t, traj.ego_id, traj, fb))
        sdk = cls.FromString(scene.trajectory_update(t, traj.ego_id, traj, fb).encode())
        assert ours == sdk and len(ours.entities[0].lines[0].points) > 1
    cols = ("t", "x", "y", "heading", "speed", "accel", "curvature")
    short = dataclasses.replace(traj, controls={}, **{k: getattr(traj, k)[:3] for k in cols})
    ours = cls.FromString(scene.trajectory_update_bytes(1.25, "P9", short, False))
    sdk = cls.FromString(scene.trajectory_update(1.25, "P9", short, False).encode())
    assert ours == sdk and len(ours.entities[0].lines[0].points) == 3
    # a change the comparison must see
    moved = cls.FromString(scene.trajectory_update_bytes(1.30, "P9", short, False))
    assert moved != sdk


@pytest.mark.sumo
def test_a_recording_that_fails_mid_run_costs_no_run(tmp_path, monkeypatch):
    """A hook that raises stops the recording, removes the unfinished file, and the run
    directory is complete with an artefact-failed event (exit 3 in the CLI)."""
    from cosim.recording import scene
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario

    calls = []

    def broken(t, actors, skip):
        calls.append(t)
        if t >= 1.0:
            raise OSError(28, "No space left on device")
        return real(t, actors, skip)

    real = scene.road_users_update_bytes
    monkeypatch.setattr(scene, "road_users_update_bytes", broken)
    monkeypatch.setenv("COSIM_RECORDER", "thread")  # the patch is in this process's recorder
    scen = load_scenario("roundabout-platoon").with_overrides(duration=2.0)
    run_dir, result, _ = run_scenario(scen, tmp_path, planners="in-process", mcap=True)
    assert max(calls) == pytest.approx(1.0)  # stopped at the first failure
    assert not (run_dir / MCAP_NAME).exists()
    assert (run_dir / "log.parquet").is_file() and result.t_end == pytest.approx(2.0)
    failed = [e for e in result.events if e.kind == "artefact-failed"]
    assert len(failed) == 1 and "run.mcap" in failed[0].detail
    assert "No space left on device" in failed[0].detail
    assert json.loads((run_dir / "settings.json").read_text())["mcap"] is False


# -- the live server --------------------------------------------------------------------------


class _FakeSocket:
    """A websocket that replays server frames and records what the client sends."""

    def __init__(self, frames):
        self.frames, self.sent = list(frames), []

    def recv(self, timeout=None):
        if not self.frames:
            raise TimeoutError
        return self.frames.pop(0)

    def send(self, text):
        self.sent.append(json.loads(text))


class _Done:
    def run(self):
        pass


def test_the_live_client_subscribes_again_to_a_channel_refused_as_unknown():
    """foxglove-sdk sends an advertisement before it records the channel for the client, so a
    quick subscription can be refused as unknown: the tests' client subscribes again (at most
    `MAX_RETRIES` times) and counts the messages of the new subscription; frames still in the
    socket after the run are read."""
    import struct

    import live_helpers

    advertise = {"op": "advertise", "channels": [{"id": 7, "topic": "/scene/road_users"}]}
    refused = {"op": "status", "level": 2, "message": "Unknown channel ID: 7"}
    data = b"\x01" + struct.pack("<IQ", 2, 1_000)
    ws = _FakeSocket([json.dumps(advertise), json.dumps(refused), data, data])
    channels, got, channel_of = live_helpers.watch_live(ws, _Done())
    assert [s["subscriptions"] for s in ws.sent] == [
        [{"id": 1, "channelId": 7}],
        [{"id": 2, "channelId": 7}],
    ]
    assert channel_of == {1: 7, 2: 7} and got == Counter({2: 2}) and 7 in channels
    many = [json.dumps(advertise)] + [json.dumps(refused)] * 9
    ws = _FakeSocket(many)
    live_helpers.watch_live(ws, _Done())
    assert len(ws.sent) == 1 + live_helpers.MAX_RETRIES


@pytest.mark.sumo
@pytest.mark.slow
def test_live_server_advertises_the_channels_and_sends_messages():
    """A Foxglove WebSocket protocol client connected before the run gets the channel advertisements,
    subscribes to each, and receives message data on them while the run goes."""
    import dataclasses

    from websockets.sync.client import connect

    from cosim.loop import CoSimulation
    from cosim.scenario import load_scenario

    scen = load_scenario("roundabout-platoon")
    scen = dataclasses.replace(
        scen.with_overrides(duration=3.0),
        sim=dataclasses.replace(scen.sim, end_when_egos_done=False),
    )
    with LiveServer("127.0.0.1", 0) as live:
        rec = RunRecorder(None, live=live)
        # the SDK's server speaks the Foxglove WebSocket protocol as "foxglove.sdk.v1" (the
        # successor of "foxglove.websocket.v1", whose frames it keeps)
        protocols = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
        with connect(f"ws://127.0.0.1:{live.port}", subprotocols=protocols) as ws, rec:
            assert ws.subprotocol in protocols
            hello = json.loads(ws.recv(timeout=10))
            assert hello["op"] == "serverInfo"
            sim = CoSimulation(scen, observer=rec, sync="realtime")  # 3 s of wall time
            rec.project = sim.v2x.project
            channels, got, channel_of = watch_live(ws, sim)
    check_channels(channels, got, channel_of)


def test_foxglove_address_parsing():
    assert parse_address(None) == ("127.0.0.1", 8765)
    assert parse_address("") == ("127.0.0.1", 8765)
    assert parse_address("9000") == ("127.0.0.1", 9000)
    assert parse_address(":9001") == ("127.0.0.1", 9001)
    assert parse_address("0.0.0.0:9002") == ("0.0.0.0", 9002)
    assert parse_address("localhost") == ("localhost", 8765)
    for bad in ("host:port", "1.2.3.4:70000"):
        with pytest.raises(LiveServerError):
            parse_address(bad)


def test_a_port_in_use_is_refused_by_the_server():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(LiveServerError, match="in use"):
            LiveServer("127.0.0.1", port)


def _cosim(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "cosim.cli", *args], cwd=cwd, capture_output=True, text=True
    )


def test_cli_port_in_use_and_unwritable_out_fail_before_the_run(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = _cosim("run", "roundabout-platoon", "--in-process", "--out", "runs",
                   "--foxglove", f"127.0.0.1:{port}", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        f"cosim: error: cannot serve Foxglove on 127.0.0.1:{port}: in use"
    ]
    assert not list((tmp_path / "runs").iterdir())  # nothing started, nothing written
    (tmp_path / "afile").write_text("")
    r = _cosim("run", "roundabout-platoon", "--in-process", "--out", "afile/runs", cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cosim: error: cannot write run directories")
    r = _cosim("run", "roundabout-platoon", "--foxglove", "x:y", "--out", "runs", cwd=tmp_path)
    assert (
        r.returncode == 2
        and r.stderr.strip() == "cosim: error: --foxglove takes HOST:PORT, got 'x:y'"
    )


DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.mark.parametrize("kind", ["cam", "cpm", "denm", "plan_request", "trajectory"])
def test_the_recordings_json_schemas_are_the_committed_ones(kind):
    """The schema each JSON topic carries is docs/schemas/KIND.schema.json (regenerate with
    `cosim schema KIND > docs/schemas/KIND.schema.json`)."""
    from cosim.recording.writer import schema

    committed = json.loads((DOCS / "schemas" / f"{kind}.schema.json").read_text())
    sdk = schema(kind)
    assert sdk.encoding == "jsonschema" and sdk.name == f"events.{kind}"
    assert json.loads(sdk.data) == committed
    jsonschema.Draft202012Validator.check_schema(committed)


def test_the_layout_shows_topics_the_recording_has():
    import re

    layout = json.loads((DOCS / "foxglove-layout.json").read_text())
    panels = layout["configById"]

    def leaves(node):
        if isinstance(node, str):
            return [node]
        return leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
    ego = "[A-Za-z0-9_]+"
    known = re.compile(
        rf"^(/map|/scene/road_users|/scene/egos|/events|/run|/v2x/(cam|cpm|denm)/[0-9]+"
        rf"|/ego/{ego}/(location|planned_path|reference_window|plan_request|trajectory))$"
    )
    named = set(panels["3D!scene"]["topics"])
    named |= {panels[p]["topicPath"] for p in panels if p.startswith("RawMessages!")}
    named |= {s["value"].split(".")[0] for s in panels["Plot!speed"]["paths"]}
    named |= {panels["RosOut!events"]["topicToRender"], panels["map!geo"]["followTopic"]}
    assert all(known.match(t) for t in named), [t for t in named if not known.match(t)]


@pytest.mark.sumo
def test_a_queued_hook_that_fails_stops_the_recording_under_its_name(tmp_path, monkeypatch):
    """Requests are encoded when the recorder flushes (every `flush_every` steps); one that
    fails there stops the recording as its own hook would have, and the run goes on."""
    from cosim.recording import encode
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario

    seen = []

    def broken(self, req, codec):
        seen.append(req.t)
        if req.t >= 1.0:
            raise ValueError("no JSON today")
        return real(self, req, codec)

    real = encode.WireEncoder.request
    monkeypatch.setattr(encode.WireEncoder, "request", broken)
    monkeypatch.setenv("COSIM_RECORDER", "thread")  # the patch is in this process's recorder
    scen = load_scenario("roundabout-platoon").with_overrides(duration=2.0)
    run_dir, result, _ = run_scenario(scen, tmp_path, planners="in-process", mcap=True)
    assert min(seen) < 1.0 <= max(seen) < 1.1  # the first failing request ended it
    assert not (run_dir / MCAP_NAME).exists() and result.t_end == pytest.approx(2.0)
    (failed,) = [e for e in result.events if e.kind == "artefact-failed"]
    assert "request: ValueError: no JSON today" in failed.detail


@pytest.mark.sumo
def test_the_recorders_cpu_time_is_accounted_by_hook(tmp_path):
    """`RunRecorder.cpu_parts` splits `cpu_time` by hook (what bench_recording.py prints): the
    hooks' parts add up to it, the flushes lie within the steps and the close, and the
    scenes queued by the last steps are logged by `close` (one road-user update a step)."""
    from cosim.loop import CoSimulation
    from cosim.scenario import load_scenario

    scen = load_scenario("roundabout-platoon").with_overrides(duration=2.0)
    rec = RunRecorder(tmp_path / MCAP_NAME)
    sim = CoSimulation(scen, observer=rec)
    rec.project = sim.v2x.project
    result = sim.run()
    rec.close()
    parts = dict(rec.cpu_parts)
    assert rec.failure is None and {"start", "step", "flush", "close"} <= set(parts)
    flush = parts.pop("flush")
    assert sum(parts.values()) == pytest.approx(rec.cpu_time, rel=1e-9, abs=1e-12)
    assert 0.0 < flush <= parts["step"] + parts["close"]
    steps = round(result.t_end / 0.05)
    assert rec.counts[T.ROAD_USERS] == rec.counts[T.EGOS] == steps
    _, messages = _read(tmp_path / MCAP_NAME)
    assert sum(ch.topic == T.ROAD_USERS for ch, _ in messages) == steps


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("recorder", ["process", "thread"])
def test_road_user_cubes_have_sumos_heights(tmp_path, monkeypatch, recorder):
    """The road users' cubes stand as tall as SUMO's vType heights (urban-vru's walkers 1.719 m,
    not the class default), with either recorder."""
    from cosim.runner import run_scenario
    from cosim.scenario import load_scenario
    from cosim.world import DEFAULT_HEIGHT, SumoWorld
    from v2x.plan import ObjectClass

    scen = load_scenario("urban-vru")
    with SumoWorld(scen.net_file, scen.route_files, scen.additional_files, seed=1) as world:
        world.add_ego(scen.egos[0].id, scen.egos[0].route, scen.vehicle)
        for _ in range(100):
            world.step()
        a = world.snapshot().actors
        sumo = {c.value: h for c, h in zip(a.cls, a.height.tolist())}
    assert sumo["pedestrian"] != DEFAULT_HEIGHT[ObjectClass.PEDESTRIAN]  # the test can tell
    monkeypatch.setenv("COSIM_RECORDER", recorder)
    run_dir, _, _ = run_scenario(
        scen.with_overrides(duration=5.0), tmp_path, planners="in-process", mcap=True
    )
    seen = Counter()
    with (run_dir / MCAP_NAME).open("rb") as f:
        for *_, proto in _reader(f).iter_decoded_messages(topics=[T.ROAD_USERS]):
            for e in proto.entities:
                cls = next(kv.value for kv in e.metadata if kv.key == "class")
                assert e.cubes[0].size.z == pytest.approx(sumo[cls], abs=1e-12), (e.id, cls)
                assert e.cubes[0].pose.position.z == pytest.approx(0.5 * sumo[cls], abs=1e-12)
                seen[cls] += 1
    assert seen["pedestrian"] > 0 and seen["vehicle"] > 0
