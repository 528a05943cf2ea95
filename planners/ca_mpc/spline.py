"""The reference-path window as `n_segments` cubic segments (D4.2 section 2.3: "a sequence of
cubic splines that are smoothed together, ensuring first-order continuity").

Each cycle the planner fits, over the stretch of the path the horizon can reach, piecewise
cubic Hermite segments of x(s), y(s) (slopes cos/sin of the path heading: C1 and unit speed at
the knots), of the corridor bounds b_l(s), b_r(s) and of the adaptive reference velocity
s_t(s) (slopes from finite differences of the knot values). The knots and coefficients are the
solver's parameters; `evaluate` is the same piecewise polynomial on floats or CasADi symbols.
Past the last knot x(s), y(s) continue along the last tangent and the other channels hold their
last value; before the first knot the first segment is used.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hdmap.polyline import Segments, project_on_segments, segment_lengths2

CHANNELS = ("x", "y", "b_left", "b_right", "v_ref")
"""Channels of a window, in parameter order."""


@dataclass(frozen=True, eq=False)
class SplineWindow:
    """Knots [m] (n + 1, increasing) and per channel an (n, 4) array of coefficients of
    a + b u + c u^2 + d u^3, u = s - knot_i."""

    knots: np.ndarray
    coeffs: dict

    def vector(self) -> np.ndarray:
        """Parameter layout: knots, then each channel's coefficients row by row."""
        return np.concatenate([self.knots] + [self.coeffs[c].ravel() for c in CHANNELS])

    @staticmethod
    def size(n_segments: int) -> int:
        return n_segments + 1 + len(CHANNELS) * 4 * n_segments


