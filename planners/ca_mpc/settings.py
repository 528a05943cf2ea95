"""Settings of the EXP1 planners: D4.2 Table 1's values as defaults, and the weights file.

Reading of Table 1 (see the shared notes on the D4.2 text): its descriptions of q_s and q_c are
swapped relative to eq. 2.3. Here q_s weighs the velocity along the path (0.075) and q_c the
contouring error (0.015, terminal 0.075), as eq. 2.3 writes them.

Weights file: TOML with one `[weights]` table whose keys are the fields of `CaMpcWeights`
(unknown keys are rejected by name), e.g. written by `cosim tune ca-mpc`:

    [weights]
    q_s = 0.075
    q_c = 0.015
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

SolverName = Literal["ipopt", "fatrop", "sqp-hpipm"]


class WeightsFileError(ValueError):
    """A weights file that is missing, malformed or has unknown keys."""


@dataclass(frozen=True)
class CaMpcWeights:
    """Cost weights (eqs. 2.3-2.6). Passed to the solver as parameters: changing them never
    rebuilds it."""

    q_s: float = 0.075
    """Velocity-along-the-path weight q_s of eq. 2.3 [s^2/m^2]."""
    q_c: float = 0.015
    """Contouring weight q_c of eq. 2.3 [1/m^2]."""
    q_c_terminal: float = 0.075
    """Terminal contouring weight [1/m^2]."""
    q_heading_terminal: float = 0.075
    """Terminal weight on the heading deviation from the path, on 2 (1 - cos(dpsi)) [-]."""
    q_r: float = 0.05
    """Obstacle repulsion weight q_r of eq. 2.4 [m^2]."""
    q_a: float = 0.2
    """Acceleration weight q_a of eq. 2.5 [s^4/m^2]."""
    q_omega: float = 0.05
    """Steering-rate weight q_omega of eq. 2.5 [s^2/rad^2]."""
    q_j: float = 0.01
    """Jerk weight q_j of eq. 2.5 [s^6/m^2]."""
    q_slack: float = 10.0
    """Slack weight q_slack of eq. 2.6 [1/m]."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"weight {f.name} must be finite and >= 0, got {v}")

    def vector(self) -> list[float]:
        return [float(getattr(self, f.name)) for f in dataclasses.fields(self)]


WEIGHT_NAMES = tuple(f.name for f in dataclasses.fields(CaMpcWeights))


