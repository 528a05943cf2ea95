"""Properties of ReferencePath built from bare polylines (no SUMO network needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hdmap import PathError, ReferencePath
from hdmap.refpath import _whittaker

R = 22.0
"""Test circle radius [m]."""


def circle_points(
    radius: float = R,
    step_deg: float = 3.0,
    start_deg: float = -90.0,
    sweep_deg: float = 270.0,
    decimals: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Points on a counter-clockwise circular arc, rounded like a SUMO net.xml (0.01 m)."""
    a = np.radians(np.arange(start_deg, start_deg + sweep_deg + 1e-9, step_deg))
    return np.round(radius * np.cos(a), decimals), np.round(radius * np.sin(a), decimals)


def sine_path() -> ReferencePath:
    x = np.linspace(0.0, 120.0, 241)
    return ReferencePath.from_points(x, 8.0 * np.sin(x / 15.0))


SINE = sine_path()


def unit_speed(path: ReferencePath, s: np.ndarray, h: float = 1e-4) -> np.ndarray:
    x0, y0 = path.position(s - h)
    x1, y1 = path.position(s + h)
    return np.hypot(x1 - x0, y1 - y0) / (2 * h)


@pytest.mark.parametrize("step_deg", [2.0, 3.0, 5.0])
def test_circle_curvature_matches_one_over_radius(step_deg: float) -> None:
    path = ReferencePath.from_points(*circle_points(step_deg=step_deg))
    s = np.linspace(0.0, path.length, 2000)
    err = np.abs(path.curvature(s) - 1.0 / R)
    inner = (s > 5.0) & (s < path.length - 5.0)
    assert np.max(err[inner]) < 0.02 / R
    # mirror padding keeps the ends close too (no pull towards zero curvature)
    assert np.max(err) < 1.5e-3
    assert path.length == pytest.approx(1.5 * math.pi * R, rel=1e-3)


def test_straight_has_zero_curvature_and_constant_heading() -> None:
    x = np.linspace(0.0, 50.0, 6)
    path = ReferencePath.from_points(x, 0.5 * x)
    s = np.linspace(0.0, path.length, 500)
    assert np.max(np.abs(path.curvature(s))) < 1e-9
    assert np.allclose(path.heading(s), math.atan2(0.5, 1.0))
    assert path.length == pytest.approx(math.hypot(50.0, 25.0), rel=1e-9)


def test_curvature_sign_is_positive_for_a_left_turn() -> None:
    x, y = circle_points()
    left = ReferencePath.from_points(x, y)
    right = ReferencePath.from_points(x[::-1], y[::-1])
    mid = left.length / 2
    assert left.curvature(mid) > 0
    assert right.curvature(mid) < 0


@pytest.mark.parametrize(
    "path", [SINE, ReferencePath.from_points(*circle_points())], ids=["sine", "circle"]
)
def test_arc_length_parameterisation(path: ReferencePath) -> None:
    s = np.linspace(1e-3, path.length - 1e-3, 3001)
    assert np.max(np.abs(unit_speed(path, s) - 1.0)) < 1e-3


def test_curvature_is_the_derivative_of_heading() -> None:
    s = np.linspace(1.0, SINE.length - 1.0, 1000)
    h = 1e-4
    fd = (SINE.heading(s + h) - SINE.heading(s - h)) / (2 * h)
    assert np.allclose(fd, SINE.curvature(s), atol=1e-5)


def test_heading_is_unwrapped_over_several_turns() -> None:
    x, y = circle_points(sweep_deg=3 * 360.0, start_deg=0.0)
    path = ReferencePath.from_points(x, y)
    s = np.linspace(0.0, path.length, 5000)
    heading = path.heading(s)
    assert np.all(np.diff(heading) > 0)
    assert heading[-1] - heading[0] == pytest.approx(6 * math.pi, abs=0.02)
    # scalar queries agree with the array query, also far along the path
    assert float(path.heading(s[-10])) == pytest.approx(heading[-10])


