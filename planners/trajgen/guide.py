"""The guide as an arc-length-parameterised polyline: projection, points, tangents, bounds.

Built once per `generate` call (the guide changes every request), so it is written for few numpy
calls rather than for generality. The polyline is extended by straight pieces before its first
and beyond its last point (along the chord of its first / last `END_FIT` metres), so that a
follower slightly behind the guide's start, or a look-ahead past its end, still has a guide.
"""

from __future__ import annotations

import math

import numpy as np

from hdmap.geometry import smoothstep
from hdmap.polyline import project_on_polyline

from .base import Guide

END_FIT = 2.0
"""The straight extensions continue the chord over this much guide at each end [m]."""
EXTENSION = 60.0
"""Length of the straight extension added at each end [m]."""
DUPLICATE = 1e-6
"""Guide points closer than this to their predecessor are dropped [m]."""


class GuideFrame:
    """Arc length `s` [m] along the (extended) guide; s = 0 at the guide's first point."""

    __slots__ = (
        "x",
        "y",
        "s",
        "s_end",
        "has_bounds",
        "_dx",
        "_dy",
        "_seg2",
        "_bl",
        "_br",
        "_bounds",
    )

    def __init__(self, guide: Guide) -> None:
        x, y = guide.x, guide.y
        dx, dy = np.diff(x), np.diff(y)
        seg = np.hypot(dx, dy)
        bl, br = guide.b_left, guide.b_right
        if seg.min() <= DUPLICATE:
            keep = np.concatenate(([True], seg > DUPLICATE))
            x, y = x[keep], y[keep]
            bl = None if bl is None else bl[keep]
            br = None if br is None else br[keep]
            if x.size < 2:
                raise ValueError("the guide has fewer than 2 distinct points")
            dx, dy = np.diff(x), np.diff(y)
            seg = np.hypot(dx, dy)
        n = x.size
        s = np.empty(n + 2)
        s[0] = -EXTENSION
        s[1] = 0.0
        np.cumsum(seg, out=s[2:-1])
        s_end = float(s[-2])
        s[-1] = s_end + EXTENSION
        # end directions: chord over the first / last END_FIT metres (at least one segment)
        sg = s[1:-1]
        i0 = min(int(np.searchsorted(sg, END_FIT)), n - 1) or 1
        i1 = min(max(int(np.searchsorted(sg, s_end - END_FIT)) - 1, 0), n - 2)
        ux, uy = float(x[i0] - x[0]), float(y[i0] - y[0])
        k0 = EXTENSION / math.hypot(ux, uy)
        vx, vy = float(x[-1] - x[i1]), float(y[-1] - y[i1])
        k1 = EXTENSION / math.hypot(vx, vy)
        xe = np.empty(n + 2)
        ye = np.empty(n + 2)
        xe[1:-1] = x
        ye[1:-1] = y
        xe[0], ye[0] = x[0] - k0 * ux, y[0] - k0 * uy
        xe[-1], ye[-1] = x[-1] + k1 * vx, y[-1] + k1 * vy
        dxe = np.empty(n + 1)
        dye = np.empty(n + 1)
        seg2 = np.empty(n + 1)
        dxe[1:-1], dye[1:-1] = dx, dy
        dxe[0], dye[0] = k0 * ux, k0 * uy
        dxe[-1], dye[-1] = k1 * vx, k1 * vy
        seg2[1:-1] = seg * seg
        seg2[0] = seg2[-1] = EXTENSION * EXTENSION
        self.x, self.y, self.s, self.s_end = xe, ye, s, s_end
        self._dx, self._dy, self._seg2 = dxe, dye, seg2
        self.has_bounds = bl is not None or br is not None
        self._bl, self._br, self._bounds = bl, br, None

    # -- queries ------------------------------------------------------------------------------
    def project_point(self, px: float, py: float) -> tuple[float, float]:
        """(s [m], signed lateral offset [m], positive left) of the closest guide point."""
        rx = px - self.x[:-1]
        ry = py - self.y[:-1]
        u = np.clip((rx * self._dx + ry * self._dy) / self._seg2, 0.0, 1.0)
        ex = rx - u * self._dx
        ey = ry - u * self._dy
        i = int(np.argmin(ex * ex + ey * ey))
        ui = float(u[i])
        lateral = math.hypot(float(ex[i]), float(ey[i]))
        cross = float(self._dx[i] * ry[i] - self._dy[i] * rx[i])
        return float(self.s[i] + ui * (self.s[i + 1] - self.s[i])), math.copysign(lateral, cross)

    def project(self, px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised `project_point`: (s [m], lateral offset [m]) per point."""
        return project_on_polyline(self.x, self.y, self.s, px, py)

    def point(self, s):
        """Guide point(s) at arc length `s` [m]: (x, y)."""
        return np.interp(s, self.s, self.x), np.interp(s, self.s, self.y)

    def tangent(self, s, half_window: float = 1.0):
        """Unit tangent(s) (tx, ty) at `s`: chord from s - half_window to s + half_window [m]."""
        s = np.asarray(s, dtype=float)
        if s.ndim == 0:
            ends = np.array((float(s) - half_window, float(s) + half_window))
            xs = np.interp(ends, self.s, self.x)
            ys = np.interp(ends, self.s, self.y)
            tx, ty = float(xs[1] - xs[0]), float(ys[1] - ys[0])
            n = max(math.hypot(tx, ty), 1e-12)
            return tx / n, ty / n
        lo = s - half_window
        hi = s + half_window
        tx = np.interp(hi, self.s, self.x) - np.interp(lo, self.s, self.x)
        ty = np.interp(hi, self.s, self.y) - np.interp(lo, self.s, self.y)
        n = np.maximum(np.hypot(tx, ty), 1e-12)
        return tx / n, ty / n

    def bounds(self, s) -> tuple[np.ndarray, np.ndarray]:
        """(b_left, b_right) [m] at `s`; +inf where the guide has no bounds."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if self._bounds is None:  # padded for the extensions, on first use
            self._bounds = tuple(
                None if b is None else np.concatenate(([b[0]], b, [b[-1]]))
                for b in (self._bl, self._br)
            )
        bl, br = self._bounds
        return (
            np.full(s.shape, np.inf) if bl is None else np.interp(s, self.s, bl),
            np.full(s.shape, np.inf) if br is None else np.interp(s, self.s, br),
        )

    def lateral_offsets(self, path: np.ndarray) -> np.ndarray:
        """Signed lateral offset [m] of each path point from the guide."""
        return self.project(path[:, 0], path[:, 1])[1]


def path_length(path: np.ndarray) -> float:
    """Polyline length of an (M, 2) path [m]."""
    d = np.diff(path, axis=0)
    return float(np.sum(np.hypot(d[:, 0], d[:, 1])))


def corridor(
    frame: GuideFrame, s: np.ndarray, s0: float, d0: float, margin: float, recover_distance: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds (lower, upper) [m] on the lateral offset at arc lengths `s`: [-b_right + margin,
    b_left - margin], widened where needed to contain the follower's offset `d0` at `s0`, the
    widening fading with a smoothstep over `recover_distance` [m] (zero slope at the follower,
    so that a follower outside the corridor and parallel to it can get back in). Infinite bounds
    come back as -+1e20 (the NLP solvers' infinity)."""
    bl, br = frame.bounds(s)
    lo = -br + margin
    hi = bl - margin
    if frame.has_bounds:
        u = np.clip((s - s0) / recover_distance, 0.0, 1.0)
        keep = 1.0 - smoothstep(u)
        bl0, br0 = frame.bounds([s0])
        lo = lo - max((-br0[0] + margin) - d0, 0.0) * keep
        hi = hi + max(d0 - (bl0[0] - margin), 0.0) * keep
    return np.where(np.isfinite(lo), lo, -1e20), np.where(np.isfinite(hi), hi, 1e20)
