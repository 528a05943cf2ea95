"""The back-off of the chance-constrained collision avoidance (D4.2 eq. 2.7).

For a Gaussian obstacle position o ~ N(mu, Sigma) and a vehicle disc at p, linearised along the
unit normal a = (p - mu) / |p - mu|, the collision probability at that stage stays below
epsilon if

    a' (p - mu) - r >= erfinv(1 - 2 epsilon) sqrt(2 a' Sigma a)

(Zhu and Alonso-Mora 2019). The text prints the last factor as A' Sigma A'; the quadratic form
a' Sigma a is what the derivation gives (the variance of a' o). `backoff` is written once for
floats and CasADi symbols alike.
"""

from __future__ import annotations

import math
from functools import lru_cache

from scipy.special import erfinv


@lru_cache(maxsize=32)
def erfinv_factor(epsilon: float) -> float:
    """erfinv(1 - 2 epsilon) [-]; 1.1631 for epsilon = 0.05 (kept per epsilon: every cycle asks)."""
    if not 0.0 < epsilon < 0.5:
        raise ValueError(f"epsilon must be in (0, 0.5), got {epsilon}")
    return float(erfinv(1.0 - 2.0 * epsilon))


def backoff(a, sigma, epsilon: float, sqrt=math.sqrt, floor: float = 0.0):
    """erfinv(1 - 2 epsilon) sqrt(2 a' Sigma a) [m].

    :param a: the constraint normal (a_x, a_y), unit length
    :param sigma: (s_xx, s_xy, s_yy), the obstacle position covariance [m^2]
    :param sqrt: the square root to use (math.sqrt, numpy.sqrt or casadi.sqrt)
    :param floor: added under the root (keeps the derivative finite at Sigma = 0 in the NLP)
    """
    ax, ay = a
    sxx, sxy, syy = sigma
    quad = ax * ax * sxx + 2.0 * ax * ay * sxy + ay * ay * syy
    return erfinv_factor(epsilon) * sqrt(2.0 * quad + floor)


def collision_probability_bound(distance_margin: float, a, sigma) -> float:
    """P(a' o > a' p - r) for the Gaussian of `sigma`, given the margin a'(p - mu) - r [m]:
    the probability the linearised constraint protects against (used by the tests)."""
    ax, ay = a
    sxx, sxy, syy = sigma
    var = ax * ax * sxx + 2.0 * ax * ay * sxy + ay * ay * syy
    return 0.5 * (1.0 - math.erf(distance_margin / math.sqrt(2.0 * var)))
