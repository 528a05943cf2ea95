"""Re-drive a planner on a run's recorded PlanRequests, open loop (`cosim replay RUN_DIR`).

The requests come from the recording's `/ego/EGO/plan_request` topics (the JSON codec, which
keeps every float64 exactly: decoded, the very PlanRequest the planner got), in their order; each
ego gets a fresh planner -- the one the run used with its options (the recording's `/run`
topic), or `planner` with `options` -- and answers every request in turn, as in the run. The
answers are compared with the recorded ones (`/ego/EGO/trajectory`), cycle by cycle:

- `identical`: every sample, control and field but the wall-clock `solve_time` bit-for-bit equal;
- position and speed differences over the horizon: the replayed trajectory interpolated at the
  recorded one's sample times where both are defined (max and RMS [m], max [m/s]);
- solve times: the recorded trajectory's and the replayed one's (`solve_time`), and the wall time
  of the replayed `plan()` call [s].

Written to RUN_DIR/replay/PLANNER[-N]/: `diff.csv` (one row per cycle), `summary.json`, and
`trajectories.mcap` with the recorded and the replayed trajectories side by side (JSON topics
`/ego/EGO/trajectory` and `/ego/EGO/trajectory/replay`, and both as line strips), for Foxglove.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from planners.registry import check_planner_options, make_planner
from v2x.codec import decode, encode
from v2x.codec_errors import CodecError
from v2x.plan import PlanRequest, Trajectory

from .recording import MCAP_NAME, topics
from .recording.errors import ReplayError

TRAJECTORY_FIELDS = ("t", "x", "y", "heading", "speed", "accel", "curvature")


@dataclass
class Recorded:
    """What a recording holds for replay."""

    info: dict
    """The `/run` topic: scenario, seed, codec, the egos' planners and options."""
    requests: dict[str, list[PlanRequest]] = field(default_factory=dict)
    """Per ego, its requests in the order they went out."""
    answers: dict[str, dict[int, Trajectory]] = field(default_factory=dict)
    """Per ego, the planner's answers by request seq."""


def read_recording(run_dir: Path) -> Recorded:
    """The requests and answers of a run directory's recording.

    :raises ReplayError: no run.mcap, or one that cannot be read or holds no requests
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = Path(run_dir) / MCAP_NAME
    if not Path(run_dir).is_dir():
        raise ReplayError(f"{run_dir} is no run directory")
    if not path.is_file():
        raise ReplayError(
            f"{run_dir} has no recording ({MCAP_NAME}); run with `cosim run ... --mcap`"
        )
    rec = Recorded(info={})
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            for _, channel, message in reader.iter_messages(log_time_order=False):
                topic = channel.topic
                if topic == topics.RUN_INFO:
                    rec.info = json.loads(message.data)
                    continue
                parts = topic.split("/")  # "", "ego", EGO, kind
                if len(parts) != 4 or parts[1] != "ego":
                    continue
                ego, kind, codec = parts[2], parts[3], channel.message_encoding
                if kind == "plan_request":
                    req = decode(message.data, codec, PlanRequest)
                    rec.requests.setdefault(ego, []).append(req)
                elif kind == "trajectory":
                    traj = decode(message.data, codec, Trajectory)
                    rec.answers.setdefault(ego, {})[traj.seq] = traj
    except (McapError, CodecError, ValueError, OSError, EOFError) as exc:
        raise ReplayError(f"cannot read the recording {path}: {exc}") from None
    if not rec.requests:
        raise ReplayError(f"the recording {path} holds no PlanRequests")
    return rec


def same_trajectory(a: Trajectory, b: Trajectory) -> bool:
    """Bit-for-bit equal but for the wall-clock solve time."""
    if (a.planner_id, a.status, a.ego_id, a.seq) != (b.planner_id, b.status, b.ego_id, b.seq):
        return False
    for name in TRAJECTORY_FIELDS:
        if not np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True):
            return False
    if a.controls.keys() != b.controls.keys():
        return False
    return all(np.array_equal(a.controls[k], b.controls[k], equal_nan=True) for k in a.controls)


def horizon_diff(rec: Trajectory, new: Trajectory) -> tuple[float, float, float, int]:
    """(max position difference [m], its RMS [m], max speed difference [m/s], samples) over
    the recorded samples within both horizons (NaN, 0 when they do not overlap)."""
    t = rec.t[(rec.t >= new.t[0]) & (rec.t <= new.t[-1])] if new.t.size else rec.t[:0]
    if not t.size:
        return math.nan, math.nan, math.nan, 0
    keep = np.isin(rec.t, t)
    dx = np.interp(t, new.t, new.x) - rec.x[keep]
    dy = np.interp(t, new.t, new.y) - rec.y[keep]
    dv = np.interp(t, new.t, new.speed) - rec.speed[keep]
    d = np.hypot(dx, dy)
    return float(d.max()), float(np.sqrt(np.mean(d**2))), float(np.abs(dv).max()), int(t.size)


@dataclass
class CycleRow:
    ego: str
    seq: int
    t: float
    recorded: str
    """Recorded answer's status ("none": the planner gave none in the run)."""
    replayed: str
    """Replayed answer's status ("none": plan() returned nothing or raised)."""
    identical: bool
    pos_max: float
    pos_rms: float
    speed_max: float
    samples: int
    solve_time_recorded: float
    solve_time_replayed: float
    plan_wall_replayed: float
    error: str = ""


