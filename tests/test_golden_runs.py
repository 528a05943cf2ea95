"""The four built-in scenarios give exactly their pinned outputs (`tests/golden_runs.py`):
metrics.json without wall-clock figures, and log.parquet without wall-clock columns, bit for bit."""

import json

import pandas as pd
import pytest
from golden_runs import DURATIONS, GOLDEN, run_golden

pytestmark = [pytest.mark.slow, pytest.mark.sumo]


@pytest.mark.parametrize("name", list(DURATIONS))
def test_scenario_matches_its_golden_outputs(name, tmp_path):
    metrics, log = run_golden(name, tmp_path)
    want = json.loads((GOLDEN / f"{name}.metrics.json").read_text())
    assert json.loads(json.dumps(metrics, sort_keys=True)) == want
    golden = pd.read_parquet(GOLDEN / f"{name}.log.parquet")
    assert list(log.columns) == list(golden.columns)
    pd.testing.assert_frame_equal(log, golden, check_exact=True)
