"""Plausible lane boundary from a row of bollards (D4.2 section 4.2 step 3).

In the road frame (arc length s and lateral offset d along the prior map's reference, positive
left) the confirmed bollards are sorted by s and fitted by a locally weighted straight line
(LOESS of degree 1 with a Gaussian kernel of width `bandwidth`, evaluated every `ds` metres):
a line through the row wherever the row is straight or a straight taper, rounded over about a
bandwidth where the taper meets the straight, and the detections' noise averaged over the
neighbours. The boundary of the drivable road is that line moved towards the open lane by the
bollard radius plus `margin`. Bollards more than `max_gap` apart along the road make separate
rows, each with its own boundary; a "row" of fewer than `min_bollards` (a lone false track) makes
none.

Tapers. Before the first bollard the boundary runs in from the road's outer edge over
`taper_length`. Beyond the last bollard it depends on whether the row is known to end there:
the camera could have seen a next bollard (the last one is nearer than `end_visible_range`, a
range inside which a bollard 3 m further on is not hidden by its neighbours) -> the boundary
tapers back out over `taper_length`; otherwise it is held at the last bollard's offset up to
the camera's range ahead (the row may go on behind the bollards that hide it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdmap.map_update import closure_profile


@dataclass(frozen=True)
class BoundarySettings:
    bandwidth: float = 4.0
    """Kernel width of the local line fit [m]."""
    margin: float = 0.25
    """Safety margin between the bollards' surface and the boundary [m]."""
    bollard_radius: float = 0.15
    """Radius of a roadworks bollard, known a priori [m]."""
    taper_length: float = 15.0
    """Length of the boundary's tapers beyond the first and last bollard [m]."""
    end_visible_range: float = 25.0
    """The row is taken to end at its last bollard once that one is this close ahead [m] ..."""
    end_clear: float = 6.0
    """... and no bollard was confirmed within this distance beyond it [m]."""
    ds: float = 1.0
    """Sample spacing of the boundary [m]."""
    min_bollards: int = 3
    """Fewest confirmed bollards that make a row."""
    max_gap: float = 10.0
    """Bollards farther apart than this along the road belong to different rows [m]."""


def local_line_fit(
    s: np.ndarray,
    d: np.ndarray,
    s_eval: np.ndarray,
    bandwidth: float,
    weights: np.ndarray | None = None,
    neighbours: int = 24,
) -> np.ndarray:
    """Locally weighted linear regression of d(s) evaluated at `s_eval` (Gaussian kernel), each
    evaluation point using its `neighbours` nearest samples in s (`s` sorted increasing; with
    the kernel's weight beyond 3 bandwidths under 1 %, the rest do not count)."""
    s = np.asarray(s, dtype=float)
    d = np.asarray(d, dtype=float)
    s_eval = np.asarray(s_eval, dtype=float)
    w0 = np.ones_like(s) if weights is None else np.asarray(weights, dtype=float)
    k = min(neighbours, s.size)
    start = np.clip(np.searchsorted(s, s_eval) - k // 2, 0, s.size - k)
    idx = start[:, None] + np.arange(k)[None, :]
    ss, dd = s[idx], d[idx]
    dz = (s_eval[:, None] - ss) / bandwidth
    w = np.exp(-0.5 * dz * dz) * w0[idx]
    sw = np.maximum(w.sum(axis=1), 1e-300)
    ms = (w * ss).sum(axis=1) / sw
    md = (w * dd).sum(axis=1) / sw
    cs = ss - ms[:, None]
    var = (w * cs * cs).sum(axis=1)
    cov = (w * cs * (dd - md[:, None])).sum(axis=1)
    slope = np.where(var > 1e-9 * sw, cov / np.maximum(var, 1e-300), 0.0)
    return md + slope * (s_eval - ms)


def split_rows(s_b: np.ndarray, max_gap: float) -> list[np.ndarray]:
    """Indices of the bollards of each row, rows in increasing s: a gap of more than `max_gap`
    metres along the road starts a new row."""
    if s_b.size == 0:
        return []
    order = np.argsort(s_b, kind="stable")
    cuts = np.flatnonzero(np.diff(s_b[order]) > max_gap) + 1
    return np.split(order, cuts)


def row_boundary(
    s_b: np.ndarray,
    d_b: np.ndarray,
    d_outer_start: float,
    d_outer_end: float,
    s_ego: float,
    camera_range: float,
    settings: BoundarySettings,
    weights: np.ndarray | None = None,
    ended: bool | None = None,
) -> tuple[np.ndarray, np.ndarray, bool] | None:
    """Right-side closure boundary (s, d) [m] in the road frame from one row of bollards at
    (s_b, d_b), the road's outer edge offsets before and after the row, and the ego's s; also
    whether the row's end was seen (`ended`: given, e.g. for a row followed by another; None:
    by the rule of the module docstring). None if fewer than `min_bollards` bollards."""
    cfg = settings
    if s_b.size < cfg.min_bollards:
        return None
    order = np.argsort(s_b)
    s_b, d_b = s_b[order], d_b[order]
    w = None if weights is None else np.asarray(weights)[order]
    n = max(int(np.ceil((s_b[-1] - s_b[0]) / cfg.ds)), 1)
    s_row = np.linspace(s_b[0], s_b[-1], n + 1)
    d_row = local_line_fit(s_b, d_b, s_row, cfg.bandwidth, w) + cfg.bollard_radius + cfg.margin
    if ended is None:
        ended = s_b[-1] - s_ego < cfg.end_visible_range - cfg.end_clear
    if not ended:
        hold = max(s_ego + camera_range - s_row[-1], 0.0)
        if hold > cfg.ds:
            extra = np.arange(cfg.ds, hold + 1e-9, cfg.ds)
            s_row = np.concatenate((s_row, s_row[-1] + extra))
            d_row = np.concatenate((d_row, np.full(extra.size, d_row[-1])))
    s, d = closure_profile(
        s_row,
        d_row,
        d_outer_start,
        d_outer_end,
        cfg.taper_length,
        cfg.taper_length if ended else None,
        cfg.ds,
    )
    return s, d, bool(ended)
