"""`cosim tune ca-mpc`: Optuna (TPE) over the CA-MPC weights on a set of urban-vru variants, as
the seed did for its initial guesses (D4.2 section 2.3, after Table 1).

Each trial samples the weights log-uniformly from a tenth to ten times Table 1's values (q_slack
from 1 to 100), runs every variant (urban-vru's `[spaces.zebra]`, in-process, one planner whose
weights are solver parameters: no rebuild per trial) and scores it against

- safety: 100 per collision, plus 10 per metre the clearance to a VRU fell below 1 m;
- comfort: (a_lon_max + a_lat_max) / 3 m/s^2 + (jerk_lon_max + jerk_lat_max) / 20 m/s^3;
- time: the seconds lost against driving the whole run at the departure speed.

The objective is the mean over the variants; the best trial's weights are written as a weights
file (`planners.ca_mpc.settings.load_weights` reads it: planner option `weights_file`). A trial
is a pure function of (weights, variants): the same seed gives the same study.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from planners.ca_mpc.planner import CaMpcPlanner
from planners.ca_mpc.settings import CaMpcSettings, CaMpcWeights, weights_toml

from ...errors import CosimError
from ...links import InProcessLink
from ...loop import CoSimulation
from ...metrics import run_metrics
from .variants import zebra_variants

TUNED = ("q_s", "q_c", "q_c_terminal", "q_r", "q_a", "q_omega", "q_j", "q_slack")
"""The weights a study searches over."""


class TuneError(CosimError):
    """Bad tuning settings."""


@dataclass(frozen=True)
class TuneResult:
    best: CaMpcWeights
    best_value: float
    trials: list
    """(trial number, objective, weights as a dict) for every trial."""
    path: Path


class _SharedLink(InProcessLink):
    def close(self) -> None:
        pass


def variant_score(metrics: dict, drive_time: float, v0: float) -> float:
    """Safety + comfort + time of one variant's metrics.json (see the module docstring)."""
    e = metrics["run"]["vru"]["EGO"]
    ego = metrics["egos"]["EGO"]
    clearance = e.get("min_dist_vru")
    safety = 100.0 * e["collisions"] + (
        10.0 * max(0.0, 1.0 - clearance) if clearance is not None else 0.0
    )
    comfort = (e.get("a_lon_max", 0.0) + e.get("a_lat_max", 0.0)) / 3.0 + (
        e.get("jerk_lon_max", 0.0) + e.get("jerk_lat_max", 0.0)
    ) / 20.0
    lost = max(drive_time - ego["distance"] / max(v0, 0.1), 0.0)
    return safety + comfort + lost


def evaluate(planner: CaMpcPlanner, weights: CaMpcWeights, scenarios, drive_time: float) -> float:
    planner.weights = weights
    scores = []
    for scen in scenarios:
        planner.reset()
        res = CoSimulation(scen, link_factory=lambda spec: _SharedLink(planner)).run()
        scores.append(variant_score(run_metrics(res), drive_time, scen.egos[0].depart_speed))
    return float(np.mean(scores))


def tune_ca_mpc(
    out: Path,
    trials: int = 20,
    variants: int = 4,
    seed: int = 0,
    drive_time: float = 5.0,
    settings: CaMpcSettings | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> TuneResult:
    """Run the study and write the best weights to `out` (a TOML weights file)."""
    if trials < 1 or variants < 1:
        raise TuneError(f"--trials and --variants must be >= 1, got {trials} and {variants}")
    if not drive_time > 0.0:
        raise TuneError(f"--drive-time must be > 0 s, got {drive_time}")
    out = Path(out)
    if out.exists() and out.is_dir():
        raise TuneError(f"--out '{out}' is a directory; give a file name")
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    scenarios = zebra_variants(
        variants, seed=seed, drive_time=drive_time, planner="ca-mpc", options={}
    )
    planner = CaMpcPlanner(settings or CaMpcSettings(v_ref_from_target=True))  # as urban-vru
    base = CaMpcWeights()
    history = []

    def objective(trial) -> float:
        kw = {}
        for name in TUNED:
            v = getattr(base, name)
            lo, hi = (1.0, 100.0) if name == "q_slack" else (v / 10.0, v * 10.0)
            kw[name] = trial.suggest_float(name, lo, hi, log=True)
        w = dataclasses.replace(base, **kw)
        value = evaluate(planner, w, scenarios, drive_time)
        history.append((trial.number, value, dataclasses.asdict(w)))
        if progress is not None:
            progress(trial.number, value)
        return value

    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({name: getattr(base, name) for name in TUNED})  # Table 1 first
    study.optimize(objective, n_trials=trials)
    best = dataclasses.replace(base, **study.best_params)
    text = weights_toml(
        best,
        f"cosim tune ca-mpc: {trials} trials on {variants} urban-vru variants "
        f"(seed {seed}, {drive_time:g} s each); objective {study.best_value:.4f} "
        f"(Table 1: {history[0][1]:.4f})",
    )
    tmp = out.with_name(f".{out.name}.partial")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(out)
    return TuneResult(best=best, best_value=float(study.best_value), trials=history, path=out)
