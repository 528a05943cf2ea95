"""`spline-<k>-s<sigma>`: parametric smoothing splines of degree k through the guide points ahead
(D4.2 section 3.2.2: "splines of different degrees as well as ... different smoothing rate").

x(u), y(u) are fitted together by FITPACK's smoothing parametric spline (`scipy.interpolate.
splprep`, one call for both coordinates) over the guide's arc length u, to

- the follower's position at u = its projection s_f, weighted 1 / `follower_sigma` so that the
  path starts there (the returned first point is the follower's position exactly);
- the guide's points with u in (s_f + `start_gap`, s_f + length + `tail`], weight 1 (straight
  continuation points past the guide's end).

The smoothing factor is s = m sigma^2 for m guide points: FITPACK adds knots until the weighted
sum of squared residuals is below s, so sigma [m] is the RMS distance from the guide points that
the spline may keep (the "smoothing rate"). Cubic and quintic use the same routine so that the
degree is the only difference; `make_smoothing_spline` (cubic only) was measured at 1.6 ms per
path, splprep at 0.04-0.3 ms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import splev, splprep

from .base import TRAJECTORY_LENGTH, FollowerState, GenerationInfo, Generator, Guide
from .guide import GuideFrame


@dataclass(frozen=True)
class SplineSettings:
    """Settings of a smoothing-spline generator."""

    degree: int = 3
    """Spline degree k (3 or 5)."""
    sigma: float = 0.05
    """RMS distance the spline may keep from the guide points [m] (smoothing s = m sigma^2)."""
    follower_sigma: float = 0.01
    """Tolerance of the follower's own point [m] (its weight is 1 / follower_sigma)."""
    start_gap: float = 2.0
    """Guide points closer than this ahead of the follower's projection are not fitted [m]
    (an offset follower would otherwise be pulled onto the guide within a metre)."""
    heading_lead: float = 0.5
    """A second fitted point this far ahead of the follower, parallel to the guide, fixes the
    start tangent [m] (at most half of `start_gap`)."""
    tail: float = 5.0
    """Guide fitted this far beyond the path's end [m] (keeps the end away from the spline's
    free boundary)."""
    min_points: int = 12
    """With fewer guide points in the window, the guide is resampled every metre."""
    samples: int = 81
    """Points of the returned path (uniform in u)."""

    def __post_init__(self) -> None:
        if self.degree not in (1, 2, 3, 4, 5):
            raise ValueError(f"SplineSettings.degree must be 1..5, got {self.degree}")
        if self.sigma < 0.0:
            raise ValueError(f"SplineSettings.sigma must be >= 0, got {self.sigma}")


class SmoothingSpline(Generator):
    """Smoothing spline of degree k through the guide points ahead, starting at the follower."""

    def __init__(
        self, name: str = "spline-3-s0.05", settings: SplineSettings | None = None
    ) -> None:
        self.name = name
        self.settings = settings or SplineSettings()
        self._unit = np.linspace(0.0, 1.0, self.settings.samples)
        self.last_info = GenerationInfo()

    def generate(
        self, state: FollowerState, guide: Guide, length: float = TRAJECTORY_LENGTH
    ) -> np.ndarray:
        cfg = self.settings
        frame = GuideFrame(guide)
        s0, _ = frame.project_point(state.x, state.y)
        lo, hi = s0 + cfg.start_gap, s0 + length + cfg.tail
        sv = frame.s[1:-1]
        inside = (sv > lo) & (sv <= hi)
        u = sv[inside]
        if u.size < cfg.min_points or frame.s_end < hi:
            # too sparse, or the guide ends early: sample it (and its straight continuation)
            u = (
                np.arange(lo + 1.0, hi + 1e-9, 1.0)
                if u.size < cfg.min_points
                else np.concatenate((u, np.arange(max(frame.s_end, lo) + 1.0, hi + 1e-9, 1.0)))
            )
            gx, gy = frame.point(u)
        else:
            gx, gy = frame.x[1:-1][inside], frame.y[1:-1][inside]
        m = u.size
        # the follower's point, and one `heading_lead` further parallel to the guide: the path
        # leaves the follower along the road (without it the start direction is whatever the
        # fit gives, and re-planning every 0.1 s hands the steering PID a new one each cycle:
        # on breadcrumb guides the loop oscillated off the road)
        d = min(cfg.heading_lead, 0.5 * cfg.start_gap)
        tx, ty = frame.tangent(s0)
        hx, hy = state.x + d * float(tx), state.y + d * float(ty)
        w = np.ones(m + 2)
        w[:2] = 1.0 / cfg.follower_sigma
        tck, _ = splprep(
            [np.concatenate(([state.x, hx], gx)), np.concatenate(([state.y, hy], gy))],
            u=np.concatenate(([s0, s0 + d], u)),
            w=w,
            k=cfg.degree,
            s=m * cfg.sigma**2,
            quiet=1,
        )
        px, py = splev(s0 + length * self._unit, tck)
        path = np.column_stack((px, py))
        path[0] = (state.x, state.y)
        self.last_info = GenerationInfo("ok", f"{len(tck[0])} knots")
        return path
