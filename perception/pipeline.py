"""The EXP4 perception pipeline, one camera frame at a time (D4.2 section 4.2, Figure 17):

1. 2D detection -- the boxes come in (from a detector; in the co-simulation from
   `cosim.camera`); boxes cut by the image's edge are dropped;
2. 2D -> 3D -- each box back-projected onto the ground from the pose a noisy GPS and heading
   give (`PinholeCamera.locate`), then associated with bollard tracks (`BollardTracker`);
3. plausible lane boundary -- the confirmed bollards in the prior map's road frame, a local
   line fit through the row, radius plus margin towards the open lane, tapers
   (`perception.boundary`);
4. HD-map update -- a new `MapUpdate` (source "camera") whenever the boundary moved by more
   than `update_tolerance` anywhere, grew or shrank, or the row's end became known.

The pipeline only knows the prior map (the road frame: a `ReferencePath` with the
carriageway's bounds), the camera model and what it is given each frame; it never sees the
ground truth.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from hdmap.map_update import LaneBoundary, MapUpdate
from hdmap.refpath import ReferencePath

from .boundary import BoundarySettings, row_boundary, split_rows
from .pinhole import PinholeCamera
from .tracking import BollardTracker, TrackerSettings, point_covariances


@dataclass(frozen=True)
class PipelineSettings:
    tracker: TrackerSettings = field(default_factory=TrackerSettings)
    boundary: BoundarySettings = field(default_factory=BoundarySettings)
    max_range: float = 80.0
    """Ground points farther than this from the camera are dropped [m]."""
    road_slack: float = 0.5
    """Ground points more than this outside the carriageway are dropped [m]."""
    bollard_height: float = 1.0
    """Height of a bollard, known a priori [m]."""
    expect_range: float = 25.0
    """Within this range a bollard in the image is not hidden by its neighbours: a confirmed
    track there that is not detected for a while is a ghost [m]."""
    image_border: float = 2.0
    """Boxes this close to the image's edge are dropped (truncated: their centre is not the
    bollard's) [px]."""
    update_tolerance: float = 0.05
    """A new map version when the boundary moved by more than this [m] ..."""
    extent_tolerance: float = 1.0
    """... or its ends moved by more than this [m]."""


@dataclass
class FrameResult:
    """What one frame gave."""

    points: np.ndarray
    """Ground points of the boxes kept (m, 2) [m]."""
    update: MapUpdate | None
    compute_time: float
    """Wall-clock time of the frame [s]."""


