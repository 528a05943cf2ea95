"""One run, start to finish: simulate, then write the run directory (log, metrics, plot, settings)."""

from __future__ import annotations

import platform
from pathlib import Path
from typing import Callable

from .loop import CoSimulation, LinkFactory, RunResult, in_process_links
from .metrics import run_metrics
from .plots import plot_run
from .recorder import LOG_COLUMNS
from .rundir import run_directory, write_json
from .scenario import Scenario
from .settings_io import to_plain


def _versions() -> dict:
    import casadi
    import numpy
    import shapely

    import sumo

    return {"python": platform.python_version(), "sumo": getattr(sumo, "__version__", "?"),
            "numpy": numpy.__version__, "shapely": shapely.__version__,
            "casadi": casadi.__version__}


def run_scenario(scenario: Scenario, out: Path, *, gui: bool = False,
                 link_factory: LinkFactory = in_process_links,
                 progress: Callable[[float], None] | None = None) -> tuple[Path, RunResult, dict]:
    """Run `scenario` and write `out/<scenario>-<timestamp>/`.

    :returns: (run directory, the result, the metrics)
    """
    with run_directory(out, scenario.name) as holder:
        scratch = holder[0]
        sim = CoSimulation(scenario, link_factory=link_factory, gui=gui,
                           sumo_log=scratch / "sumo.log")
        result = sim.run(progress=progress)
        result.log.to_parquet(scratch / "log.parquet", index=False)
        result.traffic.to_parquet(scratch / "traffic.parquet", index=False)
        metrics = run_metrics(result)
        write_json(scratch / "metrics.json", metrics)
        write_json(scratch / "events.json", [e.__dict__ for e in result.events])
        write_json(scratch / "settings.json", {
            "scenario": to_plain(scenario), "gui": gui, "versions": _versions(),
            "log_columns": dict(LOG_COLUMNS)})
        plot_run(result, scratch / "plot.png")
    return holder[0], result, metrics
