"""Regression checks, JUnit XML and reports on hand-made batch tables (no simulation runs)."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest

from cosim.batch.errors import BatchError
from cosim.batch.regression import (
    DEFAULT_RULES,
    Thresholds,
    check_baseline,
    compare,
    failures,
    load_thresholds,
)
from cosim.batch.report import write_junit, write_report
from cosim.batch.space import parse_variant_space
from cosim.batch.table import build_table, read_table, write_table

SPACE = parse_variant_space({"friction": {"uniform": [0.5, 1.0]}}, "t")


def table(values: dict[str, list], status=None, errors=None, friction=None):
    n = len(next(iter(values.values())))
    rows = []
    for i in range(n):
        r = {
            "variant": i,
            "scenario": "s",
            "status": (status or ["ok"] * n)[i],
            "error": (errors or [""] * n)[i],
            "friction": (friction or [0.5 + 0.1 * k for k in range(n)])[i],
        }
        r.update({k: v[i] for k, v in values.items()})
        rows.append(r)
    return build_table(rows, SPACE)


def test_table_round_trips_through_parquet_and_csv(tmp_path):
    t = table(
        {"a_lat_max": [1.0, 2.5, math.nan], "collisions": [0, 1, 0]},
        status=["ok", "ok", "error"],
        errors=["", "", "boom, with comma"],
        friction=[0.1234567890123456789, 0.7, 1 / 3],
    )
    pq, csv = write_table(t, tmp_path)
    for path in (pq, csv):
        back = read_table(path)
        pd.testing.assert_frame_equal(back, t, check_dtype=False)
    assert np.isnan(t["min_dist_vru"]).all()  # columns a run did not give are NaN


def test_rules_against_a_baseline_closed_form():
    base = table(
        {
            "a_lat_max": [2.0, 2.0, 2.0, 2.0],
            "min_dist_vru": [3.0, 3.0, math.nan, 3.0],
            "collisions": [0, 0, 0, 1],
        }
    )
    new = table(
        {
            "a_lat_max": [2.2, 2.21, 1.0, 2.0],
            "min_dist_vru": [2.5, 2.49, math.nan, 3.0],
            "collisions": [0, 0, 0, 1],
        }
    )
    rules = {
        "a_lat_max": {"max_rise_pct": 10.0},
        "min_dist_vru": {"max_drop": 0.5},
        "collisions": {"max_rise": 0.0},
    }
    checks = compare(new, Thresholds(rules, base, "b"), ["friction"]).set_index(
        ["variant", "metric"]
    )
    passed = checks["passed"]
    assert passed[(0, "a_lat_max")] == True and passed[(1, "a_lat_max")] == False  # noqa: E712
    assert passed[(0, "min_dist_vru")] == True and passed[(1, "min_dist_vru")] == False  # noqa: E712
    assert passed[(2, "min_dist_vru")] == True  # noqa: E712 - NaN in both: not measured anywhere
    assert passed[(3, "collisions")] == True  # noqa: E712 - as many as the baseline
    assert set(failures(checks.reset_index())["variant"]) == {1}


def test_absolute_rules_failed_runs_and_missing_baselines():
    base = table({"a_lat_max": [2.0]}, friction=[0.5])
    new = table(
        {"a_lat_max": [5.0, 1.0, 1.0]},
        status=["ok", "ok", "error"],
        errors=["", "", "worker process crashed: killed by SIGSEGV"],
    )
    rules = {"a_lat_max": {"max": 4.0, "max_rise": 0.5}}
    checks = compare(new, Thresholds(rules, base, "b"), ["friction"])
    by = {(r.variant, r.rule): r for r in checks.itertuples()}
    assert by[(0, "max")].passed == False and by[(0, "max_rise")].passed == False  # noqa: E712
    assert by[(1, "max")].passed == True and pd.isna(by[(1, "max_rise")].passed)  # noqa: E712 - no baseline row
    assert by[(2, "max")].passed == False and "SIGSEGV" in by[(2, "max")].message  # noqa: E712


def test_baseline_from_another_seed_or_scenario_is_refused():
    base = table({"a_lat_max": [2.0]}, friction=[0.9])
    new = table({"a_lat_max": [2.0]}, friction=[0.6])
    with pytest.raises(BatchError, match="variant 0 has friction"):
        compare(new, Thresholds(DEFAULT_RULES, base, "b"), ["friction"])
    with pytest.raises(BatchError, match="is a batch of s, not other"):
        check_baseline(Thresholds(DEFAULT_RULES, base, "b"), "other", {0: {"friction": 0.9}})
    check_baseline(
        Thresholds(DEFAULT_RULES, base, "b"), "s", {0: {"friction": 0.9}, 1: {"friction": 0.1}}
    )


def test_thresholds_file(tmp_path):
    t = table({"a_lat_max": [2.0], "collisions": [0]})
    write_table(t, tmp_path)
    f = tmp_path / "limits.toml"
    f.write_text('baseline = "results.parquet"\n[metrics.a_lat_max]\nmax_rise_pct = 5\nmax = 3.0\n')
    th = load_thresholds(f)
    assert th.rules == {"a_lat_max": {"max_rise_pct": 5.0, "max": 3.0}}
    assert th.baseline is not None and len(th.baseline) == 1
    for text, match in [
        ("[metrics.a_lat_maxx]\nmax = 1\n", "unknown metric 'a_lat_maxx'"),
        ("[metrics.a_lat_max]\nmost = 1\n", "unknown rule 'most'"),
        ("[metrics.a_lat_max]\nmax_rise = 1\n", "names no baseline table"),
        ("[metrics.a_lat_max]\nmax_rise = -1\nbaseline = 1\n", "must be >= 0"),
        ("speed = 1\n", "unknown key 'speed'"),
        ("[metrics.a_lat_max\n", "malformed TOML"),
    ]:
        f.write_text(text)
        with pytest.raises(BatchError, match=match):
            load_thresholds(f)
    with pytest.raises(BatchError, match="does not exist"):
        load_thresholds(tmp_path / "nope.csv")


@pytest.mark.slow
def test_junit_and_report(tmp_path):
    base = table({"a_lat_max": [2.0, 2.0, 2.0], "min_dist_vru": [3.0, 3.0, 3.0]})
    new = table(
        {"a_lat_max": [2.0, 3.0, 2.0], "min_dist_vru": [3.0, 1.0, 3.0]},
        status=["ok", "ok", "error"],
        errors=["", "", "SimulationError: SUMO did not start"],
    )
    checks = compare(new, Thresholds(DEFAULT_RULES, base, "b"), ["friction"])
    write_junit(new, checks, ["friction"], tmp_path / "junit.xml", suite="s")
    root = ET.parse(tmp_path / "junit.xml").getroot()
    suite = root.find("testsuite")
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("3", "1", "1")
    cases = suite.findall("testcase")
    assert cases[0].find("failure") is None and cases[0].find("error") is None
    fail = cases[1].find("failure")
    assert "a_lat_max" in fail.text and "min_dist_vru" in fail.text
    assert "SUMO did not start" in cases[2].find("error").get("message")
    for fmt in ("md", "html"):
        path = write_report(new, checks, ["friction"], tmp_path, title="t", fmt=fmt, baseline=base)
        text = path.read_text()
        assert "distributions.png" in text and "Worst variants" in text and "Regressions" in text
        assert "SUMO did not start" in text
    assert (tmp_path / "distributions.png").stat().st_size > 1000
