"""EXP4 perception without SUMO: pinhole geometry, back-projection, tracking, boundary fit, and the
whole pipeline on a synthetic drive past a row of bollards (real camera model, seeded noise)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.features.roadworks.camera import BollardCamera, CameraSettings
from cosim.features.roadworks.gnss import Gnss, GnssSettings
from hdmap.refpath import ReferencePath
from perception.boundary import BoundarySettings, local_line_fit, row_boundary
from perception.pinhole import PinholeCamera
from perception.pipeline import BollardPipeline, PipelineSettings
from perception.tracking import BollardTracker, TrackerSettings, point_covariances

CAM = PinholeCamera()


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-50, 50),
    y=st.floats(-20, 20),
    psi=st.floats(-math.pi, math.pi),
    rng_=st.floats(4.0, 80.0),
    bearing=st.floats(-0.45, 0.45),
)
def test_exact_detection_back_projects_onto_the_bollard_within_1cm(x, y, psi, rng_, bearing):
    pose = (x, y, psi)
    c = CAM.centre(*pose)
    bx, by = c[0] + rng_ * math.cos(psi + bearing), c[1] + rng_ * math.sin(psi + bearing)
    box, front = CAM.boxes([bx], [by], 0.15, 1.0, pose)
    assert front[0]
    est = CAM.locate(box, 0.15, 1.0, pose)
    assert math.hypot(est[0, 0] - bx, est[0, 1] - by) < 0.01


@settings(max_examples=60, deadline=None)
@given(u=st.floats(0, 1280), v=st.floats(380, 720), psi=st.floats(-3, 3))
def test_ground_point_and_projection_are_inverse(u, v, psi):
    pose = (3.0, -2.0, psi)
    gx, gy = CAM.ground_point(np.array([u]), np.array([v]), pose)
    pu, pv, z = CAM.project(np.array([[gx[0], gy[0], 0.0]]), pose)
    assert z[0] > 0 and pu[0] == pytest.approx(u, abs=1e-6) and pv[0] == pytest.approx(v, abs=1e-6)


def test_rays_above_the_horizon_have_no_ground_point():
    gx, _ = CAM.ground_point(np.array([640.0]), np.array([CAM.cy - 100.0]), (0, 0, 0))
    assert np.isnan(gx[0])


def test_box_of_a_bollard_ahead_matches_the_pinhole_closed_form():
    # level camera, bollard straight ahead at distance D: height fy h / D ... on the image
    cam = PinholeCamera(pitch=0.0, mount_x=0.0, mount_z=1.0)
    d = 20.0
    box, _ = cam.boxes([d], [0.0], 0.15, 1.0, (0.0, 0.0, 0.0))
    u0, v0, u1, v1 = box[0]
    # bottom: the rim's nearest point (D - r) at 1 m below; top: the rim's nearest point at eye level
    assert v1 == pytest.approx(cam.cy + cam.fy * 1.0 / (d - 0.15), rel=1e-9)
    assert v0 == pytest.approx(cam.cy, abs=1e-9)
    assert u1 - u0 == pytest.approx(2 * cam.fx * 0.15 / math.sqrt(d**2 - 0.15**2), rel=2e-2)


def test_range_sigma_is_the_finite_difference_of_the_back_projection():
    cfg = TrackerSettings(pixel_sigma=1.0, position_sigma=1e-6, heading_sigma=1e-9)
    pose = (0.0, 0.0, 0.0)
    cam = PinholeCamera(pitch=0.0)
    for d in (10.0, 30.0, 60.0):
        pu, pv, _ = cam.project(np.array([[cam.mount_x + d, 0.0, 0.0]]), pose)
        g1 = cam.ground_point(pu, pv + 0.5, pose)[0][0]
        g0 = cam.ground_point(pu, pv - 0.5, pose)[0][0]
        cov = point_covariances(
            np.array([[cam.mount_x + d, 0.0]]), cam.centre(*pose), cam.fx, cam.fy, cfg
        )
        assert math.sqrt(cov[0, 0, 0]) == pytest.approx(abs(g1 - g0), rel=0.02)


def test_tracker_keeps_a_row_apart_and_drops_one_off_false_positives():
    rng = np.random.default_rng(0)
    truth = np.column_stack((np.arange(0.0, 30.0, 3.0), np.zeros(10)))
    tr = BollardTracker(TrackerSettings(min_hits=3, max_misses=2))
    cov = np.tile(np.eye(2) * 0.05**2, (10, 1, 1))
    for k in range(20):
        pts = truth + rng.normal(0.0, 0.05, truth.shape)
        fp = rng.uniform(-5, 35, (1, 2)) + [0.0, 10.0]  # a clutter point off the row
        tr.update(0.1 * k, np.vstack((pts, fp)), np.concatenate((cov, cov[:1])))
    conf = tr.confirmed
    assert conf.sum() == 10 and len(tr) <= 10 + 3
    pos = tr.positions[conf]
    pos = pos[np.argsort(pos[:, 0])]
    assert np.max(np.hypot(*(pos - truth).T)) < 0.05


def test_fused_track_is_the_inverse_variance_mean():
    tr = BollardTracker()
    a, b = np.array([[10.0, 0.0]]), np.array([[10.2, 0.1]])
    ca, cb = np.eye(2)[None] * 0.01, np.eye(2)[None] * 0.04
    tr.update(0.0, a, ca)
    tr.update(0.1, b, cb)
    expect = (a / 0.01 + b / 0.04) / (1 / 0.01 + 1 / 0.04)
    assert len(tr) == 1 and np.allclose(tr.positions, expect)
    assert np.allclose(tr.covariances[0], np.eye(2) / (1 / 0.01 + 1 / 0.04))


@pytest.mark.slow
@given(a=st.floats(-3, 3), b=st.floats(-0.5, 0.5))
def test_local_line_fit_is_exact_on_a_line(a, b):
    s = np.linspace(0, 60, 21)
    out = local_line_fit(s, a + b * s, np.linspace(-5, 65, 30), 4.0)
    assert np.allclose(out, a + b * np.linspace(-5, 65, 30), atol=1e-7)


def test_row_boundary_tapers_and_holds():
    cfg = BoundarySettings(margin=0.25, bollard_radius=0.15, taper_length=15.0)
    s_b = np.arange(100.0, 160.0, 3.0)
    d_b = np.full(s_b.size, -0.2)
    s, d, ended = row_boundary(s_b, d_b, -3.5, -3.5, s_ego=40.0, camera_range=80.0, settings=cfg)
    assert not ended and s[0] == pytest.approx(85.0) and d[0] == pytest.approx(-3.5)
    inner = (s >= 100) & (s <= 157)
    assert np.allclose(d[inner], -0.2 + 0.4, atol=1e-9)
    assert s[-1] == pytest.approx(120.0, abs=1.0) or s[-1] >= 157.0  # held to 40 + 80 m at least
    s, d, ended = row_boundary(s_b, d_b, -3.5, -3.5, s_ego=150.0, camera_range=80.0, settings=cfg)
    assert ended and s[-1] == pytest.approx(157.0 + 15.0) and d[-1] == pytest.approx(-3.5)


# -- the whole pipeline on a synthetic drive -----------------------------------------------------


def _row():
    """The roadworks scenario's bollards: taper-in, straight, taper-out (x 200..360 m)."""
    x_in = np.arange(200.0, 230.01, 3.0)
    y_in = -3.5 + (x_in - 200.0) * 3.3 / 30.0
    x_mid = np.linspace(230.0, 330.0, 34)[1:-1]
    x_out = np.arange(330.0, 360.01, 3.0)
    y_out = -0.2 - (x_out - 330.0) * 3.3 / 30.0
    return (
        np.concatenate((x_in, x_mid, x_out)),
        np.concatenate((y_in, np.full(x_mid.size, -0.2), y_out)),
    )


