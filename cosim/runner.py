"""One run, start to finish: simulate, then write the run directory (log, metrics, plot, settings)."""

from __future__ import annotations

import json
import os
import platform
import shutil
from contextlib import ExitStack
from pathlib import Path
from typing import Callable, Literal

from v2x.transport import ZenohSettings
from v2x.v2x_codec import check_codec

from .features import ZenohContext
from .loop import CoSimulation, Event, RunResult, in_process_links
from .metrics import run_metrics
from .plots import plot_run
from .recorder import LOG_COLUMNS
from .recording import MCAP_NAME
from .remote_planners import remote_planners
from .rundir import run_directory, write_json
from .scenario import Scenario
from .settings_io import to_plain
from .timeline import plot_timeline
from .v2x_capture import V2xCapture
from .zenoh_link import LOCKSTEP_DEADLINE, V2xPublisher

EXIT_ARTEFACT_FAILED = 3
"""`cosim run` exit status when the run directory is complete but an artefact (a plot, a
feature's file) failed: each failure is an `artefact-failed` event in events.json."""


def _artefact(result: RunResult, what: str, make: Callable[[], object]) -> None:
    """Make one artefact; a failure becomes an `artefact-failed` event (in events.json)."""
    try:
        make()
    except Exception as exc:  # noqa: BLE001 - any failure of a plot must not lose the run
        reason = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        result.events.append(Event(result.t_end, "", "artefact-failed", f"{what}: {reason}"))


def _versions() -> dict:
    import casadi
    import numpy
    import shapely
    import sumo

    return {
        "python": platform.python_version(),
        "sumo": getattr(sumo, "__version__", "?"),
        "numpy": numpy.__version__,
        "shapely": shapely.__version__,
        "casadi": casadi.__version__,
    }


PlannerMode = Literal["process", "in-process", "attach"]


class RecordingStopped(Exception):
    """A recording that stopped mid-run (its reason), as the `artefact-failed` event says it."""


def _raise(reason: str) -> None:
    raise RecordingStopped(reason)


def _recorder(stack: ExitStack, scratch: Path, scenario: Scenario, run: str, codec, mcap, live):
    """The run's RunRecorder (None: neither `mcap` nor `live`), its live server started first."""
    if not mcap and live is None:
        return None
    from .recording import LiveServer, ProcessRecorder, RunRecorder

    info = {
        "scenario": scenario.name,
        "seed": scenario.info.seed,
        "duration": scenario.info.duration,
        "run_id": run,
        "codec": codec,
        "planners": {
            e.id: {"planner": e.planner, "options": to_plain(dict(e.planner_options))}
            for e in scenario.egos
        },
    }
    path = scratch / MCAP_NAME if mcap else None
    if os.environ.get("COSIM_RECORDER", "process") == "thread":  # the in-thread baseline
        server = None if live is None else stack.enter_context(LiveServer(*live))
        rec = RunRecorder(path, info=info, live=server)
    else:  # its own process: off the loop's critical path (docs/recording.md)
        rec = ProcessRecorder(path, info=info, live=live, wait=False)  # starts meanwhile
    stack.enter_context(rec)
    return rec