def test_position_and_heading_are_continuous_everywhere() -> None:
    path = ReferencePath.from_points(*circle_points())
    s = np.concatenate((path.knots[1:-1], np.linspace(0.0, path.length - 1e-6, 777)))
    x0, y0 = path.position(s)
    x1, y1 = path.position(s + 1e-6)
    assert np.max(np.hypot(x1 - x0, y1 - y0)) < 2e-6
    assert np.max(np.abs(path.heading(s + 1e-6) - path.heading(s))) < 1e-6


def test_smoothing_removes_the_curvature_spike_of_a_kink() -> None:
    # two straights meeting at a 10 degree kink
    kink = math.radians(10.0)
    x = np.array([0.0, 50.0, 50.0 + 50.0 * math.cos(kink)])
    y = np.array([0.0, 0.0, 50.0 * math.sin(kink)])
    smooth = ReferencePath.from_points(x, y)
    sharp = ReferencePath.from_points(x, y, smoothing=0.0)
    s = np.linspace(0.0, smooth.length, 20001)
    peak_smooth = np.max(np.abs(smooth.curvature(s)))
    peak_sharp = np.max(np.abs(sharp.curvature(s)))
    assert peak_sharp > 4 * peak_smooth
    # the heading change is spread over a few smoothing lengths, not one sample
    assert peak_smooth < kink / 2.5
    assert smooth.heading(smooth.length) - smooth.heading(0.0) == pytest.approx(kink, abs=1e-3)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(u=st.floats(0.0, 1.0), v=st.floats(-1.0, 1.0))
def test_frenet_round_trip(u: float, v: float) -> None:
    kappa_max = float(np.max(np.abs(SINE.curvature(np.linspace(0, SINE.length, 4000)))))
    s = u * SINE.length
    d = 0.8 * v / kappa_max
    x, y = SINE.to_xy(s, d)
    s2, d2 = SINE.project(x, y)
    assert float(s2) == pytest.approx(s, abs=1e-6)
    assert float(d2) == pytest.approx(d, abs=1e-6)


@pytest.mark.slow
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_random_smooth_polylines_give_unit_speed_c1_paths(seed: int) -> None:
    rng = np.random.default_rng(seed)
    heading = np.cumsum(rng.normal(0.0, 0.08, 60))
    step = rng.uniform(1.0, 4.0, 60)
    x = np.concatenate(([0.0], np.cumsum(step * np.cos(heading))))
    y = np.concatenate(([0.0], np.cumsum(step * np.sin(heading))))
    path = ReferencePath.from_points(x, y)
    s = np.linspace(1e-3, path.length - 1e-3, 2000)
    assert np.max(np.abs(unit_speed(path, s) - 1.0)) < 1e-3
    assert np.max(np.abs(path.heading(s + 1e-6) - path.heading(s))) < 1e-5


def test_project_is_vectorised_and_keeps_shapes() -> None:
    s = np.linspace(5.0, 100.0, 12).reshape(3, 4)
    d = np.full_like(s, -1.5)
    x, y = SINE.to_xy(s, d)
    s2, d2 = SINE.project(x, y)
    assert s2.shape == (3, 4) and d2.shape == (3, 4)
    assert np.allclose(s2, s, atol=1e-6) and np.allclose(d2, d, atol=1e-6)
    s0, d0 = SINE.project(float(x[0, 0]), float(y[0, 0]))
    assert np.ndim(s0) == 0 and float(s0) == pytest.approx(5.0, abs=1e-6)


def test_d_is_positive_left_of_the_path() -> None:
    path = ReferencePath.from_points([0.0, 10.0], [0.0, 0.0])
    _, d = path.project([5.0, 5.0], [2.0, -3.0])
    assert d == pytest.approx([2.0, -3.0])


def test_queries_clip_s_to_the_path() -> None:
    path = ReferencePath.from_points([0.0, 10.0], [0.0, 0.0])
    x, y = path.position([-5.0, 15.0])
    assert x == pytest.approx([0.0, 10.0]) and y == pytest.approx([0.0, 0.0])


