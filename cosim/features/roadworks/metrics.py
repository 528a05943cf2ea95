"""EXP4 metrics (metrics.json `run.roadworks.<ego>`): perception, map and driving figures of each
ego that ran the roadworks stack.

| key | what |
|---|---|
| `detection_precision`, `detection_recall` | per box over all frames: true boxes / boxes; true boxes / bollards unoccluded in view (`recall_in_view`: / bollards in view, occluded included) |
| `track_precision`, `track_recall` | confirmed tracks within `MATCH_RADIUS` of a distinct true bollard / confirmed tracks; matched bollards / bollards ever unoccluded in view |
| `position_error_mean/max/rms` | 3-D (ground-plane) error of the matched confirmed tracks [m]; `detection_error_mean/p95`: of single back-projected boxes |
| `boundary_error_mean/max` | the final camera map version's boundary (the most restrictive of its rows' boundaries) against the true closure boundary (the bollards' left surfaces plus the pipeline's margin, piecewise linear) over the row's length where the map has a boundary [m]; `denm_boundary_error_*` likewise for the DENM's |
| `min_clearance_bollards` | smallest distance between the ego's footprint and a bollard's disc over the run [m] |
| `boundary_violations` | steps in which a footprint corner lay beyond the boundary of the map version in use (by more than `VIOLATION_TOLERANCE`); must be 0; `boundary_violation_max` the depth [m] |
| `closure_violations` | steps in which a footprint corner lay inside the true closed area (right of the bollards' left surfaces, along the row); `closure_violation_max` [m] |
| `a_lat_max`, `lat_jerk_max`, `jerk_max` | [m/s^2], d a_lat / dt and longitudinal jerk [m/s^3] |
| `map_update_latency` | first camera map version minus the first detection of a bollard [s] (simulation time); `first_sight`, `first_camera_update`, `denm_received`, `first_denm_update` [s] |
| `perception_time_mean/max` | wall clock of the pipeline per frame [s] (not deterministic) |
| `map_versions`, `camera_updates`, `denm_updates` | counts |
"""

from __future__ import annotations

import math

import numpy as np

from hdmap.map_update import MapUpdate
from planners.models import VehicleParams

from ...corridor import BOUNDARY_TOLERANCE, footprint_frenet

MATCH_RADIUS = 0.5
"""A confirmed track matches a true bollard within this distance [m]."""
VIOLATION_TOLERANCE = BOUNDARY_TOLERANCE
"""Footprint corners this close beyond a boundary do not count [m] (`cosim.corridor`)."""


def _stats(v) -> tuple[float | None, float | None]:
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    return (float(v.mean()), float(v.max())) if v.size else (None, None)


def _boundaries_sd(road, update: MapUpdate):
    """[(s, d, side)] of each boundary of an update in the road frame, sorted by s."""
    out = []
    for b in update.boundaries:
        s, d = road.project(b.x, b.y)
        order = np.argsort(s, kind="stable")
        out.append((s[order], d[order], b.side))
    return out


def _true_row(road, bollards, margin: float):
    """(s, d) of the true closure boundary: each bollard's left surface plus `margin`."""
    bx = np.array([o.x for o in bollards])
    by = np.array([o.y for o in bollards])
    s, d = road.project(bx, by)
    order = np.argsort(s)
    r = np.array([o.radius for o in bollards])[order]
    return s[order], d[order] + r, margin


def boundary_error(road, update: MapUpdate | None, true_s, true_d, margin: float, ds: float = 0.5):
    """(mean, max) |boundary - true boundary| [m] over the row's length where the update's
    boundary reaches."""
    if update is None or true_s.size < 2:
        return None, None
    grid = np.arange(true_s[0], true_s[-1] + 1e-9, ds)
    best = np.full(grid.size, -np.inf)  # the most restrictive right boundary
    for s, d, side in _boundaries_sd(road, update):
        if side != "right":
            continue
        reach = (grid >= s[0]) & (grid <= s[-1])
        best[reach] = np.maximum(best[reach], np.interp(grid[reach], s, d))
    ok = np.isfinite(best)
    if not ok.any():
        return None, None
    err = np.abs(best[ok] - (np.interp(grid[ok], true_s, true_d) + margin))
    return float(err.mean()), float(err.max())


