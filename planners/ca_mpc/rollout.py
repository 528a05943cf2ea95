"""Rollouts of the local planner's model as one CasADi call each, instead of a Python loop over
stages (the loops cost more per cycle than the solver).

- `StageRollout`: the problem's own stage dynamics (`LocalSolver`'s step, RK4 for the bicycle
  and Euler for s) over the horizon: the states a solution's inputs give from the measured
  state, and the constraint rows there (the sqp-hpipm feasibility check).
- `sample_rollout`: `model.rollout` (the solution sampled every dt / substeps for the returned
  trajectory) with the same `model.step` built once as a CasADi SX function per (segments,
  samples). Same expressions as the float code, so the same numbers up to
  rounding (a test compares them).

Both are called through CasADi's zero-copy buffer (`mpcc._Buffered`: numpy in and out, no
conversion to and from DM, which cost more than the evaluation). `sample_rollout` steps a
compiled `model.step` (`stagewise.compiled`, one small function per window size, cached on
disk) with a `mapaccum`: the same step, on the same numbers, as the inlined SX function (a
test; the virtual machine's step without a C compiler). `LEGACY`: the calls as before
(issue 22's baseline).
"""

from __future__ import annotations

import threading
from functools import lru_cache

import casadi as ca
import numpy as np

from ..mpcc import _Buffered
from . import model

LEGACY = False
"""`sample_rollout` and `StageRollout.fast_rows_states` as before issue 22's work outside
the solver (a Function call converting every argument to DM; the whole unrolled rollout in
the virtual machine): the benchmark's baseline, the same numbers."""

LEGACY3 = False
"""`sample_rollout`'s states stacked by `np.vstack` and its inputs repeated by `np.repeat`
(before issue 22's third round outside the solver; the same numbers): the benchmark's
baseline."""


