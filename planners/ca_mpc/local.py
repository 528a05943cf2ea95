"""One local planner: its warm start, one solve on a cycle's data, and the solution as a
trajectory.

Warm start: the previous solution re-timed to the new request time (states interpolated in time,
the last one held; inputs likewise), with its first state replaced by the measured one, and its
multipliers (not for fatrop, which rejects a dual warm start). When there is none, or the last
solve failed, a cold start: the reference path at the current speed. The solution is the inputs
rolled out through the model at `output_dt` (a 0.2 s stage split in two for the default 0.1 s),
so the returned samples satisfy the model exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import model
from .cycle import Cycle, _tau
from .problem import Layout, LocalSolver, SolveResult
from .rollout import sample_rollout
from .spline import interp

LAM_WARM_MAX = 1.0e6
"""Largest multiplier a warm start reuses (issue 22). EXP1's multipliers are of order 1-10; a
QP that hpipm could not solve (at a stop line the linearised bounds can be infeasible: hpipm
stops at its minimum step length) leaves multipliers of 1e17 to 1e59 behind. Warm-started, they
made the next cycles' QPs fail as well (their Hessian and the line search's penalty carry them)
and each such cycle hit hpipm's iteration cap twice. A previous solution with such multipliers
warm-starts the primal variables only (the duals from zero, as after a cold start), when
`DROP_DIVERGED` is set."""
LEGACY3 = False
"""The warm start's and the samples' time grids made anew, `np.max` through its wrapper
(before issue 22's third round outside the solver; the same numbers): the benchmark's
baseline."""
LEGACY = False
"""`plan_samples` as before issue 22's second round outside the solver (the steering angle's
tangent taken twice): the benchmark's baseline, the same numbers."""
DROP_DIVERGED = False
"""Drop diverged multipliers (above `LAM_WARM_MAX`, or NaN) from the warm start. Off: with it,
stress variant 39 of seed 0 collided (see `problem.HPIPM_OPTIONS`); the solver's p99 gain it
brings is measured by `benchmarks/bench_qp_floor.py`."""


@dataclass(frozen=True, eq=False)
class LocalPlan:
    """A local planner's answer for one cycle."""

    states: np.ndarray
    """(N+1, 7) at the stages."""
    inputs: np.ndarray
    """(N, 3)."""
    result: SolveResult
    t: float

    @property
    def feasible(self) -> bool:
        return self.result.success

    @property
    def cost(self) -> float:
        return self.result.cost


def cold_start(cycle: Cycle, layout: Layout) -> np.ndarray:
    """The reference path at the current speed, from the ego's lateral offset."""
    n = layout.cfg.horizon_steps
    return profile_guess(
        cycle, layout, np.full(n + 1, max(cycle.x_init[3], 0.5)), np.full(n + 1, cycle.d0)
    )


def braking_speeds(v0: float, n: int, dt: float, decel: float, floor: float) -> np.ndarray:
    """Speeds at the stages of braking at `decel` from v0 down to `floor` [m/s]."""
    return np.maximum(v0 - decel * dt * np.arange(n + 1), min(floor, v0))


def profile_guess(
    cycle: Cycle, layout: Layout, speeds: np.ndarray, offsets: np.ndarray
) -> np.ndarray:
    """A guess along the reference at `speeds` (N+1) [m/s] and lateral `offsets` (N+1) [m]."""
    cfg = layout.cfg
    n = cfg.horizon_steps
    v = np.asarray(speeds, dtype=float)
    s = cycle.x_init[6] + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * cfg.dt)])
    d = np.asarray(offsets, dtype=float)
    s_end = cycle.s_ref[-1]
    sc = np.minimum(s, s_end)
    h = interp(sc, cycle.s_ref, cycle.heading_ref)
    extra = np.maximum(s - s_end, 0.0)
    xs = np.zeros((n + 1, model.NX))
    xs[:, 0] = interp(sc, cycle.s_ref, cycle.x_ref) + extra * np.cos(h) - d * np.sin(h)
    xs[:, 1] = interp(sc, cycle.s_ref, cycle.y_ref) + extra * np.sin(h) + d * np.cos(h)
    xs[:, 2] = h
    xs[:, 3] = v
    if LEGACY:
        xs[:, 4] = np.concatenate([np.diff(v) / cfg.dt, [0.0]])
    else:  # np.diff's subtraction, in place
        xs[:-1, 4] = (v[1:] - v[:-1]) / cfg.dt
        xs[-1, 4] = 0.0
    xs[:, 6] = s
    xs[0] = cycle.x_init
    return layout.join(xs, np.zeros((n, model.NU)))


