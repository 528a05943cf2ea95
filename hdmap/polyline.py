"""Projection onto polylines (trajectories, sampled reference windows), vectorised with numpy."""

from __future__ import annotations

import math

import numpy as np


def closest_on_polyline(xs: np.ndarray, ys: np.ndarray, px: float, py: float):
    """Closest point of the polyline (xs, ys) to (px, py).

    :returns: (segment index i, fraction u in [0, 1] along segment i, signed lateral offset of
        the point, positive to the left of the polyline [m])
    """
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
