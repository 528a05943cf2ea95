"""Bezier curves (D4.2 eqs. 3.1, 3.2, 3.7, 3.8) and the equidistant-control-point generators
(section 3.2.1.1, eqs. 3.3-3.6).

Everything here is plain numpy on an (n + 1, 2) array of control points. Evaluation on a fixed
parameter grid is one matrix product: :class:`BezierBasis` holds the matrices that map control
points to the curve and its first three derivatives at the grid (the curvature-optimised
generator reuses them as constants inside its CasADi transcription).

Eq. 3.7 is garbled in the seed (its numerator reads x' y' - y' x''); the curvature of a plane
curve c(t) = (x(t), y(t)) is

    kappa = (x' y'' - y' x'') / (x'^2 + y'^2)^(3/2)        [1/m], positive turning left,

and its rate along the arc length s (for eq. 3.8) is

    dkappa/ds = [ (x' y''' - y' x''') / |c'|^3 - 3 (x' y'' - y' x'') (x' x'' + y' y'') / |c'|^5 ] / |c'|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import TRAJECTORY_LENGTH, FollowerState, GenerationInfo, Generator, Guide
from .guide import GuideFrame


# -- curve math ---------------------------------------------------------------------------------
def bernstein(n: int, t) -> np.ndarray:
    """Bernstein basis b_{i,n}(t) = C(n, i) t^i (1 - t)^(n - i) (eq. 3.2), shape (len(t), n + 1)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
    i = np.arange(n + 1)[None, :]
    comb = np.array([math.comb(n, k) for k in range(n + 1)], dtype=float)[None, :]
    return comb * t**i * (1.0 - t) ** (n - i)


def difference_matrix(n: int, order: int) -> np.ndarray:
    """D with shape (n + 1 - order, n + 1): the control points of the `order`-th derivative of a
    degree-n Bezier curve are D @ P (n!/(n - order)! times the forward differences)."""
    d = np.eye(n + 1)
    for k in range(order):
        m = n - k
        d = m * (d[1:] - d[:-1])
    return d


class BezierBasis:
    """Evaluation matrices of a degree-n Bezier curve on a fixed parameter grid `t`.

    `curve[k] @ P` is the k-th derivative (k = 0..3) of the curve with control points P at t.
    """

    def __init__(self, n: int, t) -> None:
        self.n = n
        self.t = np.atleast_1d(np.asarray(t, dtype=float))
        self.curve = [
            bernstein(n - k, self.t) @ difference_matrix(n, k)
            if k <= n
            else np.zeros((self.t.size, n + 1))
            for k in range(4)
        ]


def bezier(points: np.ndarray, t) -> np.ndarray:
    """B(t) = sum_i b_{i,n}(t) P_i (eq. 3.1), shape (len(t), 2) [m]."""
    points = np.asarray(points, dtype=float)
    return bernstein(points.shape[0] - 1, t) @ points


def bezier_derivative(points: np.ndarray, t, order: int = 1) -> np.ndarray:
    """d^order B / dt^order at t, shape (len(t), 2) [m]."""
    points = np.asarray(points, dtype=float)
    n = points.shape[0] - 1
    if order > n:
        return np.zeros((np.atleast_1d(t).size, points.shape[1]))
    return bernstein(n - order, t) @ (difference_matrix(n, order) @ points)


