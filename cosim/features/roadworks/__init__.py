"""EXP4 (D4.2 section 4): roadworks closing a lane, perceived by camera and GPS and announced by
DENM, turned into versions of the ego's HD map.

The `[roadworks]` table (`stack.RoadworksSettings`) turns it on for the egos it names (all by
default). Each such ego plans on the prior map (`reference_path`), runs its own stack
(`stack.RoadworksStack`: camera, GNSS, perception pipeline, DENM reception, versioned map;
generators `[seed, 4, i]` for ego i), and every request's corridor comes from the current map
version (`shape_request`). Metrics under `run.roadworks.<ego>` (`metrics`), the map versions in
`map_updates.json`, the close-up of the works in `roadworks.png`; each new map version is put on
Zenoh (`events/RUN/map/update`) when the run has a session.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ...rundir import write_json
from ..base import Feature
from .stack import RoadworksSettings


class RoadworksFeature(Feature):
    name = "roadworks"
    experiment = "EXP4"
    title = "camera + GNSS + DENM map updates around a lane closure"
    Settings = RoadworksSettings
    ego_field = "egos"
    metric_units = {
        "frames": "-",
        "confirmed_tracks": "-",
        "map_versions": "-",
        "camera_updates": "-",
        "denm_updates": "-",
        "detection_precision": "-",
        "detection_recall": "-",
        "recall_in_view": "-",
        "track_precision": "-",
        "track_recall": "-",
        "position_error_mean": "m",
        "position_error_max": "m",
        "position_error_rms": "m",
        "detection_error_mean": "m",
        "detection_error_p95": "m",
        "boundary_error_mean": "m",
        "boundary_error_max": "m",
        "denm_boundary_error_mean": "m",
        "denm_boundary_error_max": "m",
        "min_clearance_bollards": "m",
        "boundary_violations": "steps",
        "boundary_violation_max": "m",
        "closure_violations": "steps",
        "closure_violation_max": "m",
        "a_lat_max": "m/s^2",
        "lat_jerk_max": "m/s^3",
        "jerk_max": "m/s^3",
        "map_update_latency": "s",
        "first_sight": "s",
        "first_camera_update": "s",
        "denm_received": "s",
        "first_denm_update": "s",
        "perception_time_mean": "s",
        "perception_time_max": "s",
    }
    wall_clock_metrics = frozenset({"perception_time_mean", "perception_time_max"})
    batch_columns = {
        "boundary_violations": "steps with a footprint corner beyond the map's boundary [-]",
        "boundary_violation_max": "deepest corner beyond the map's boundary [m]",
        "closure_violations": "steps with a footprint corner in the true closed area [-]",
        "closure_violation_max": "deepest corner in the true closed area [m]",
        "map_update_latency": "first camera map version after the first detection [s]",
        "detection_precision": "true boxes / boxes over all frames [-]",
        "detection_recall": "true boxes / bollards unoccluded in view [-]",
        "min_clearance_bollards": "smallest clearance to a bollard [m]",
    }

    @classmethod
    def add_run_options(cls, parser) -> None:
        from .cli import add_run_options

        add_run_options(parser)

    @classmethod
    def run_overrides(cls, args) -> dict:
        from .cli import run_overrides

        return run_overrides(args)

    smaller_is_worse = frozenset(
        {"detection_precision", "detection_recall", "min_clearance_bollards"}
    )

    def __init__(self, settings: RoadworksSettings, ctx) -> None:
        super().__init__(settings, ctx)
        self.stacks: dict = {}
        """{ego: `stack.RoadworksStack`}, made at `start`."""
        self._publish = None

    def reference_path(self, spec):
        rw = self.settings
        if rw.applies_to(spec.id) and rw.prior_map == "open":
            from hdmap.prior_map import lane_keeping_path  # the map before the works

            return lane_keeping_path(self.ctx.network, spec.route, rw.lane_index)
        return None

    def start(self) -> None:
        from .stack import RoadworksStack

        z = self.ctx.zenoh
        if z is not None:
            from .map_publisher import MapUpdatePublisher

            self._publish = MapUpdatePublisher(z.session, z.keys, z.codec)
        views = self.ctx.egos()
        self.stacks = {
            eid: RoadworksStack(
                self.settings,
                eid,
                v.ref,
                self.ctx.network,
                self.ctx.statics,
                self.ctx.generator(4, i),
                self._publish,
            )
            for i, (eid, v) in enumerate(views.items())
            if self.settings.applies_to(eid)
        }

    def conflict_areas(self, ctx) -> list:
        """The merge area beside the taper-in in cells (`conflict.taper_merge_cells`), along
        the first roadworks ego's path: ("roadworks-taper-merge#i", polygon)."""
        from .conflict import taper_merge_cells

        bollards = [(o.x, o.y) for o in ctx.statics or () if o.kind == "bollard"]
        for eid, v in ctx.egos().items():
            if not self.settings.applies_to(eid):
                continue
            lane = ctx.network.lanes.get(v.ref.lane_at(0.0))
            cells = taper_merge_cells(v.ref, bollards, lane.width if lane else 3.5)
            if cells:
                return [(f"roadworks-taper-merge#{i}", c) for i, c in enumerate(cells)]
        return []

    def shape_request(self, ego, t, request):
        stack = self.stacks.get(ego.id)
        if stack is None:
            return request
        stack.before_request(t, ego.pose, request.v2x)
        w = request.reference
        b_left, b_right = stack.corridor(
            {"x": w.x, "y": w.y, "s": w.s, "b_left": w.b_left, "b_right": w.b_right}
        )
        window = dataclasses.replace(w, b_left=b_left, b_right=b_right)
        return dataclasses.replace(request, reference=window, map_version=stack.version)

    def metrics(self, result, egos) -> dict:
        from .metrics import roadworks_metrics

        return roadworks_metrics(result, self.settings, self.stacks)

    def artefacts(self, result, metrics, directory: Path) -> list[str]:
        write_json(
            directory / "map_updates.json",
            [
                {"ego": ego, **u.to_dict()}
                for ego, st in self.stacks.items()
                for u in st.map.history
            ],
        )
        written = ["map_updates.json"]
        if self.stacks:
            from .plot import plot_roadworks

            plot_roadworks(result, self.stacks, directory / "roadworks.png")
            written.append("roadworks.png")
        return written

    def overlay(self, ax) -> None:
        from .plot import overlay_map_boundaries

        overlay_map_boundaries(ax, self.stacks)

    @classmethod
    def summary(cls, metrics) -> str | None:
        from .metrics import roadworks_summary

        return roadworks_summary(metrics)

    def close(self) -> None:
        if self._publish is not None:
            self._publish.close()
            self._publish = None
