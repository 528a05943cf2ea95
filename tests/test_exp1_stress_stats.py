"""The rates and the paired comparison of `benchmarks/bench_exp1_stress.py` (issue 21) against
closed forms: the Wilson interval, the exact McNemar test, the per-variant misses."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_exp1_stress import mcnemar, misses, paired_lines, rate_lines, wilson  # noqa: E402

from cosim.metrics import run_metrics  # noqa: E402

Z = 1.959963984540054


def test_wilson_closed_forms():
    # no miss in n: the upper end is z^2 / (n + z^2)
    lo, hi = wilson(0, 50)
    assert lo == 0.0
    assert hi == pytest.approx(Z * Z / (50 + Z * Z), rel=1e-12)
    # all missed: symmetric
    lo, hi = wilson(50, 50)
    assert hi == 1.0 and lo == pytest.approx(50 / (50 + Z * Z), rel=1e-12)
    # half: centred at 1/2
    lo, hi = wilson(25, 50)
    assert 0.5 - lo == pytest.approx(hi - 0.5, rel=1e-12)
    assert all(math.isnan(v) for v in wilson(0, 0))


@given(st.integers(1, 400), st.data())
def test_wilson_contains_the_rate_and_shrinks(n, data):
    k = data.draw(st.integers(0, n))
    lo, hi = wilson(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0
    lo4, hi4 = wilson(4 * k, 4 * n)  # four times the variants, the same rate: narrower
    assert hi4 - lo4 < hi - lo + 1e-12


def test_mcnemar_exact():
    assert mcnemar(0, 0) == 1.0
    assert mcnemar(5, 0) == pytest.approx(2 / 32)  # 2 * (1/2)^5
    assert mcnemar(0, 5) == mcnemar(5, 0)
    assert mcnemar(3, 3) == 1.0
    # 7 against 1: 2 * (C(8,0) + C(8,1)) / 2^8
    assert mcnemar(7, 1) == pytest.approx(2 * (1 + 8) / 256)


@given(st.integers(0, 60), st.integers(0, 60))
def test_mcnemar_is_a_probability_and_symmetric(a, b):
    p = mcnemar(a, b)
    assert 0.0 < p <= 1.0
    assert p == mcnemar(b, a)


def _m(coll=0, clear=1.0, ttp=12.0):
    return {"collisions": coll, "min_dist_vru_moving": clear, "time_to_pass": ttp}


def test_misses_and_tables():
    assert misses(_m(), 0.5) == {"collision": False, "below margin": False, "never passed": False}
    assert misses(_m(coll=2, clear=0.3, ttp=None), 0.5) == dict.fromkeys(
        ("collision", "below margin", "never passed"), True
    )
    assert misses(_m(clear=None), 0.5)["below margin"] is False  # never moved near a VRU
    assert all(misses(None, 0.5).values())  # failed to run: a miss of every kind
    a = {0: _m(clear=0.3), 1: _m(), 2: _m(coll=1), 3: _m()}
    b = {0: _m(), 1: _m(clear=0.2), 2: _m(coll=1), 3: _m()}
    lines = rate_lines(a, 0.5)
    assert "below margin: 1 of 4, 25.0 %" in lines[2]
    assert "any of them: 2 of 4, 50.0 %" in lines[-1]
    paired = paired_lines(a, b, 0.5, "A", "B")
    below = next(line for line in paired if line.startswith("  below margin"))
    assert "both 0, only A 1 ['0'], only B 1 ['1'], neither 2; McNemar p = 1.000" in below
    coll = next(line for line in paired if line.startswith("  collision"))
    assert "both 1, only A 0 [], only B 0 []" in coll
    # keys of several seeds are labelled s<seed>:v<index>
    two = paired_lines({(1, 7): _m(clear=0.1)}, {(1, 7): _m()}, 0.5, "A", "B")
    assert "only A 1 ['s1:v7']" in two[2]


def _ego(x=0.0, y=0.0, heading=0.0, speed=2.0):
    from types import SimpleNamespace

    return SimpleNamespace(x=x, y=y, heading=heading, speed=speed, length=4.0, width=2.0)


def _foot(e):
    from shapely.geometry import Polygon

    c, s, hl, hw = math.cos(e.heading), math.sin(e.heading), e.length / 2, e.width / 2
    pts = [
        (e.x + c * a - s * b, e.y + s * a + c * b)
        for a, b in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))
    ]
    return Polygon(pts)


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_relative_position_sides_and_closing_speed(heading):
    """A VRU ahead is closed on at the car's speed, one behind is left at it, one beside is
    neither; the sides follow the car's frame whatever its heading."""
    from types import SimpleNamespace

    from bench_exp1_stress import relative_position

    e = _ego(3.0, -1.0, heading, speed=2.0)
    foot = _foot(e)
    c, s = math.cos(heading), math.sin(heading)

    def at(lon, lat):
        return SimpleNamespace(x=e.x + c * lon - s * lat, y=e.y + s * lon + c * lat)

    ahead = relative_position(e, at(3.0, 0.0), foot)
    assert ahead["side"] == "ahead" and ahead["closing"] == pytest.approx(2.0)
    behind = relative_position(e, at(-3.0, 0.0), foot)
    assert behind["side"] == "behind" and behind["closing"] == pytest.approx(-2.0)
    right = relative_position(e, at(-1.5, -1.6), foot)
    assert right["side"] == "beside right, rear half" and right["closing"] == pytest.approx(
        0.0, abs=1e-9
    )
    left = relative_position(e, at(1.0, 1.6), foot)
    assert left["side"] == "beside left, front half"
    assert left["lon"] == pytest.approx(1.0) and left["lat"] == pytest.approx(1.6)
    # diagonally off the front-left corner: closed on at the speed's share along the diagonal
    corner = relative_position(e, at(2.0 + 0.3, 1.0 + 0.4), foot)
    assert corner["closing"] == pytest.approx(2.0 * 0.3 / 0.5)


