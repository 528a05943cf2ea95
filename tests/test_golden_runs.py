"""The four built-in scenarios give exactly their pinned outputs (`tests/golden_runs.py`):
metrics.json without wall-clock figures, and log.parquet without wall-clock columns, bit for bit.

Bit for bit holds in the environment that made them (`environment.json`: Python, machine, the
numeric packages); a failure elsewhere says which versions moved. A newer numpy or CasADi moves
the last digits (roundabout-platoon: 1e-11 m) and the MPCC's IPOPT iterates more (wet-evasion:
3e-5 m), and a discrete decision downstream (a VRU hold) can then amplify them."""

import json

import pandas as pd
import pytest
from golden_runs import DURATIONS, GOLDEN, environment_note, run_golden

pytestmark = [pytest.mark.slow, pytest.mark.sumo]


@pytest.mark.parametrize("name", list(DURATIONS))
def test_scenario_matches_its_golden_outputs(name, tmp_path):
    metrics, log = run_golden(name, tmp_path)
    want = json.loads((GOLDEN / f"{name}.metrics.json").read_text())
    note = environment_note()
    assert json.loads(json.dumps(metrics, sort_keys=True)) == want, note
    golden = pd.read_parquet(GOLDEN / f"{name}.log.parquet")
    assert list(log.columns) == list(golden.columns)
    try:
        pd.testing.assert_frame_equal(log, golden, check_exact=True)
    except AssertionError as err:
        raise AssertionError(f"{err}\n{note}") from None