@dataclass(frozen=True)
class CaMpcSettings:
    """Everything about one local planner but its weights (Table 1 where it gives a value)."""

    horizon_steps: int = 35
    """N, stages of the horizon (Table 1)."""
    dt: float = 0.2
    """Time between stages [s] (Table 1; T = N dt = 7 s)."""
    n_segments: int = 5
    """Cubic segments of the path window (Table 1)."""
    n_obstacles: int = 4
    """Obstacles in the problem, the most relevant ones (Table 1)."""
    n_discs: int = 3
    """Discs covering the vehicle's footprint."""
    epsilon: float = 0.05
    """Probability of collision per obstacle and stage of the chance constraints (Table 1)."""
    gamma: float = 1e-5
    """Numerical stability constant of the repulsion term (eq. 2.4) [m^2]."""
    slack_max: float = 0.1
    """Largest slack d on the collision, homotopy and road constraints [m]."""
    terminal_constraints: bool = True
    """Eq. 2.1's g(x_k) <= 0 at k = N too: the road, chance and half-space rows on the last
    predicted state (7 s ahead), with its slack at d_max, unpriced (the terminal stage has no
    input); false: k = 1 .. N-1 only, as before issue 20."""
    huber_speed: float = 1.0
    """Threshold of the (pseudo-)Huber loss on the velocity error [m/s]."""
    huber_contour: float = 0.5
    """Threshold of the (pseudo-)Huber loss on the contouring error [m]."""
    v_max: float = 14.0
    """Largest speed [m/s]."""
    a_min: float = -6.0
    """Hardest braking [m/s^2]."""
    a_max: float = 2.5
    """Largest acceleration [m/s^2]."""
    jerk_max: float = 4.0
    """Largest |jerk| [m/s^3]."""
    steer_max: float = 0.5
    """Largest |road-wheel angle| [rad]."""
    steer_rate_max: float = 0.6
    """Largest |road-wheel angle rate| [rad/s]."""
    v_ref: float = 2.5
    """Top of the adaptive reference velocity s_t(s) (Table 1: "adaptive, default 2.5 m/s")
    [m/s]: s_t is this, capped by the request's target speed, the lane's speed limit, the
    curvature ahead (`a_lat_comfort`) and the stops (route end, zebra) ..."""
    v_ref_from_target: bool = False
    """... or, when true, the request's target speed instead of v_ref (the co-simulator's
    desired speed; urban-vru's scenario.toml: 8.3 m/s)."""
    a_lat_comfort: float = 2.0
    """The adaptive reference velocity keeps the lateral acceleration below this [m/s^2]."""
    a_stop: float = 1.5
    """Deceleration the reference velocity plans for when stopping at the path's end [m/s^2]."""
    stop_margin: float = 1.0
    """The reference velocity stops the front bumper this far before the route's end [m]."""
    road_margin: float = 0.1
    """Extra margin from the road edges, beyond the vehicle's half width [m]."""
    road_corners: bool = False
    """Road rows on the footprint's four corners too (issue 21, off by default): with the
    heading error dpsi = psi - psi_p, a corner l along the heading (the front and the rear
    bumper, from the discs) and w/2 across lies at e_c + l sin(dpsi) +- (w/2) cos(dpsi) from
    the path; it must stay within b_l / b_r (at s + l) less `road_corner_margin`. The cog's
    rows alone let a car that weaves while braking for a zebra stand yawed 0.27 rad with its
    front corner over the kerb line (stress variant 12), and SUMO, which draws the vehicle
    along its lane at the front's lateral offset, sees the rear of a yawed car over the kerb
    end (variant 49). Over issue 21's 50 stress variants with `zebra_commit`,
    `zebra_commit_sticky`, `vru_stale_speed` 0.5 and `vru_move_over`: 0 collisions (without:
    2), 2 variants below 0.5 m (v9 0.387 m, v38 0.473 m; without: v28 0.484 m), time to pass
    p95 26.4 s (without: 24.4 s), 0 emergency cycles while standing (the stress7 report)."""
    road_corner_margin: float = 0.0
    """Extra margin of the corner rows (`road_corners`) [m]."""
    obstacle_margin: float = 0.1
    """Added to every obstacle's radius [m] (the plant moves between the 0.2 s stages)."""
    radius_recovery: float = 0.5
    """Rate at which an obstacle radius the car is already inside grows back to its full value
    over the horizon [m/s]."""
    sigma_speed: float = 0.15
    """Velocity uncertainty of a prediction, 1 sigma per axis [m/s]: its position variance grows
    by (sigma_speed tau)^2 over the prediction time tau ..."""
    sigma_along: float = 0.4
    """Speed uncertainty along an object's motion, 1 sigma [m/s]: a pedestrian on a zebra may
    stop or hurry, so passing behind it needs more room than passing beside it ..."""
    sigma_along_max: float = 1.0
    """... up to this standard deviation [m]."""
    sigma_max: float = 0.5
    """... up to this standard deviation per axis [m] (a back-off of 0.82 m at epsilon = 0.05).
    A walker on the pavement beside the lane, 2.9 m from its centre, then leaves a car in its
    lane's centre alone; at 0.8 m (1.3 m back-off) the constraint reached into the lane seven
    seconds out, and a car waiting at the zebra edged towards the opposite lane whenever
    someone walked along the pavement towards it."""
    sigma_pos_min: float = 0.1
    """Smallest position standard deviation of a received object [m]."""
    track_timeout: float = 1.0
    """A tracked object not heard of for this long is forgotten [s]."""
    vru_track_timeout: float = 2.5
    """... a pedestrian or cyclist after this long (lossy V2X leaves a walker standing at the
    kerb unreported for more than a second) [s] ..."""
    kerb_memory: float = 6.0
    """... but a walker whose path has reached a crossing of the route since its last report
    is kept standing at the kerb there (`zebra.pin_lost_walkers`) for this long after it [s]."""
    relevance_distance: float = 60.0
    """Objects farther than this from the ego are ignored [m]."""
    solver: SolverName = "sqp-hpipm"
    """NLP solver: "ipopt" (exact Hessian, interior point), "fatrop" (structure-exploiting
    interior point) or "sqp-hpipm" (a few SQP iterations per cycle with a merit line search,
    QPs by hpipm; `sqp_iters = 1` is the real-time iteration)."""
    max_iter: int = 40
    """Iteration limit of ipopt / fatrop."""
    sqp_iters: int = 2
    """SQP iterations per cycle of sqp-hpipm (1 = one real-time iteration)."""
    feas_tol: float = 0.05
    """sqp-hpipm: a solution is feasible when no collision, road or homotopy row (after the
    slack) is violated by more than this [m] and no dynamics defect exceeds it (m, rad, m/s)."""
    jit: bool = False
    """Compile the problem's functions to C (minutes of build time)."""
    codegen: bool = True
    """sqp-hpipm: the Hessian of the Lagrangian and the constraint Jacobian assembled from one
    stage function compiled to C (`stagewise`; seconds on a machine's first build, then cached
    on disk); false, or without a C compiler: CasADi's own of the whole NLP, in its virtual
    machine. The same numbers either way (up to rounding)."""
    zebra_yield: bool = True
    """Stop before a zebra crossing of the route while a pedestrian is on it or about to step
    onto it (`zebra`; needs the request's `reference.crossings`)."""
    zebra_margin: float = 1.0
    """... with the front bumper this far before the crossing's near edge [m] ..."""
    zebra_approach: float = 2.0
    """... counting a pedestrian this close to the crossing, standing or walking towards it [m] ..."""
    zebra_approach_time: float = 2.0
    """... or walking towards it and reaching it within this time [s] ..."""
    zebra_clear_window: bool = False
    """... or before the car could clear the crossing, pulling away at `a_max` and `jerk_max`,
    if that takes longer (`zebra.clear_time`; off by default: over issue 21's 50 stress
    variants, with `vru_move_over`, it fixed the five misses of main and brought new ones,
    7 collisions and a time to pass p95 of 27.6 s, see the EXP1 doc's "Under stress") ..."""
    zebra_commit_gap: float = 0.0
    """... and commits to clear crossings this close after one another together
    (`zebra.ZebraRule.group_gap`; 0: each on its own) [m] ..."""
    zebra_commit_sticky: bool = False
    """... and keeps a commitment once it has started moving (`zebra.ZebraRule.sticky`) ..."""
    zebra_decel_max: float = 4.0
    """... where braking at no more than this still makes the stop [m/s^2]."""
    zebra_commit: bool = False
    """Commit to clear (issue 21; `zebra.ZebraRule.commit`): the car leaves the stop line only
    while no pedestrian, on either side, is on the crossing or reaches it within the time the
    car needs to clear it from its current state (`zebra.clear_time`, at `a_max` and
    `jerk_max`); a car past the stop line that has not committed stays where it stands (it
    never creeps onto the stripes); once it has committed and its front is past the stop line,
    it no longer yields at that crossing, and once its front is on the stripes the VRU hold and
    guard (`keepout`) count only VRUs ahead of its front bumper, not beside it. Off by default:
    over issue 21's 50 stress variants, with `zebra_commit_gap` 8 m and `vru_start_buffer`
    0.2 m, it fixed main's five misses but gave 5 collisions, 9 variants below 0.5 m and a
    time to pass p95 of 38.5 s (main: 0, 5, 19.7 s). With `zebra_commit_sticky` alone: 1
    collision, 4 variants below 0.5 m, p95 26.7 s; with `zebra_commit_sticky`,
    `vru_stale_speed` 0.5 m/s and `vru_move_over`: 1 collision (v12: a walker walking along
    the kerb line into the front corner of the car standing at the west zebra's stop line,
    yawed 0.27 rad after the solver's weave), 1 variant below 0.5 m (v28, 0.460 m), p95
    20.4 s (the stress6 report)."""
    vru_clearance: float = 0.5
    """Clearance margin to pedestrians and cyclists (`keepout`): the car neither moves nor pulls
    away while a VRU is, or is predicted to be, closer than this to the footprint it sweeps
    over the next `vru_sweep_time` seconds (0: off) [m] ..."""
    vru_sweep_time: float = 3.0
    """... [s] ..."""
    vru_move_over: bool = False
    """... and a car passing a VRU at the lane's edge or beyond it moves over within its lane
    to keep that margin beyond the chance back-off of the VRU's lateral uncertainty, as far as
    the lane allows (`keepout.move_over`; off by default, as `zebra_clear_window`)."""
    kerb_prior: bool = False
    """... and near each crossing of the route the car keeps that margin from a walker who
    may wait unreported at the crossing's kerb end (`keepout.kerb_shift`: a walker of
    `KERB_WALKER_RADIUS` on the end line, stepping `KERB_STEP` onto the road), moving over
    within its lane as `vru_move_over` does, whether or not V2X reports anyone there: the
    stress space's walkers who wait there beside the car are hidden by its body from the
    roadside unit and lie outside its sensor's view ahead (off by default) ..."""
    vru_start_buffer: float = 0.0
    """... and a standing car (or one creeping below `stand_speed` + `vru_start_speed`) pulls
    away only while its pull-away keeps this much more than `vru_clearance` (hysteresis: the
    noise of a walker's reported position beside the car does not start it; 0: off) [m] ..."""
    vru_start_speed: float = 0.2
    """... [m/s] ..."""
    vru_stale_speed: float = 0.0
    """... and a VRU whose last report is older than `vru_stale_after` counts, in the hold and
    the guard, as anywhere between where it was reported (stopped there) and its
    constant-velocity prediction (walked on), widened by this speed times its age beyond
    `vru_stale_after` (turned; at most `vru_stale_max`) (`keepout.Stale`; 0: off, the
    prediction's mean alone; alone at 0.5 m/s, over issue 21's 50 stress variants: 0
    collisions, 6 variants below 0.5 m, p95 20.0 s, against main's 0, 5, 19.7 s) [m/s] ..."""
    vru_stale_after: float = 0.5
    """... [s] ..."""
    vru_stale_max: float = 1.0
    """... [m]; such a VRU, lost to the tracker, still counts so until `vru_stale_keep` seconds
    after its report ..."""
    vru_stale_keep: float = 0.0
    """... [s] (0: only the tracked ones; the age of the report, so only a value above
    `vru_track_timeout` keeps any: on single stress reruns with `road_corners`, 3.5 s fixed
    v9 and v38 but gave v39 52.7 s to pass, 3.0 s v13 0.427 m). The set counts where the car
    stands or pulls away; for the plan of a moving car only with `vru_stale_moving` ..."""
    vru_stale_moving: bool = False
    """... (a moving car's guard against the widened set brakes it as an emergency) ."""
    vru_reach_speed: float = 0.0
    """The by-construction guard (issue 21; 0: off): every pedestrian and cyclist the tracker
    still holds (up to its memory, `kerb_memory`, not only `vru_track_timeout`) counts, in the
    hold, the pull-away check and the moving plan's guard, as anywhere in its age-inflated
    reachable set: between where it was reported (stopped there) and its constant-velocity
    prediction (walked on), widened by this speed times the report's age, with no delay and no
    cap (`keepout.Stale` with `strict`: behind the car only when the whole set is behind the
    rear bumper by more than the margin). A moving plan that brushes the set is replaced by a
    yielding one that must keep the margin itself, else the car brakes as an emergency
    (`vru_stale_after`, `vru_stale_max`, `vru_stale_keep` and `vru_stale_moving` do not apply);
    a rolling car's hold is then a stop that keeps the margin itself, else emergency braking.
    Off by default: over issue 21's 50 stress variants (seed 0) at 0.3 m/s, 0 collisions, 6
    variants below 0.5 m (worst 0.015 m), 19 never passed the zebra; at 1.0 m/s, 20 collisions
    (19 of them walkers walking into the car frozen on the crossing), 5 below, 35 never passed;
    at 2.0 m/s (the walkers' speed: the true reachable set), 0 collisions, none below (1.27 m),
    but none of the 50 passed the west zebra (main: 0, 5, 0); see the EXP1 doc's "Under
    stress" [m/s]."""
    hold_speed: float = 1.0
    """Below this speed a car with a VRU within the margin of its pull-away stops (at
    `hold_decel`) and stands ("vru-hold") instead of solving [m/s]; above it the plan itself is
    checked and, when it brushes a VRU, the car yields [m/s]."""
    hold_decel: float = 2.0
    """Deceleration of that stop [m/s^2]."""
    stand_speed: float = 0.1
    """Below this speed the car stands: a standing car that has no feasible plan stays put
    ("standing-hold"); only a moving one brakes as an emergency [m/s]."""
    pull_away: bool = True
    """Once the way is clear (no VRU within the margin, no stop ahead, the quickest pull-away
    within every collision and road row), the plan's speeds are bounded from below by that
    pull-away (`keepout.pull_away`: a_max and jerk_max, to the reference velocity): the car
    reaches its reference speed as fast as its acceleration and jerk limits allow."""
    emergency_decel: float = 5.0
    """When no local planner has a solution: brake along the path at this deceleration [m/s^2]
    (a DEGRADED trajectory from the planner itself, not the co-simulator's fallback)."""
    output_dt: float = 0.1
    """Sample spacing of the returned trajectory [s]."""

    def __post_init__(self) -> None:
        if self.horizon_steps < 2 or self.dt <= 0.0:
            raise ValueError("horizon_steps must be >= 2 and dt > 0")
        if not 0.0 < self.epsilon < 0.5:
            raise ValueError(f"epsilon must be in (0, 0.5), got {self.epsilon}")
        if self.n_segments < 1 or self.n_obstacles < 0 or self.n_discs < 1:
            raise ValueError("n_segments and n_discs must be >= 1, n_obstacles >= 0")
        if self.solver not in ("ipopt", "fatrop", "sqp-hpipm"):
            raise ValueError(f"unknown solver '{self.solver}'; solvers: ipopt, fatrop, sqp-hpipm")
        if not (math.isfinite(self.v_ref) and self.v_ref > 0.0):
            raise ValueError(f"v_ref must be a speed > 0, got {self.v_ref}")
        if self.sqp_iters < 1 or not self.feas_tol > 0.0:
            raise ValueError("sqp_iters must be >= 1 and feas_tol > 0")
        if not (self.vru_clearance >= 0.0 and self.vru_sweep_time > 0.0):
            raise ValueError("vru_clearance must be >= 0 m and vru_sweep_time > 0 s")
        if not self.vru_reach_speed >= 0.0:
            raise ValueError(f"vru_reach_speed must be >= 0 m/s, got {self.vru_reach_speed}")
        if not (self.hold_speed >= 0.0 and self.hold_decel > 0.0 and self.stand_speed >= 0.0):
            raise ValueError("hold_speed and stand_speed must be >= 0, hold_decel > 0")

    @property
    def horizon(self) -> float:
        """T = N dt [s]."""
        return self.horizon_steps * self.dt

    @functools.cached_property
    def zebra_rule(self):
        """The `zebra.ZebraRule` of these settings, or None when the planner does not yield at
        crossings by rule (made once per settings object: both are frozen)."""
        from .zebra import ZebraRule

        if not self.zebra_yield:
            return None
        return ZebraRule(
            margin=self.zebra_margin,
            approach=self.zebra_approach,
            decel_max=self.zebra_decel_max,
            approach_time=self.zebra_approach_time,
            clear_window=self.zebra_clear_window,
            commit=self.zebra_commit,
            group_gap=self.zebra_commit_gap,
            sticky=self.zebra_commit_sticky,
            clear_accel=self.a_max,
            clear_jerk=self.jerk_max,
        )


