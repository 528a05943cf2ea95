"""Small geometric helpers shared by hdmap and the planners: one definition each.

In `hdmap` (which imports no other package of the project) because its network builder and the
planners (which import hdmap, never the other way round) both blend with them; angles live in
`v2x.angles`, the layer below.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def smoothstep(u: ArrayLike) -> NDArray[np.float64]:
    """C1 blend weight 3u^2 - 2u^3 of `u` clipped to [0, 1] [-]: 0 at u <= 0, 1 at u >= 1, zero
    slope at both ends, symmetric (smoothstep(1 - u) = 1 - smoothstep(u))."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)
