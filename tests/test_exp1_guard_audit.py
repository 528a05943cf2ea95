"""The information audit of bench_exp1_stress (issue 21) on two of the default planner's misses
of the 0.5 m margin while moving, each a real run of a seeded stress variant (seed 0), in
process, with predictions from V2X only:

- v13 (0.306 m over 90 s): ped_2 walks west along the kerb line past the right side of the car
  standing at the west zebra. Her newest report, 2.5 s old, is dropped at vru_track_timeout and
  the car starts at once while she is still beside it: class S (the tracker still held her
  report, too old to count);
- v25 (0.333 m): peds_SN.0 stands at the west zebra's south kerb end while the car pulls away
  past her. The roadside unit's view of her is blocked by the car itself, and its own sensor
  (120 degrees ahead) does not see beside it: no report of her for about 10 s, class U.

The audit reruns the variant as the batch does; the rerun's clearance is the batch's figure."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_exp1_stress import audit_line, audit_variant  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.sumo]


def test_the_audit_classes_a_report_dropped_beside_the_car_as_stale(tmp_path):
    a = audit_variant(0, 13, {}, 0.5, tmp_path / "v13", drive_time=30.0)
    assert a["rerun_clearance"] == pytest.approx(0.306, abs=5e-4)
    assert a["vru"] == "ped_2" and a["class"] == "S"
    assert not a["counted"] and a["age"] > 2.5  # held by the tracker, older than the timeout
    assert "S ped_2" in audit_line(13, a["rerun_clearance"], a)


def test_the_audit_classes_a_walker_hidden_by_the_car_as_unseen(tmp_path):
    a = audit_variant(0, 25, {}, 0.5, tmp_path / "v25", drive_time=30.0)
    assert a["rerun_clearance"] == pytest.approx(0.333, abs=5e-4)
    assert a["vru"] == "peds_SN.0" and a["class"] == "U"
    assert a["age"] is None and a["last_report"] is not None and a["last_report"] > 6.0
