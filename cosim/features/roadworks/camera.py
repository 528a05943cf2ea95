"""Simulated bollard detector of a forward pinhole camera (EXP4, D4.2 section 4.2 step 1).

Each frame, from the ego's true pose and the snapshot's bollards (static objects of kind
"bollard", vertical cylinders of their radius and height):

1. every bollard in front of the camera, within `max_range` and whose box overlaps the image,
   gets its silhouette box (`perception.pinhole.PinholeCamera.boxes`), clipped to the image;
   boxes lower than `min_box_height` pixels are not detected (too far);
2. occlusion by nearer bollards: a bollard whose box is covered, over more than
   1 - `min_visible` of its width, by the boxes of nearer bollards that span at least half of
   its height is hidden (a row seen end-on hides its far members);
3. a visible bollard is missed with probability `miss_rate`;
4. each box edge gets Gaussian pixel noise (`pixel_noise`, 1 sigma);
5. false positives: a Poisson number (mean `false_positives` per frame) of bollard-sized boxes
   of things on the ground at random places in the camera's view on the road.

All draws come from the Generator passed in, in a fixed order, so a seed gives the same
detections. `truth` tells which bollard made each box (-1: false positive), for the metrics
only: the perception pipeline never sees it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from perception.pinhole import PinholeCamera


@dataclass(frozen=True)
class CameraSettings(PinholeCamera):
    """The `[roadworks.camera]` table: the camera's model (intrinsics and mount, the fields of
    `PinholeCamera`; with the default fx and width a horizontal field of view of 65 deg) and its
    detector's errors."""

    max_range: float = 80.0
    """Nothing farther is detected [m]."""
    frame_period: float = 0.1
    """Time between frames [s]; a multiple of the planner period."""
    pixel_noise: float = 1.0
    """Noise of each box edge, 1 sigma [px]."""
    miss_rate: float = 0.05
    """Probability that a visible bollard is not detected in a frame [-]."""
    false_positives: float = 0.3
    """Mean number of false detections per frame [-]."""
    min_box_height: float = 6.0
    """Boxes lower than this are not detected [px]."""
    min_visible: float = 0.5
    """Fraction of a box's width that must be unoccluded [-]."""

    def __post_init__(self) -> None:
        if not (0.0 <= self.miss_rate < 1.0):
            raise ValueError(f"miss_rate must be in [0, 1), got {self.miss_rate}")
        if self.pixel_noise < 0 or self.false_positives < 0:
            raise ValueError("pixel_noise and false_positives must be >= 0")
        if not (self.max_range > 0 and self.frame_period > 0):
            raise ValueError("max_range and frame_period must be > 0")
        if not 0.0 <= self.min_visible <= 1.0:
            raise ValueError(f"min_visible must be in [0, 1], got {self.min_visible}")
        super().__post_init__()  # intrinsics and mount

    def model(self) -> PinholeCamera:
        """The bare camera geometry (what the perception pipeline is given)."""
        return PinholeCamera(**{f.name: getattr(self, f.name) for f in fields(PinholeCamera)})


@dataclass
class Detections:
    """One frame's boxes."""

    boxes: np.ndarray
    """(m, 4): u_min, v_min, u_max, v_max [px]."""
    truth: np.ndarray
    """(m,) index into the bollards given, -1 for a false positive."""
    in_view: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    """Indices of the bollards in range and in the image (visible or occluded)."""
    visible: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    """Indices of the bollards in view and not occluded."""


