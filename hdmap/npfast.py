"""numpy's compiled routines without their Python wrappers, for the planners' per-cycle code.

On arrays of tens to hundreds of floats a wrapper costs as much as the arithmetic or more: on
140 floats `np.clip` adds 4.1 us to its ufunc's 2.1 us, `np.diff` 3.7 us, `np.max` 2.8 us,
`np.interp` 1.7 us and `np.all` 1.0 us (the project's 2-core machine, numpy 2.4, fastest of 3
timeit runs, another job running). These are the routines the wrappers call for float
inputs, so the numbers are the same, NaNs and signed zeros included; on a numpy whose layout
differs, the wrappers themselves."""

from __future__ import annotations

import numpy as np

try:
    from numpy._core.multiarray import interp as _interp
    from numpy._core.umath import clip
except ImportError:  # pragma: no cover - numpy < 2 or another layout: the wrappers themselves
    clip = np.clip
    _interp = None

max_reduce = np.maximum.reduce
"""`np.max` of an array (all axes of a 1-d one)."""
min_reduce = np.minimum.reduce
"""`np.min` of an array (all axes of a 1-d one)."""
all_true = np.logical_and.reduce
"""`np.all` of a 1-d boolean array."""
any_true = np.logical_or.reduce
"""`np.any` of a 1-d boolean array."""


def interp(x, xp: np.ndarray, fp: np.ndarray):
    """`np.interp(x, xp, fp)` for real float arrays xp, fp (no period, the default ends)."""
    if _interp is None:  # pragma: no cover - see the module's docstring
        return np.interp(x, xp, fp)
    return _interp(x, xp, fp, None, None)


def diff(a: np.ndarray) -> np.ndarray:
    """`np.diff` of a 1-d array: its subtraction, a[1:] - a[:-1]."""
    return a[1:] - a[:-1]