def test_project_beyond_the_ends_clips_s() -> None:
    path = ReferencePath.from_points([0.0, 10.0], [0.0, 0.0])
    s, d = path.project([15.0, -4.0], [1.0, -2.0])
    assert s == pytest.approx([10.0, 0.0]) and d == pytest.approx([1.0, -2.0])


def test_sample_past_the_end_stops_at_the_end() -> None:
    out = SINE.sample(SINE.length - 1.0, SINE.length + 5.0, 0.5)
    assert out["s"][-1] == pytest.approx(SINE.length) and out["s"].size == 3
    assert SINE.sample(SINE.length + 3.0, SINE.length + 9.0, 0.5)["s"].size == 1
    with pytest.raises(PathError):
        SINE.sample(10.0, 5.0, 0.5)


def test_sample_matches_the_single_queries() -> None:
    out = SINE.sample(10.0, 30.0, 0.5)
    assert set(out) == {"s", "x", "y", "heading", "curvature", "b_left", "b_right", "speed_limit"}
    assert out["s"][0] == 10.0 and out["s"][-1] == pytest.approx(30.0) and out["s"].size == 41
    x, y = SINE.position(out["s"])
    assert np.allclose(out["x"], x) and np.allclose(out["y"], y)
    assert np.allclose(out["heading"], SINE.heading(out["s"]))
    assert np.allclose(out["curvature"], SINE.curvature(out["s"]))
    assert np.allclose(out["speed_limit"], SINE.speed_limit(out["s"]))


def test_per_point_attributes_are_kept() -> None:
    x = np.linspace(0.0, 100.0, 11)
    speed = np.where(x <= 50.0, 10.0, 20.0)
    lanes = ["a_0" if v <= 50.0 else "b_0" for v in x]
    path = ReferencePath.from_points(
        x,
        0 * x,
        b_left=2.0,
        b_right=np.full(11, 1.0),
        speed_limit=speed,
        point_lanes=lanes,
        point_edges=[ln[0] for ln in lanes],
        edges=("a", "b"),
    )
    bl, br = path.bounds([10.0, 90.0])
    assert bl == pytest.approx([2.0, 2.0]) and br == pytest.approx([1.0, 1.0])
    assert path.speed_limit([10.0, 90.0]) == pytest.approx([10.0, 20.0])
    assert path.edge_at(10.0) == "a" and path.edge_at(90.0) == "b"
    assert path.lane_at(90.0) == "b_0"
    assert [sp.lane_id for sp in path.spans] == ["a_0", "b_0"]
    assert path.spans[0].s_end == pytest.approx(50.0, abs=0.5)
    assert path.edges == ("a", "b")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"x": [0.0, 1.0, 2.0], "y": [0.0, 1.0]},
        {"x": [0.0, float("nan")], "y": [0.0, 1.0]},
        {"x": [1.0, 1.0, 1.0], "y": [2.0, 2.0, 2.0]},
        {"x": [0.0, 1.0], "y": [0.0, 0.0], "ds": 0.0},
        {"x": [0.0, 1.0], "y": [0.0, 0.0], "smoothing": -1.0},
        {"x": [0.0, 1.0], "y": [0.0, 0.0], "b_left": [1.0, 2.0, 3.0]},
    ],
)
def test_bad_polylines_raise_path_error(kwargs: dict) -> None:
    with pytest.raises(PathError):
        ReferencePath.from_points(**kwargs)
    assert issubclass(PathError, ValueError)


def test_whittaker_matches_the_dense_solution() -> None:
    n = 9
    second = np.diff(np.eye(n), 2, axis=0)
    y = np.random.default_rng(3).normal(size=(n, 2))
    dense = np.linalg.solve(np.eye(n) + 7.0 * second.T @ second, y)
    assert np.allclose(_whittaker(y, 7.0), dense, atol=1e-12)


def test_arrays_are_read_only() -> None:
    with pytest.raises(ValueError):
        SINE.knots[0] = 1.0