class BollardCamera:
    """The detector: ground truth in, noisy boxes out."""

    def __init__(
        self,
        settings: CameraSettings,
        bx: np.ndarray,
        by: np.ndarray,
        radius: np.ndarray,
        height: np.ndarray,
        road_band: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """:param bx, by, radius, height: the bollards [m]
        :param road_band: (x, y) points of the road's surface from which false positives are
            drawn (None: anywhere on the ground in view)"""
        self.settings = settings
        self.camera = settings.model()
        self.bx, self.by = np.asarray(bx, dtype=float), np.asarray(by, dtype=float)
        self.radius = np.broadcast_to(np.asarray(radius, dtype=float), self.bx.shape)
        self.height = np.broadcast_to(np.asarray(height, dtype=float), self.bx.shape)
        self.road_band = road_band

    def frame(self, pose: tuple[float, float, float], rng: np.random.Generator) -> Detections:
        cfg, cam = self.settings, self.camera
        c = cam.centre(*pose)
        dist = np.hypot(self.bx - c[0], self.by - c[1])
        near = np.flatnonzero(dist <= cfg.max_range)
        boxes, front = cam.boxes(
            self.bx[near], self.by[near], self.radius[near], self.height[near], pose
        )
        keep = (
            front
            & (boxes[:, 2] > 0)
            & (boxes[:, 0] < cam.width)
            & (boxes[:, 3] > 0)
            & (boxes[:, 1] < cam.height)
        )
        near, boxes = near[keep], boxes[keep]
        boxes = _clip(boxes, cam)
        tall = (boxes[:, 3] - boxes[:, 1]) >= cfg.min_box_height
        in_view = near[tall]
        boxes = boxes[tall]
        vis = _unoccluded(boxes, dist[in_view], cfg.min_visible)
        visible = in_view[vis]
        boxes = boxes[vis]
        detected = rng.random(visible.size) >= cfg.miss_rate
        noise = (
            rng.normal(0.0, cfg.pixel_noise, (visible.size, 4))
            if cfg.pixel_noise > 0
            else np.zeros((visible.size, 4))
        )
        out = boxes[detected] + noise[detected]
        truth = visible[detected]
        fp = self._false_positives(pose, rng)
        if fp.size:
            out = np.vstack((out, fp))
            truth = np.concatenate((truth, np.full(fp.shape[0], -1)))
        out = np.column_stack(
            (
                np.minimum(out[:, 0], out[:, 2]),
                np.minimum(out[:, 1], out[:, 3]),
                np.maximum(out[:, 0], out[:, 2]),
                np.maximum(out[:, 1], out[:, 3]),
            )
        )
        return Detections(boxes=out, truth=truth, in_view=in_view, visible=visible)

    def _false_positives(self, pose, rng: np.random.Generator) -> np.ndarray:
        cfg, cam = self.settings, self.camera
        k = int(rng.poisson(cfg.false_positives)) if cfg.false_positives > 0 else 0
        if k == 0:
            return np.zeros((0, 4))
        half = 0.5 * cam.fov
        rr = rng.uniform(5.0, cfg.max_range, k)
        aa = rng.uniform(-half, half, k) + pose[2] + cam.yaw
        c = cam.centre(*pose)
        gx, gy = c[0] + rr * np.cos(aa), c[1] + rr * np.sin(aa)
        if self.road_band is not None:
            # snap to the nearest road point: clutter lies on the road, not in the fields
            rx, ry = self.road_band
            j = np.argmin(
                (rx[None, :] - gx[:, None]) ** 2 + (ry[None, :] - gy[:, None]) ** 2, axis=1
            )
            # ... anywhere on it, not on the sample grid (a grid point hit twice would repeat)
            gx = rx[j] + rng.uniform(-1.0, 1.0, k)
            gy = ry[j] + rng.uniform(-0.25, 0.25, k)
        r0 = float(self.radius[0]) if self.radius.size else 0.15
        h0 = float(self.height[0]) if self.height.size else 1.0
        boxes, front = cam.boxes(gx, gy, r0, h0, pose)
        boxes = boxes[front]
        noise = rng.normal(0.0, max(cfg.pixel_noise, 1e-9), boxes.shape)
        return _clip(boxes + noise, cam)


def _clip(boxes: np.ndarray, cam: PinholeCamera) -> np.ndarray:
    out = boxes.copy()
    out[:, [0, 2]] = np.clip(out[:, [0, 2]], 0.0, cam.width)
    out[:, [1, 3]] = np.clip(out[:, [1, 3]], 0.0, cam.height)
    return out


def _unoccluded(boxes: np.ndarray, depth: np.ndarray, min_visible: float) -> np.ndarray:
    """Mask of the boxes whose width is at least `min_visible` uncovered by nearer boxes that
    span at least half of their height."""
    n = boxes.shape[0]
    vis = np.ones(n, dtype=bool)
    if n < 2:
        return vis
    order = np.argsort(depth, kind="stable")
    for rank in range(1, n):
        i = order[rank]
        nearer = order[:rank]
        u0, v0, u1, v1 = boxes[i]
        wdt = max(u1 - u0, 1e-9)
        ov = np.minimum(boxes[nearer, 3], v1) - np.maximum(boxes[nearer, 1], v0)
        blockers = nearer[ov >= 0.5 * (v1 - v0)]
        if blockers.size == 0:
            continue
        a = np.clip(boxes[blockers, 0], u0, u1)
        b = np.clip(boxes[blockers, 2], u0, u1)
        srt = np.argsort(a)
        covered, end = 0.0, u0
        for lo, hi in zip(a[srt], b[srt]):
            if hi <= end:
                continue
            covered += hi - max(lo, end)
            end = hi
        vis[i] = (wdt - covered) / wdt >= min_visible
    return vis


def road_band_points(
    xs: np.ndarray,
    ys: np.ndarray,
    heading: np.ndarray,
    left: np.ndarray,
    right: np.ndarray,
    step: float = 0.5,
) -> tuple[np.ndarray, np.ndarray]:
    """Points covering the carriageway around a sampled centreline (for false positives)."""
    px, py = [], []
    for off in np.arange(-float(np.max(right)), float(np.max(left)) + 1e-9, step):
        px.append(xs - off * np.sin(heading))
        py.append(ys + off * np.cos(heading))
    return np.concatenate(px), np.concatenate(py)


def frame_due(t: float, period: float) -> bool:
    """Whether a frame falls at time t [s] on the grid of `period` [s]."""
    k = round(t / period)
    return abs(t - k * period) < 1e-6 and not math.isnan(t)