def run_scenario(
    scenario: Scenario,
    out: Path,
    *,
    gui: bool = False,
    planners: PlannerMode = "process",
    zenoh_settings: ZenohSettings | None = None,
    codec: str = "msgpack",
    deadline: float = LOCKSTEP_DEADLINE,
    sync: str = "lockstep",
    run_id: str | None = None,
    progress: Callable[[float], None] | None = None,
    v2x_codec: str | None = None,
    pcap: Path | None = None,
    generated: Path | None = None,
    provenance: dict | None = None,
    mcap: bool = False,
    foxglove: tuple[str, int] | None = None,
) -> tuple[Path, RunResult, dict]:
    """Run `scenario` and write `out/<scenario>-<timestamp>/`.

    :param planners: "process" (one `cosim planner serve` process per ego over loopback Zenoh),
        "in-process" (planners called directly), or "attach" (wait for planners started elsewhere)
    :param deadline: wall-clock wait for each trajectory in lockstep mode [s]: a hang guard (a
        planner whose liveliness is lost is given up at once)
    :param sync: "lockstep" (wait for each trajectory up to the deadline) or "realtime" (paced
        to the wall clock; a trajectory late for its planner period is a miss)
    :param v2x_codec: codec of the V2X messages published on Zenoh ("etsi-uper", "msgpack",
        "json"; None: the planner wire's `codec`)
    :param pcap: write the run's V2X traffic to this pcap file (ETSI UPER in GeoNetworking /
        BTP-B, `cosim.v2x_capture`); its frame count goes to metrics["run"]["v2x"]["pcap_frames"]
        (and the messages left out to "pcap_encode_errors"; the Zenoh publisher's counts to
        "published", "unheard" (not encoded: no subscriber) and "publish_encode_errors")
    :param generated: a folder of files made for this run (generated traffic): moved into the
        run directory as `generated/`, and every path into it in settings.json rewritten to
        the run directory's copy, so the run reproduces from its own directory
    :param provenance: how a user's route and traffic were made (settings.json "provenance")
    :param mcap: record the run to `run.mcap` in the run directory (`cosim.recording`; `cosim
        run` does with --mcap, `cosim.cli.MCAP_BY_DEFAULT`; batch variants do not); a recording that fails mid-run is an
        `artefact-failed` event, never a lost run
    :param foxglove: (host, port): serve the recording's channels live over the Foxglove
        WebSocket protocol while the run goes (started before anything else, so that a port in
        use fails first)
    :returns: (run directory, the result, the metrics)
    """
    listen_v2x = v2x_codec  # planners listen to the V2X keys only when a codec is asked for
    v2x_codec = check_codec(v2x_codec or codec)
    capture = None
    with run_directory(out, scenario.name) as holder:
        scratch, final = holder
        run = run_id or final.name
        with ExitStack() as stack:
            recorder = _recorder(stack, scratch, scenario, run, codec, mcap, foxglove)
            link_factory, publish, zenoh = in_process_links, None, None
            if planners != "in-process":
                wait = deadline if sync == "lockstep" else scenario.sim.planner_period
                link_factory, session, keys, _ = stack.enter_context(
                    remote_planners(
                        scenario,
                        run,
                        scratch,
                        zenoh_settings=zenoh_settings,
                        attach=planners == "attach",
                        codec=codec,
                        deadline=wait,
                        v2x_codec=listen_v2x,
                    )
                )
                publish = V2xPublisher(session, keys, v2x_codec)
                stack.callback(publish.close)
                zenoh = ZenohContext(session, keys, codec)
            if recorder is not None:
                recorder.ready()  # the recording's file and server open: else an error now
            if pcap is not None:
                capture = stack.enter_context(V2xCapture(pcap))
            sim = CoSimulation(
                scenario,
                link_factory=link_factory,
                gui=gui,
                sumo_log=scratch / "sumo.log",
                sync=sync,
                run_id=run,
                v2x_publish=publish,
                v2x_tap=capture,
                zenoh=zenoh,
                observer=recorder,
            )
            if recorder is not None:
                recorder.project = sim.v2x.project

            def lane_count(edge: str) -> int:
                return len(sim.network.edge_lanes(edge))

            for sink in (publish, capture):
                if sink is not None:
                    sink.lane_count = lane_count
            result = sim.run(progress=progress)
            if recorder is not None:
                recorder.close()
                if recorder.failure is not None:
                    _artefact(result, MCAP_NAME, lambda: _raise(recorder.failure))
        result.log.to_parquet(scratch / "log.parquet", index=False)
        result.traffic.to_parquet(scratch / "traffic.parquet", index=False)
        for f in result.features.values():
            for stem, frame in f.frames().items():
                frame.to_parquet(scratch / f"{stem}.parquet", index=False)
        metrics = run_metrics(result)
        if capture is not None:
            metrics["run"]["v2x"]["pcap_frames"] = capture.frames
            metrics["run"]["v2x"]["pcap_encode_errors"] = capture.encode_errors
        if publish is not None:
            metrics["run"]["v2x"]["published"] = publish.published
            metrics["run"]["v2x"]["unheard"] = publish.unheard
            metrics["run"]["v2x"]["publish_encode_errors"] = publish.encode_errors
        write_json(scratch / "metrics.json", metrics)
        plain = to_plain(scenario)
        if generated is not None:
            shutil.move(str(generated), str(scratch / "generated"))
            text = json.dumps(plain).replace(
                json.dumps(str(generated))[1:-1], json.dumps(str(final / "generated"))[1:-1]
            )
            plain = json.loads(text)
        write_json(
            scratch / "settings.json",
            {
                "scenario": plain,
                **({} if provenance is None else {"provenance": provenance}),
                "gui": gui,
                "planners": planners,
                "codec": codec,
                "v2x_codec": v2x_codec,
                "pcap": None if pcap is None else str(pcap),
                "mcap": mcap and (recorder is None or recorder.failure is None),
                "foxglove": None if foxglove is None else f"{foxglove[0]}:{foxglove[1]}",
                "deadline": deadline,
                "sync": sync,
                "run_id": run,
                "versions": _versions(),
                "log_columns": dict(LOG_COLUMNS),
            },
        )
        # the artefacts last: one that fails is an event and a line, never a lost run
        for name, f in result.features.items():
            _artefact(result, f"feature {name}", lambda f=f: f.artefacts(result, metrics, scratch))
        _artefact(result, "plot.png", lambda: plot_run(result, scratch / "plot.png"))
        _artefact(result, "timeline.png", lambda: plot_timeline(result, scratch / "timeline.png"))
        write_json(scratch / "events.json", [e.__dict__ for e in result.events])
    return holder[0], result, metrics
