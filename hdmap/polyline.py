"""Projection onto polylines (trajectories, sampled reference windows), vectorised with numpy."""

from __future__ import annotations

import math

import numpy as np

from .npfast import clip, diff


def closest_on_polyline(xs: np.ndarray, ys: np.ndarray, px: float, py: float):
    """Closest point of the polyline (xs, ys) to (px, py).

    :returns: (segment index i, fraction u in [0, 1] along segment i, signed lateral offset of
        the point, positive to the left of the polyline [m])
    """
    if xs.size == 1:
        return 0, 0.0, math.hypot(px - xs[0], py - ys[0])
    dx, dy = diff(xs), diff(ys)
    seg2 = np.maximum(dx * dx + dy * dy, 1e-12)
    u = clip(((px - xs[:-1]) * dx + (py - ys[:-1]) * dy) / seg2, 0.0, 1.0)
    cx, cy = xs[:-1] + u * dx, ys[:-1] + u * dy
    d2 = (px - cx) ** 2 + (py - cy) ** 2
    i = int(np.argmin(d2))
    cross = dx[i] * (py - ys[i]) - dy[i] * (px - xs[i])
    return i, float(u[i]), math.copysign(math.sqrt(float(d2[i])), cross)


def project_on_polyline(
    xs: np.ndarray, ys: np.ndarray, ss: np.ndarray, px: np.ndarray, py: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Project many points onto a polyline whose vertices have arc lengths `ss`.

    :returns: (s [m], signed lateral offset d [m], positive left), one per point
    """
    dx, dy = np.diff(xs), np.diff(ys)
    return project_on_segments(xs, ys, ss, dx, dy, segment_lengths2(dx, dy), px, py)


def segment_lengths2(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """Squared segment lengths of a polyline from its vertex differences (at least 1e-12)."""
    return np.maximum(dx * dx + dy * dy, 1e-12)


def project_on_segments(xs, ys, ss, dx, dy, seg2, px, py) -> tuple[np.ndarray, np.ndarray]:
    """`project_on_polyline` with the polyline's vertex differences (dx, dy) and squared
    segment lengths `seg2` given, for callers that project onto one polyline many times."""
    px = np.atleast_1d(np.asarray(px, dtype=float))
    py = np.atleast_1d(np.asarray(py, dtype=float))
    rx = px[:, None] - xs[None, :-1]
    ry = py[:, None] - ys[None, :-1]
    u = np.clip((rx * dx + ry * dy) / seg2, 0.0, 1.0)
    ex, ey = rx - u * dx, ry - u * dy
    d2 = ex * ex + ey * ey
    i = np.argmin(d2, axis=1)
    rows = np.arange(px.size)
    ui = u[rows, i]
    s = ss[i] + ui * (ss[i + 1] - ss[i])
    cross = dx[i] * ry[rows, i] - dy[i] * rx[rows, i]
    d = np.sqrt(d2[rows, i]) * np.where(cross >= 0.0, 1.0, -1.0)
    return s, d


def _fractions_and_d2(rx, ry, dx, dy, seg2) -> tuple[np.ndarray, np.ndarray]:
    """(u, d2) of the offsets (rx, ry) of points from the segments' starts (one row per point,
    or one point's row): the fraction along each segment of the closest point, clamped to
    [0, 1], and the squared distance to it. `project_on_segments`' expressions, in place where
    they make temporaries (`ry`'s product's array is reused)."""
    u = rx * dx
    t = ry * dy
    u += t
    u /= seg2
    clip(u, 0.0, 1.0, out=u)
    ex = np.multiply(u, dx, out=t)
    np.subtract(rx, ex, out=ex)
    ey = u * dy
    np.subtract(ry, ey, out=ey)
    ex *= ex
    ey *= ey
    ex += ey
    return u, ex


def project_on_tables(x0, y0, s0, ds, dx, dy, seg2, px, py) -> tuple[np.ndarray, np.ndarray]:
    """`project_on_segments(xs, ys, ss, dx, dy, seg2, px, py)` of the points (px, py) (Python
    floats or arrays) with the vertices but the last x0 = xs[:-1], y0 = ys[:-1], their arc
    lengths s0 = ss[:-1] and steps ds = ss[1:] - ss[:-1]: its expressions, in place where it
    makes temporaries (the same numbers, NaNs' bits included; ss[i + 1] - ss[i] is ds[i])."""
    pa = np.array(px, dtype=float).reshape(-1)
    pb = np.array(py, dtype=float).reshape(-1)
    rx = np.subtract.outer(pa, x0)
    ry = np.subtract.outer(pb, y0)
    u, d2 = _fractions_and_d2(rx, ry, dx, dy, seg2)
    i = d2.argmin(axis=1)
    flat = i + np.arange(0, pa.size * x0.size, x0.size)
    ui = u.take(flat)
    s = s0[i] + ui * ds[i]
    cross = dx[i] * ry.take(flat) - dy[i] * rx.take(flat)
    d = np.sqrt(d2.take(flat))
    d *= np.where(cross >= 0.0, 1.0, -1.0)
    return s, d


class Segments:
    """One polyline's per-segment terms, computed once, for projecting onto it many times:
    `project` is `project_on_polyline` (the same numbers, bit for bit) and `point` the same
    for one point in Python floats, without the arrays' per-row bookkeeping."""

    __slots__ = ("x0", "y0", "s0", "ds", "dx", "dy", "seg2")

    def __init__(self, xs: np.ndarray, ys: np.ndarray, ss: np.ndarray) -> None:
        xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
        ss = np.asarray(ss, dtype=float)
        self.x0, self.y0, self.s0 = xs[:-1], ys[:-1], ss[:-1]
        self.ds = ss[1:] - ss[:-1]
        self.dx, self.dy = diff(xs), diff(ys)
        self.seg2 = segment_lengths2(self.dx, self.dy)

    def project(self, px, py) -> tuple[np.ndarray, np.ndarray]:
        """(s [m], signed lateral offset d [m], positive left), one per point."""
        return project_on_tables(
            self.x0, self.y0, self.s0, self.ds, self.dx, self.dy, self.seg2, px, py
        )

    def point(self, px: float, py: float) -> tuple[float, float]:
        """(s, d) of one point as Python floats: `project`'s expressions on one row, the
        selected segment's in float arithmetic (the same IEEE operations)."""
        dx, dy = self.dx, self.dy
        rx = px - self.x0
        ry = py - self.y0
        u, d2s = _fractions_and_d2(rx, ry, dx, dy, self.seg2)
        i = int(d2s.argmin())
        d2 = float(d2s[i])
        s = float(self.s0[i]) + float(u[i]) * float(self.ds[i])
        cross = float(dx[i]) * float(ry[i]) - float(dy[i]) * float(rx[i])
        return s, math.sqrt(d2) * (1.0 if cross >= 0.0 else -1.0)
