"""A batch, start to finish: draw the variants, run the missing ones, write the table."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from sumo_nets import scenario_names

from ..scenario import load_scenario
from .apply import check_space
from .errors import BatchInterrupted, VariantSpaceError
from .execute import Executor
from .space import Variant
from .store import BatchDir, flat_row, scenario_digest
from .table import build_table, timings_table, write_table
from .task import PlannerMode, VariantTask, prepare_scenario

Progress = Callable[[int, int, int], None]
"""progress(finished, failed, remaining) after each variant (and once at the start)."""


@dataclass(frozen=True)
class BatchConfig:
    """What `cosim batch` was asked to do."""

    scenario: str
    """Built-in scenario name or a scenario folder / scenario.toml."""
    variants: int
    """Number of variants (indices 0 .. variants - 1)."""
    out: Path
    """The batch directory."""
    seed: int = 0
    """Seed of the variant draws."""
    space: str | None = None
    """The variant space: None for `[variants]`, else a `[spaces.NAME]` of the scenario."""
    duration: float | None = None
    """Simulated time per run [s] (None: the scenario's)."""
    planner: str | None = None
    planner_options: dict[str, Any] = field(default_factory=dict)
    planners: PlannerMode = "in-process"
    keep_runs: bool = False
    """Keep each variant's run directory under OUT/runs/."""
    resume: bool = False
    retry_failed: bool = False
    """With resume: run the variants that ended in an error row again."""
    timeout: float = 600.0
    """Wall-clock limit per run [s]."""


@dataclass
class BatchResult:
    table: pd.DataFrame
    directory: Path
    ran: int
    """Variants run by this call (the others came from an earlier, resumed batch)."""
    failed: int
    """Error rows in the table."""


def _definition(cfg: BatchConfig, scen) -> dict:
    return {
        "scenario": scen.name,
        "scenario_digest": scenario_digest(scen),
        "seed": cfg.seed,
        "space_name": cfg.space or "variants",
        "space": scen.space(cfg.space).to_plain(),
        "duration": cfg.duration,
        "planner": cfg.planner,
        "planner_options": dict(sorted(cfg.planner_options.items())),
        "planners": cfg.planners,
    }


def plan_batch(cfg: BatchConfig):
    """Load and check everything before anything runs: (scenario, variants, tasks)."""
    scen = load_scenario(cfg.scenario)
    space = scen.space(cfg.space)
    if not space:
        table = "[variants]" if cfg.space is None else f"[spaces.{cfg.space}]"
        raise VariantSpaceError(
            f"scenario '{scen.name}' has no {table} table in its scenario.toml; "
            f"`cosim batch` needs one"
        )
    if cfg.variants < 1:
        raise VariantSpaceError(f"--variants must be >= 1, got {cfg.variants}")
    if not 0 <= cfg.seed < 2**63:
        raise VariantSpaceError(f"--seed must be in [0, 2^63), got {cfg.seed}")
    check_space(scen, space)
    variants = [Variant(i, space.draw(cfg.seed, i)) for i in range(cfg.variants)]
    keep = str((Path(cfg.out) / "runs").resolve()) if cfg.keep_runs else None
    # a scenario given by path reaches the workers as an absolute path (their cwd is not ours)
    where = cfg.scenario if cfg.scenario in scenario_names() else str(Path(cfg.scenario).resolve())
    tasks = [
        VariantTask(
            scenario=where,
            index=v.index,
            params=v.params,
            duration=cfg.duration,
            planner=cfg.planner,
            planner_options=dict(cfg.planner_options),
            planners=cfg.planners,
            keep_runs=keep,
            timeout=cfg.timeout,
            space=cfg.space,
        )
        for v in variants
    ]
    with tempfile.TemporaryDirectory() as tmp:  # the overrides and variant 0 apply cleanly
        prepare_scenario(scen, tasks[0], Path(tmp))
    return scen, variants, tasks


def run_batch(
    cfg: BatchConfig, executor: Executor, progress: Progress | None = None
) -> BatchResult:
    """Run the batch `cfg` on `executor`; write OUT/results.{parquet,csv} and OUT/timings.csv.

    :raises BatchInterrupted: on Ctrl-C, after writing the table of the finished variants
    """
    scen, variants, tasks = plan_batch(cfg)
    store = BatchDir(Path(cfg.out))
    store.open(_definition(cfg, scen), cfg.resume)
    done = store.finished() if cfg.resume else {}
    if cfg.retry_failed:
        done = {i: r for i, r in done.items() if r.get("status") == "ok"}
    todo = [t for t in tasks if t.index not in done]
    wanted = {v.index for v in variants}
    counts = {
        "finished": sum(1 for i in done if i in wanted),
        "failed": sum(1 for i, r in done.items() if i in wanted and r["status"] != "ok"),
    }
    if progress is not None:
        progress(counts["finished"], counts["failed"], len(todo))
    ran = 0

    def on_done(task: VariantTask, row: dict) -> None:
        nonlocal ran
        row = {
            "scenario": scen.name,
            "error": "",
            **row,
            "variant": task.index,
            "params": task.params,
        }
        store.write_row(row)
        done[task.index] = row
        ran += 1
        counts["finished"] += 1
        counts["failed"] += row["status"] != "ok"
        if progress is not None:
            progress(counts["finished"], counts["failed"], len(todo) - ran)

    interrupted = False
    try:
        executor.run(todo, on_done)
    except KeyboardInterrupt:
        interrupted = True
    # from disk: a row written just as Ctrl-C came is in the table too
    rows = [flat_row(r) for i, r in store.finished().items() if i in wanted]
    table = build_table(rows, scen.space(cfg.space), list(scen.features))
    write_table(table, store.path)
    timings_table(rows).to_csv(store.path / "timings.csv", index=False)
    if interrupted:
        raise BatchInterrupted(
            f"interrupted: {len(rows)} of {len(variants)} variants finished and kept in "
            f"{store.path}; run again with --resume to complete the batch",
            finished=len(rows),
            remaining=len(variants) - len(rows),
        )
    return BatchResult(
        table=table, directory=store.path, ran=ran, failed=int((table["status"] != "ok").sum())
    )