@dataclass
class ReplayResult:
    out: Path
    """The replay's folder."""
    rows: list[CycleRow]
    planners: dict[str, dict]
    """Per ego: the planner and options replayed."""

    def summary(self) -> dict:
        per = {}
        for ego in self.planners:
            rows = [r for r in self.rows if r.ego == ego]
            compared = [r for r in rows if r.samples]

            def worst(name, rows=compared):
                vals = [getattr(r, name) for r in rows if math.isfinite(getattr(r, name))]
                return max(vals) if vals else None

            def median(name, rows=rows):
                vals = [getattr(r, name) for r in rows if math.isfinite(getattr(r, name))]
                return float(np.median(vals)) if vals else None

            per[ego] = {
                **self.planners[ego],
                "cycles": len(rows),
                "identical": sum(r.identical for r in rows),
                "pos_max": worst("pos_max"),
                "speed_max": worst("speed_max"),
                "solve_time_recorded_median": median("solve_time_recorded"),
                "solve_time_replayed_median": median("solve_time_replayed"),
                "errors": sum(bool(r.error) for r in rows),
            }
        return per


def _out_dir(run_dir: Path, label: str) -> Path:
    base = Path(run_dir) / "replay"
    path, n = base / label, 1
    while path.exists():
        n += 1
        path = base / f"{label}-{n}"
    return path