@dataclass(frozen=True)
class TMpcSettings:
    """The T-MPC layer over the local planners (D4.2 section 2.2, Figure 3)."""

    n_guided: int = 4
    """Guided local planners, one per homotopy-distinct guidance path (plus 1 unguided)."""
    unguided: bool = True
    """Also run one local planner without homotopy constraints."""
    workers: int = -1
    """Worker processes solving the local planners at the same time, one shared pool: -1 = as
    many as cores, at most one per local planner; N = N workers; 0 = solve them one after
    another in this process."""
    consistency_bonus: float = 0.15
    """The local planner of last cycle's executed homotopy class has its cost scaled by
    (1 - consistency_bonus) when choosing [-]."""
    lateral_offsets: tuple[float, ...] = (-2.0, -1.0, 0.0, 1.0, 2.0)
    """Lateral offsets from the reference the guidance paths aim at [m]."""
    speed_factors: tuple[float, ...] = (1.0, 0.6, 0.3, 0.0)
    """Speeds of the guidance paths, as fractions of the reference velocity (0: stop) [-]."""

    def __post_init__(self) -> None:
        if self.n_guided < 0 or (self.n_guided == 0 and not self.unguided):
            raise ValueError("t-mpc needs at least one local planner")
        if self.workers < -1:
            raise ValueError(f"workers must be -1, 0 or more, got {self.workers}")
        if not 0.0 <= self.consistency_bonus < 1.0:
            raise ValueError(f"consistency_bonus must be in [0, 1), got {self.consistency_bonus}")


