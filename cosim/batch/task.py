"""One variant's simulation, run in its own process.

`run_isolated(task)` runs the task in a child process and waits for it. libsumo allows one
simulation per process, and a crash inside it (a segfault included) takes the whole process
down: here that is just a child process that died, and it becomes an error row with the
signal's name while the rest of the batch goes on. The same function runs in the local pool's
threads and inside Dask workers (a Dask worker process survives a crashing simulation and its
nanny need not restart it).

Two ways to start the child, with the same result:

- "zygote" (the default): a warm `python -m cosim.batch.zygote` process, which has imported the
  co-simulator once, forks one child per variant (`cosim.batch.zygote`). Importing SciPy, pandas,
  CasADi and libsumo costs 1.5-4 s per process, several times a short run; a fork costs
  milliseconds. The zygote is single-threaded and started with `subprocess`, so this also works
  inside Dask's daemonic worker processes, where multiprocessing may not start children (and,
  unlike a multiprocessing forkserver, it never re-imports the caller's `__main__`).
- "exec": `python -m cosim.batch.child` per variant, a fresh interpreter each time (slow; the
  plainest reference, and what the tests compare the zygote with).

The child writes its result as JSON and its output to a log file; it is in its own session /
process group, so a Ctrl-C in the terminal reaches only the batch, which then stops its children.

Fault injection for the tests of crash handling: when the environment variable
`COSIM_BATCH_INJECT_CRASH` of the process calling `run_isolated` holds a comma-separated list of
variant indices, those variants die of a real SIGSEGV 0.5 s (simulated) into their run.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from ..scenario import Scenario
from .errors import BatchError

if TYPE_CHECKING:
    from .zygote import ZygotePool

PlannerMode = Literal["in-process", "process"]
StartMethod = Literal["zygote", "exec"]
CRASH_ENV = "COSIM_BATCH_INJECT_CRASH"


@dataclass(frozen=True)
class VariantTask:
    """Everything a worker needs to run one variant (plain data: JSON and pickle friendly)."""

    scenario: str
    """Built-in scenario name, or a path to a scenario folder / scenario.toml (on the worker)."""
    index: int
    params: dict[str, float | int]
    duration: float | None = None
    """Simulated time [s] (None: the scenario's)."""
    planner: str | None = None
    """Planner for every ego (None: each ego's own)."""
    planner_options: dict[str, Any] = field(default_factory=dict)
    """Planner settings applied to every ego whose planner has them."""
    planners: PlannerMode = "in-process"
    """Planners in the simulation's process, or one process per ego over Zenoh."""
    keep_runs: str | None = None
    """Directory to keep each variant's run directory in (None: keep nothing but metrics)."""
    timeout: float = 600.0
    """Wall-clock limit of the run [s]."""
    space: str | None = None
    """The variant space the params come from (None: `[variants]`)."""

    @property
    def variant_id(self) -> str:
        return f"v{self.index:05d}"


def prepare_scenario(scenario: Scenario, task: VariantTask, workdir: Path) -> Scenario:
    """The scenario a task runs: planner and duration overrides, then the variant applied."""
    from planners.errors import PlannerError
    from planners.registry import UnknownPlannerError, check_planner_options, planner_options

    from .apply import apply_variant

    scen = scenario.with_overrides(duration=task.duration)
    egos = []
    for e in scen.egos:
        name = task.planner or e.planner
        try:
            allowed = planner_options(name)
        except UnknownPlannerError as exc:
            raise BatchError(str(exc)) from None
        opts = {k: v for k, v in e.planner_options.items() if k in allowed}
        opts.update({k: v for k, v in task.planner_options.items() if k in allowed})
        try:
            opts = check_planner_options(name, opts)
        except PlannerError as exc:
            raise BatchError(str(exc)) from None
        egos.append(dataclasses.replace(e, planner=name, planner_options=opts))
    unused = [
        k for k in task.planner_options if not any(k in planner_options(e.planner) for e in egos)
    ]
    if unused:
        raise BatchError(
            f"planner option '{unused[0]}' is taken by none of the egos' planners "
            f"({', '.join(sorted({e.planner for e in egos}))}); see `cosim planners`"
        )
    scen = dataclasses.replace(scen, egos=tuple(egos))
    return apply_variant(scen, task.params, workdir, space=scen.space(task.space))


def error_row(task: VariantTask, reason: str) -> dict:
    return {"variant": task.index, "status": "error", "error": reason}


def _tail(path: Path, n: int = 1) -> str:
    try:
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return " | ".join(lines[-n:])


SINGLE_THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
}
"""Set for every simulation process: the batch runs one simulation per core, and a BLAS that
spreads each small matrix operation over every core in each of K simulations oversubscribes the
machine (measured: 1.3-1.5x instead of about 2x from 2 jobs on 2 cores). One thread also keeps
the floating-point reduction order, and so the table, the same on every machine."""