def curvature_from_derivatives(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Curvature [1/m] from first and second derivatives (eq. 3.7, corrected), rows of (x, y)."""
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return cross / np.hypot(d1[:, 0], d1[:, 1]) ** 3


def curvature_rate_from_derivatives(d1, d2, d3) -> np.ndarray:
    """dkappa/ds [1/m^2] from the first three derivatives with respect to any parameter."""
    speed2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
    speed = np.sqrt(speed2)
    cross12 = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    cross13 = d1[:, 0] * d3[:, 1] - d1[:, 1] * d3[:, 0]
    dot12 = d1[:, 0] * d2[:, 0] + d1[:, 1] * d2[:, 1]
    dkappa_dt = cross13 / speed**3 - 3.0 * cross12 * dot12 / speed**5
    return dkappa_dt / speed


def bezier_curvature(points: np.ndarray, t) -> np.ndarray:
    """Curvature kappa(t) [1/m] of the Bezier curve, positive turning left."""
    return curvature_from_derivatives(
        bezier_derivative(points, t, 1), bezier_derivative(points, t, 2)
    )


def bezier_curvature_rate(points: np.ndarray, t) -> np.ndarray:
    """dkappa/ds at t [1/m^2]."""
    return curvature_rate_from_derivatives(*(bezier_derivative(points, t, k) for k in (1, 2, 3)))


def gauss_legendre_01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def curvature_rate_cost(points: np.ndarray, n_quad: int = 32) -> float:
    """J = integral of (dkappa/ds)^2 ds over the curve (eq. 3.8) [1/m^3], by Gauss-Legendre
    quadrature in t (ds = |B'(t)| dt)."""
    t, w = gauss_legendre_01(n_quad)
    d1 = bezier_derivative(points, t, 1)
    rate = curvature_rate_from_derivatives(
        d1, bezier_derivative(points, t, 2), bezier_derivative(points, t, 3)
    )
    return float(np.sum(w * rate**2 * np.hypot(d1[:, 0], d1[:, 1])))


# -- the equidistant generators -------------------------------------------------------------------
@dataclass(frozen=True)
class EquidistantSettings:
    """Control-point spacing d_s = d_fix + K_v v + K_a |a_lat| (eqs. 3.3-3.6).

    The gains make d_s = 6.8 m at the EXP2 set-point (8.3 m/s) in the 22 m roundabout
    (a_lat = 8.3^2 / 22 = 3.13 m/s^2): one fifth of the 34.7 m chord of a 40 m arc there, the
    spacing at which the quintic (whose curvature is zero at both ends, P0..P2 and P3..P5 being
    collinear) stays closest to the arc (0.24 m at most; 1.1 m at d_s = 6 m, 2.0 m at 8.5 m
    outwards, so that a third of the chord would leave a 3.2 m lane). Speed rule (eq. 3.4):
    K_v = 0.8 s; acceleration rule (3.5): K_a = 2.1 s^2; combined (3.6): half of each.
    The acceleration rule shrinks d_s on gentle curves and straights (d_s -> d_fix), so it cuts
    gentle curves: that is eq. 3.5's behaviour, which the benchmark is there to measure.
    """

    k_v: float = 0.8
    """K_v [s]: spacing per unit speed."""
    k_a: float = 0.0
    """K_a [s^2]: spacing per unit lateral acceleration (its magnitude is used)."""
    d_fix: float = 0.2
    """Fixed spacing d_fix [m] (seed: 0.2 m)."""
    max_chord_fraction: float = 1.0 / 3.0
    """d_s is capped at this fraction of the chord |P5 - P0| so that P2 and P3 cannot cross."""
    samples: int = 81
    """Points of the returned path (uniform in the curve parameter t)."""
    tangent_window: float = 1.0
    """The guide's end tangent is the chord over +- this arc length [m]."""


SPEED_RULE = EquidistantSettings(k_v=0.8, k_a=0.0)
"""Eq. 3.4: d_dyn = K_v v."""
ACCEL_RULE = EquidistantSettings(k_v=0.0, k_a=2.1)
"""Eq. 3.5: d_dyn = K_a a_lat."""
COMBINED_RULE = EquidistantSettings(k_v=0.4, k_a=1.05)
"""Eq. 3.6: d_dyn = K_v v + K_a a_lat."""


def end_geometry(
    state: FollowerState, frame: GuideFrame, length: float, tangent_window: float = 1.0
) -> tuple[float, float, float, float, float]:
    """(s of the follower's projection [m], P5 x, P5 y [m], end tangent x, y [-]): P5 is the
    guide point `length` metres of arc beyond the follower's projection."""
    s0, _ = frame.project_point(state.x, state.y)
    s5 = s0 + length
    x5, y5 = frame.point(s5)
    tx, ty = frame.tangent(s5, tangent_window)
    return s0, float(x5), float(y5), float(tx), float(ty)


def equidistant_points(
    state: FollowerState, p5: tuple[float, float], t5: tuple[float, float], d_s: float
) -> np.ndarray:
    """The six control points: P0 at the follower, P1, P2 at d_s, 2 d_s along its heading, P5 at
    `p5`, P4, P3 at d_s, 2 d_s behind it along the end tangent `t5`."""
    c, s = math.cos(state.heading), math.sin(state.heading)
    x0, y0 = state.x, state.y
    x5, y5 = p5
    tx, ty = t5
    return np.array(
        [
            [x0, y0],
            [x0 + d_s * c, y0 + d_s * s],
            [x0 + 2 * d_s * c, y0 + 2 * d_s * s],
            [x5 - 2 * d_s * tx, y5 - 2 * d_s * ty],
            [x5 - d_s * tx, y5 - d_s * ty],
            [x5, y5],
        ]
    )


def spacing(settings: EquidistantSettings, state: FollowerState, chord: float) -> float:
    """d_s [m] (eq. 3.3), capped at `max_chord_fraction` of the chord [m]."""
    d = settings.d_fix + settings.k_v * abs(state.speed) + settings.k_a * abs(state.a_lat)
    return max(min(d, settings.max_chord_fraction * chord), min(settings.d_fix, chord / 4.0))


class EquidistantBezier(Generator):
    """Quintic Bezier with equidistant inner control points (section 3.2.1.1)."""

    def __init__(
        self, name: str = "bezier-eq-v", settings: EquidistantSettings = SPEED_RULE
    ) -> None:
        self.name = name
        self.settings = settings
        self._basis = bernstein(5, np.linspace(0.0, 1.0, settings.samples))
        self.last_info = GenerationInfo()

    def control_points(
        self, state: FollowerState, guide: Guide | GuideFrame, length: float = TRAJECTORY_LENGTH
    ) -> np.ndarray:
        """The (6, 2) control points for this state and guide [m]."""
        frame = guide if isinstance(guide, GuideFrame) else GuideFrame(guide)
        _, x5, y5, tx, ty = end_geometry(state, frame, length, self.settings.tangent_window)
        chord = math.hypot(x5 - state.x, y5 - state.y)
        d_s = spacing(self.settings, state, chord)
        return equidistant_points(state, (x5, y5), (tx, ty), d_s)

    def generate(
        self, state: FollowerState, guide: Guide, length: float = TRAJECTORY_LENGTH
    ) -> np.ndarray:
        return self._basis @ self.control_points(state, guide, length)