ROAD = ReferencePath.from_points(
    np.array([0.0, 600.0]),
    np.array([-1.75, -1.75]),
    b_left=5.25,
    b_right=1.75,
    smoothing=0.0,
    ds=1.0,
)


def drive(
    seed: int,
    cam_settings: CameraSettings | None = None,
    gnss: GnssSettings | None = None,
    frames: int = 320,
    extra=(),
):
    """Drive along y = -1.75 then y = 1.85 past the row at 13.89 m/s, 10 frames/s."""
    rng = np.random.default_rng(seed)
    bx, by = _row()
    if extra:  # objects that look like bollards but are not part of the row
        ex, ey = np.array(extra).T
        bx, by = np.concatenate((bx, ex)), np.concatenate((by, ey))
    cs = cam_settings or CameraSettings()
    cam = BollardCamera(cs, bx, by, 0.15, 1.0)
    receiver = Gnss(gnss or GnssSettings(), rng)
    pipe = BollardPipeline(cs.model(), ROAD, PipelineSettings())
    version, last = 0, None
    for k in range(frames):
        t = 0.1 * k
        x = 100.0 + 13.89 * t
        y = -1.75 + 3.6 / (1.0 + math.exp(-(x - 185.0) / 6.0))
        det = cam.frame((x, y, 0.0), rng)
        res = pipe.frame(t, det.boxes, receiver.measure(t, x, y, 0.0), version + 1)
        if res.update is not None:
            version, last = res.update.version, res.update
    n = len(extra)
    return pipe, last, (bx[: bx.size - n], by[: by.size - n])