def child_environment() -> dict[str, str]:
    return {**os.environ, **SINGLE_THREAD_ENV}


def _crash_requested(index: int) -> bool:
    text = os.environ.get(CRASH_ENV, "")
    return index in {int(t) for t in text.split(",") if t.strip()}


def _signal_name(rc: int) -> str:
    try:
        return signal.Signals(-rc).name
    except ValueError:
        return f"signal {-rc}"


def run_isolated(
    task: VariantTask,
    stop: threading.Event | None = None,
    start: StartMethod = "zygote",
    zygotes: "ZygotePool | None" = None,
) -> dict | None:
    """Run `task` in a child process; its result row, an error row, or None when `stop` was set
    before it finished (the variant then counts as not run).

    :param zygotes: the warm processes to fork from (default: this process's own pool, kept
        until it exits -- a Dask worker keeps its zygote from one variant to the next)
    """
    from .zygote import ZygotePool

    t0 = time.perf_counter()
    crash = _crash_requested(task.index)
    with (
        tempfile.TemporaryDirectory(prefix=f"cosim-batch-{task.variant_id}-") as tmp,
        ExitStack() as stack,
    ):
        tmp_path = Path(tmp)
        result_file, log_file = tmp_path / "result.json", tmp_path / "child.log"
        if start == "zygote":
            zygote = stack.enter_context((zygotes or ZygotePool.process_default()).lease())
            try:
                handle = zygote.start(
                    dataclasses.asdict(task), str(result_file), str(log_file), crash
                )
            except ChildProcessError as exc:
                return {**error_row(task, str(exc)), "wall_s": time.perf_counter() - t0}
        else:
            task_file = tmp_path / "task.json"
            task_file.write_text(json.dumps(dataclasses.asdict(task)), encoding="utf-8")
            cmd = [sys.executable, "-m", "cosim.batch.child", str(task_file), str(result_file)]
            if crash:
                cmd.append("--inject-crash")
            with open(log_file, "wb") as log:
                handle = _ExecHandle(
                    subprocess.Popen(
                        cmd,
                        stdin=subprocess.DEVNULL,
                        stdout=log,
                        stderr=subprocess.STDOUT,
                        cwd=tmp,
                        start_new_session=True,
                        env=child_environment(),
                    )
                )
        stack.callback(handle.stop)  # on every way out: a child still running is stopped
        while True:
            try:
                rc = handle.wait(0.2)
            except ChildProcessError as exc:  # the zygote itself died (the pool replaces it)
                return {**error_row(task, str(exc)), "wall_s": time.perf_counter() - t0}
            if rc is not None:
                break
            if stop is not None and stop.is_set():
                return None
            if time.perf_counter() - t0 > task.timeout:
                return {
                    **error_row(task, f"timed out after {task.timeout:g} s wall clock"),
                    "wall_s": time.perf_counter() - t0,
                }
        wall = time.perf_counter() - t0
        if rc < 0:
            return {
                **error_row(task, f"worker process crashed: killed by {_signal_name(rc)}"),
                "wall_s": wall,
            }
        if rc != 0 or not result_file.is_file():
            tail = _tail(log_file)
            return {
                **error_row(
                    task, f"worker process exited with status {rc}{': ' + tail if tail else ''}"
                ),
                "wall_s": wall,
            }
        row = json.loads(result_file.read_text(encoding="utf-8"))
        row["wall_s"] = wall
        return row


class _ExecHandle:
    """A `python -m cosim.batch.child` process with the same interface."""

    def __init__(self, popen: subprocess.Popen) -> None:
        self.popen = popen

    def wait(self, timeout: float) -> int | None:
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self) -> None:
        if self.popen.poll() is None:
            self.popen.terminate()
            try:
                self.popen.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
