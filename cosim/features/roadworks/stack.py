"""The EXP4 roadworks stack of an ego in the co-simulation: camera, GPS, perception pipeline,
DENM reception and the ego's versioned HD map (D4.2 section 4).

The `[roadworks]` table of a scenario (`RoadworksSettings`, loaded strictly) turns it on. Then
each ego it names:

- plans on the prior map (`prior_map = "open"`: `hdmap.prior_map.lane_keeping_path`, the road
  as before the roadworks; "net": SUMO's network, which already knows the closure);
- before every plan request (the camera runs at `camera.frame_period`, on the planner's grid):
  its camera (`camera`) detects the bollards from the true pose, its GPS (`gnss`)
  gives the noisy pose, the pipeline (`perception.pipeline`) updates the bollard tracks and,
  when the boundary changed, makes a new map version (source "camera");
- every roadworks DENM (cause 3) it received through the channel with closed lanes becomes a
  map version too (source "denm"): the closed lane's open-side edge over the event zone
  (from the event position over `event_extent`), with `denm_taper` long tapers before and
  after it;
- every new map version is applied to its `MapState`, published (`events/RUN/map/update`
  when the run has a Zenoh session) and logged; the request's corridor bounds come from the
  current version (`corridor`), and `PlanRequest.map_version` says which.

`perception = false` and `denm = false` switch the two sources off; with neither the ego
drives on the prior map alone, and the metrics show what happens.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Literal

import numpy as np

from hdmap.map_update import LaneBoundary, MapState, MapUpdate, closure_profile
from hdmap.network import RoadNetwork
from hdmap.refpath import ReferencePath
from perception.pipeline import BollardPipeline, PipelineSettings
from v2x.messages import CauseCode, Denm, Termination

from .camera import BollardCamera, CameraSettings, Detections, frame_due, road_band_points
from .gnss import Gnss, GnssSettings


@dataclass(frozen=True)
class RoadworksSettings:
    """The `[roadworks]` table (with `[roadworks.camera]`, `[roadworks.gnss]`,
    `[roadworks.pipeline]`, `[roadworks.pipeline.tracker]`, `[roadworks.pipeline.boundary]`)."""

    perception: bool = True
    """Run the camera + GPS perception pipeline and update the map from it."""
    denm: bool = True
    """Update the map from received roadworks DENMs (cause 3)."""
    prior_map: Literal["open", "net"] = "open"
    """The ego's map before any update: "open" (lane permissions ignored: the closure is
    unknown) or "net" (SUMO's network, closure included)."""
    lane_index: int = 0
    """The ego's lane in the prior map (0 = rightmost)."""
    egos: tuple[str, ...] = ()
    """Egos that run the stack (empty: every ego)."""
    denm_taper: float = 30.0
    """Taper of a DENM closure before and after its event zone [m]."""
    camera: CameraSettings = field(default_factory=CameraSettings)
    gnss: GnssSettings = field(default_factory=GnssSettings)
    pipeline: PipelineSettings = field(default_factory=PipelineSettings)

    def __post_init__(self) -> None:
        if self.lane_index < 0:
            raise ValueError(f"lane_index must be >= 0, got {self.lane_index}")
        if self.denm_taper < 0:
            raise ValueError(f"denm_taper must be >= 0 m, got {self.denm_taper}")

    def applies_to(self, ego: str) -> bool:
        return not self.egos or ego in self.egos


@dataclass
class FrameRecord:
    """One camera frame, for the metrics."""

    t: float
    in_view: int
    visible: int
    detections: int
    true_positives: int
    false_positives: int
    compute_time: float
    """Wall clock of the perception pipeline for the frame [s]."""


def denm_boundary(
    road: ReferencePath, network: RoadNetwork, denm: Denm, taper: float
) -> LaneBoundary | None:
    """The boundary a roadworks DENM implies in the road frame: the open-side edge of its
    closed lanes from the event position over the event zone, with tapers (None if the DENM
    closes no lane the network knows, or the lanes are not beside the road frame)."""
    lanes = [network.lanes[l] for l in denm.closed_lanes if l in network.lanes]
    if not lanes or denm.event_extent <= 0:
        return None
    (s0,), _ = road.project(np.array([denm.x]), np.array([denm.y]))
    s1 = float(s0) + denm.event_extent
    inner, outer = -math.inf, math.inf
    for lane in lanes:
        cx, cy = np.asarray(lane.centerline.coords, dtype=float).T
        _, dc = road.project(cx, cy)
        c = float(np.mean(dc))
        inner, outer = max(inner, c + 0.5 * lane.width), min(outer, c - 0.5 * lane.width)
    closed = {l.id for l in lanes}
    edge_lanes = network.edge_lanes(lanes[0].edge_id)
    open_left = any(
        l.index > max(c.index for c in lanes) and l.id not in closed for l in edge_lanes
    )
    grid = np.array([float(s0), s1])
    if open_left:  # the drivable road lies left of the closed lanes' left edge
        s, d = closure_profile(grid, np.array([inner, inner]), outer, outer, taper, taper)
        side = "right"
    else:  # the closed lanes are the leftmost: their right edge bounds from the left
        s, d = closure_profile(grid, np.array([outer, outer]), inner, inner, taper, taper)
        side = "left"
    x, y = road.to_xy(s, d)
    return LaneBoundary(side, x, y)


class RoadworksStack:
    """One ego's camera, GPS, pipeline and map."""

    def __init__(
        self,
        settings: RoadworksSettings,
        ego: str,
        road: ReferencePath,
        network: RoadNetwork,
        statics,
        rng: np.random.Generator,
        publish: Callable[[MapUpdate], None] | None = None,
    ) -> None:
        self.settings, self.ego, self.road, self.network = settings, ego, road, network
        self.rng = rng
        self.publish = publish
        self.map = MapState()
        bollards = [o for o in statics if o.kind == "bollard"]
        self.bollards = bollards
        bx = np.array([o.x for o in bollards])
        by = np.array([o.y for o in bollards])
        rad = np.array([o.radius for o in bollards])
        hgt = np.array([o.height for o in bollards])
        w = road.sample(0.0, road.length, 2.0)
        band = road_band_points(w["x"], w["y"], w["heading"], w["b_left"], w["b_right"])
        self.camera = BollardCamera(settings.camera, bx, by, rad, hgt, road_band=band)
        self.gnss = Gnss(settings.gnss, rng)
        self.pipeline = BollardPipeline(settings.camera.model(), road, settings.pipeline)
        self.frames: list[FrameRecord] = []
        self.point_errors: list[float] = []
        """Ground-point errors of true-positive detections [m]."""
        self.first_detection: float | None = None
        """When the camera first detected a true bollard [s]."""
        self.ever_visible: set[int] = set()
        """Indices of the bollards the camera had unoccluded in view at least once."""
        self._denm_seen: set[tuple[int, int, float]] = set()
        self.denm_received: float | None = None

    @property
    def version(self) -> int:
        return self.map.version

    def before_request(self, t: float, pose: tuple[float, float, float], deliveries) -> None:
        """Take in what arrived since the last request (DENMs) and a camera frame if due."""
        if self.settings.denm:
            for d in deliveries:
                m = d.message
                if (
                    isinstance(m, Denm)
                    and m.cause == CauseCode.ROADWORKS
                    and m.termination == Termination.NONE
                    and m.closed_lanes
                ):
                    key = (m.originating_station, m.sequence_number, m.reference_time)
                    if key in self._denm_seen:
                        continue
                    self._denm_seen.add(key)
                    b = denm_boundary(self.road, self.network, m, self.settings.denm_taper)
                    if b is None:
                        continue
                    if self.denm_received is None:
                        self.denm_received = d.t_received
                    self._apply(
                        MapUpdate(
                            version=self.map.next_version(),
                            source="denm",
                            t=t,
                            boundaries=(b,),
                            closed_lanes=m.closed_lanes,
                            t_first_sight=d.t_received,
                        )
                    )
        if self.settings.perception and frame_due(t, self.settings.camera.frame_period):
            self._frame(t, pose)

    def _frame(self, t: float, pose) -> None:
        det: Detections = self.camera.frame(pose, self.rng)
        gps = self.gnss.measure(t, *pose)
        res = self.pipeline.frame(t, det.boxes, gps, self.map.next_version())
        tp = int(np.sum(det.truth >= 0))
        self.ever_visible.update(int(i) for i in det.visible)
        if tp and self.first_detection is None:
            self.first_detection = t
        if tp:
            # 3-D error of single detections (for the metrics; the pipeline does not keep
            # which box made which point): the true positives back-projected as it does
            cam = self.pipeline.camera
            pts = cam.locate(
                det.boxes[det.truth >= 0],
                self.settings.pipeline.boundary.bollard_radius,
                self.settings.pipeline.bollard_height,
                gps,
            )
            idx = det.truth[det.truth >= 0]
            bx = np.array([self.bollards[i].x for i in idx])
            by = np.array([self.bollards[i].y for i in idx])
            err = np.hypot(pts[:, 0] - bx, pts[:, 1] - by)
            self.point_errors.extend(err[np.isfinite(err)].tolist())
        self.frames.append(
            FrameRecord(
                t=t,
                in_view=int(det.in_view.size),
                visible=int(det.visible.size),
                detections=int(det.boxes.shape[0]),
                true_positives=tp,
                false_positives=int(det.boxes.shape[0]) - tp,
                compute_time=res.compute_time,
            )
        )
        if res.update is not None:
            self._apply(res.update)

    def _apply(self, update: MapUpdate) -> None:
        self.map.apply(update)
        if self.publish is not None:
            self.publish(update)

    def corridor(self, w: dict) -> tuple[np.ndarray, np.ndarray]:
        """(b_left, b_right) [m] of a sampled reference window under the current map."""
        if self.map.version == 0:
            return w["b_left"], w["b_right"]
        return self.map.corridor(w["x"], w["y"], w["s"], w["b_left"], w["b_right"])