def _violations(road, rows, veh: VehicleParams, history: list[MapUpdate], true_s, true_d):
    """(map steps, map depth max, closure steps, closure depth max)."""
    if not len(rows):
        return 0, 0.0, 0, 0.0
    t = rows["t"].to_numpy()
    cs, cd = footprint_frenet(road, rows["x"], rows["y"], rows["heading"], veh)
    # the true closed area
    depth_c = np.zeros(cs.shape)
    if true_s.size >= 2:
        inrow = (cs >= true_s[0]) & (cs <= true_s[-1])
        depth_c = np.where(inrow, np.interp(cs, true_s, true_d) - cd, 0.0)
    closure = depth_c.max(axis=1)
    # the map in use at each step: the latest update of each source made before it
    depth_m = np.zeros(t.size)
    latest: dict[str, MapUpdate] = {}
    bounds = [u.t for u in history] + [math.inf]
    for k, u in enumerate(history):
        latest[u.source] = u
        sel = (t >= bounds[k] - 1e-9) & (t < bounds[k + 1] - 1e-9)
        if not sel.any():
            continue
        for upd in latest.values():
            for s, d, side in _boundaries_sd(road, upd):
                ss, dd = cs[sel], cd[sel]
                reach = (ss >= s[0]) & (ss <= s[-1])
                b = np.interp(ss, s, d)
                dep = np.where(reach, (b - dd) if side == "right" else (dd - b), 0.0)
                depth_m[sel] = np.maximum(depth_m[sel], dep.max(axis=1))
    tol = VIOLATION_TOLERANCE
    return (
        int(np.sum(depth_m > tol)),
        float(max(depth_m.max(), 0.0)),
        int(np.sum(closure > tol)),
        float(max(closure.max(), 0.0)),
    )


def _min_clearance(rows, veh: VehicleParams, bollards) -> float | None:
    if not len(rows) or not bollards:
        return None
    import shapely

    from ...geometry import rectangles

    x, y, psi = rows["x"].to_numpy(), rows["y"].to_numpy(), rows["heading"].to_numpy()
    d = veh.cog_to_centre
    polys = rectangles(
        x + d * np.cos(psi),
        y + d * np.sin(psi),
        psi,
        np.full(x.size, veh.length),
        np.full(x.size, veh.width),
    )
    pts = shapely.points([o.x for o in bollards], [o.y for o in bollards])
    r = np.array([o.radius for o in bollards])
    dist = shapely.distance(polys[:, None], pts[None, :]) - r[None, :]
    return float(max(dist.min(), 0.0))


def _track_match(stack):
    tr = stack.pipeline.tracker
    conf = tr.confirmed
    pos = tr.positions[conf]
    bx = np.array([o.x for o in stack.bollards])
    by = np.array([o.y for o in stack.bollards])
    if pos.shape[0] == 0 or bx.size == 0:
        return 0, 0, np.zeros(0)
    dist = np.hypot(pos[:, None, 0] - bx[None, :], pos[:, None, 1] - by[None, :])
    used_t, used_b, errs = set(), set(), []
    for f in np.argsort(dist, axis=None, kind="stable"):
        i, j = divmod(int(f), bx.size)
        if dist[i, j] > MATCH_RADIUS:
            break
        if i in used_t or j in used_b:
            continue
        used_t.add(i)
        used_b.add(j)
        errs.append(dist[i, j])
    return len(used_t), pos.shape[0], np.array(errs)


