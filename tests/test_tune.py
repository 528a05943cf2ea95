"""`cosim tune ca-mpc`: a tiny study (2 trials, 1 short variant) writes a weights file the
planner loads; bad settings are a one-line error."""

from __future__ import annotations

import pytest

from cosim.cli import EXIT_ERROR, main
from cosim.features.vru.tune import tune_ca_mpc
from planners.ca_mpc.settings import CaMpcWeights, load_weights
from planners.registry import make_planner


@pytest.mark.slow
@pytest.mark.sumo
def test_tiny_study_writes_a_weights_file_the_planner_loads(tmp_path):
    out = tmp_path / "w.toml"
    res = tune_ca_mpc(out, trials=2, variants=1, seed=3, drive_time=1.5)
    assert len(res.trials) == 2
    assert res.trials[0][2] == CaMpcWeights().__dict__  # Table 1 is trial 0
    assert res.best_value == min(v for _, v, _ in res.trials)
    w = load_weights(out)
    assert w == res.best
    planner = make_planner("ca-mpc", {"weights_file": str(out), "q_j": 0.02})
    assert planner.weights.q_s == w.q_s and planner.weights.q_j == 0.02
    assert "objective" in out.read_text().splitlines()[0]


def test_cli_rejects_bad_tuning_settings(tmp_path, capsys):
    assert (
        main(["tune", "ca-mpc", "--trials", "0", "--out", str(tmp_path / "w.toml")]) == EXIT_ERROR
    )
    err = capsys.readouterr().err
    assert (
        err.startswith("cosim: error:") and "--trials" in err and len(err.strip().splitlines()) == 1
    )
    assert not (tmp_path / "w.toml").exists()
