"""Small geometric helpers shared by hdmap and the planners: one definition each.

In `hdmap`, which imports no other package of the project (tests/test_hdmap_network.py pins
that), because hdmap itself and the planners (which import hdmap, never the other way round) use
them. `wrap_angle` is `v2x.angles.wrap_angle` (v2x needs it and imports nothing of hdmap).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

TAU = 2.0 * math.pi
"""A full turn [rad]."""


def turn_offset(raw: ArrayLike, ref: ArrayLike) -> NDArray[np.float64]:
    """The whole turns 2 pi k [rad] that bring heading `raw` nearest to heading `ref` [rad]:
    raw + turn_offset(raw, ref) is within pi of ref (unwrapping onto a reference)."""
    return TAU * np.round((np.asarray(ref) - raw) / TAU)


def smoothstep(u: ArrayLike) -> NDArray[np.float64]:
    """C1 blend weight 3u^2 - 2u^3 of `u` clipped to [0, 1] [-]: 0 at u <= 0, 1 at u >= 1, zero
    slope at both ends, symmetric (smoothstep(1 - u) = 1 - smoothstep(u))."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)