def load_weights(path: str | Path) -> CaMpcWeights:
    """The `[weights]` table of a weights file (missing keys keep Table 1's values)."""
    path = Path(path)
    if not path.is_file():
        raise WeightsFileError(f"weights file '{path}' does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise WeightsFileError(f"{path}: malformed TOML: {exc}") from None
    extra = [k for k in data if k != "weights"]
    if extra or "weights" not in data:
        raise WeightsFileError(
            f"{path}: needs exactly one table [weights]"
            + (f", found '{extra[0]}'" if extra else "")
        )
    table = data["weights"]
    bad = [k for k in table if k not in WEIGHT_NAMES]
    if bad:
        raise WeightsFileError(
            f"{path}: unknown weight '{bad[0]}'; weights: {', '.join(WEIGHT_NAMES)}"
        )
    for k, v in table.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise WeightsFileError(f"{path}: weight '{k}' must be a number, got {v!r}")
    try:
        return CaMpcWeights(**{k: float(v) for k, v in table.items()})
    except ValueError as exc:
        raise WeightsFileError(f"{path}: {exc}") from None


def weights_toml(weights: CaMpcWeights, comment: str = "") -> str:
    """The text of a weights file holding `weights` (read back by `load_weights`)."""
    lines = [f"# {c}" for c in comment.splitlines()] + ["[weights]"]
    lines += [f"{name} = {getattr(weights, name)!r}" for name in WEIGHT_NAMES]
    return "\n".join(lines) + "\n"
