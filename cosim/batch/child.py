"""The process of one variant's simulation (see `cosim.batch.task.run_isolated`).

Two entry points with the same work: `child_entry(...)`, the target of a child forked from the
forkserver, and `python -m cosim.batch.child TASK.json RESULT.json [--inject-crash]`. A failure
that Python sees (bad input, SUMO refusing to start, a planner raising) is written as an error
row with its reason; a crash that kills the process is reported by the parent from the signal.
"""

from __future__ import annotations

import faulthandler
import json
import os
import sys
import tempfile
import time
from pathlib import Path


def run_task(task_data: dict, crash: bool = False) -> dict:
    """Run one variant in this process and return its result row.

    :param crash: die of a real SIGSEGV 0.5 s (simulated) into the run (fault injection)
    """
    from ..errors import CosimError
    from ..loop import CoSimulation
    from ..metrics import run_metrics
    from ..scenario import load_scenario
    from .table import flatten_metrics, wall_figures
    from .task import VariantTask, prepare_scenario

    task = VariantTask(**task_data)
    row: dict = {"variant": task.index, "params": task.params}
    with tempfile.TemporaryDirectory(prefix="variant-") as tmp:
        work = Path(tmp)
        try:
            scen = prepare_scenario(load_scenario(task.scenario), task, work / "files")

            def progress(t: float) -> None:
                if crash and t >= 0.5:
                    faulthandler._sigsegv()

            if task.keep_runs is None and task.planners == "in-process":
                result = CoSimulation(
                    scen, sumo_log=work / "sumo.log", run_id=f"batch-{task.variant_id}"
                ).run(progress=progress)
                metrics = run_metrics(result)
                run_dir = None
            else:
                from ..runner import run_scenario

                out = (
                    Path(task.keep_runs) / task.variant_id
                    if task.keep_runs is not None
                    else work / "runs"
                )
                run_dir, _, metrics = run_scenario(
                    scen,
                    out,
                    planners=task.planners,
                    progress=progress,
                    run_id=f"batch-{task.variant_id}-{os.getpid()}",
                )
        except (CosimError, ValueError, KeyError, RuntimeError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else ""
            return {**row, "status": "error", "error": f"{type(exc).__name__}: {reason}"}
    return {
        **row,
        "status": "ok",
        "error": "",
        "metrics": flatten_metrics(metrics),
        **wall_figures(metrics),
        "run_dir": None if run_dir is None else str(run_dir),
    }


def _write(row: dict, result_file: Path) -> None:
    tmp = result_file.with_suffix(".tmp")
    tmp.write_text(json.dumps(row, allow_nan=True), encoding="utf-8")
    tmp.replace(result_file)


def _die_with_parent() -> None:
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def child_entry(task_data: dict, result_file: str, log_file: str, crash: bool) -> None:
    """Target of a forked child: own session, output to `log_file`, result to `result_file`.

    On Linux the child also dies with its zygote (PR_SET_PDEATHSIG), so a zygote killed from
    outside leaves no simulation running on."""
    os.setsid()
    _die_with_parent()
    fd = os.open(log_file, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    faulthandler.enable()
    t0 = time.perf_counter()
    row = run_task(task_data, crash=crash)
    row["wall_s"] = time.perf_counter() - t0
    _write(row, Path(result_file))


def main(argv: list[str]) -> int:
    task_file, result_file = Path(argv[0]), Path(argv[1])
    task_data = json.loads(task_file.read_text(encoding="utf-8"))
    faulthandler.enable()
    t0 = time.perf_counter()
    row = run_task(task_data, crash="--inject-crash" in argv[2:])
    row["wall_s"] = time.perf_counter() - t0
    _write(row, result_file)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