def boundary_error(update, row, margin=0.25, radius=0.15):
    bx, by = row
    assert len(update.boundaries) == 1  # one row
    s, d = ROAD.project(update.boundaries[0].x, update.boundaries[0].y)
    grid = np.arange(200.0, 360.0, 0.5)
    truth = np.interp(grid, bx, by + 1.75) + radius + margin
    err = np.abs(np.interp(grid, s, d) - truth)
    return err.mean(), err.max()


BOUNDARY_ERROR_MEAN_BOUND = 0.15
"""Stated bound on the mean boundary error with the scenario's noise (1 px, 5 % misses, 0.3
false positives a frame, GPS 0.1 m white + 0.05 m bias, 0.003 rad heading) [m]; measured
0.03-0.10 over seeds 0-7 (the GPS bias is what does not average out)."""
BOUNDARY_ERROR_MAX_BOUND = 0.35
"""Stated bound on the max boundary error [m]; measured 0.11-0.28 over seeds 0-7, at the taper
corners, where the local line fit rounds the kink over its 4 m kernel."""


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_noisy_boundary_error_stays_within_the_stated_bound(seed):
    pipe, last, row = drive(seed)
    assert last is not None and last.source == "camera" and last.version > 1
    mean, mx = boundary_error(last, row)
    assert mean < BOUNDARY_ERROR_MEAN_BOUND and mx < BOUNDARY_ERROR_MAX_BOUND


@pytest.mark.slow
def test_noise_free_pipeline_is_exact_up_to_the_fit():
    quiet = CameraSettings(pixel_noise=0.0, miss_rate=0.0, false_positives=0.0)
    pipe, last, row = drive(7, quiet, GnssSettings(sigma=0.0, bias_sigma=0.0, heading_sigma=0.0))
    tr = pipe.tracker
    pos = tr.positions[tr.confirmed]
    bx, by = row
    err = np.min(np.hypot(pos[:, None, 0] - bx[None, :], pos[:, None, 1] - by[None, :]), axis=1)
    assert np.max(err) < 0.01 and tr.confirmed.sum() == bx.size
    mean, mx = boundary_error(last, row)
    assert mean < 0.02 and mx < 0.2  # only the fit's rounding at the taper corners (4 m kernel)


@pytest.mark.slow
def test_map_updates_are_a_function_of_the_seed():
    a = drive(3, frames=140)[1]
    b = drive(3, frames=140)[1]
    assert (
        a.version == b.version
        and np.array_equal(a.boundaries[0].x, b.boundaries[0].x)
        and np.array_equal(a.boundaries[0].y, b.boundaries[0].y)
    )
    c = drive(4, frames=140)[1]
    assert not np.array_equal(a.boundaries[0].y, c.boundaries[0].y)


@pytest.mark.slow
def test_split_rows_and_a_lone_track_makes_no_boundary():
    from perception.boundary import split_rows

    rows = split_rows(np.array([50.0, 0.0, 3.0, 6.0, 30.0, 33.0, 36.0, 39.0]), 10.0)
    assert [r.tolist() for r in rows] == [[1, 2, 3], [4, 5, 6, 7], [0]]
    # a lone bollard-like object on the road far beyond the works: still one row, one boundary
    pipe, last, row = drive(2, extra=((470.0, 1.0),))
    tr = pipe.tracker
    assert np.any(np.hypot(*(tr.positions[tr.confirmed] - [470.0, 1.0]).T) < 0.5)  # tracked ...
    assert len(last.boundaries) == 1  # ... no row
    mean, mx = boundary_error(last, row)
    assert mean < BOUNDARY_ERROR_MEAN_BOUND and mx < BOUNDARY_ERROR_MAX_BOUND