class _Raising:
    """A planner link whose planner raises every cycle (as a planner of code that does not
    match its settings did, mid-batch): the co-simulator stops the car as its fallback."""

    def submit(self, req):
        pass

    def result(self, req):
        self.failure_kind, self.last_error = "", "AttributeError: no attribute 'x'"
        return None

    def close(self):
        pass


def _clean_vru() -> dict:
    """`run.vru.EGO` of a variant without a miss, every figure `summary` reads."""
    times = dict.fromkeys(("solve_time_p50", "solve_time_p99", "solver_time_p50"), 0.004)
    return (
        _m()
        | times
        | {"solver_time_p99": 0.008, "hold_cycles": 0}
        | dict.fromkeys(("emergency_moving", "emergency_standing"), 0)
    )


def _batch_dir(tmp_path, runs: dict) -> Path:
    """A batch directory as `cosim batch` writes it: a row per variant naming its run's
    directory, where its metrics.json lies."""
    import json

    rows = tmp_path / "rows"
    rows.mkdir()
    for i, res in runs.items():
        run_dir = tmp_path / f"run{i}"
        run_dir.mkdir()
        m = run_metrics(res)
        m["run"]["vru"] = {"EGO": _clean_vru()}  # the VRU figures of a clean variant
        (run_dir / "metrics.json").write_text(json.dumps(m, default=float), encoding="utf-8")
        row = {"variant": i, "status": "ok", "run_dir": str(run_dir)}
        (rows / f"v{i:05d}.json").write_text(json.dumps(row), encoding="utf-8")
    return tmp_path


@pytest.mark.sumo
def test_a_planner_that_raises_fails_its_variant(tmp_path):
    """Its run stands still with 0 collisions and no clearance below the margin; the benchmark
    counts it as failed to run, not as a safe variant."""
    from bench_exp1_stress import _metrics, planner_faults, summary
    from verdict import Verdicts

    from cosim.links import InProcessLink
    from cosim.loop import CoSimulation
    from cosim.scenario import custom_scenario, load_scenario
    from planners.lane_follow import LaneFollowPlanner

    base = load_scenario("wet-evasion")
    scen = custom_scenario(base.net_file, base.egos[0].route, duration=2.0, target_speed=8.3)
    bad = CoSimulation(scen, link_factory=lambda spec: _Raising()).run()
    good = CoSimulation(scen, link_factory=lambda spec: InProcessLink(LaneFollowPlanner())).run()
    assert planner_faults(run_metrics(good)["run"]) == {}
    assert planner_faults(run_metrics(bad)["run"])["no_trajectories"] == 20
    per = _metrics(_batch_dir(tmp_path, {0: bad, 1: good}))
    assert per[0] is None and per[1] is not None
    v = Verdicts("bench_exp1_stress")
    lines = summary(per, 0.5, v)
    assert lines[0] == "variants: 2 (1 failed to run: ['0'])"
    assert [r.figure for r in v.rows if r.met is None] == ["every variant ran"]
    assert v.finish(None) == 1  # the benchmark's exit status
