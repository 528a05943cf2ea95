"""EXP2 trajectory generators (planners.trajgen) on synthetic guides and requests (no SUMO)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.validation import trajectory_problem
from planners.models import VehicleParams
from planners.trajgen import (
    GENERATORS,
    MPC_WEIGHTS,
    BezierOptSettings,
    CurvatureOptimalBezier,
    EquidistantBezier,
    FollowerState,
    Guide,
    KinematicMpc,
    MpcSettings,
    TimingSettings,
    UnknownGeneratorError,
    bernstein,
    bezier,
    bezier_curvature,
    bezier_curvature_rate,
    bezier_derivative,
    curvature_rate_cost,
    make_generator,
    make_generator_planner,
    reference_guide,
)
from planners.trajgen.bezier import ACCEL_RULE, COMBINED_RULE, SPEED_RULE
from planners.trajgen.guide import GuideFrame, path_length
from planners.trajgen.mpc import densify, rollout, steer_for_curvature
from planners.trajgen.planner import GeneratorPlanner
from v2x.plan import EgoState, PlanRequest, ReferenceWindow, TrajectoryStatus

P = VehicleParams()
R_ROUNDABOUT = 22.0
"""Radius of the EXP2 roundabout guide [m]."""
V = 8.3
"""EXP2 speed set-point [m/s]."""
HALF_WIDTH = 1.6


# -- fixtures ------------------------------------------------------------------------------------
def arc_xy(s, radius):
    """Counter-clockwise arc through the origin heading +x, at arc lengths s."""
    return radius * np.sin(s / radius), radius - radius * np.cos(s / radius)


def window(kappa: float, behind: float = 10.0, ahead: float = 66.0, half_width=HALF_WIDTH):
    s = np.arange(-behind, ahead + 0.5, 1.0)
    if kappa:
        x, y = arc_xy(s, 1.0 / kappa)
        heading = s * kappa
    else:
        x, y, heading = s.copy(), np.zeros_like(s), np.zeros_like(s)
    n = s.size
    return ReferenceWindow(
        s=s + behind,
        x=x,
        y=y,
        heading=heading,
        curvature=np.full(n, kappa),
        b_left=np.full(n, half_width),
        b_right=np.full(n, half_width),
        speed_limit=np.full(n, 13.9),
    )


def ego(x=0.0, y=0.0, heading=0.0, v=V):
    return EgoState(
        x=x,
        y=y,
        heading=heading,
        speed=v,
        accel=0.0,
        steer=0.0,
        length=P.length,
        width=P.width,
        wheelbase=P.wheelbase,
        rear_to_cog=P.l_r,
        cog_to_front=P.cog_to_front,
    )


def request(kappa: float, offset: float = 0.0, target=V):
    """The ego at the window's s = 10 m, `offset` metres left of the guide, heading along it."""
    return PlanRequest(
        run="t",
        ego_id="EGO",
        seq=3,
        t=10.0,
        ego=ego(y=offset),
        target_speed=target,
        reference=window(kappa),
    )


def arc_guide(radius=R_ROUNDABOUT, half_width=HALF_WIDTH, start=-10.0, end=66.0):
    s = np.arange(start, end + 0.5, 1.0)
    x, y = arc_xy(s, radius)
    return Guide(x, y, np.full(s.size, half_width), np.full(s.size, half_width))


def follower(offset=0.0, radius=R_ROUNDABOUT):
    return FollowerState(0.0, offset, 0.0, V, V**2 / radius)


@pytest.fixture(scope="module")
def planners():
    return {name: make_generator_planner(name) for name in GENERATORS}


# -- Bezier math -----------------------------------------------------------------------------------
@given(n=st.integers(1, 12), t=st.floats(0.0, 1.0))
def test_bernstein_partition_of_unity(n, t):
    b = bernstein(n, [t])
    assert b.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.all(b >= 0.0)


coords = st.floats(-50.0, 50.0, allow_nan=False)
control_polygons = st.lists(st.tuples(coords, coords), min_size=6, max_size=6).map(np.array)


