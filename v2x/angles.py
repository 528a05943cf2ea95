"""Angles [rad]: the one `wrap_angle` of the code base.

It lives in `v2x`, the bottom layer (it imports no other package of the project), so that every
package may import it without a cycle: v2x itself (CAM / CPM generation rules, the UPER codec),
planners and cosim (`cosim.control.wrap_angle` re-exports it). hdmap imports no other package
either (tests/test_hdmap_network.py pins that), so the unwrapping of a heading onto a reference,
which hdmap needs, is `hdmap.geometry.turn_offset`.

The formula is the modulo one the co-simulator, the CAM / CPM services and the codec have always
used, `(a + pi) % 2 pi - pi`, so that replacing their copies kept every output bit for bit. It is
not the exact IEEE remainder (`math.remainder(a, 2 pi)`): adding pi first rounds away the low bits
of a small angle (an error up to 4.4e-16 rad), which is harmless for the differences of headings
it is used on.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

TAU = 2.0 * math.pi
"""A full turn [rad]."""


def wrap_angle(a: float) -> float:
    """`a` [rad] wrapped into [-pi, pi)."""
    r = (a + math.pi) % TAU - math.pi
    # (a + pi) % 2 pi rounds up to 2 pi itself for a just below -pi (the modulo of a tiny
    # negative number); r = pi then, and -pi is the same angle inside the interval
    return r if r < math.pi else -math.pi


def wrap_angles(a: ArrayLike) -> NDArray[np.float64]:
    """`wrap_angle` of each element of `a` [rad] (numpy's modulo: the same formula)."""
    r = (np.asarray(a, dtype=float) + math.pi) % TAU - math.pi
    return np.where(r < math.pi, r, -math.pi)