class StageRollout:
    """x_{k+1} = step(x_k, u_k, p) for k = 0 .. n-1 in one call; `step` a Function
    (x (7), u (3), p) -> x_next (7), inlined stage after stage into one SX function (a
    `mapaccum` of it costs four times more per call); with `rows` (w, p) -> g, also the
    constraint rows along the rollout in one call."""

    def __init__(
        self,
        step: ca.Function,
        n: int,
        rows: ca.Function | None = None,
        stage: ca.Function | None = None,
        layout=None,
        compile: bool = False,
        terminal: ca.Function | None = None,
    ) -> None:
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
        self._roll_buf: _Buffered | None = None
        self._rows_buf: _Buffered | None = None
        """The rollout (and its rows) through their zero-copy buffers (`fast_rows_states`),
        made on first use."""
        self._fast = None
        """With `stage` (`LocalSolver.stage`) and `compile`: the states and path rows along the
        rollout from the stage function, compiled (`stagewise.compiled`); `rows` puts them
        in the NLP's row order."""
        if stage is not None and compile:
            from ..stagewise import compiled

            fast, ok = compiled(_rollout_rows(stage, layout, terminal))
            if ok:
                self._fast = fast
                nx, nr = stage.size1_out(1), stage.size1_out(2)
                nt = terminal.size1_out(1) if terminal is not None else 0
                self._eq = np.array(
                    [True] * nx + ([True] * nx + [False] * nr) * (n - 1) + [False] * nt
                )

    @property
    def compiled(self) -> bool:
        return self._fast is not None

    def __call__(self, x_init: np.ndarray, us: np.ndarray, p: np.ndarray) -> np.ndarray:
        """States (n+1, 7) of the inputs `us` (n, 3) from `x_init`."""
        xs = np.asarray(self._roll(x_init, us.T, p))
        return np.vstack([np.asarray(x_init, dtype=float).reshape(1, -1), xs.T])

    def rows(self, x_init: np.ndarray, us: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The constraint rows at the rollout of `us` from `x_init` (the variable vector
        `join(rollout, us)`)."""
        return self.rows_states(x_init, us, p)[0]

    def rows_states(
        self, x_init: np.ndarray, us: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(`rows`, the rollout's states x_1 .. x_n as (n, 7) when the compiled function
        gave them in the same call, else None)."""
        if self._fast is None:
            return np.asarray(self._rows(x_init, us.T, p)).ravel(), None
        states, path = (v.full() for v in self._fast(x_init, us.T, p))
        g = np.empty(self._eq.size)
        g[self._eq] = (states - states).T.ravel()  # x_{k+1} - F(x_k, u_k) at the rollout: 0, or nan
        g[~self._eq] = path.T.ravel()
        return g, states.T

    def fast_rows_states(
        self, x_init: np.ndarray, us: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """`rows_states` with numpy arguments (`p` the parameter vector as an array) through
        the function's zero-copy buffer, and the states x_1 .. x_n always ((n, 7); without the
        compiled function from the rollout's own buffer): the same numbers, nothing converted
        to DM."""
        x_init = np.asarray(x_init, dtype=float)
        u = np.asarray(us, dtype=float).ravel()  # (n, 3) row by row: us.T column by column
        nx = x_init.size
        if self._fast is None:
            if self._rows_buf is None:
                self._rows_buf = _Buffered(self._rows)
                self._roll_buf = _Buffered(self._roll)
            (g,) = self._rows_buf(x_init, u, p)
            (states,) = self._roll_buf(x_init, u, p)
            return g, states.reshape(self.n, nx)
        if self._rows_buf is None:
            self._rows_buf = _Buffered(self._fast)
        states, path = self._rows_buf(x_init, u, p)  # column-major: stage after stage
        g = np.empty(self._eq.size)
        g[self._eq] = states - states  # x_{k+1} - F(x_k, u_k) at the rollout: 0, or nan
        g[~self._eq] = path
        return g, states.reshape(self.n, nx)

    def fast_states_path(
        self, x_init: np.ndarray, us: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The compiled function's own outputs through its zero-copy buffer: the states
        x_1 .. x_n stage after stage (7 n) and the path rows (`rows` without its dynamics
        rows), as flat arrays (`compiled` only)."""
        if self._rows_buf is None:
            self._rows_buf = _Buffered(self._fast)
        return self._rows_buf(x_init, np.asarray(us, dtype=float).ravel(), p)


def _rollout_rows(stage: ca.Function, layout, terminal: ca.Function | None = None) -> ca.Function:
    """(x_init, us (3 x n), p) -> (states x_1 .. x_n (7 x n), path rows of stages 1 .. n-1 and,
    with `terminal` rows, of stage n (one column each)): the stage function called stage after
    stage, then the terminal one."""
    n = layout.cfg.horizon_steps
    x0 = ca.MX.sym("x0", stage.size1_in(0))
    us = ca.MX.sym("us", stage.size1_in(1), n)
    p = ca.MX.sym("p", layout.np)
    pc, obs, hom = layout.stage_params(p)
    xs, path = [x0], []
    for k in range(n):
        _, nxt, rows = stage(xs[-1], us[:, k], pc, obs[:, k], hom[:, k])
        if k > 0:
            path.append(rows)
        xs.append(nxt)
    if terminal is not None and terminal.size1_out(1):
        path.append(terminal(xs[-1], pc, obs[:, n], hom[:, n])[1])
    return ca.Function("ca_mpc_rollout_rows", [x0, us, p], [ca.horzcat(*xs[1:]), ca.horzcat(*path)])


@lru_cache(maxsize=16)
def _step(n_segments: int) -> ca.Function:
    """`model.step` of a window of `n_segments` as an SX function (z, u, h, l_r, wheelbase,
    knots, cx, cy) -> z_next."""
    z = ca.SX.sym("z", model.NX)
    u = ca.SX.sym("u", 2)
    h, l_r, wheelbase = ca.SX.sym("h"), ca.SX.sym("l_r"), ca.SX.sym("wheelbase")
    knots = ca.SX.sym("knots", n_segments + 1)
    cx = ca.SX.sym("cx", 4 * n_segments)
    cy = ca.SX.sym("cy", 4 * n_segments)
    coeffs = {
        name: [[c[4 * r + q] for q in range(4)] for r in range(n_segments)]
        for name, c in (("x", cx), ("y", cy))
    }
    nxt = model.step(
        [z[i] for i in range(model.NX)],
        [u[0], u[1]],
        h,
        l_r,
        wheelbase,
        [knots[i] for i in range(n_segments + 1)],
        coeffs,
        ca,
    )
    return ca.Function(
        "ca_mpc_sample_step", [z, u, h, l_r, wheelbase, knots, cx, cy], [ca.vertcat(*nxt)]
    )


@lru_cache(maxsize=16)
def _sampler(n_segments: int, n_samples: int) -> ca.Function:
    f = _step(n_segments)
    z = ca.SX.sym("z", model.NX)
    h, l_r, wheelbase = ca.SX.sym("h"), ca.SX.sym("l_r"), ca.SX.sym("wheelbase")
    knots = ca.SX.sym("knots", n_segments + 1)
    cx = ca.SX.sym("cx", 4 * n_segments)
    cy = ca.SX.sym("cy", 4 * n_segments)
    us = ca.SX.sym("us", 2, n_samples)
    zs = [z]
    for k in range(n_samples):
        zs.append(f(zs[-1], us[:, k], h, l_r, wheelbase, knots, cx, cy))
    return ca.Function(
        "ca_mpc_sample_rollout", [z, us, h, l_r, wheelbase, knots, cx, cy], [ca.horzcat(*zs[1:])]
    )


@lru_cache(maxsize=4)
def _compiled_step(n_segments: int) -> ca.Function:
    """`_step` compiled to C (`stagewise.compiled`; the virtual machine's without a compiler)."""
    from ..stagewise import compiled

    return compiled(_step(n_segments))[0]


@lru_cache(maxsize=16)
def _fast_sampler(n_segments: int, n_samples: int, whole: bool = False) -> _Buffered:
    """`_sampler` as a `mapaccum` of the compiled step, through its zero-copy buffer; `whole`:
    the mapaccum itself compiled (its loop in C; one library per number of samples, so for
    the planner's own trajectory, `plan_samples`)."""
    f = _step(n_segments) if whole else _compiled_step(n_segments)
    acc = f.mapaccum("ca_mpc_sample_steps", n_samples)
    z = ca.MX.sym("z", model.NX)
    us = ca.MX.sym("us", 2, n_samples)
    rest = [ca.MX.sym(f.name_in(i), f.size1_in(i)) for i in range(2, f.n_in())]
    out = acc(z, us, *[ca.repmat(r, 1, n_samples) for r in rest])
    fn = ca.Function(f"ca_mpc_sample_rollout_{n_samples}", [z, us, *rest], [out])
    if whole:
        from ..stagewise import compiled

        fn, ok = compiled(fn)
        if not ok:  # no compiler: the mapaccum of the (virtual machine's) step
            return _fast_sampler(n_segments, n_samples)
    return _Buffered(fn)


def build_sampler(cfg) -> None:
    """Build (or load) the compiled sampler of a planner's trajectory (`plan_samples`: the
    horizon's stages split every `output_dt`) now, with the planner, rather than in its first
    cycle: a cold cache compiles for a second or two."""
    sub = max(int(round(cfg.dt / cfg.output_dt)), 1)
    _fast_sampler(cfg.n_segments, cfg.horizon_steps * sub, True)


_FAST_LOCK = threading.Lock()
"""The module's buffers are shared: one call at a time (planners on several threads)."""


def sample_rollout(
    x0,
    inputs,
    dt: float,
    substeps: int,
    l_r: float,
    wheelbase: float,
    knots,
    coeffs,
    whole: bool = False,
) -> np.ndarray:
    """`model.rollout` in one call: states at every dt / substeps of the inputs (N, >= 2) held
    per stage, (N substeps + 1, 7). `whole`: its loop compiled too (`_fast_sampler`; a
    library per number of samples, built once: for a size called every cycle)."""
    inputs = np.asarray(inputs, dtype=float)[:, :2]
    knots = np.asarray(knots, dtype=float)
    n_seg = knots.size - 1
    n_samples = inputs.shape[0] * substeps
    x0 = np.asarray(x0, dtype=float)
    if n_samples == 0:
        return x0.reshape(1, -1).copy()
    if not LEGACY:
        fast = _fast_sampler(n_seg, n_samples, whole)
        # column by column of its transpose (`LEGACY3`: through np.repeat's wrapper)
        us = (
            np.repeat(inputs, substeps, axis=0) if LEGACY3 else inputs.repeat(substeps, 0)
        ).ravel()
        cx = np.asarray(coeffs["x"], dtype=float).ravel()
        cy = np.asarray(coeffs["y"], dtype=float).ravel()
        with _FAST_LOCK:
            (out,) = fast(x0, us, dt / substeps, l_r, wheelbase, knots, cx, cy)
        if LEGACY3:
            return np.vstack([x0.reshape(1, -1), out.reshape(n_samples, x0.size)])
        states = np.empty((n_samples + 1, x0.size), np.result_type(x0, out))
        states[0] = x0  # the same rows, copied in place (np.vstack without its wrapper)
        states[1:] = out.reshape(n_samples, x0.size)
        return states
    f = _sampler(n_seg, n_samples)
    us = np.repeat(inputs, substeps, axis=0).T
    out = np.asarray(
        f(
            x0,
            us,
            dt / substeps,
            l_r,
            wheelbase,
            knots,
            np.asarray(coeffs["x"], dtype=float).ravel(),
            np.asarray(coeffs["y"], dtype=float).ravel(),
        )
    )
    return np.vstack([x0.reshape(1, -1), out.T])