@pytest.mark.slow
@given(pts=control_polygons)
def test_bezier_end_points_and_tangents(pts):
    curve = bezier(pts, [0.0, 1.0])
    assert curve[0] == pytest.approx(pts[0], abs=1e-9)
    assert curve[1] == pytest.approx(pts[5], abs=1e-9)
    d = bezier_derivative(pts, [0.0, 1.0])
    # B'(0) = 5 (P1 - P0), B'(1) = 5 (P5 - P4): parallel and same direction
    assert d[0] == pytest.approx(5.0 * (pts[1] - pts[0]), abs=1e-9)
    assert d[1] == pytest.approx(5.0 * (pts[5] - pts[4]), abs=1e-9)


def well_spread(pts, t):
    """Curve whose speed stays away from 0 on t (finite differences are meaningful)."""
    return np.all(np.hypot(*bezier_derivative(pts, t).T) > 1.0)


@settings(max_examples=60)
@given(pts=control_polygons, t=st.floats(0.05, 0.95))
def test_bezier_derivatives_against_finite_differences(pts, t):
    h = 1e-5
    if not well_spread(pts, [t - 2 * h, t, t + 2 * h]):
        return
    b = bezier(pts, [t - h, t, t + h])
    d1_fd = (b[2] - b[0]) / (2 * h)
    d2_fd = (b[2] - 2 * b[1] + b[0]) / h**2
    scale = np.abs(pts).max() + 1.0
    assert bezier_derivative(pts, [t], 1)[0] == pytest.approx(d1_fd, abs=1e-5 * scale)
    assert bezier_derivative(pts, [t], 2)[0] == pytest.approx(d2_fd, abs=2e-3 * scale)
    d3_fd = (bezier_derivative(pts, [t + h], 2)[0] - bezier_derivative(pts, [t - h], 2)[0]) / (
        2 * h
    )
    assert bezier_derivative(pts, [t], 3)[0] == pytest.approx(d3_fd, abs=1e-4 * scale)


@settings(max_examples=60)
@given(pts=control_polygons, t=st.floats(0.1, 0.9))
def test_curvature_and_its_rate_against_finite_differences_of_the_curve(pts, t):
    """kappa from eq. 3.7 (corrected) against the turning of finite-difference chords, and
    dkappa/ds against the finite difference of kappa over arc length."""
    h = 1e-4
    ts = np.array([t - h, t, t + h])
    if not well_spread(pts, np.linspace(t - 2 * h, t + 2 * h, 5)):
        return
    b = bezier(pts, ts)
    d1 = (b[2] - b[0]) / (2 * h)
    d2 = (b[2] - 2 * b[1] + b[0]) / h**2
    kappa_fd = (d1[0] * d2[1] - d1[1] * d2[0]) / np.hypot(*d1) ** 3
    kappa = bezier_curvature(pts, [t])[0]
    assert kappa == pytest.approx(kappa_fd, rel=1e-3, abs=1e-5)

    def rate(step):  # central difference of kappa over the arc length between t +- step
        tt = np.array([t - step, t + step])
        k, bb = bezier_curvature(pts, tt), bezier(pts, tt)
        return (k[1] - k[0]) / np.hypot(*(bb[1] - bb[0]))

    # Richardson extrapolation cancels the O(h^2) truncation error, which near a sharp bend
    # (|dkappa/ds| in the thousands) is otherwise larger than the tolerance
    rate_fd = (4.0 * rate(h / 2) - rate(h)) / 3.0
    assert bezier_curvature_rate(pts, [t])[0] == pytest.approx(rate_fd, rel=1e-3, abs=1e-6)