class LocalPlanner:
    """A local planner slot: solver shared, warm start its own."""

    def __init__(self, solver: LocalSolver) -> None:
        self.solver = solver
        self.layout = solver.layout
        self.previous: LocalPlan | None = None
        self._guessed: tuple | None = None
        """(key, guess) of the last `guess`: a cycle asks for it up to three times (the
        nominal motion, the stop-line check, the solve)."""

    def reset(self) -> None:
        self.previous = None

    def guess(self, cycle: Cycle) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """(variables, lam_g, lam_x) of the warm start (the caller must not modify them)."""
        key = (self.previous, cycle.s_ref, cycle.t, cycle.x_init.tobytes(), cycle.d0)
        got = self._guessed
        if self.solver.legacy:
            return self._guess(cycle)
        if (
            got is not None
            and got[0][0] is key[0]
            and got[0][1] is key[1]
            and got[0][2:] == key[2:]
        ):
            return got[1]
        out = self._guess(cycle)
        self._guessed = (key, out)
        return out

    def _guess(self, cycle: Cycle) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        prev = self.previous
        if prev is None or not prev.feasible:
            return cold_start(cycle, self.layout), None, None
        cfg = self.layout.cfg
        n = cfg.horizon_steps
        if LEGACY3:
            tk = prev.t + cfg.dt * np.arange(n + 1)
            tn = cycle.t + cfg.dt * np.arange(n + 1)
        else:  # the same grid, dt * arange(n + 1) made once
            tau = _tau(cfg.dt, n)
            tk, tn = prev.t + tau, cycle.t + tau
        if LEGACY:
            xs = np.stack([interp(tn, tk, prev.states[:, i]) for i in range(model.NX)], axis=1)
            us = np.stack(
                [interp(tn[:-1], tk[:-1], prev.inputs[:, i]) for i in range(model.NU)], axis=1
            )
        else:  # the same columns, filled in place
            xs = np.empty((n + 1, model.NX))
            for i in range(model.NX):
                xs[:, i] = interp(tn, tk, prev.states[:, i])
            us = np.empty((n, model.NU))
            t_in, k_in = tn[:-1], tk[:-1]
            for i in range(model.NU):
                us[:, i] = interp(t_in, k_in, prev.inputs[:, i])
        xs[0] = cycle.x_init
        shift = cycle.t - prev.t
        lam_g = prev.result.lam_g if abs(shift) < cfg.dt + 1e-9 else None
        lam_x = prev.result.lam_x if lam_g is not None else None
        if (
            DROP_DIVERGED
            and lam_g is not None
            and not self.solver.qp_legacy
            and not _usable(lam_g, lam_x)
        ):
            lam_g = lam_x = None
        return self.layout.join(xs, us), lam_g, lam_x

    def nominal_xy(self, cycle: Cycle) -> np.ndarray:
        """Positions of the warm start at the stages (for choosing obstacles)."""
        w, _, _ = self.guess(cycle)
        xs, _ = self.layout.split(w)
        return xs[:, :2]

    def solve(
        self,
        cycle: Cycle,
        params: np.ndarray,
        guess: np.ndarray | None = None,
        v_min: np.ndarray | None = None,
    ) -> LocalPlan:
        """Solve warm-started (or from `guess`, a stage-ordered variable vector); `v_min`: the
        stages' speeds bounded from below (the pull-away)."""
        if guess is None:
            w0, lam_g, lam_x = self.guess(cycle)
        else:
            w0, lam_g, lam_x = guess, None, None
        res = self.solver.solve(params, cycle.x_init, w0, lam_g, lam_x, cycle.s_max, v_min)
        xs, us = self.layout.split(res.w)
        plan = LocalPlan(states=xs, inputs=us, result=res, t=cycle.t)
        self.previous = plan
        return plan


def _max(a: np.ndarray):
    """`np.max(a)` (`LEGACY3`), or its reduction without the wrapper (the same number)."""
    return np.max(a) if LEGACY3 else np.maximum.reduce(a, None)


def _usable(lam_g: np.ndarray, lam_x: np.ndarray | None) -> bool:
    """Multipliers fit for a warm start: finite and at most `LAM_WARM_MAX` in size."""
    for lam in (lam_g, lam_x):
        if lam is not None and lam.size and not _max(np.abs(lam)) <= LAM_WARM_MAX:
            return False  # (also a NaN)
    return True


@lru_cache(maxsize=16)
def _grid(step: float, n: int) -> np.ndarray:
    """`step * np.arange(n)`, made once (read-only)."""
    g = step * np.arange(n)
    g.flags.writeable = False
    return g


def plan_samples(plan: LocalPlan, cycle: Cycle, dt: float, output_dt: float) -> dict:
    """The plan as trajectory samples every `output_dt`: t, x, y, heading, speed, accel,
    curvature, steer (arrays)."""
    sub = max(int(round(dt / output_dt)), 1)
    w = cycle.window
    states = sample_rollout(
        plan.states[0],
        plan.inputs[:, :2],
        dt,
        sub,
        cycle.l_r,
        cycle.wheelbase,
        w.knots,
        w.coeffs,
        whole=True,
    )
    tan = np.tan(states[:, 5])
    beta = np.arctan(cycle.l_r / cycle.wheelbase * tan)
    if LEGACY3:
        times = plan.t + (dt / sub) * np.arange(states.shape[0])
    else:  # the same grid: (dt / sub) * arange made once
        times = plan.t + _grid(dt / sub, states.shape[0])
    return {
        "t": times,
        "x": states[:, 0],
        "y": states[:, 1],
        "heading": states[:, 2],
        "speed": np.maximum(states[:, 3], 0.0),
        "accel": states[:, 4],
        "curvature": np.cos(beta) * (np.tan(states[:, 5]) if LEGACY else tan) / cycle.wheelbase,
        "steer": states[:, 5],
    }
