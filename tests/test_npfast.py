"""`hdmap.npfast` (numpy's routines without their wrappers) and `hdmap.polyline.Segments` give
numpy's own numbers bit for bit: random arrays with NaNs, signed zeros and repeated values;
random polylines with repeated vertices and zero arc-length steps, points on vertices."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hdmap import npfast
from hdmap.polyline import Segments, closest_on_polyline, project_on_segments, segment_lengths2

_floats = st.floats(width=64, min_value=-1e6, max_value=1e6)
_special = st.sampled_from([0.0, -0.0, float("nan"), 1.0, -1.0, 0.5])


def _same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, st.integers(1, 60), elements=st.one_of(_floats, _special)))
def test_reductions_clip_and_diff_are_numpys(a):
    assert _same(npfast.clip(a, -0.0, 1.0), np.clip(a, -0.0, 1.0))
    assert _same(npfast.clip(a, 0.0, 1.0), np.clip(a, 0.0, 1.0))
    lo, hi = np.minimum(a, 0.25), np.maximum(a, 0.5)
    assert _same(npfast.clip(a, lo, hi), np.clip(a, lo, hi))
    assert _same(npfast.max_reduce(a), np.max(a))
    assert _same(npfast.min_reduce(a), np.min(a))
    assert _same(npfast.diff(a), np.diff(a))
    m = a > 0.0
    assert bool(npfast.all_true(m)) is bool(np.all(m))
    assert bool(npfast.any_true(m)) is bool(np.any(m))


@settings(max_examples=200, deadline=None)
@given(
    st.integers(2, 40),
    st.data(),
)
def test_interp_is_np_interp(n, data):
    xp = np.cumsum(data.draw(arrays(np.float64, n, elements=st.floats(0.0, 10.0))))
    fp = data.draw(arrays(np.float64, n, elements=st.one_of(_floats, _special)))
    x = data.draw(arrays(np.float64, st.integers(1, 30), elements=st.one_of(_floats, _special)))
    assert _same(npfast.interp(x, xp, fp), np.interp(x, xp, fp))
    x0 = float(x[0])
    got, want = npfast.interp(x0, xp, fp), np.interp(x0, xp, fp)
    assert type(got) is type(want) and _same(got, want)


def _polyline(rng, trial: int):
    n = int(rng.integers(2, 80))
    s = np.cumsum(rng.uniform(0.0 if trial % 7 == 0 else 0.5, 1.5, n))
    s -= s[0]
    x, y = np.cumsum(rng.normal(size=n)), np.cumsum(rng.normal(size=n))
    if trial % 11 == 0:
        x[3 % n], y[3 % n] = x[2 % n], y[2 % n]
    return x, y, s


def _points(rng, trial: int, x, y, m: int):
    px, py = list(rng.normal(0, 10, m)), list(rng.normal(0, 10, m))
    if trial % 5 == 0:
        px[0], py[0] = float(x[1]), float(y[1])
    if trial % 13 == 0:
        px[0], py[0] = -0.0, 0.0
    if trial % 17 == 0:
        px[-1] = float("nan")
    return px, py


@pytest.mark.parametrize("seed", range(3))
def test_segments_are_project_on_segments(seed):
    """`Segments.project` gives `project_on_segments`' arrays and `Segments.point` each row's
    (s, d) as Python floats, bit for bit (NaN's bits, signed zeros)."""
    rng = np.random.default_rng(seed)
    for trial in range(400):
        x, y, s = _polyline(rng, trial)
        px, py = _points(rng, trial, x, y, int(rng.integers(1, 12)))
        dx, dy = np.diff(x), np.diff(y)
        want_s, want_d = project_on_segments(x, y, s, dx, dy, segment_lengths2(dx, dy), px, py)
        seg = Segments(x, y, s)
        got_s, got_d = seg.project(px, py)
        assert _same(got_s, want_s) and _same(got_d, want_d)
        for k in range(len(px)):
            ps, pd = seg.point(px[k], py[k])
            assert type(ps) is float and type(pd) is float
            assert _same(ps, want_s[k]) and _same(pd, want_d[k])


def _closest_before(xs, ys, px, py):
    """`closest_on_polyline` as it was written with np.diff and np.clip (main 3fe27bd)."""
    if xs.size == 1:
        return 0, 0.0, math.hypot(px - xs[0], py - ys[0])
    dx, dy = np.diff(xs), np.diff(ys)
    seg2 = np.maximum(dx * dx + dy * dy, 1e-12)
    u = np.clip(((px - xs[:-1]) * dx + (py - ys[:-1]) * dy) / seg2, 0.0, 1.0)
    cx, cy = xs[:-1] + u * dx, ys[:-1] + u * dy
    d2 = (px - cx) ** 2 + (py - cy) ** 2
    i = int(np.argmin(d2))
    cross = dx[i] * (py - ys[i]) - dy[i] * (px - xs[i])
    return i, float(u[i]), math.copysign(math.sqrt(float(d2[i])), cross)


def test_closest_on_polyline_is_unchanged():
    rng = np.random.default_rng(7)
    for trial in range(600):
        x, y, _ = _polyline(rng, trial)
        px, py = _points(rng, trial, x, y, 1)
        got = closest_on_polyline(x, y, px[0], py[0])
        want = _closest_before(x, y, px[0], py[0])
        assert got[0] == want[0] and _same(got[1], want[1]) and _same(got[2], want[2])
