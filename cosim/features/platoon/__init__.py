"""EXP2 (D4.2 section 3): a platoon in a roundabout, split by an unconnected vehicle.

The `[platoon]` table names the members (the leader first). Every step the monitor
(`monitor.PlatoonMonitor`) measures each follower's gap, finds intruders, and on a split sends
the platoon round the roundabout once more (`reroute`). Metrics under `run.platoon`, one row
per step and follower in `platoon.parquet`. `cosim bench trajectories` runs D4.2's Table 2
benchmark of the trajectory generators (`bench_trajectories`).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from ...errors import ScenarioError
from ..base import Feature
from .monitor import PlatoonMonitor, PlatoonSpec

if TYPE_CHECKING:  # pandas imported where it is used: the plug-in imports light, for the CLI
    import pandas as pd


class PlatoonFeature(Feature):
    name = "platoon"
    experiment = "EXP2"
    title = "platoon gap keeping, split by an intruder and reconnection"
    Settings = PlatoonSpec
    ego_field = "members"
    metric_units = {
        "gap_error_mean": "m",
        "gap_error_max": "m",
        "t_split": "s",
        "t_reconnect": "s",
        "time_to_reconnect": "s",
        "split": "-",
        "reconnected": "-",
        "rerouted": "-",
        "crossed_together": "-",
    }
    batch_columns = {
        "gap_error_mean": "platoon gap error, mean [m]",
        "gap_error_max": "platoon gap error, max [m]",
        "split": "1 when the platoon was split [-]",
        "reconnected": "1 when the platoon reconnected [-]",
        "time_to_reconnect": "time from split to reconnection [s]",
    }

    @classmethod
    def check(cls, settings: PlatoonSpec, egos, where: str) -> None:
        if len(settings.members) < 2:
            raise ScenarioError(f"{where}: needs at least two members")
        by_id = {e.id: e for e in egos}
        if len({by_id[m].route for m in settings.members}) != 1:
            raise ScenarioError(f"{where}: members must share one route")

    @classmethod
    def prepare_egos(cls, settings: PlatoonSpec, egos):
        """The platoon's gap law goes to its members' platoon planners."""
        shared = {"time_gap": settings.time_gap, "standstill": settings.standstill}
        return tuple(
            dataclasses.replace(e, planner_options={**shared, **e.planner_options})
            if e.id in settings.members and e.planner.startswith("platoon-")
            else e
            for e in egos
        )

    @classmethod
    def batch_row(cls, section: dict) -> dict[str, float]:
        from ..base import _num

        return {k: _num(section.get(k)) for k in cls.batch_columns}

    @classmethod
    def add_commands(cls, commands, bench) -> None:
        from .cli import add_bench_parser

        add_bench_parser(bench)

    def __init__(self, settings, ctx) -> None:
        super().__init__(settings, ctx)
        self.monitor = PlatoonMonitor(settings, ctx)

    def step(self, t: float, snap) -> None:
        self.monitor.step(t, snap)

    def metrics(self, result, egos) -> dict:
        return self.monitor.metrics()

    def frames(self) -> dict[str, pd.DataFrame]:
        import pandas as pd

        return {"platoon": pd.DataFrame(self.monitor.rows)}
