"""Settings of the EXP8 MPCC (`planners.mpcc`), apart from the solver so that the registry can
list the options without importing CasADi."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class MpccSettings:
    """Horizon, weights and limits of the MPCC (every field is a planner option)."""

    steps: int = 20
    """Horizon N [stages]."""
    dt: float = 0.1
    """Stage length [s] (horizon N dt, at least 2 s)."""
    substeps: int = 2
    """RK4 sub-steps per stage (the tyre dynamics are stiff at low speed)."""
    q_contour: float = 2.0
    """Contouring error weight [1/m^2]."""
    q_lag: float = 2.0
    """Lag error weight [1/m^2]."""
    q_track: float = 1.0
    """Position error to the given trajectory while tracking [1/m^2]."""
    q_speed: float = 0.5
    """Speed error weight [s^2/m^2]."""
    q_progress: float = 0.05
    """Progress reward per metre of theta_N - theta_0 [1/m]."""
    r_steer_rate: float = 2.0
    """delta_dot weight [s^2/rad^2]."""
    r_force_rate: float = 0.02
    """F_x_dot weight [(kN/s)^-2]."""
    r_steer: float = 1.0
    """delta weight [1/rad^2]."""
    q_obstacle: float = 40.0
    """Obstacle hinge weight [1/m^2] (eq. 5.11's radius in the cost)."""
    d_safe: float = 0.8
    """Extra distance the obstacle cost asks for beyond the inflated radius [m]."""
    q_slack: float = 200.0
    """Linear slack weight."""
    q_slack2: float = 0.0
    """Quadratic slack weight (a large one made ipopt crawl: 200 iterations where 10 do)."""
    obstacles: int = 2
    """Obstacle circles in the OCP (the nearest relevant ones; unused slots are parked far)."""
    discs: int = 4
    """Discs covering the ego's footprint."""
    pos_var: float = 0.04
    """Obstacle position variance per axis when the request gives none [m^2] (0.2 m sigma)."""
    pos_var_per_m: float = 0.0005
    """... growing with the distance to the ego [m^2/m] (section 5.3: closer is surer)."""
    safe_distance: float = 1.0
    """The given trajectory must keep this clearance (beyond radii) to be tracked [m]."""
    feasible_share: float = 0.9
    """The given trajectory is infeasible beyond this share of mu g [-]."""
    evasion_left: float = 3.5
    """Extra room left of the lane while replanning [m] (the oncoming lane)."""
    road_margin: float = 0.1
    """Clearance to the corridor edges [m]."""
    max_steer: float = 0.5
    """Road-wheel angle bound [rad]."""
    max_steer_rate: float = 0.7
    """Road-wheel angle rate bound [rad/s]."""
    max_accel: float = 3.0
    """Largest drive acceleration [m/s^2] (F_x <= m max_accel)."""
    max_jerk: float = 25.0
    """|F_x_dot| <= m max_jerk [m/s^3]."""
    friction_share: float = 0.95
    """Each axle's |F_x| stays below this share of mu F_z [-]."""
    slip_limit: float = 1.0
    """Each axle's |alpha| stays below slip_limit * alpha_thr (softened); 0 = no slip bound."""
    max_iter: int = 15
    """Solver iteration cap per cycle. A capped solve is still a warm-started improvement of
    the previous plan (real-time iteration in spirit) and is returned as `degraded`."""


@dataclass(frozen=True)
class MpccSolver:
    """Which NLP solver `nlpsol` uses, and its options. The default is the real-time
    iteration: one Gauss-Newton SQP step per cycle with the hpipm QP solver, warm-started from
    the shifted previous solution, with a full ipopt solve when the step is unusable (see
    benchmarks/bench_mpcc.py for all candidates measured in one run)."""

    plugin: Literal["ipopt", "fatrop", "sqpmethod"] = "sqpmethod"
    """"sqpmethod" (CasADi's SQP; with `qpsol`); "ipopt" (interior point, MUMPS, at most
    `MpccSettings.max_iter` iterations per cycle); or "fatrop" (structure-exploiting interior
    point; its structure detection needs each stage's constraints in x_k, u_k only, which
    leaves the last predicted state unconstrained, and it takes no custom Hessian, so it runs
    with the exact one, measured about 3x slower than ipopt with Gauss-Newton here; not for
    closed loop)."""
    qpsol: Literal["hpipm", "qrqp"] = "hpipm"
    """sqpmethod's QP solver: "hpipm" (Riccati-based interior point on the OCP structure; the
    NLP then gets one dummy stage so that x_N's constraints have a slack) or "qrqp" (dense;
    measured 200-400 ms per cycle: for cross-checking only)."""
    sqp_iterations: int | None = 1
    """SQP iterations per cycle, as real-time iterations (full steps, no line search): 1 is
    RTI proper. None: iterate to convergence (line search, at most `MpccSettings.max_iter`)."""
    rti_line_search: int = 3
    """Backtracking steps of sqpmethod's merit line search in each real-time iteration; 0 =
    full steps (the RTI before issue #22). Measured in wet-evasion (3 variants): the evasion
    drives the tyres to the slip bound, at the Fiala peak, where the Gauss-Newton step's
    linearisation of the lateral and yaw dynamics overshoots; five full steps on a frozen
    cycle still left a fifth of the cycles above `rti_tolerance`, whereas damped steps
    contract (benchmarks/bench_mpcc.py)."""
    rti_extra_iterations: int = 3
    """Further SQP iterations (same line search) after the `sqp_iterations` of a real-time
    iteration, taken only while the new point violates a constraint row by more than
    `rti_tolerance` (sqpmethod's `tol_pr`; its dual tolerance is then not checked); 0 = none
    (the RTI before issue #22). Measured in wet-evasion: 1.6 iterations per cycle on average,
    and the share of `degraded` steps from 56 % to 4 % (benchmarks/bench_mpcc.py)."""
    fallback: Literal["sqp", "ipopt", "none"] = "sqp"
    """Real-time iteration: when a step is rejected (not finite, a constraint row violated by
    more than `rti_max_violation`, or a slack beyond `rti_max_slack`), solve the cycle again
    from the same guess with "sqp" (the same SQP with its line search, at most
    `fallback_iterations` iterations; a few ms each) or "ipopt" (Gauss-Newton, at most
    `MpccSettings.max_iter` iterations; 40-90 ms), or "none"; counted in
    `MpccPlanner.stats["fallbacks"]`."""
    fallback_iterations: int = 2
    """SQP iterations of the "sqp" fallback."""
    rti_tolerance: float = 0.05
    """A real-time step whose largest constraint violation at the new point (dynamics rows in
    state units: m, rad, m/s, kN; the softened rows in theirs) exceeds this is returned as
    `degraded` (the next cycle's step continues from it, as RTI does) [-]."""
    rti_max_violation: float = 1.0
    """... and beyond this it is rejected and the fallback solves the cycle [-]. Measured in
    wet-evasion: the largest violations are the lateral speed's defect during the swerve
    (up to about 1.7 m/s); a 0.05 or 0.5 bound made 30 % or 5 % of the cycles fall back, and the
    capped ipopt solve rarely did better (benchmarks/bench_mpcc.py)."""
    rti_max_slack: float = 1.0
    """... or when it leans on the softening slack beyond this [m for the obstacle rows]: a
    step from a guess straight through an obstacle standing on the path (no lateral gradient)
    softens the obstacle constraint instead of swerving; ipopt then finds the way round."""
    sym_band: float = 0.3
    """sqpmethod while replanning: guessed positions inside an obstacle's circle within this
    lateral distance of its centre start at the circle's left edge instead (a guess through
    the centre gives a Newton step no lateral direction) [m]; 0 = off."""
    hpipm_mode: Literal["speed_abs", "speed", "balance", "robust"] = "speed"
    """hpipm's preset for the SQPs that converge: the "sqp" fallback and `sqp_iterations`
    None. "speed_abs" was measured (issue #22) 20-30 % faster per cycle in wet-evasion, but
    its QPs are not accurate enough for an SQP converged to tol_du 1e-4: the line-search
    fallback and the converged sqpmethod of tests/test_mpcc*.py then return `degraded`."""
    rti_hpipm_mode: Literal["speed_abs", "speed", "balance", "robust"] = "speed_abs"
    """hpipm's preset for the real-time iteration's own QPs (`sqp_iterations` set). A
    real-time step is judged by its constraint rows against `rti_tolerance` (0.05), not by a
    dual tolerance, so the coarser preset's QPs serve it. Measured on bench_mpcc's 3
    wet-evasion variants, closed loop, twice each against "speed" (issue #22): solver
    median 2.40 / 2.57 ms against 3.03 / 3.56, degraded steps 3.0 % against 4.4 %, the same
    fallback (1 of 135), no collision, the closest VRU 1.39 m against 1.42 m.
    "speed" gives the real-time iteration of before this setting."""
    qp_iter_max: int = 15
    """hpipm's interior-point iteration cap per QP. 15 (was 30): on the 135 cycles of
    bench_mpcc's 3 wet-evasion variants the steps agree to 4e-9 and the QP takes 30 % less
    time (the QPs beyond 15 iterations were polishing digits)."""
    expand: bool = True
    """Expand the NLP to SX (faster evaluation)."""
    codegen: bool = True
    """sqpmethod with the hpipm layout and the Gauss-Newton Hessian: the NLP, its Jacobian and
    its Hessian from one stage function whose derivatives are compiled to C
    (`planners.stagewise`, shared with EXP1; seconds on a machine's first build, then cached
    on disk); False, or no working C compiler: CasADi's own derivatives of the whole NLP in
    its virtual machine (the same numbers up to rounding, measured 3-4x slower per
    iteration)."""
    jit: bool = False
    """Compile the NLP functions with the machine's C compiler when the solver is built
    (CasADi `jit`, compiler "shell"): measured about 5 minutes per solver (15 MB of C) at
    every build, not cached; run time not measured to the end, so off."""
    hessian: Literal["exact", "gauss-newton", "limited-memory"] = "gauss-newton"
    """Hessian of the Lagrangian: Gauss-Newton of the least-squares cost (the constraints'
    curvature left out; the default); exact (sqpmethod: convexified by eigenvalue clipping);
    or L-BFGS."""