def replay_run(
    run_dir: Path,
    planner: str | None = None,
    options: dict | None = None,
    egos: list[str] | None = None,
) -> ReplayResult:
    """Re-drive planners on a run's recorded requests; write the comparison.

    :param planner: the planner for every ego (None: each ego's planner in the run)
    :param options: planner options (text values are typed by the planner): on top of the run's
        options when `planner` is None or the run's, else the only ones
    :param egos: the egos to replay (None: all that sent requests)
    :raises ReplayError: no recording, or an ego it does not hold
    :raises planners.errors.PlannerError: an unknown planner or option (before any replay)
    """
    rec = read_recording(run_dir)
    chosen = list(rec.requests) if egos is None else list(egos)
    missing = [e for e in chosen if e not in rec.requests]
    if missing:
        raise ReplayError(
            f"the recording has no requests of ego {', '.join(missing)} "
            f"(it has {', '.join(rec.requests)})"
        )
    run_planners = rec.info.get("planners", {})
    setup: dict[str, dict] = {}
    for ego in chosen:
        ran = run_planners.get(ego, {})
        name = planner or ran.get("planner")
        if not name:
            raise ReplayError(f"the recording does not say ego {ego}'s planner; give --planner")
        opts = dict(ran.get("options", {})) if name == ran.get("planner") else {}
        opts.update(options or {})
        check_planner_options(name, opts)  # an unknown planner or option: before any replay
        setup[ego] = {"planner": name, "options": opts}
    label = planner or ("+".join(sorted({s["planner"] for s in setup.values()})))
    out = _out_dir(run_dir, label)
    rows: list[CycleRow] = []
    replayed: dict[str, list[tuple[PlanRequest, Trajectory | None]]] = {}
    for ego in chosen:
        impl = make_planner(setup[ego]["planner"], setup[ego]["options"])
        answers = rec.answers.get(ego, {})
        replayed[ego] = []
        for req in rec.requests[ego]:
            error = ""
            w0 = time.perf_counter()
            try:
                new = impl.plan(req)
            except Exception as exc:  # noqa: BLE001 - as the run's link: an answer of none
                new, error = None, f"{type(exc).__name__}: {exc}"
            wall = time.perf_counter() - w0
            replayed[ego].append((req, new))
            old = answers.get(req.seq)
            pos_max = pos_rms = speed_max = math.nan
            samples = 0
            if old is not None and new is not None:
                pos_max, pos_rms, speed_max, samples = horizon_diff(old, new)
            rows.append(
                CycleRow(
                    ego=ego,
                    seq=req.seq,
                    t=req.t,
                    recorded="none" if old is None else old.status.value,
                    replayed="none" if new is None else new.status.value,
                    identical=(old is None and new is None)
                    or (old is not None and new is not None and same_trajectory(old, new)),
                    pos_max=pos_max,
                    pos_rms=pos_rms,
                    speed_max=speed_max,
                    samples=samples,
                    solve_time_recorded=math.nan if old is None else old.solve_time,
                    solve_time_replayed=math.nan if new is None else new.solve_time,
                    plan_wall_replayed=wall,
                    error=error,
                )
            )
    result = ReplayResult(out=out, rows=rows, planners=setup)
    _write(out, result, rec, replayed)
    return result


def _write(out: Path, result: ReplayResult, rec: Recorded, replayed) -> None:
    """diff.csv, summary.json and trajectories.mcap, into a scratch folder renamed at the end."""
    import os
    import shutil

    import pandas as pd

    scratch = out.with_name(f".{out.name}.partial")
    scratch.mkdir(parents=True)
    try:
        pd.DataFrame([asdict(r) for r in result.rows]).to_csv(scratch / "diff.csv", index=False)
        summary = {"run": rec.info.get("run_id"), "egos": result.summary()}
        (scratch / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
        _write_mcap(scratch / "trajectories.mcap", rec, replayed)
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise
    os.replace(scratch, out)


def _write_mcap(path: Path, rec: Recorded, replayed) -> None:
    import foxglove
    from foxglove import Channel
    from foxglove.channels import SceneUpdateChannel

    from .recording.scene import nanoseconds, trajectory_update
    from .recording.writer import schema

    ctx = foxglove.Context()
    chans = []
    with foxglove.open_mcap(path, context=ctx):
        for ego, pairs in replayed.items():
            answers = rec.answers.get(ego, {})
            rec_json = Channel(
                topics.trajectory(ego),
                message_encoding="json",
                schema=schema("trajectory"),
                context=ctx,
            )
            new_json = Channel(
                topics.trajectory(ego) + "/replay",
                message_encoding="json",
                schema=schema("trajectory"),
                context=ctx,
            )
            rec_line = SceneUpdateChannel(topics.ego_planned_path(ego), context=ctx)
            new_line = SceneUpdateChannel(topics.ego_planned_path(ego) + "/replay", context=ctx)
            chans += [rec_json, new_json, rec_line, new_line]
            for req, new in pairs:
                ns = nanoseconds(req.t)
                old = answers.get(req.seq)
                if old is not None:
                    rec_json.log(encode(old, "json"), log_time=ns)
                    rec_line.log(trajectory_update(req.t, ego, old, False), log_time=ns)
                if new is not None:
                    new_json.log(encode(new, "json"), log_time=ns)
                    new_line.log(trajectory_update(req.t, f"{ego}/replay", new, True), log_time=ns)
        for ch in chans:
            ch.close()
