"""The statistics the recording and scale benchmarks print (issues 17 and 19), against closed
forms: the order-statistics interval of a median, and the per-ego-step parts of a step."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from bench_recording import median_interval  # noqa: E402
from bench_scale import PARTS, parts_lines  # noqa: E402


def test_median_interval_closed_forms():
    # n = 12: k = 3 covers 1 - 2 (1 + 12 + 66) / 4096; k = 4 would cover less than 95 %
    lo, hi, cover = median_interval([float(i) for i in range(12)])
    assert (lo, hi) == (2.0, 9.0)
    assert cover == pytest.approx(1.0 - 2.0 * 79 / 4096)
    assert 1.0 - 2.0 * (79 + 220) / 4096 < 0.95
    # n = 6: only (min, max), covering 1 - 2 / 64
    assert median_interval([3.0, 1.0, 2.0, 6.0, 5.0, 4.0]) == (1.0, 6.0, 1.0 - 2.0 / 64)
    # n = 5: even (min, max) covers 1 - 2 / 32 < 95 %: no interval
    assert median_interval([1.0, 2.0, 3.0, 4.0, 5.0]) is None


@given(st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=40))
def test_median_interval_contains_the_median(xs):
    lo, hi, cover = median_interval(xs)
    xs = sorted(xs)
    n = len(xs)
    median = (xs[(n - 1) // 2] + xs[n // 2]) / 2.0
    assert lo <= median <= hi
    assert 0.95 <= cover <= 1.0
    k = xs.index(lo) + 1  # the order statistic's rank (ties: the first)
    assert k <= n // 2


def test_parts_lines_subtract_the_nested_calls():
    """The planner's time is taken out of the answers', the safety measures' out of the
    control's; the rest is what no part covers; each per ego-step in microseconds."""
    labels = [label for *_, label in PARTS]
    parts = dict.fromkeys(labels, 0.0)
    parts[labels[0]] = 0.3  # snapshot
    parts[labels[4]] = 1.0  # answers, planner included
    parts[labels[5]] = 0.9  # control, safety included
    parts[labels[6]] = 0.4  # safety
    run = {"steps": 100, "egos": 2, "cpu": 3.0, "planner": 0.8, "parts": parts}
    lines = parts_lines({"parts_run": run}, floor=1e-5)
    per = 200.0
    got = {line.split("us", 1)[1].strip(): float(line.split()[0]) for line in lines[1:]}
    assert got[labels[0]] == pytest.approx(1e6 * 0.3 / per)
    assert got[labels[4]] == pytest.approx(1e6 * 0.2 / per)
    assert got[labels[5]] == pytest.approx(1e6 * 0.5 / per)
    assert got[labels[6]] == pytest.approx(1e6 * 0.4 / per)
    rest = 3.0 - 0.8 - (0.3 + 0.2 + 0.5 + 0.4)
    assert got["the rest of the loop (features, observers, glue)"] == pytest.approx(
        1e6 * rest / per
    )
    assert "3x the floor = 30.0 us" in lines[0]
    assert math.isclose(sum(got.values()) * per / 1e6, 3.0 - 0.8, rel_tol=1e-3)


def _tmpc_cycle(prepare, guidance, choice, early, guided):
    return {
        "prepare": prepare,
        "guidance": guidance,
        "choice": choice,
        "jobs": [early, *guided],
        "early": [True] + [False] * len(guided),
    }


def test_tmpc_cycle_schedule_and_floor_closed_forms():
    from bench_ca_mpc import cycle_floor, idle_cycle

    # prepare 1; guidance 2 beside the unguided job 4 (two runnable on 2 cores); the guided 3, 3
    # then take the free worker and the second when the unguided ends: 1 + 2 + 2 + 1 + 2 + choice 1
    c = _tmpc_cycle(1.0, 2.0, 1.0, 4.0, [3.0, 3.0])
    assert idle_cycle(c, cores=2, workers=2) == pytest.approx(9.0)
    # the work on 2 cores: (1 + 2 + 1 + 4 + 3 + 3) / 2 = 7 > the chains 1 + 4 + 1 and 1 + 2 + 3 + 1
    assert cycle_floor(c, 2) == pytest.approx(7.0)
    # one core: everything in turn, and the floor is the same sum
    assert idle_cycle(c, cores=1, workers=2) == pytest.approx(14.0)
    assert cycle_floor(c, 1) == pytest.approx(14.0)
    # a long guided job: the chain prepare, guidance, that job, choice bounds it (and is the cycle)
    c = _tmpc_cycle(1.0, 2.0, 1.0, 1.0, [10.0])
    assert cycle_floor(c, 2) == pytest.approx(14.0)
    assert idle_cycle(c, cores=2, workers=2) == pytest.approx(14.0)


@given(
    st.floats(0.0, 5.0),
    st.floats(0.0, 5.0),
    st.floats(0.0, 5.0),
    st.floats(0.1, 30.0),
    st.lists(st.floats(0.1, 30.0), max_size=4),
    st.integers(1, 3),
)
def test_tmpc_cycle_floor_never_exceeds_the_schedule(
    prepare, guidance, choice, early, guided, cores
):
    from bench_ca_mpc import cycle_floor, idle_cycle

    c = _tmpc_cycle(prepare, guidance, choice, early, guided)
    assert cycle_floor(c, cores) <= idle_cycle(c, cores=cores, workers=cores) * (1 + 1e-9) + 1e-12
