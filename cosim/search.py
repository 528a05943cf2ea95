"""Falsification search: Optuna (TPE, seeded) over a scenario's variant space for the variants
that are worst on one batch-table column, compared with random sampling at the same budget.

The space is the one `cosim batch` draws from (`Scenario.space(name)`): uniform entries are
searched over their interval, normal ones over their clip interval (the key's domain without
one), integers over theirs, choices as categories, fixed ones stay fixed. Random sampling is
the batch's own draw (`VariantSpace.draw(seed, i)`, variant i of the batch seeded `seed`). Both
run through the batch machinery (`VariantTask`, `run_isolated`, a `LocalPool` or a
`DaskCluster`), `jobs` at a time: the search asks for that many trials at once and tells their
results when they come back, so the order of the trials is fixed for a given (seed, jobs).

The objective is minimised when the column's worse side is its smaller value
(`batch.table.smaller_is_worse`), else maximised. A run that fails or cannot measure the column
(NaN), or whose planner did not answer every cycle (`batch.table.planner_faults`: a planner that
raises leaves the car standing, which would look benign; unless those counts are the objective),
is a failed trial and does not count as found.

Output (OUT): `search.csv` and `random.csv` (one row per run: index, params, objective, best so
far), `search.png` (best so far against runs, both curves), `report.md`, and `worst/NN-TAG/`:
the `top` worst variants found (by either method) as scenario folders that `cosim run FOLDER`
runs exactly as the search ran them (`write_variant_folder`): with planner processes (lockstep
waits for every answer) or `--in-process`, as the search ran its planners.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .batch.errors import BatchError, VariantSpaceError
from .batch.execute import Executor
from .batch.table import PLANNER_FAULTS, metric_columns, planner_faults, smaller_is_worse
from .batch.task import VariantTask, prepare_scenario
from .scenario import Scenario, load_scenario
from .settings_io import to_plain


class SearchError(BatchError):
    """Bad search input (objective, budget, space) or a variant folder that would not
    reproduce its variant."""


@dataclass(frozen=True)
class SearchConfig:
    """What `cosim search` was asked to do."""

    scenario: str
    """Built-in scenario name or a scenario folder."""
    objective: str
    """A batch-table column of the scenario (`batch.table.metric_columns`)."""
    budget: int
    """Runs of the search, and of the random sampling beside it."""
    out: Path
    space: str | None = None
    seed: int = 0
    """Seed of the sampler and of the random draws."""
    jobs: int = 1
    """Trials asked for at once (the executor's parallelism)."""
    top: int = 3
    """Worst variants written as scenario folders."""
    random: bool = True
    """Run the random-sampling comparison."""
    duration: float | None = None
    timeout: float = 600.0


@dataclass
class Trial:
    method: str
    """"search" or "random"."""
    index: int
    params: dict
    value: float
    """The objective (NaN: failed or not measured)."""
    status: str
    error: str = ""


@dataclass
class SearchResult:
    trials: list[Trial]
    minimise: bool
    directory: Path
    worst: list[Path]

    def best_so_far(self, method: str) -> list[float]:
        return best_so_far([t.value for t in self.trials if t.method == method], self.minimise)


def best_so_far(values: list[float], minimise: bool) -> list[float]:
    """The worst objective found after each run (NaN until one is found)."""
    out, best = [], math.nan
    for v in values:
        if math.isfinite(v) and (not math.isfinite(best) or (v < best if minimise else v > best)):
            best = v
        out.append(best)
    return out


def check_search(cfg: SearchConfig) -> tuple[Scenario, object, bool]:
    """(scenario, space, minimise) or a SearchError before anything runs or is written."""
    scen = load_scenario(cfg.scenario)
    columns = metric_columns(scen.features)
    if cfg.objective not in columns or cfg.budget < 1:
        what = (
            f"unknown objective '{cfg.objective}'"
            if cfg.objective not in columns
            else f"--budget must be >= 1, got {cfg.budget}"
        )
        raise SearchError(f"{what}; valid objectives for {scen.name}: {', '.join(columns)}")
    space = scen.space(cfg.space)
    if not space:
        table = "[variants]" if cfg.space is None else f"[spaces.{cfg.space}]"
        raise VariantSpaceError(
            f"scenario '{scen.name}' has no {table} table in its scenario.toml; "
            f"`cosim search` searches one"
        )
    if cfg.jobs < 1:
        raise SearchError(f"--jobs must be >= 1, got {cfg.jobs}")
    return scen, space, smaller_is_worse(cfg.objective)


def optuna_distributions(space) -> tuple[dict, dict]:
    """(Optuna distributions of the searched keys, the fixed keys' values)."""
    from optuna.distributions import (
        CategoricalDistribution,
        FloatDistribution,
        IntDistribution,
    )

    dists, fixed = {}, {}
    for d in space.entries:
        if d.form == "fixed":
            fixed[d.key] = d.draw(None)
        elif d.form == "choice":
            dists[d.key] = CategoricalDistribution(list(d.args))
        elif d.form == "integers":
            dists[d.key] = IntDistribution(int(d.args[0]), int(d.args[1]))
        else:
            lo, hi = d.bounds()
            dists[d.key] = FloatDistribution(float(lo), float(hi))
    return dists, fixed


def _task(cfg: SearchConfig, scen_ref: str, index: int, params: dict) -> VariantTask:
    return VariantTask(
        scenario=scen_ref,
        index=index,
        params=params,
        duration=cfg.duration,
        timeout=cfg.timeout,
        space=cfg.space,
    )


def _value(row: dict, objective: str) -> tuple[float, str, str]:
    """(objective, status, error) of a batch row: a run whose planner did not answer every
    cycle (`table.planner_faults`) is a failed trial ("planner-fault"), not a benign one,
    unless the objective is one of those counts (a search for them)."""
    if row.get("status") != "ok":
        return math.nan, "error", str(row.get("error", ""))
    faults = {} if objective in PLANNER_FAULTS else planner_faults(row.get("metrics") or {})
    if faults:
        return math.nan, "planner-fault", f"the planner did not answer every cycle: {faults}"
    v = (row.get("metrics") or {}).get(objective)
    v = math.nan if v is None else float(v)
    return v, "ok", ""


def run_search(
    cfg: SearchConfig, executor: Executor, progress: Callable[[str, int], None] | None = None
) -> SearchResult:
    """Search, sample at random, write OUT (see the module doc)."""
    import optuna

    from sumo_nets import scenario_names

    scen, space, minimise = check_search(cfg)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    ref = cfg.scenario if cfg.scenario in scenario_names() else str(Path(cfg.scenario).resolve())
    dists, fixed = optuna_distributions(space)
    with tempfile.TemporaryDirectory() as tmp:  # variant 0 applies cleanly before any run
        prepare_scenario(scen, _task(cfg, ref, 0, space.draw(cfg.seed, 0)), Path(tmp))
    trials: list[Trial] = []

    def run(method: str, tasks: list[VariantTask]) -> dict[int, dict]:
        rows: dict[int, dict] = {}

        def on_done(task: VariantTask, row: dict) -> None:
            rows[task.index] = row
            if progress is not None:
                progress(method, len(rows))

        executor.run(tasks, on_done)
        return rows

    # random start-up trials: a quarter of the budget, 2 to 10 (Optuna's default is 10, which
    # would leave a small budget without any TPE step)
    startup = max(2, min(10, cfg.budget // 4))
    sampler = optuna.samplers.TPESampler(seed=cfg.seed, n_startup_trials=startup)
    study = optuna.create_study(direction="minimize" if minimise else "maximize", sampler=sampler)
    done = 0
    while done < cfg.budget:
        batch = [study.ask(dists) for _ in range(min(cfg.jobs, cfg.budget - done))]
        params = {t.number: {**t.params, **fixed} for t in batch}
        tasks = [
            _task(cfg, ref, t.number, {k: params[t.number][k] for k in space.keys}) for t in batch
        ]
        rows = run("search", tasks)
        for t, task in zip(batch, tasks):
            v, status, err = _value(rows.get(task.index, {"status": "error"}), cfg.objective)
            if math.isfinite(v):
                study.tell(t, v)
            else:
                study.tell(t, state=optuna.trial.TrialState.FAIL)
            trials.append(Trial("search", task.index, task.params, v, status, err))
        done += len(batch)
    if cfg.random:
        tasks = [_task(cfg, ref, i, space.draw(cfg.seed, i)) for i in range(cfg.budget)]
        rows = run("random", tasks)
        for task in tasks:
            v, status, err = _value(rows.get(task.index, {"status": "error"}), cfg.objective)
            trials.append(Trial("random", task.index, task.params, v, status, err))
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    result = SearchResult(trials, minimise, out, [])
    _write_tables(result, out, cfg.objective)
    found = sorted(
        (t for t in trials if math.isfinite(t.value)),
        key=lambda t: (t.value if minimise else -t.value, t.method, t.index),
    )
    seen: set[str] = set()
    worst_dir = out / "worst"
    if worst_dir.exists():
        shutil.rmtree(worst_dir)
    for t in found:
        key = json.dumps(t.params, sort_keys=True)
        if key in seen:
            continue
        seen.add(key)
        k = len(result.worst)
        dest = worst_dir / f"{k:02d}-{t.method}-{t.index:05d}"
        write_variant_folder(scen, _task(cfg, ref, t.index, t.params), dest)
        result.worst.append(dest)
        if len(result.worst) >= cfg.top:
            break
    _plot(result, out / "search.png", cfg.objective)
    _report(result, cfg, scen, out / "report.md")
    return result


def _write_tables(result: SearchResult, out: Path, objective: str) -> None:
    import pandas as pd

    for method in ("search", "random"):
        ts = [t for t in result.trials if t.method == method]
        if not ts:
            continue
        best = result.best_so_far(method)
        df = pd.DataFrame(
            [
                {"run": i + 1, "index": t.index, **t.params, objective: t.value,
                 "best_so_far": b, "status": t.status, "error": t.error}
                for i, (t, b) in enumerate(zip(ts, best))
            ]
        )  # fmt: skip
        df.to_csv(out / f"{method}.csv", index=False)


def _plot(result: SearchResult, path: Path, objective: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for method, style in (("search", "-"), ("random", "--")):
        best = result.best_so_far(method)
        if best:
            ax.step(range(1, len(best) + 1), best, style, where="post", marker=".", label=method)
    side = "smaller" if result.minimise else "larger"
    ax.set_xlabel("runs")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.set_ylabel(f"worst {objective} so far ({side} is worse)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _report(result: SearchResult, cfg: SearchConfig, scen: Scenario, path: Path) -> None:
    lines = [
        f"# cosim search: {scen.name}, objective `{cfg.objective}`",
        "",
        f"- variant space: {cfg.space or 'variants'}; seed {cfg.seed}; budget {cfg.budget} "
        f"runs per method; {'minimised' if result.minimise else 'maximised'} (its worse side)",
        "- search: Optuna TPE (seeded); random: the batch's own draws (variant i of seed S)",
        "",
        "| method | runs | failed | worst found | after run |",
        "|---|---|---|---|---|",
    ]
    for method in ("search", "random"):
        ts = [t for t in result.trials if t.method == method]
        if not ts:
            continue
        best = result.best_so_far(method)
        final = best[-1]
        first = next((i + 1 for i, b in enumerate(best) if b == final), "-")
        lines.append(
            f"| {method} | {len(ts)} | {sum(t.status != 'ok' for t in ts)} | "
            f"{final:.6g} | {first} |"
        )
    lines += [
        "",
        "![best so far](search.png)",
        "",
        "## Worst variants (cosim run FOLDER)",
        "",
        "The search ran the planners in-process, as `cosim batch` does. `cosim run FOLDER` "
        "(planner processes, lockstep: every answer awaited) and `cosim run --in-process "
        "FOLDER` give the same log (`missed_answers` in metrics.json stays 0 unless a planner "
        "hangs for the 30 s hang guard).",
        "",
    ]
    for d in result.worst:
        lines.append(f"- `{d.relative_to(result.directory)}`")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


# -- variant folders -----------------------------------------------------------------------

_TABLES = {
    "info": "scenario",
    "sim": "sim",
    "vehicle": "vehicle",
    "control": "control",
    "v2x": "v2x",
    "plant": "plant",
}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        items = ", ".join(
            f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items() if x is not None
        )
        return "{ " + items + " }"
    raise SearchError(f"cannot write {type(v).__name__} to TOML")


def dumps_toml(data: dict) -> str:
    """TOML text of a scenario.toml-shaped dict: top-level tables and arrays of tables, their
    nested tables inline."""
    out: list[str] = []
    for name, value in data.items():
        if isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
            for item in value:
                out.append(f"[[{name}]]")
                out += [
                    f"{json.dumps(k)} = {_toml_value(v)}" for k, v in item.items() if v is not None
                ]
                out.append("")
        elif isinstance(value, dict):
            out.append(f"[{json.dumps(name)}]")
            out += [
                f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items() if v is not None
            ]
            out.append("")
        else:
            raise SearchError(f"scenario.toml key '{name}' is not a table")
    return "\n".join(out)


def _changed(base: dict, new: dict) -> dict:
    return {k: v for k, v in new.items() if base.get(k) != v}


def _comparable(scen: Scenario) -> dict:
    """The scenario as plain data without where it lies (name, folder, file locations) but
    with the files' contents."""
    plain = to_plain(scen)
    for k in ("name", "folder"):
        plain.pop(k, None)
    info = plain["info"]
    info["net"] = Path(scen.net_file).name
    info["routes"] = [p.read_text(encoding="utf-8") for p in scen.route_files]
    info["additional"] = [p.read_text(encoding="utf-8") for p in scen.additional_files]
    return plain


def write_variant_folder(scenario: Scenario, task: VariantTask, dest: Path) -> Path:
    """Write the scenario folder of one variant to `dest`: a copy of the scenario's folder, the
    variant's rewritten SUMO files beside the originals, and a scenario.toml with every field
    the variant changed. Checked: loading `dest` gives the scenario the variant runs (files'
    contents included), else SearchError (and nothing is left at `dest`)."""
    dest = Path(dest)
    if dest.exists():
        shutil.rmtree(dest)
    with tempfile.TemporaryDirectory() as tmp:
        variant = prepare_scenario(scenario, task, Path(tmp) / "files")
        shutil.copytree(scenario.folder, dest)
        data = tomllib.loads((scenario.folder / "scenario.toml").read_text(encoding="utf-8"))
        base_p, var_p = to_plain(scenario), to_plain(variant)
        info = _changed(base_p["info"], var_p["info"])
        for field in ("routes", "additional"):
            if field in info:
                names = []
                files = variant.route_files if field == "routes" else variant.additional_files
                for p in files:
                    if Path(p).parent.resolve() == scenario.folder.resolve():
                        names.append(Path(p).name)
                    else:
                        name = f"variant-{Path(p).name}"
                        shutil.copyfile(p, dest / name)
                        names.append(name)
                info[field] = names
        for section, table in _TABLES.items():
            changed = info if section == "info" else _changed(base_p[section], var_p[section])
            if changed:
                data.setdefault(table, {}).update(changed)
        for name in variant.features:
            changed = _changed(base_p["features"].get(name, {}), var_p["features"][name])
            if changed:
                data.setdefault(name, {}).update(changed)
        egos = data.get("ego", [])
        for i, (b, v) in enumerate(zip(base_p["egos"], var_p["egos"])):
            egos[i].update(_changed(b, v))
        # the provenance goes to variant.json: scenario.toml is mapped strictly
        (dest / "scenario.toml").write_text(dumps_toml(data), encoding="utf-8")
        (dest / "variant.json").write_text(
            json.dumps(
                {"scenario": scenario.name, "space": task.space or "variants",
                 "index": task.index, "params": task.params, "duration": task.duration},
                indent=1,
            )
            + "\n",
            encoding="utf-8",
        )  # fmt: skip
        try:
            again = load_scenario(str(dest))
            same = _comparable(again) == _comparable(variant)
        except Exception as exc:  # noqa: BLE001 - any failure to load is a failed write
            shutil.rmtree(dest, ignore_errors=True)
            raise SearchError(f"the variant folder {dest} does not load: {exc}") from None
        if not same:
            shutil.rmtree(dest, ignore_errors=True)
            raise SearchError(
                f"the variant folder {dest} would not reproduce variant {task.index} of "
                f"{scenario.name} (a key its scenario.toml cannot carry)"
            )
    return dest