class BollardPipeline:
    """Camera frames and GPS poses in, map updates out."""

    def __init__(
        self,
        camera: PinholeCamera,
        road: ReferencePath,
        settings: PipelineSettings | None = None,
        closed_lanes: tuple[str, ...] = (),
    ) -> None:
        self.camera = camera
        self.road = road
        self.settings = settings or PipelineSettings()
        self.tracker = BollardTracker(self.settings.tracker)
        self.closed_lanes = closed_lanes
        self._published: list[tuple[np.ndarray, np.ndarray, bool]] | None = None
        self._cache = np.full((0, 4), -1.0)
        """Per track id: hits when last projected, s, d, lateral variance."""
        self._s_ego = 0.0
        self.updates = 0

    def frame(
        self, t: float, boxes: np.ndarray, pose: tuple[float, float, float], next_version: int
    ) -> FrameResult:
        """Process one frame's bollard boxes (m, 4) [px] seen from the GPS `pose` (x [m], y [m],
        heading [rad]); a MapUpdate numbered `next_version` if the boundary changed."""
        t0 = time.perf_counter()
        cfg = self.settings
        cam, b = self.camera, cfg.image_border
        boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
        whole = (
            (boxes[:, 0] > b)
            & (boxes[:, 1] > b)
            & (boxes[:, 2] < cam.width - b)
            & (boxes[:, 3] < cam.height - b)
        )
        boxes = boxes[whole]
        pts = self.camera.locate(boxes, cfg.boundary.bollard_radius, cfg.bollard_height, pose)
        c = self.camera.centre(*pose)
        rng = np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1])
        ok = np.isfinite(rng) & (rng <= cfg.max_range)
        idx = np.flatnonzero(ok)
        # one projection for the points and the ego: (s, d) in the road frame
        s, d = self.road.project(np.append(pts[idx, 0], pose[0]), np.append(pts[idx, 1], pose[1]))
        self._s_ego = float(s[-1])
        if idx.size:
            bl, br = self.road.bounds(s[:-1])
            inside = (d[:-1] <= bl + cfg.road_slack) & (d[:-1] >= -br - cfg.road_slack)
            ok[idx[~inside]] = False
        pts = pts[ok]
        covs = point_covariances(pts, c, self.camera.fx, self.camera.fy, cfg.tracker)
        self.tracker.update(t, pts, covs, self._active(c, pose[2]), self._expected(pose))
        update = self._boundary_update(t, pose, next_version)
        return FrameResult(points=pts, update=update, compute_time=time.perf_counter() - t0)

    def _active(self, c: np.ndarray, heading: float) -> np.ndarray:
        """Tracks the camera may see now (within its range plus a margin, not behind it)."""
        tr = self.tracker
        if not len(tr):
            return np.zeros(0, dtype=bool)
        p = tr.positions
        rx, ry = p[:, 0] - c[0], p[:, 1] - c[1]
        ahead = rx * np.cos(heading) + ry * np.sin(heading)
        return (np.hypot(rx, ry) <= self.settings.max_range + 10.0) & (ahead > -5.0)

    def _expected(self, pose) -> np.ndarray:
        """Tracks the camera should plainly see: nearer than `expect_range`, their boxes well
        inside the image."""
        tr = self.tracker
        if not len(tr):
            return np.zeros(0, dtype=bool)
        p = tr.positions
        cfg, cam = self.settings, self.camera
        c = cam.centre(*pose)
        out = np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]) < cfg.expect_range
        idx = np.flatnonzero(out)
        if idx.size:
            box, front = cam.boxes(
                p[idx, 0], p[idx, 1], cfg.boundary.bollard_radius, cfg.bollard_height, pose
            )
            m = 4.0 * cfg.image_border
            with np.errstate(invalid="ignore"):
                inside = (
                    (box[:, 0] > m) & (box[:, 2] < cam.width - m) & (box[:, 3] < cam.height - m)
                )
            out[idx] = front & inside
        return out

    def _road_frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, d, lateral variance) of the confirmed tracks in the road frame, recomputed only
        for the tracks that changed since the last frame (cached by track id)."""
        tr = self.tracker
        conf = np.flatnonzero(tr.confirmed)
        ids, hits = tr.ids[conf], tr.hits[conf]
        need = int(ids.max()) + 1 if ids.size else 0
        if need > self._cache.shape[0]:
            grown = np.full((max(need, 2 * self._cache.shape[0]), 4), -1.0)
            grown[: self._cache.shape[0]] = self._cache
            self._cache = grown
        stale = self._cache[ids, 0] != hits
        if stale.any():
            idx = conf[stale]
            p = tr.positions_of(idx)
            cov = tr.covariances_of(idx)
            s_b, d_b = self.road.project(p[:, 0], p[:, 1])
            h = self.road.heading(s_b)
            nrm = np.column_stack((-np.sin(h), np.cos(h)))
            var = np.einsum("ki,kij,kj->k", nrm, cov, nrm)
            self._cache[ids[stale]] = np.column_stack((hits[stale], s_b, d_b, var))
        rows = self._cache[ids]
        return rows[:, 1], rows[:, 2], rows[:, 3]

    def boundary(
        self, pose: tuple[float, float, float]
    ) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        """[(s, d, ended)] of the current boundaries in the road frame, one per row."""
        cfg = self.settings.boundary
        tr = self.tracker
        if tr.confirmed.sum() < cfg.min_bollards:
            return []
        s_b, d_b, var_d = self._road_frame()
        w = 1.0 / np.maximum(var_d, 1e-6)
        rows = [r for r in split_rows(s_b, cfg.max_gap) if r.size >= cfg.min_bollards]
        out = []
        for k, r in enumerate(rows):
            _, br = self.road.bounds(np.array([s_b[r].min(), s_b[r].max()]))
            got = row_boundary(
                s_b[r],
                d_b[r],
                -float(br[0]),
                -float(br[1]),
                self._s_ego,
                self.settings.max_range,
                cfg,
                weights=w[r],
                ended=True if k < len(rows) - 1 else None,
            )
            if got is not None:
                out.append(got)
        return out

    def first_sight(self) -> float | None:
        """When the first confirmed bollard was first detected [s]."""
        conf = self.tracker.confirmed
        return float(self.tracker.first_seen[conf].min()) if conf.any() else None

    def _boundary_update(self, t: float, pose, version: int) -> MapUpdate | None:
        rows = self.boundary(pose)
        if not rows:
            return None
        if (
            self._published is not None
            and len(self._published) == len(rows)
            and all(not self._changed(new, old) for new, old in zip(rows, self._published))
        ):
            return None
        self._published = rows
        self.updates += 1
        bounds = tuple(LaneBoundary("right", *self.road.to_xy(s, d)) for s, d, _ in rows)
        return MapUpdate(
            version=version,
            source="camera",
            t=t,
            boundaries=bounds,
            closed_lanes=self.closed_lanes,
            t_first_sight=self.first_sight(),
        )

    def _changed(self, new, old) -> bool:
        """Whether a row's boundary moved, grew or shrank, or its end became known."""
        cfg = self.settings
        (s, d, ended), (ps, pd_, pended) = new, old
        lo, hi = max(s[0], ps[0]), min(s[-1], ps[-1])
        moved = 0.0
        if hi > lo:
            grid = np.linspace(lo, hi, max(int(hi - lo), 2))
            moved = float(np.max(np.abs(np.interp(grid, s, d) - np.interp(grid, ps, pd_))))
        return (
            moved > cfg.update_tolerance
            or abs(s[0] - ps[0]) > cfg.extent_tolerance
            or abs(s[-1] - ps[-1]) > cfg.extent_tolerance
            or ended != pended
        )
