"""Rollouts of the local planner's model as one CasADi call each, instead of a Python loop over
stages (the loops cost more per cycle than the solver).

- `StageRollout`: the problem's own stage dynamics (`LocalSolver`'s step, RK4 for the bicycle
  and Euler for s) over the horizon, `mapaccum`'ed: the states a solution's inputs give from
  the measured state (the sqp-hpipm feasibility check).
- `sample_rollout`: `model.rollout` (the solution sampled every dt / substeps for the returned
  trajectory) with the same `model.step` built once as a CasADi function per (segments,
  samples) and `mapaccum`'ed. Same expressions as the float code, so the same numbers up to
  rounding (a test compares them).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from . import model


class StageRollout:
    """x_{k+1} = step(x_k, u_k, p) for k = 0 .. n-1 in one call; `step` a Function
    (x (7), u (3), p) -> x_next (7)."""

    def __init__(self, step: ca.Function, n: int) -> None:
        self.n = n
        self._roll = step.mapaccum("ca_mpc_stage_rollout", n)

    def __call__(self, x_init: np.ndarray, us: np.ndarray, p: np.ndarray) -> np.ndarray:
        """States (n+1, 7) of the inputs `us` (n, 3) from `x_init`."""
        xs = np.asarray(self._roll(x_init, us.T, p))
        return np.vstack([np.asarray(x_init, dtype=float).reshape(1, -1), xs.T])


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
    return f.mapaccum("ca_mpc_sample_rollout", n_samples)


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