def ego_roadworks_metrics(result, settings, ego: str, stack) -> dict:
    scen = result.scenario
    veh = scen.vehicle
    road = stack.road
    rows = result.log[result.log["ego"] == ego]
    margin = settings.pipeline.boundary.margin
    true_s, true_d, _ = (
        _true_row(road, stack.bollards, margin)
        if stack.bollards
        else (np.zeros(0), np.zeros(0), margin)
    )
    m: dict = {}
    frames = stack.frames
    tp = sum(f.true_positives for f in frames)
    det = sum(f.detections for f in frames)
    vis = sum(f.visible for f in frames)
    inv = sum(f.in_view for f in frames)
    m["frames"] = len(frames)
    m["detection_precision"] = tp / det if det else None
    m["detection_recall"] = tp / vis if vis else None
    m["recall_in_view"] = tp / inv if inv else None
    matched, confirmed, errs = _track_match(stack)
    m["confirmed_tracks"] = confirmed
    m["track_precision"] = matched / confirmed if confirmed else None
    m["track_recall"] = matched / len(stack.ever_visible) if stack.ever_visible else None
    m["position_error_mean"], m["position_error_max"] = _stats(errs)
    m["position_error_rms"] = float(np.sqrt(np.mean(errs**2))) if errs.size else None
    pe = np.asarray(stack.point_errors)
    m["detection_error_mean"] = float(pe.mean()) if pe.size else None
    m["detection_error_p95"] = float(np.percentile(pe, 95)) if pe.size else None
    cam = [u for u in stack.map.history if u.source == "camera"]
    den = [u for u in stack.map.history if u.source == "denm"]
    m["boundary_error_mean"], m["boundary_error_max"] = boundary_error(
        road, cam[-1] if cam else None, true_s, true_d, margin
    )
    m["denm_boundary_error_mean"], m["denm_boundary_error_max"] = boundary_error(
        road, den[-1] if den else None, true_s, true_d, margin
    )
    m["min_clearance_bollards"] = _min_clearance(rows, veh, stack.bollards)
    (
        m["boundary_violations"],
        m["boundary_violation_max"],
        m["closure_violations"],
        m["closure_violation_max"],
    ) = _violations(road, rows, veh, stack.map.history, true_s, true_d)
    _, m["a_lat_max"] = _stats(np.abs(rows["a_lat"].to_numpy())) if len(rows) else (None, None)
    dt = scen.sim.step_length
    alat = rows["a_lat"].to_numpy()
    m["lat_jerk_max"] = float(np.max(np.abs(np.diff(alat)) / dt)) if alat.size > 1 else None
    _, m["jerk_max"] = (
        _stats(np.abs(rows["jerk"].to_numpy()[1:])) if len(rows) > 1 else (None, None)
    )
    m["first_sight"] = stack.first_detection
    m["first_camera_update"] = cam[0].t if cam else None
    m["map_update_latency"] = (
        (cam[0].t - stack.first_detection) if cam and stack.first_detection is not None else None
    )
    m["denm_received"] = stack.denm_received
    m["first_denm_update"] = den[0].t if den else None
    ct = np.array([f.compute_time for f in frames])
    m["perception_time_mean"], m["perception_time_max"] = _stats(ct)
    m["map_versions"] = stack.map.version
    m["camera_updates"] = len(cam)
    m["denm_updates"] = len(den)
    m["perception"] = settings.perception
    m["denm"] = settings.denm
    return m


def roadworks_metrics(result, settings, stacks: dict) -> dict:
    """{ego: metrics} of every ego with a roadworks stack."""
    return {
        ego: ego_roadworks_metrics(result, settings, ego, stack) for ego, stack in stacks.items()
    }


def roadworks_summary(metrics: dict) -> str:
    """Lines for the terminal summary."""
    out = []
    fmt = lambda v, f="{:.2f}": "-" if v is None else f.format(v)
    for ego, m in metrics.items():
        out.append(
            f"EXP4 {ego}: map versions {m['map_versions']} (camera {m['camera_updates']}, "
            f"DENM {m['denm_updates']}); detection P/R {fmt(m['detection_precision'])}/"
            f"{fmt(m['detection_recall'])}; track error {fmt(m['position_error_mean'])} m; "
            f"boundary error mean/max {fmt(m['boundary_error_mean'])}/"
            f"{fmt(m['boundary_error_max'])} m; min clearance to bollards "
            f"{fmt(m['min_clearance_bollards'])} m; boundary violations "
            f"{m['boundary_violations']}; closure violations {m['closure_violations']}; "
            f"map-update latency {fmt(m['map_update_latency'])} s"
        )
    return "\n".join(out)