def hermite(values: np.ndarray, slopes: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Coefficients (n, 4) of the cubic Hermite segments through `values` with `slopes`
    (or (..., n, 4) for several channels at once, values and slopes (..., n + 1))."""
    if LEGACY or LEGACY2:
        h = np.diff(knots)
    else:  # np.diff's subtraction without its wrapper
        h = knots[1:] - knots[:-1]
    p0, p1, m0, m1 = values[..., :-1], values[..., 1:], slopes[..., :-1], slopes[..., 1:]
    c = (3.0 * (p1 - p0) / h - 2.0 * m0 - m1) / h
    d = (2.0 * (p0 - p1) / h + m0 + m1) / h**2
    if LEGACY or LEGACY2:
        return np.stack([p0, m0, c, d], axis=-1)
    if not LEGACY3 and p0.shape == c.shape and p0.dtype == c.dtype == m0.dtype == d.dtype:
        out = np.empty(p0.shape + (4,), p0.dtype)  # (the shape and type below, known here)
    else:
        shape = np.broadcast_shapes(p0.shape, c.shape)
        out = np.empty(shape + (4,), np.result_type(p0, m0, c, d))
    out[..., 0], out[..., 1], out[..., 2], out[..., 3] = p0, m0, c, d
    return out


try:  # the C function np.interp calls for real values
    from numpy._core.multiarray import interp as _c_interp
except ImportError:  # pragma: no cover - another numpy layout: np.interp itself
    _c_interp = None


def interp(x, xp, fp):
    """`np.interp(x, xp, fp)` of real values: the same C function without the wrapper's checks
    (`LEGACY`: np.interp)."""
    if LEGACY or _c_interp is None:
        return np.interp(x, xp, fp)
    return _c_interp(x, xp, fp, None, None)


LEGACY = False
"""`fit_window` with `np.gradient` (before issue 22's work outside the solver; the same
numbers as `gradient`): the benchmark's baseline."""
LEGACY3 = False
"""`project_on_reference` with `hdmap.polyline.project_on_segments`, `hermite`'s output shape
and type by `np.broadcast_shapes` / `np.result_type`, `fit_window`'s knot steps made anew
(before issue 22's third round outside the solver; the same numbers): the benchmark's
baseline."""
LEGACY2 = False
"""`fit_window`, `hermite` and `gradient` as before issue 22's second round outside the solver
(`np.diff` and `np.stack` with their wrappers; the same numbers): the benchmark's baseline."""


def gradient(f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """`np.gradient(f, x, axis=-1)` (first-order edges) for x of 3 or more increasing points,
    bit for bit: numpy's expressions (its uniform-spacing case where every step is equal),
    without its argument handling."""
    dx = np.diff(x) if LEGACY2 else x[1:] - x[:-1]
    out = np.empty_like(f, dtype=float)
    if (dx == dx[0]).all():
        h = dx[0]
        out[..., 1:-1] = (f[..., 2:] - f[..., :-2]) / (2.0 * h)
        out[..., 0] = (f[..., 1] - f[..., 0]) / h
        out[..., -1] = (f[..., -1] - f[..., -2]) / h
        return out
    dx1, dx2 = dx[0:-1], dx[1:]
    a = -(dx2) / (dx1 * (dx1 + dx2))
    b = (dx2 - dx1) / (dx1 * dx2)
    c = dx1 / (dx2 * (dx1 + dx2))
    out[..., 1:-1] = a * f[..., :-2] + b * f[..., 1:-1] + c * f[..., 2:]
    out[..., 0] = (f[..., 1] - f[..., 0]) / dx[0]
    out[..., -1] = (f[..., -1] - f[..., -2]) / dx[-1]
    return out


@lru_cache(maxsize=16)
def _steps(n: int) -> np.ndarray:
    """`np.arange(n + 1)`, made once (read-only)."""
    a = np.arange(n + 1)
    a.flags.writeable = False
    return a


def fit_window(
    s_ref,
    x_ref,
    y_ref,
    heading_ref,
    b_left,
    b_right,
    v_ref,
    s_start: float,
    length: float,
    n_segments: int,
) -> SplineWindow:
    """Fit the window [s_start, s_start + length] of a sampled path (arrays over `s_ref`)."""
    steps = np.arange(n_segments + 1) if LEGACY3 else _steps(n_segments)
    knots = s_start + length * steps / n_segments
    s_end = float(s_ref[-1])
    h_end = float(heading_ref[-1])
    inside = np.minimum(knots, s_end)
    beyond = np.maximum(knots - s_end, 0.0)
    head = interp(inside, s_ref, heading_ref)
    xk = interp(inside, s_ref, x_ref) + beyond * np.cos(h_end)
    yk = interp(inside, s_ref, y_ref) + beyond * np.sin(h_end)
    # the five channels in one call each (elementwise the same as channel by channel)
    if LEGACY or LEGACY2:
        vals = np.stack([interp(knots, s_ref, arr) for arr in (b_left, b_right, v_ref)])
    else:  # the same rows, filled in place
        vals5 = np.empty((5, knots.size))
        vals5[0], vals5[1] = xk, yk
        vals5[2], vals5[3], vals5[4] = (interp(knots, s_ref, a) for a in (b_left, b_right, v_ref))
        vals = vals5[2:]
    if knots.size <= 2:
        slopes = np.zeros_like(vals)
    elif LEGACY:
        slopes = np.gradient(vals, knots, axis=1)
    else:
        slopes = gradient(vals, knots)
    if LEGACY or LEGACY2:
        c = hermite(
            np.concatenate([np.stack([xk, yk]), vals]),
            np.concatenate([np.stack([np.cos(head), np.sin(head)]), slopes]),
            knots,
        )
    else:
        slopes5 = np.empty((5, knots.size))
        slopes5[0], slopes5[1], slopes5[2:] = np.cos(head), np.sin(head), slopes
        c = hermite(vals5, slopes5, knots)
    return SplineWindow(knots=knots, coeffs=dict(zip(CHANNELS, c)))


def _poly(c, u):
    return c[0] + u * (c[1] + u * (c[2] + u * c[3]))


def _dpoly(c, u):
    return c[1] + u * (2.0 * c[2] + u * 3.0 * c[3])


def _ddpoly(c, u):
    return 2.0 * c[2] + u * 6.0 * c[3]


def evaluate(knots, coeffs, s, derivative: int = 0, extend: str = "hold", lib=np):
    """Value (or first / second derivative) at s of the piecewise cubic `coeffs` (n rows of 4).

    :param extend: past the last knot, "hold" the end value or continue "linear"ly
    :param lib: numpy (floats) or casadi (symbols)
    """
    if lib is not np:
        return evaluate_many(knots, coeffs, s, (derivative,), extend, lib)[0]
    n = len(coeffs)
    f = (_poly, _dpoly, _ddpoly)[derivative]
    out = f(coeffs[0], s - knots[0])
    for i in range(1, n):
        out = np.where(s >= knots[i], f(coeffs[i], s - knots[i]), out)
    return np.where(s >= knots[n], _tail(knots, coeffs, s, derivative, extend), out)


def _tail(knots, coeffs, s, derivative: int, extend: str):
    n = len(coeffs)
    k_end = knots[n]
    h = knots[n] - knots[n - 1]
    last = coeffs[n - 1]
    if extend == "linear":
        return (_poly(last, h) + _dpoly(last, h) * (s - k_end), _dpoly(last, h), 0.0)[derivative]
    return (_poly(last, h), 0.0, 0.0)[derivative]


def evaluate_many(knots, coeffs, s, derivatives=(0, 1, 2), extend: str = "hold", lib=np):
    """`evaluate` for several derivatives at once. With CasADi symbols the segment's knot and
    coefficients are selected first (a chain of if_else on parameters, flat in s) and one
    polynomial is evaluated, shared by the derivatives: the same values as evaluating every
    segment's polynomial and selecting among them, with a fraction of the expression graph
    (and of its derivatives, which the solver evaluates every iteration)."""
    if lib is np:
        return tuple(evaluate(knots, coeffs, s, d, extend, np) for d in derivatives)
    n = len(coeffs)
    c = list(coeffs[0])
    k = knots[0]
    for i in range(1, n):
        cond = s >= knots[i]
        c = [lib.if_else(cond, coeffs[i][q], c[q]) for q in range(4)]
        k = lib.if_else(cond, knots[i], k)
    u = s - k
    beyond = s >= knots[n]
    return tuple(
        lib.if_else(beyond, _tail(knots, coeffs, s, d, extend), (_poly, _dpoly, _ddpoly)[d](c, u))
        for d in derivatives
    )


class _Projections:
    """The projections onto one reference's polyline asked for so far (a cycle asks for the
    ego's and the predictions' several times: the frame, the obstacle choice, the zebra
    rules), and its segments' tables, computed once."""

    def __init__(self, ref) -> None:
        self.ref = ref
        self.memo: dict = {}
        self._segments: Segments | None = None
        """The tables of `Segments.project`, made on first use."""
        self._legacy_seg: tuple | None = None
        """`LEGACY3`'s (dx, dy, seg2) for `project_on_segments`, made on first use."""

    def project(self, px: list, py: list) -> tuple[np.ndarray, np.ndarray]:
        """`project_on_segments` of the points (px, py) onto this reference (`LEGACY3`: the
        function itself)."""
        ref = self.ref
        if LEGACY3:
            if self._legacy_seg is None:
                if LEGACY2:
                    dx, dy = np.diff(ref.x), np.diff(ref.y)
                else:  # np.diff's subtraction without its wrapper
                    dx, dy = ref.x[1:] - ref.x[:-1], ref.y[1:] - ref.y[:-1]
                self._legacy_seg = (dx, dy, segment_lengths2(dx, dy))
            return project_on_segments(ref.x, ref.y, ref.s, *self._legacy_seg, px, py)
        if self._segments is None:
            self._segments = Segments(ref.x, ref.y, ref.s)
        return self._segments.project(px, py)


_PROJ = threading.local()


def project_on_reference(ref, px, py) -> tuple[np.ndarray, np.ndarray]:
    """`hdmap.polyline.project_on_polyline(ref.x, ref.y, ref.s, px, py)` of the request's
    reference window `ref`, each point computed once per reference (the last reference, per
    thread): `project_on_segments` row by row is the same numbers whichever points it is given
    with, so a point's (s, d) is the same as projected alone."""
    got = getattr(_PROJ, "last", None)
    if got is None or got.ref is not ref:
        got = _PROJ.last = _Projections(ref)
    if LEGACY2:
        px = [float(v) for v in np.atleast_1d(px)]
        py = [float(v) for v in np.atleast_1d(py)]
    else:  # the same Python floats (signed zeros kept), without a call per number
        px = np.asarray(px, dtype=float).ravel().tolist()
        py = np.asarray(py, dtype=float).ravel().tolist()
    memo = got.memo
    # the signs of zeros in the key: -0.0 and 0.0 may project differently (in the last bit)
    keys = [(x, y, math.copysign(1.0, x), math.copysign(1.0, y)) for x, y in zip(px, py)]
    todo = [i for i, k in enumerate(keys) if k not in memo]
    if todo:
        s_new, d_new = got.project([px[i] for i in todo], [py[i] for i in todo])
        for i, sv, dv in zip(todo, s_new, d_new):
            memo[keys[i]] = (sv, dv)
    if not LEGACY2:  # the same numbers in one array call
        sd = np.array([memo.get(k, _NO_PROJECTION) for k in keys], dtype=float)
        sd = sd.reshape(len(keys), 2).T.copy()
        return sd[0], sd[1]
    s = np.empty(len(keys))
    d = np.empty(len(keys))
    for i, k in enumerate(keys):
        s[i], d[i] = memo.get(k, (np.nan, np.nan))
    return s, d


_NO_PROJECTION = (np.nan, np.nan)
