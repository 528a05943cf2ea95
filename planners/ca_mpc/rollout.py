"""Rollouts of the local planner's model as one CasADi call each, instead of a Python loop over
stages (the loops cost more per cycle than the solver).

- `StageRollout`: the problem's own stage dynamics (`LocalSolver`'s step, RK4 for the bicycle
  and Euler for s) over the horizon: the states a solution's inputs give from the measured
  state, and the constraint rows there (the sqp-hpipm feasibility check).
- `sample_rollout`: `model.rollout` (the solution sampled every dt / substeps for the returned
  trajectory) with the same `model.step` built once as a CasADi SX function per (segments,
  samples). Same expressions as the float code, so the same numbers up to
  rounding (a test compares them).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from . import model


class StageRollout:
    """x_{k+1} = step(x_k, u_k, p) for k = 0 .. n-1 in one call; `step` a Function
    (x (7), u (3), p) -> x_next (7), inlined stage after stage into one SX function (a
    `mapaccum` of it costs four times more per call); with `rows` (w, p) -> g, also the
    constraint rows along the rollout in one call."""

    def __init__(self, step: ca.Function, n: int, rows: ca.Function | None = None) -> None:
        self.n = n
        x0 = ca.SX.sym("x0", step.size1_in(0))
        us = ca.SX.sym("us", step.size1_in(1), n)
        p = ca.SX.sym("p", step.size1_in(2))
        xs = [x0]
        for k in range(n):
            xs.append(step(xs[-1], us[:, k], p))
        states = ca.horzcat(*xs[1:])
        self._roll = ca.Function("ca_mpc_stage_rollout", [x0, us, p], [states])
        self._rows = None
        if rows is not None:
            w = ca.vertcat(*[ca.vertcat(xs[k], us[:, k]) for k in range(n)], xs[n])
            self._rows = ca.Function("ca_mpc_rollout_rows", [x0, us, p], [rows(w, p)])

    def __call__(self, x_init: np.ndarray, us: np.ndarray, p: np.ndarray) -> np.ndarray:
        """States (n+1, 7) of the inputs `us` (n, 3) from `x_init`."""
        xs = np.asarray(self._roll(x_init, us.T, p))
        return np.vstack([np.asarray(x_init, dtype=float).reshape(1, -1), xs.T])

    def rows(self, x_init: np.ndarray, us: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The constraint rows at the rollout of `us` from `x_init` (the variable vector
        `join(rollout, us)`)."""
        return np.asarray(self._rows(x_init, us.T, p)).ravel()


@lru_cache(maxsize=16)
def _sampler(n_segments: int, n_samples: int) -> ca.Function:
    z = ca.SX.sym("z", model.NX)
    u = ca.SX.sym("u", 2)
    h, l_r, wheelbase = ca.SX.sym("h"), ca.SX.sym("l_r"), ca.SX.sym("wheelbase")
    knots = ca.SX.sym("knots", n_segments + 1)
    cx = ca.SX.sym("cx", 4 * n_segments)
    cy = ca.SX.sym("cy", 4 * n_segments)
    coeffs = {name: [[c[4 * r + q] for q in range(4)] for r in range(n_segments)]
              for name, c in (("x", cx), ("y", cy))}
    nxt = model.step([z[i] for i in range(model.NX)], [u[0], u[1]], h, l_r, wheelbase,
                     [knots[i] for i in range(n_segments + 1)], coeffs, ca)
    f = ca.Function("ca_mpc_sample_step", [z, u, h, l_r, wheelbase, knots, cx, cy], [ca.vertcat(*nxt)])
    us = ca.SX.sym("us", 2, n_samples)
    zs = [z]
    for k in range(n_samples):
        zs.append(f(zs[-1], us[:, k], h, l_r, wheelbase, knots, cx, cy))
    return ca.Function("ca_mpc_sample_rollout", [z, us, h, l_r, wheelbase, knots, cx, cy],
                       [ca.horzcat(*zs[1:])])


def sample_rollout(x0, inputs, dt: float, substeps: int, l_r: float, wheelbase: float, knots,
                   coeffs) -> np.ndarray:
    """`model.rollout` in one call: states at every dt / substeps of the inputs (N, >= 2) held
    per stage, (N substeps + 1, 7)."""
    inputs = np.asarray(inputs, dtype=float)[:, :2]
    knots = np.asarray(knots, dtype=float)
    n_seg = knots.size - 1
    n_samples = inputs.shape[0] * substeps
    x0 = np.asarray(x0, dtype=float)
    if n_samples == 0:
        return x0.reshape(1, -1).copy()
    f = _sampler(n_seg, n_samples)
    us = np.repeat(inputs, substeps, axis=0).T
    out = np.asarray(f(x0, us, dt / substeps, l_r, wheelbase, knots,
                       np.asarray(coeffs["x"], dtype=float).ravel(),
                       np.asarray(coeffs["y"], dtype=float).ravel()))
    return np.vstack([x0.reshape(1, -1), out.T])