def test_curvature_closed_form_parabola():
    """The quadratic Bezier (-1, 1), (0, -1), (1, 1) is y = x^2: kappa = 2 / (1 + 4 x^2)^1.5."""
    pts = np.array([[-1.0, 1.0], [0.0, -1.0], [1.0, 1.0]])
    t = np.linspace(0.0, 1.0, 11)
    x = bezier(pts, t)[:, 0]
    assert bezier(pts, t)[:, 1] == pytest.approx(x**2, abs=1e-12)
    assert bezier_curvature(pts, t) == pytest.approx(2.0 / (1.0 + 4.0 * x**2) ** 1.5, rel=1e-12)


@pytest.mark.parametrize("radius", [10.0, 22.0, 60.0])
def test_curvature_sign_and_size_on_arc_control_points(radius):
    """Control points on a left-turning arc: kappa > 0 and a little below 1/R (the curve lies
    inside its control polygon, which is inscribed in the circle, so it bends less); mirrored
    about the x axis: exactly -kappa."""
    phi = np.linspace(0.0, 1.2, 6)
    pts = np.column_stack((radius * np.sin(phi), radius - radius * np.cos(phi)))
    t = np.linspace(0.0, 1.0, 21)
    kappa = bezier_curvature(pts, t)
    assert np.all(kappa > 0.0)
    assert 0.7 / radius < np.median(kappa) <= 1.0 / radius
    mirrored = pts * np.array([1.0, -1.0])
    assert bezier_curvature(mirrored, t) == pytest.approx(-kappa, rel=1e-12)


def test_curvature_rate_cost_is_zero_on_a_line_and_scales_as_length_cubed():
    line = np.column_stack((np.linspace(0, 40, 6), np.linspace(0, 10, 6)))
    assert curvature_rate_cost(line) == pytest.approx(0.0, abs=1e-20)
    pts = np.array([[0, 0], [5, 0], [10, 1], [20, 5], [25, 12], [26, 20]], dtype=float)
    # J = int (dkappa/ds)^2 ds has units 1/m^3: scaling the curve by c divides J by c^3
    assert curvature_rate_cost(2.0 * pts) == pytest.approx(curvature_rate_cost(pts) / 8.0, rel=1e-9)


# -- guide geometry ----------------------------------------------------------------------------------
def test_guide_validates_its_arrays():
    with pytest.raises(ValueError, match="y has 2 points"):
        Guide(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="at least 2"):
        Guide([0.0], [0.0])
    with pytest.raises(ValueError, match="b_left has 2"):
        Guide(np.arange(3.0), np.zeros(3), b_left=np.ones(2))


def test_guide_frame_extends_straight_beyond_the_end():
    frame = GuideFrame(Guide(np.arange(0.0, 11.0), np.zeros(11)))
    x, y = frame.point(25.0)
    assert (x, y) == pytest.approx((25.0, 0.0))
    s, d = frame.project_point(-3.0, 0.5)  # behind the first point
    assert (s, d) == pytest.approx((-3.0, 0.5))
    bl, br = frame.bounds([3.0])
    assert np.isinf(bl).all() and np.isinf(br).all()


# -- equidistant and curvature-optimised Bezier ----------------------------------------------------
@pytest.mark.parametrize(
    "rule, expected",
    [
        (SPEED_RULE, 0.2 + 0.8 * V),
        (ACCEL_RULE, 0.2 + 2.1 * V**2 / R_ROUNDABOUT),
        (COMBINED_RULE, 0.2 + 0.4 * V + 1.05 * V**2 / R_ROUNDABOUT),
    ],
)
def test_equidistant_control_points(rule, expected):
    pts = EquidistantBezier("x", rule).control_points(follower(), arc_guide())
    d = np.hypot(*np.diff(pts, axis=0).T)
    assert d[0] == pytest.approx(expected) and d[1] == pytest.approx(expected)
    assert d[3] == pytest.approx(expected) and d[4] == pytest.approx(expected)
    assert pts[5] == pytest.approx(arc_xy(40.0, R_ROUNDABOUT), abs=1e-2)  # 1 m chords
    end_dir = (pts[5] - pts[4]) / d[4]
    assert end_dir == pytest.approx([math.cos(40 / 22), math.sin(40 / 22)], abs=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("offset", [0.0, 0.3, -0.3])
def test_optimised_bezier_beats_equidistant_and_stays_in_the_road(offset):
    guide = arc_guide()
    frame = GuideFrame(guide)
    state = follower(offset)
    gen = CurvatureOptimalBezier()
    pts = gen.control_points(state, guide)
    assert gen.last_info.status == "ok", gen.last_info
    j_opt = curvature_rate_cost(pts)
    for rule in (SPEED_RULE, ACCEL_RULE, COMBINED_RULE):
        j_eq = curvature_rate_cost(EquidistantBezier("eq", rule).control_points(state, guide))
        assert j_opt <= j_eq
    path = bezier(pts, np.linspace(0.0, 1.0, 201))
    lateral = frame.lateral_offsets(path)
    assert np.all(lateral <= HALF_WIDTH + 1e-3) and np.all(lateral >= -HALF_WIDTH - 1e-3)
    # end conditions: P0 at the follower along its course, P5 on the guide along its tangent
    assert pts[0] == pytest.approx([0.0, offset])
    assert abs(pts[1, 1] - offset) < 1e-9 and pts[1, 0] > 0.0
    if offset == 0.0:  # on the arc: the optimum is the arc itself
        assert bezier_curvature(pts, np.linspace(0, 1, 11)) == pytest.approx(1 / 22.0, rel=0.01)


@pytest.mark.slow
def test_optimised_bezier_respects_binding_bounds():
    """Straight into the 22 m roundabout with 0.25 m of room each side: the smoothest curve
    would cut the corner; the constraints keep the samples within the corridor."""
    s = np.arange(-10.0, 70.0, 1.0)
    s_arc = np.maximum(s - 15.0, 0.0)
    ax, ay = arc_xy(s_arc, R_ROUNDABOUT)
    x = np.where(s < 15.0, s, 15.0 + ax)
    y = np.where(s < 15.0, 0.0, ay)
    room = 0.25
    guide = Guide(x, y, np.full(s.size, room), np.full(s.size, room))
    gen = CurvatureOptimalBezier()
    path = gen.generate(FollowerState(0.0, 0.0, 0.0, V, 0.0), guide)
    assert gen.last_info.status == "ok", gen.last_info
    lateral = GuideFrame(guide).lateral_offsets(path)
    assert np.abs(lateral).max() <= room + 0.03
    # and the unconstrained optimum does leave that corridor
    free = Guide(x, y)
    path_free = CurvatureOptimalBezier().generate(FollowerState(0.0, 0.0, 0.0, V, 0.0), free)
    assert np.abs(GuideFrame(free).lateral_offsets(path_free)).max() > room + 0.03


@pytest.mark.slow
def test_optimised_bezier_falls_back_and_reports():
    gen = CurvatureOptimalBezier(settings=BezierOptSettings(max_iter=1))
    state, guide = follower(0.3), arc_guide()
    path = gen.generate(state, guide)
    assert gen.last_info.status == "fallback"
    assert "equidistant" in gen.last_info.message
    expected = EquidistantBezier("eq", SPEED_RULE).generate(state, guide)
    assert path == pytest.approx(expected)
    planner = GeneratorPlanner(CurvatureOptimalBezier(settings=BezierOptSettings(max_iter=1)))
    req = request(1 / R_ROUNDABOUT, 0.3)
    traj = planner.plan(req)
    assert traj.status is TrajectoryStatus.DEGRADED
    assert trajectory_problem(traj, req) is None


@pytest.mark.slow
def test_warm_started_generators_track_a_moving_follower():
    """200 calls along the roundabout: no fallback, warm starts converge in few iterations."""
    gens = [CurvatureOptimalBezier(), KinematicMpc()]
    iterations = {g.name: [] for g in gens}
    for k in range(60):
        s0 = 0.83 * k
        (x,), (y,) = arc_xy(np.array([s0]), R_ROUNDABOUT)
        wobble = 0.1 * math.sin(k / 5.0)
        h = s0 / R_ROUNDABOUT
        state = FollowerState(
            x - wobble * math.sin(h), y + wobble * math.cos(h), h, V, V**2 / R_ROUNDABOUT
        )
        guide = arc_guide(start=s0 - 10.0, end=s0 + 66.0)
        for g in gens:
            path = g.generate(state, guide)
            assert g.last_info.status == "ok", (k, g.name, g.last_info)
            assert path[0] == pytest.approx([state.x, state.y])
            iterations[g.name].append(g.last_info.iterations)
    for name, its in iterations.items():
        assert np.median(its[1:]) <= 4, (name, its)


# -- MPC -------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_mpc_lateral_error_falls_with_q_over_r():
    guide, frame = arc_guide(), GuideFrame(arc_guide())
    errors = []
    for q, r in sorted(MPC_WEIGHTS, key=lambda w: w[0] / w[1]):
        gen = KinematicMpc(f"mpc-{q}-{r}", MpcSettings(q=q, r=r))
        path = gen.generate(follower(0.3), guide)
        assert gen.last_info.status == "ok"
        errors.append(float(np.mean(np.abs(frame.lateral_offsets(path)))))
    assert all(a > b for a, b in zip(errors, errors[1:])), errors


@pytest.mark.slow
def test_mpc_solvers_agree():
    """One problem, every solver (rockit's practice): the same path."""
    guide = arc_guide()
    paths = []
    for solver, qp in (("sqpmethod", "qrqp"), ("sqpmethod", "osqp"), ("ipopt", "qrqp")):
        gen = KinematicMpc("m", MpcSettings(solver=solver, qpsol=qp))
        paths.append(gen.generate(follower(0.3), guide))
        assert gen.last_info.status == "ok", (solver, qp, gen.last_info)
    for p in paths[1:]:
        assert p == pytest.approx(paths[0], abs=1e-4)


def test_mpc_path_obeys_the_kinematic_model_and_limits():
    gen = KinematicMpc("m", MpcSettings(q=10.0, r=1.0))
    path = gen.generate(follower(0.3), arc_guide())
    delta = gen.last_info.extra["delta"]
    assert np.all(np.abs(delta) <= P.max_steer + 1e-9)
    dt = 40.0 / 20 / V
    assert np.all(np.abs(np.diff(delta)) <= P.max_steer_rate * dt + 1e-6)
    # densified path == exact roll-out of the steering from the follower
    beta0 = math.atan(P.l_r * math.tan(steer_for_curvature(1 / 22.0, P)) / P.wheelbase)
    X = rollout((0.0, 0.3, -beta0), delta, V, dt, P)
    assert X[-1, :2] == pytest.approx(path[-1], abs=1e-3)
    assert densify(X, delta, V, dt, P, 4)[::4] == pytest.approx(X[:, :2], abs=1e-12)


def test_steer_for_curvature_inverts_the_model():
    for kappa in (-0.1, -1 / 22, 0.0, 0.02, 1 / 22):
        delta = float(steer_for_curvature(kappa, P))
        beta = math.atan(P.l_r * math.tan(delta) / P.wheelbase)
        assert math.cos(beta) * math.tan(delta) / P.wheelbase == pytest.approx(kappa, abs=1e-12)


# -- every generator through the planner -------------------------------------------------------------
CASES = [(0.0, 0.0), (0.0, 0.3), (1 / R_ROUNDABOUT, 0.0), (1 / R_ROUNDABOUT, 0.3)]


@pytest.mark.parametrize("name", list(GENERATORS))
@pytest.mark.parametrize("kappa, offset", CASES)
def test_every_generator_gives_valid_trajectories(planners, name, kappa, offset):
    planner = planners[name]
    planner.reset()
    req = request(kappa, offset)
    traj = planner.plan(req)
    assert trajectory_problem(traj, req) is None
    assert traj.status is TrajectoryStatus.OK
    assert traj.planner_id == name and traj.ego_id == "EGO" and traj.seq == 3
    assert traj.solve_time > 0.0
    assert (traj.x[0], traj.y[0]) == pytest.approx((req.ego.x, req.ego.y), abs=1e-6)
    assert traj.t[0] == pytest.approx(req.t)
    assert np.diff(traj.t) == pytest.approx(np.full(traj.t.size - 1, 0.1))
    assert traj.speed == pytest.approx(np.full(traj.t.size, V)) and np.all(traj.accel == 0.0)
    # the generator's own path: ~40 m, starting at the ego
    guide = reference_guide(req)
    path = planner.generator.generate(planner.follower_state(req), guide)
    assert path[0] == pytest.approx([req.ego.x, req.ego.y], abs=1e-9)
    assert path_length(path) == pytest.approx(40.0, abs=1.0)
    # the trajectory covers at least the path
    assert traj.duration * V >= path_length(path) - 1e-6
    lateral = GuideFrame(guide).lateral_offsets(np.column_stack((traj.x, traj.y)))
    if offset == 0.0:
        assert np.abs(lateral).max() <= 0.5
        if kappa:  # heading and curvature come from the path
            inner = slice(5, int(35 / (V * 0.1)))
            assert traj.curvature[inner] == pytest.approx(kappa, abs=0.02)
    assert np.abs(lateral).max() <= HALF_WIDTH


def test_planner_time_parameterisation_and_speed_setting():
    planner = GeneratorPlanner(make_generator("bezier-opt"), speed=5.0)
    req = request(0.0)
    traj = planner.plan(req)
    assert traj.speed == pytest.approx(np.full(traj.t.size, 5.0))
    assert traj.duration == pytest.approx(8.0)
    assert traj.x[-1] == pytest.approx(40.0, abs=1e-6)
    still = GeneratorPlanner(make_generator("raw"), speed=0.0).plan(req)
    assert still.duration == pytest.approx(1.0)
    assert trajectory_problem(still, req) is None
    assert np.allclose(still.x, 0.0)


def test_planner_uses_the_course_and_lateral_acceleration():
    # (bezier-opt: the equidistant curves start straight, so their own curvature there is 0)
    planner = GeneratorPlanner(
        make_generator("bezier-opt"), timing=TimingSettings(a_lat_source="previous")
    )
    req = request(1 / R_ROUNDABOUT)
    state = planner.follower_state(req)
    assert state.a_lat == pytest.approx(V**2 / R_ROUNDABOUT)
    planner.plan(req)
    assert planner.follower_state(req).a_lat == pytest.approx(V**2 / R_ROUNDABOUT, rel=0.1)
    steer = 0.1
    e = ego()
    turned = PlanRequest(
        run="t",
        ego_id="EGO",
        seq=0,
        t=0.0,
        target_speed=V,
        reference=window(0.0),
        ego=EgoState(**{**e.__dict__, "steer": steer}),
    )
    beta = math.atan(P.l_r * math.tan(steer) / P.wheelbase)
    assert planner.follower_state(turned).heading == pytest.approx(beta)


def test_custom_guide_function():
    """A guide other than the reference (e.g. the leader's breadcrumbs): a path 1 m to the left."""

    def breadcrumbs(req):
        ref = req.reference
        return Guide(ref.x, ref.y + 1.0)

    planner = GeneratorPlanner(make_generator("spline-3-s0.05"), guide_fn=breadcrumbs)
    traj = planner.plan(request(0.0))
    assert traj.y[-1] == pytest.approx(1.0, abs=0.05)


def test_raw_is_the_guide():
    guide = arc_guide()
    path = make_generator("raw").generate(follower(), guide)
    assert path[1:-1] == pytest.approx(np.column_stack((guide.x, guide.y))[11:50])


def test_unknown_generator_names_the_valid_ones():
    with pytest.raises(UnknownGeneratorError, match="unknown generator 'bezier'.*bezier-opt"):
        make_generator_planner("bezier")


@pytest.mark.slow
def test_catalog_has_every_variant():
    names = set(GENERATORS)
    assert {"raw", "bezier-eq-v", "bezier-eq-a", "bezier-eq-va", "bezier-opt"} <= names
    assert len([n for n in names if n.startswith("spline-")]) >= 4
    assert len([n for n in names if n.startswith("mpc-")]) >= 3
    for name in names:
        assert make_generator(name).name == name


def test_corridor_widens_for_a_follower_outside_it():
    from planners.trajgen.guide import corridor

    s = np.arange(0.0, 60.0)
    guide = Guide(s, np.zeros_like(s), b_left=np.full(s.size, 1.0), b_right=np.full(s.size, 3.0))
    frame = GuideFrame(guide)
    probe = np.array([10.0, 15.0, 30.0, 50.0])
    lo, hi = corridor(frame, probe, 10.0, 1.5, 0.0, 20.0)  # 0.5 m beyond the left edge
    assert hi == pytest.approx([1.5, 1.0 + 0.5 * (1 - (3 * 0.25**2 - 2 * 0.25**3)), 1.0, 1.0])
    assert lo == pytest.approx(np.full(4, -3.0))
    lo, hi = corridor(frame, probe, 10.0, -3.4, 0.2, 20.0)  # 0.6 m beyond the right edge - margin
    assert lo[0] == pytest.approx(-3.4) and lo[-1] == pytest.approx(-2.8)
    assert hi == pytest.approx(np.full(4, 0.8))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bezier-opt", "mpc-q1-r1"])
def test_optimisers_bring_a_follower_outside_the_road_back(name):
    s = np.arange(0.0, 70.0)
    guide = Guide(s, np.zeros_like(s), np.full(s.size, 1.6), np.full(s.size, 1.6))
    gen = make_generator(name)
    path = gen.generate(FollowerState(10.0, 2.2, 0.0, V, 0.0), guide)
    assert gen.last_info.status == "ok", gen.last_info
    lateral = GuideFrame(guide).lateral_offsets(path)
    far = np.hypot(path[:, 0] - 10.0, path[:, 1] - 2.2) > 20.0
    assert np.all(lateral[far] <= 1.6 + 1e-3)


# -- stitching, holding, closed loop --------------------------------------------------------------
def later_request(req, dt, dy=0.0, **ego_changes):
    """`req` dt seconds later, the ego moved along +x at V (and dy sideways)."""
    e = req.ego
    moved = EgoState(**{**e.__dict__, "x": e.x + V * dt, "y": e.y + dy, **ego_changes})
    return PlanRequest(
        run=req.run,
        ego_id=req.ego_id,
        seq=req.seq + 1,
        t=req.t + dt,
        ego=moved,
        target_speed=req.target_speed,
        reference=req.reference,
    )


def test_planner_stitches_onto_its_previous_trajectory():
    planner = make_generator_planner("bezier-eq-v")
    first = request(0.0, 0.3)
    traj = planner.plan(first)
    nxt = later_request(first, 0.1, dy=-0.1)  # 0.1 m off the plan: stitched
    state = planner.follower_state(nxt)
    y_plan = float(np.interp(nxt.ego.x, traj.x, traj.y))
    assert (state.x, state.y) == pytest.approx((nxt.ego.x, y_plan), abs=0.02)
    traj2 = planner.plan(nxt)
    assert trajectory_problem(traj2, nxt) is None
    assert math.hypot(traj2.x[0] - nxt.ego.x, traj2.y[0] - nxt.ego.y) <= 0.3
    far = later_request(first, 0.1, dy=0.6)  # too far off: from the ego itself
    assert (planner.follower_state(far).x, planner.follower_state(far).y) == pytest.approx(
        (far.ego.x, far.ego.y)
    )
    off = GeneratorPlanner(make_generator("bezier-eq-v"), timing=TimingSettings(stitch_distance=0))
    off.plan(first)
    assert off.follower_state(nxt).y == pytest.approx(nxt.ego.y)


def test_planner_holds_its_trajectory_for_the_replan_period():
    planner = GeneratorPlanner(
        make_generator("bezier-opt"), timing=TimingSettings(replan_period=1.0)
    )
    first = request(1 / R_ROUNDABOUT)
    traj = planner.plan(first)
    (x1,), (y1,) = arc_xy(np.array([V * 0.5]), R_ROUNDABOUT)
    half = PlanRequest(
        run="t",
        ego_id="EGO",
        seq=4,
        t=10.5,
        target_speed=V,
        reference=first.reference,
        ego=EgoState(**{**first.ego.__dict__, "x": x1, "y": y1, "heading": V * 0.5 / R_ROUNDABOUT}),
    )
    held = planner.plan(half)
    assert held.seq == 4 and held.t[0] == pytest.approx(10.5)
    assert held.x[1:] == pytest.approx(traj.x[traj.t > 10.5])
    assert trajectory_problem(held, half) is None
    late = PlanRequest(
        run="t",
        ego_id="EGO",
        seq=5,
        t=11.0,
        target_speed=V,
        reference=first.reference,
        ego=half.ego,
    )
    assert planner.plan(late).t.size > held.t.size - 5  # renewed: a fresh 40 m


@pytest.mark.slow
@pytest.mark.parametrize("name", ["raw", "spline-5-s0.05", "mpc-q1-r1"])
def test_closed_loop_on_the_roundabout(name):
    """Kinematic plant + the seed's PID tracking, re-planning at 10 Hz: 40 m straight into the
    22 m roundabout at 8.3 m/s, starting 0.3 m off; the ego keeps to the centreline."""
    from cosim.control import ControlSettings, TrackingController
    from cosim.plant import KinematicPlant, PlantState
    from hdmap.polyline import project_on_polyline

    s = np.arange(0.0, 200.0, 1.0)
    ax, ay = arc_xy(np.maximum(s - 40.0, 0.0), R_ROUNDABOUT)
    x, y = np.where(s < 40.0, s, 40.0 + ax), np.where(s < 40.0, 0.0, ay)
    kappa = np.where(s < 40.0, 0.0, 1.0 / R_ROUNDABOUT)
    heading = np.where(s < 40.0, 0.0, (s - 40.0) / R_ROUNDABOUT)
    planner = make_generator_planner(name)
    plant = KinematicPlant(P, PlantState(x=0.0, y=0.3, psi=0.0, v=V))
    control = TrackingController(P, ControlSettings())
    errors = []
    for k in range(240):  # 12 s
        t = 0.05 * k
        st_ = plant.state
        (s_ego,), (d,) = project_on_polyline(x, y, s, [st_.x], [st_.y])
        if k % 2 == 0:
            i0, i1 = max(int(s_ego) - 10, 0), min(int(s_ego) + 67, s.size)
            win = ReferenceWindow(
                s=s[i0:i1],
                x=x[i0:i1],
                y=y[i0:i1],
                heading=heading[i0:i1],
                curvature=kappa[i0:i1],
                b_left=np.full(i1 - i0, 1.6),
                b_right=np.full(i1 - i0, 1.6),
                speed_limit=np.full(i1 - i0, 14.0),
            )
            e = EgoState(
                x=st_.x,
                y=st_.y,
                heading=st_.psi,
                speed=st_.v,
                accel=st_.a,
                steer=st_.delta,
                length=P.length,
                width=P.width,
                wheelbase=P.wheelbase,
                rear_to_cog=P.l_r,
                cog_to_front=P.cog_to_front,
            )
            req = PlanRequest(
                run="t", ego_id="EGO", seq=k // 2, t=t, ego=e, target_speed=V, reference=win
            )
            traj = planner.plan(req)
            assert trajectory_problem(traj, req) is None
            assert traj.status is TrajectoryStatus.OK
        accel, steer, _ = control.command(traj, plant.state, t, 0.05)
        plant.step(accel, steer, 0.05)
        errors.append(d)
    assert np.abs(errors[60:]).max() < 0.3  # after 3 s
