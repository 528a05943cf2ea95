"""Arc-length-parameterised cubic-spline reference paths with corridor bounds and Frenet frames.

A :class:`ReferencePath` is built once from a polyline whose points carry per-point attributes
(corridor bounds, speed limit, lane and edge id), then queried many times per simulation step.
Every query is vectorised over ``s`` (or over points, for :meth:`ReferencePath.project`).

Construction, in order:

1. drop consecutive points closer than :data:`DUPLICATE_TOLERANCE`;
2. resample uniformly by chord length, spacing ``ds`` or a little less. Bounds are interpolated
   linearly inside a stretch built as one piece (a lane, a lane change, a junction lane); lane,
   edge and speed limit come from the polyline segment;
3. smooth each coordinate with a Whittaker-Henderson smoother (penalised least squares on second
   differences, ``lam = (smoothing / h)**4``; one pentadiagonal solve, O(n)). It is the discrete
   form of a cubic smoothing spline (``scipy.interpolate.make_smoothing_spline`` with
   ``lam = smoothing**4 / h`` gives the same curve up to discretisation but costs a Python loop
   per point, ~10 ms for 600 m). Its transfer function is about ``1 / (1 + (omega * smoothing)**4)``
   over spatial frequency ``omega`` [rad/m]: a circle of radius ``R`` shrinks by the factor
   ``1 / (1 + (smoothing / R)**4)``, so its curvature grows by ``(smoothing / R)**4`` (7e-5 for
   the default 2 m and R = 22 m, 1 % at R = 6.3 m), while the polygon's own vertices, the
   0.01 m rounding of net.xml coordinates and the heading kinks at lane and junction joins are
   spread over a few metres instead of one sample, which removes the curvature spikes an
   interpolating spline would give them. Before smoothing, both ends are padded with the mirror
   image of the curve across the end normal (:func:`_mirror_pad`) so that the smoother's
   natural end conditions do not pull the end curvature towards zero;
   With ``max_curvature`` (``RoadNetwork.reference_path`` gives the default car's,
   :data:`DEFAULT_MAX_CURVATURE`), a path that bends more sharply than that somewhere (OSM
   junction turns of R 1-3 m) is smoothed harder there: the smoother's data weights around
   each too-sharp point drop round by round over a growing stretch, the path cutting the turn
   within the corridor (``_CAP_CLEARANCE`` from its edges), elsewhere unchanged; a path that
   needs no cap is the same bit for bit;
4. re-parameterise by true arc length: Gauss-Legendre quadrature (4 nodes per interval) of the
   speed of an interpolating cubic spline through the smoothed points;
5. fit ``scipy.interpolate.CubicSpline`` (not-a-knot) to x(s), y(s) through the smoothed points.
   The result is C2, so heading and curvature are continuous;
6. correct the bounds for the lateral offset between each resampled point and the smoothed
   path, so that ``b_left`` / ``b_right`` stay distances to the corridor edges and not to the
   un-smoothed polyline.

Measured with the default smoothing (2 m), net.xml precision (0.01 m) and vertices every 2 to
5 degrees: curvature on a circle of R = 22 m within 1.1 % of 1/R away from its ends and within
1.3e-3 1/m at the ends. A curvature step (straight into an arc) is spread over about
+-2 smoothing lengths and overshoots by about 3 % of the step just inside the arc. On tight
junction turns the path cuts inside the lane centreline (0.33 m on a R = 5.8 m right turn,
0.25 m at a roundabout entry); the bounds account for that. A smaller ``smoothing`` follows
tight turns more closely at the price of curvature noise (1.5 m: up to 2.7 % on the 5 degree
circle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import PathError
from .geometry import turn_offset

__all__ = [
    "DEFAULT_HALF_WIDTH",
    "DEFAULT_MAX_CURVATURE",
    "DEFAULT_SMOOTHING",
    "DEFAULT_SPEED_LIMIT",
    "DUPLICATE_TOLERANCE",
    "LaneSpan",
    "ReferencePath",
]

DEFAULT_SMOOTHING = 2.0
"""Smoothing length scale [m] of the penalised spline (0 disables smoothing)."""

DEFAULT_MAX_CURVATURE = math.tan(0.60) / (1.050 + 1.651)
"""Curvature [1/m] a default passenger car can drive: ``tan(max_steer) / wheelbase`` of
``planners.models.VehicleParams`` (0.60 rad, 2.701 m: a minimum turning radius of 3.95 m;
hdmap imports no other package, a test pins the two equal)."""

DEFAULT_HALF_WIDTH = 1.6
"""Corridor half width [m] that :meth:`ReferencePath.from_points` assumes when no bound is given
(half the SUMO default lane width of 3.2 m)."""

DEFAULT_SPEED_LIMIT = 13.89
"""Speed limit [m/s] that :meth:`ReferencePath.from_points` assumes when none is given (SUMO's
default edge speed, 50 km/h)."""

DUPLICATE_TOLERANCE = 1e-3
"""Consecutive input points closer than this [m] count as one point."""

_NEWTON_ITERATIONS = 8
"""Newton steps of :meth:`ReferencePath.project` at most."""

_PAD_FACTOR = 6.0
"""Mirror padding at each end of a path, in smoothing lengths (the smoothing kernel has decayed
to about 1.5 % there)."""

_END_FIT_FACTOR = 2.0
"""End tangents are fitted over this many smoothing lengths of polyline, or more (below)."""

_END_FIT_VERTICES = 3.0
"""... or over this many polyline sides at that end, ..."""

_END_FIT_MAX = 6.0
"""... but over no more than this many smoothing lengths."""

_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(4)


@dataclass(frozen=True)
class LaneSpan:
    """One stretch of a reference path that lies on one lane."""

    lane_id: str
    """SUMO lane id ("" when the path was built from bare points)."""
    edge_id: str
    """SUMO edge id of the lane (junction-internal edges start with ':')."""
    s_start: float
    """Arc length where the stretch starts [m]."""
    s_end: float
    """Arc length where the stretch ends [m]."""


def _as_point_array(
    name: str, value: ArrayLike | None, n: int, default: float
) -> NDArray[np.float64]:
    """A per-point float array of length ``n`` from None (``default``), a scalar or a sequence."""
    if value is None:
        return np.full(n, default, dtype=float)
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise PathError(f"{name} has shape {arr.shape}, expected ({n},) like the points")
    if not np.all(np.isfinite(arr)):
        raise PathError(f"{name} holds non-finite values")
    return arr


def _as_labels(name: str, value: Sequence[str] | None, n: int, default: str) -> list[str]:
    """A per-point list of string labels of length ``n``."""
    if value is None:
        return [default] * n
    labels = [str(v) for v in value]
    if len(labels) != n:
        raise PathError(f"{name} has {len(labels)} entries, expected {n} like the points")
    return labels


def _end_tangent(
    t: NDArray[np.float64], pts: NDArray[np.float64], fit_len: float
) -> NDArray[np.float64]:
    """Unit tangent at the first of the points ``pts`` [m] (stations ``t`` [m]), from a
    least-squares quadratic over the points within ``fit_len`` [m], at least 3 of them.

    Window choice, measured on circles polygonised every 2, 3 and 5 degrees with R = 8, 22 and
    50 m and rounded to 0.01 m like a net.xml: a quadratic over two smoothing lengths, widened
    to three polygon sides where those are longer (capped at six smoothing lengths), keeps the
    end curvature within 1.3e-3 1/m of 1/R. Wider windows did worse on tight circles, narrower
    ones on the chord pattern, cubics and fits to the vertices instead of the resampled points
    on both.
    """
    k = min(max(3, int(np.searchsorted(t, t[0] + fit_len, side="right"))), t.size)
    tt = t[:k] - t[0]
    deg = min(2, k - 1)
    vec = np.array([np.polynomial.polynomial.polyfit(tt, pts[:k, j], deg)[1] for j in range(2)])
    norm = math.hypot(vec[0], vec[1])
    if not norm > 1e-12:
        vec = pts[1] - pts[0]
        norm = math.hypot(vec[0], vec[1])
    return vec / norm


def _mirror_pad(
    t: NDArray[np.float64],
    pts: NDArray[np.float64],
    pad: float,
    head_u: NDArray[np.float64],
    tail_u: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Extend uniformly spaced stations ``t`` [m] and points ``pts`` [m] by ``pad`` [m] at both
    ends with the mirror image of the curve across the normal line at each end point (``head_u``
    and ``tail_u`` the unit tangents there).

    The mirror image continues a circle as the same circle and a straight as the same straight
    (heading continuous, curvature even about the end), so the smoother's natural end
    conditions act on the padding instead of pulling the path's end curvature towards zero.
    """
    k = int(np.searchsorted(t, t[0] + pad, side="right")) - 1
    if k < 1:
        return t, pts

    def mirror(
        q: NDArray[np.float64], p0: NDArray[np.float64], u: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return q - 2.0 * ((q - p0) @ u)[:, None] * u[None, :]

    head = mirror(pts[k:0:-1], pts[0], head_u)
    tail = mirror(pts[-2 : -k - 2 : -1], pts[-1], tail_u)
    t_head = 2.0 * t[0] - t[k:0:-1]
    t_tail = 2.0 * t[-1] - t[-2 : -k - 2 : -1]
    return np.concatenate((t_head, t, t_tail)), np.concatenate((head, pts, tail))


def _whittaker(
    pts: NDArray[np.float64], lam: float, weights: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """Whittaker-Henderson smoother: the ``z`` that minimises
    ``sum |pts - z|^2 + lam * sum |second difference of z|^2``, column by column.

    One symmetric pentadiagonal solve, O(n). For samples spaced ``h`` its transfer function is
    ``1 / (1 + lam * (2 - 2 cos(omega h))^2)``, i.e. ``1 / (1 + (omega * l)^4)`` for
    ``lam = (l / h)^4`` at wavelengths well above ``h``: the discrete form of a cubic smoothing
    spline with penalty ``l^4 / h * integral(z''^2)``. ``weights`` (per point, > 0; None: all
    1) weigh the data term, ``sum w |pts - z|^2``: a small weight lets the curve leave that
    point, i.e. smooths harder there (used to cap the curvature, :func:`_cap_curvature`).
    """
    # A degenerate (near-zero-length) stretch gives h -> 0 and lam -> inf; past ~1e12 the
    # smoother is a straight-line fit anyway, so cap it to stay finite.
    lam = min(lam, 1e12)
    n = pts.shape[0]
    ab = np.zeros((3, n))  # the unused corner ab[0, :2] must not hold garbage that overflows
    ab[2] = 6.0
    ab[2, [0, -1]] = 1.0
    ab[2, [1, -2]] = 5.0
    ab[1, 1:] = -4.0
    ab[1, [1, -1]] = -2.0
    ab[0, 2:] = 1.0
    ab[:, :] *= lam
    ab[0, :2] = 0.0
    ab[1, 0] = 0.0
    from scipy.linalg import solveh_banded  # here: scipy.linalg costs about 0.3 s to import

    if weights is None:
        ab[2] += 1.0
        return solveh_banded(ab, pts, check_finite=False)
    ab[2] += weights
    return solveh_banded(ab, weights[:, None] * pts, check_finite=False)


CURVATURE_MARGIN = 0.1
"""A capped path's curvature stays below ``(1 - CURVATURE_MARGIN) * max_curvature``: the
controller needs some steering left to correct errors."""

_CAP_ITERATIONS = 40
"""Re-weighting rounds of :func:`_cap_curvature` at most."""

_CAP_WINDOW = 3.0
"""Half length [m] of the stretch around a too-sharp point whose weights are lowered in the
first round; it grows by half of that each round, so a turn sharper than the smoother's free
stretch can bend is spread over a longer one."""

_CAP_FACTOR = 0.35
"""Factor by which each round lowers those weights."""

_CAP_CLEARANCE = 0.2
"""Smallest distance [m] a capped path keeps from its corridor edges."""


def _discrete_curvature(z: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """Signed curvature [1/m] of points ``z`` (n x 2) spaced about ``h`` [m] apart."""
    d1 = np.gradient(z, h, axis=0)
    d2 = np.gradient(d1, h, axis=0)
    num = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return num / np.maximum(np.hypot(d1[:, 0], d1[:, 1]) ** 3, 1e-12)


def _cap_curvature(
    pp: NDArray[np.float64],
    lam: float,
    first: int,
    n: int,
    h: float,
    max_curvature: float,
    b_left: NDArray[np.float64],
    b_right: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Smooth the padded points ``pp`` harder where the path ``pp[first:first + n]`` bends
    more sharply than ``(1 - CURVATURE_MARGIN) * max_curvature`` [1/m], as long as it keeps
    ``_CAP_CLEARANCE`` inside the corridor (``b_left``, ``b_right`` from the raw points [m]).

    Lowers the data weights of the Whittaker smoother around each too-sharp point round by
    round, so the path cuts the turn (a larger radius within the lanes) and stays where it was
    elsewhere; a point whose next round would leave the corridor keeps its weight.

    :returns: (smoothed points of the path, curvature [1/m]), or None when nothing is too sharp
    """
    limit = (1.0 - CURVATURE_MARGIN) * max_curvature
    w = np.ones(pp.shape[0])
    z = _whittaker(pp, lam)
    kappa = _discrete_curvature(z[first : first + n], h)
    if np.abs(kappa).max() <= limit:
        return None
    raw = pp[first : first + n]
    half0 = max(int(round(_CAP_WINDOW / h)), 1)
    frozen = np.zeros(pp.shape[0], dtype=bool)
    for rnd in range(_CAP_ITERATIONS):
        half = half0 + rnd * max(half0 // 2, 1)
        sharp = np.flatnonzero(np.abs(kappa) > limit)
        if sharp.size == 0:
            break
        mark = np.zeros(pp.shape[0], dtype=bool)
        for k in sharp:
            mark[first + max(k - half, 0) : first + min(k + half + 1, n)] = True
        mark &= ~frozen
        if not mark.any():
            break
        trial = w.copy()
        trial[mark] *= _CAP_FACTOR
        cand = _whittaker(pp, lam, trial)
        zc = cand[first : first + n]
        t = np.gradient(zc, h, axis=0)
        t /= np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-12)[:, None]
        off = raw - zc
        d = t[:, 0] * off[:, 1] - t[:, 1] * off[:, 0]  # raw point left of the path: d > 0
        bad = (b_left + d < _CAP_CLEARANCE) | (b_right - d < _CAP_CLEARANCE)
        if bad.any():
            # the points that would leave the corridor keep their weight, retry
            frozen[first + np.flatnonzero(bad)] = True
            continue
        w, z, kappa = trial, cand, _discrete_curvature(zc, h)
    return z[first : first + n], kappa


def _encode(labels: Sequence[str]) -> tuple[tuple[str, ...], NDArray[np.intp]]:
    """Integer codes for string labels, and the table that decodes them."""
    names, codes = np.unique(np.asarray(labels, dtype=object).astype(str), return_inverse=True)
    return tuple(str(v) for v in names), codes.astype(np.intp)


class ReferencePath:
    """Arc-length-parameterised C1 (in fact C2) cubic spline reference path.

    Build one with :meth:`from_points` or :meth:`hdmap.network.RoadNetwork.reference_path`; the
    constructor takes the already fitted arrays. All queries take ``s`` [m] as a scalar or an
    array, clip it to ``[0, length]`` and return arrays of the same shape (0-d for a scalar).
    Instances are immutable; their arrays are read-only.
    """

    __slots__ = (
        "_s",
        "_xy",
        "_spline",
        "_coef",
        "_heading_k",
        "_b_left",
        "_b_right",
        "_speed",
        "_lane_codes",
        "_lane_names",
        "_edge_codes",
        "_edge_names",
        "_edges",
        "_length",
        "_tree",
        "_spans",
        "_h",
        "_steps",
    )

    def __init__(
        self,
        *,
        s: NDArray[np.float64],
        xy: NDArray[np.float64],
        b_left: NDArray[np.float64],
        b_right: NDArray[np.float64],
        speed_limit: NDArray[np.float64],
        lane_codes: NDArray[np.intp],
        lane_names: tuple[str, ...],
        edge_codes: NDArray[np.intp],
        edge_names: tuple[str, ...],
        edges: tuple[str, ...],
        bound_steps: NDArray[np.bool_] | None = None,
    ) -> None:
        """Wrap fitted knot arrays (``s`` strictly increasing from 0 [m], ``xy`` [m] of shape
        (n, 2), per-knot bounds [m], speed limit [m/s] and lane / edge codes; ``bound_steps``
        flags the knot intervals where the corridor steps, which :meth:`bounds` does not
        interpolate but takes the narrower side of). Prefer :meth:`from_points`."""
        s = np.asarray(s, dtype=float)
        if s.ndim != 1 or s.size < 2 or not np.all(np.diff(s) > 0):
            raise PathError("knot arc lengths must be a strictly increasing array of 2 or more")
        self._s = s
        self._xy = np.asarray(xy, dtype=float)
        from scipy.interpolate import CubicSpline  # here: its import is about 1 s

        self._spline = CubicSpline(s, self._xy, axis=0)
        # PPoly coefficients, shape (4, n-1, 2); evaluated by hand so that value, first and
        # second derivative come from one interval search.
        self._coef = self._spline.c
        self._length = float(s[-1])
        self._h = float(np.max(np.diff(s)))
        self._b_left = np.asarray(b_left, dtype=float)
        self._b_right = np.asarray(b_right, dtype=float)
        self._speed = np.asarray(speed_limit, dtype=float)
        self._lane_codes = np.asarray(lane_codes, dtype=np.intp)
        self._lane_names = tuple(lane_names)
        self._edge_codes = np.asarray(edge_codes, dtype=np.intp)
        self._edge_names = tuple(edge_names)
        self._edges = tuple(edges)
        if bound_steps is None:
            bound_steps = np.zeros(s.size - 1, dtype=bool)
        self._steps = np.asarray(bound_steps, dtype=bool)
        if self._steps.shape != (s.size - 1,):
            raise PathError("bound_steps needs one flag per knot interval")
        _, d1, _ = self._eval(s)
        self._heading_k = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
        from scipy.spatial import cKDTree

        self._tree = cKDTree(self._xy)
        self._spans = self._make_spans()
        for arr in (
            self._s,
            self._xy,
            self._b_left,
            self._b_right,
            self._speed,
            self._lane_codes,
            self._edge_codes,
            self._heading_k,
            self._steps,
        ):
            arr.setflags(write=False)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_points(
        cls,
        x: ArrayLike,
        y: ArrayLike,
        *,
        b_left: ArrayLike | None = None,
        b_right: ArrayLike | None = None,
        speed_limit: ArrayLike | None = None,
        edges: Sequence[str] = (),
        smoothing: float = DEFAULT_SMOOTHING,
        ds: float = 0.5,
        point_lanes: Sequence[str] | None = None,
        point_edges: Sequence[str] | None = None,
    ) -> "ReferencePath":
        """Fit a reference path to a polyline.

        :param x: polyline x [m], at least 2 distinct points
        :param y: polyline y [m]
        :param b_left: lateral distance from each point to the left corridor edge [m], a scalar
            or one per point; default :data:`DEFAULT_HALF_WIDTH`
        :param b_right: the same to the right corridor edge [m]
        :param speed_limit: speed limit from each point on [m/s]; default
            :data:`DEFAULT_SPEED_LIMIT`
        :param edges: the route's edge ids, kept as :attr:`edges`
        :param smoothing: smoothing length scale [m], 0 for an interpolating spline through the
            resampled points (see the module docstring for what it does to curvature)
        :param ds: resample spacing [m] (the spacing used is ``length / ceil(length / ds)``)
        :param point_lanes: lane id of the segment that ends at each point; default ""
        :param point_edges: edge id of the segment that ends at each point; default the single
            entry of ``edges`` if there is exactly one, else ""
        :raises PathError: too few distinct points, non-finite values, mismatched lengths,
            ``ds <= 0`` or ``smoothing < 0``
        """
        xa = np.asarray(x, dtype=float).ravel()
        ya = np.asarray(y, dtype=float).ravel()
        if xa.shape != ya.shape:
            raise PathError(f"x has {xa.size} points but y has {ya.size}")
        n = xa.size
        if not np.all(np.isfinite(xa)) or not np.all(np.isfinite(ya)):
            raise PathError("the points hold non-finite coordinates")
        bl = _as_point_array("b_left", b_left, n, DEFAULT_HALF_WIDTH)
        br = _as_point_array("b_right", b_right, n, DEFAULT_HALF_WIDTH)
        v = _as_point_array("speed_limit", speed_limit, n, DEFAULT_SPEED_LIMIT)
        edges = tuple(edges)
        lanes = _as_labels("point_lanes", point_lanes, n, "")
        pedges = _as_labels("point_edges", point_edges, n, edges[0] if len(edges) == 1 else "")
        return cls._fit(
            xa, ya, bl, br, v, lanes, pedges, np.zeros(n, dtype=np.intp), edges, smoothing, ds
        )

    @classmethod
    def _fit(
        cls,
        xa: NDArray[np.float64],
        ya: NDArray[np.float64],
        bl: NDArray[np.float64],
        br: NDArray[np.float64],
        v: NDArray[np.float64],
        lanes: Sequence[str],
        pedges: Sequence[str],
        pieces: NDArray[np.intp],
        edges: tuple[str, ...],
        smoothing: float,
        ds: float,
        max_curvature: float | None = None,
    ) -> "ReferencePath":
        """Fit validated per-point arrays (see the module docstring for the steps).

        ``max_curvature`` [1/m] (None: no cap): where the smoothed path bends more sharply than
        the vehicle can drive, it is smoothed harder there within the corridor
        (:func:`_cap_curvature`); a path that needs no cap is the same bit for bit.

        ``pieces`` numbers the stretches that were built separately (one lane, one lane change,
        one internal lane). Bounds are interpolated linearly inside a piece; a segment that
        joins two pieces takes the values of the piece it leads into, so a corridor that narrows
        at an edge boundary narrows there, not gradually along the previous segment.
        """
        if not (math.isfinite(ds) and ds > 0):
            raise PathError(f"ds must be a positive length [m], got {ds}")
        if not (math.isfinite(smoothing) and smoothing >= 0):
            raise PathError(f"smoothing must be a non-negative length [m], got {smoothing}")
        n = xa.size
        # 1. drop consecutive duplicates (keep the first of a run)
        if n >= 2:
            step = np.hypot(np.diff(xa), np.diff(ya))
            keep = np.concatenate(([True], step >= DUPLICATE_TOLERANCE))
        else:
            keep = np.ones(n, dtype=bool)
        if int(keep.sum()) < 2:
            raise PathError("a reference path needs at least 2 distinct points")
        idx = np.flatnonzero(keep)
        xa, ya, bl, br, v, pieces = xa[idx], ya[idx], bl[idx], br[idx], v[idx], pieces[idx]
        lane_names, lane_codes = _encode([lanes[i] for i in idx])
        edge_names, edge_codes = _encode([pedges[i] for i in idx])

        # 2. uniform resampling by chord length
        chord = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(xa), np.diff(ya)))))
        total = float(chord[-1])
        m = max(int(math.ceil(total / ds - 1e-9)), 4)
        t = np.linspace(0.0, total, m + 1)
        px = np.interp(t, chord, xa)
        py = np.interp(t, chord, ya)
        # segment containing each station; its attributes are those of its end point
        seg = np.clip(np.searchsorted(chord, t, side="right") - 1, 0, chord.size - 2)
        k_lane = lane_codes[seg + 1]
        k_edge = edge_codes[seg + 1]
        k_speed = v[seg + 1]
        k_piece = pieces[seg + 1]
        frac = (t - chord[seg]) / (chord[seg + 1] - chord[seg])
        within = pieces[seg] == pieces[seg + 1]
        k_bl = np.where(within, bl[seg] + frac * (bl[seg + 1] - bl[seg]), bl[seg + 1])
        k_br = np.where(within, br[seg] + frac * (br[seg + 1] - br[seg]), br[seg + 1])

        # 3. smoothing
        raw = np.column_stack((px, py))
        h = total / m
        if smoothing > 0:
            pad = min(_PAD_FACTOR * smoothing, total)
            # the end fits span at least a few polygon sides (vertex spacing at that end)
            fit_max = _END_FIT_MAX * smoothing
            head_len = min(max(_END_FIT_FACTOR * smoothing, _END_FIT_VERTICES * chord[1]), fit_max)
            tail_len = min(
                max(_END_FIT_FACTOR * smoothing, _END_FIT_VERTICES * (chord[-1] - chord[-2])),
                fit_max,
            )
            head_u = _end_tangent(t, raw, head_len)
            tail_u = -_end_tangent(t[-1] - t[::-1], raw[::-1], tail_len)
            tp, pp = _mirror_pad(t, raw, pad, head_u, tail_u)
            first = int(np.searchsorted(tp, t[0] - 0.5 * h))
            smooth = _whittaker(pp, (smoothing / h) ** 4)[first : first + t.size]
            if max_curvature is not None:
                capped = _cap_curvature(
                    pp, (smoothing / h) ** 4, first, t.size, h, max_curvature, k_bl, k_br
                )
                if capped is not None:
                    smooth = capped[0]
        else:
            smooth = raw
        from scipy.interpolate import CubicSpline

        curve = CubicSpline(t, smooth, axis=0)

        # 4. true arc length of the smoothed curve
        dcurve = curve.derivative()
        half = 0.5 * h
        tq = (t[:-1, None] + half) + half * _GAUSS_NODES[None, :]
        speed_q = np.hypot(*np.moveaxis(dcurve(tq), -1, 0))
        s = np.concatenate(([0.0], np.cumsum(half * speed_q @ _GAUSS_WEIGHTS)))

        # 6. bounds measured from the smoothed curve: the resampled point lies at lateral
        # offset d_raw from it, so the corridor edges lie at d_raw + b_left and d_raw - b_right
        tangent = dcurve(t)
        tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-12)[:, None]
        off = raw - smooth
        d_raw = tangent[:, 0] * off[:, 1] - tangent[:, 1] * off[:, 0]

        # 5. the final spline through the smoothed points at their true arc length
        return cls(
            s=s,
            xy=smooth,
            b_left=np.maximum(k_bl + d_raw, 0.0),
            b_right=np.maximum(k_br - d_raw, 0.0),
            speed_limit=k_speed,
            lane_codes=k_lane,
            lane_names=lane_names,
            edge_codes=k_edge,
            edge_names=edge_names,
            edges=edges,
            bound_steps=k_piece[1:] != k_piece[:-1],
        )

    # ------------------------------------------------------------------ properties

    @property
    def length(self) -> float:
        """Arc length of the path [m]."""
        return self._length

    @property
    def edges(self) -> tuple[str, ...]:
        """The route's edge ids, in order."""
        return self._edges

    @property
    def knots(self) -> NDArray[np.float64]:
        """Arc lengths of the spline knots [m] (read-only)."""
        return self._s

    @property
    def spans(self) -> tuple[LaneSpan, ...]:
        """The stretches of the path on each lane, in order (knot resolution)."""
        return self._spans

    # ------------------------------------------------------------------ evaluation

    def _clip(self, s: ArrayLike) -> NDArray[np.float64]:
        return np.clip(np.asarray(s, dtype=float), 0.0, self._length)

    def _eval(self, s: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        """Position, first and second derivative by s, each of shape ``s.shape + (2,)``."""
        i = np.clip(np.searchsorted(self._s, s, side="right") - 1, 0, self._s.size - 2)
        dt = (s - self._s[i])[..., None]
        c3, c2, c1, c0 = (self._coef[k, i] for k in range(4))
        r = ((c3 * dt + c2) * dt + c1) * dt + c0
        r1 = (3.0 * c3 * dt + 2.0 * c2) * dt + c1
        r2 = 6.0 * c3 * dt + 2.0 * c2
        return r, r1, r2

    def position(self, s: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Position on the path.

        :param s: arc length [m], scalar or array, clipped to ``[0, length]``
        :return: x, y [m] in net coordinates
        """
        r, _, _ = self._eval(self._clip(s))
        return r[..., 0], r[..., 1]

    def heading(self, s: ArrayLike) -> NDArray[np.float64]:
        """Heading of the tangent [rad], counter-clockwise from +x, unwrapped along s (no jumps
        of 2 pi between neighbouring s).

        :param s: arc length [m], clipped to ``[0, length]``
        """
        sc = self._clip(s)
        _, r1, _ = self._eval(sc)
        raw = np.arctan2(r1[..., 1], r1[..., 0])
        ref = np.interp(sc, self._s, self._heading_k)
        return raw + turn_offset(raw, ref)

    def curvature(self, s: ArrayLike) -> NDArray[np.float64]:
        """Signed curvature [1/m], positive when the path turns left.

        :param s: arc length [m], clipped to ``[0, length]``
        """
        _, r1, r2 = self._eval(self._clip(s))
        num = r1[..., 0] * r2[..., 1] - r1[..., 1] * r2[..., 0]
        return num / np.hypot(r1[..., 0], r1[..., 1]) ** 3

    def bounds(self, s: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lateral distances from the path to the drivable corridor's edges, both >= 0.

        On a normal edge the corridor is the run of adjacent lanes that allow the route's
        vClass and contains the path; on a junction-internal lane it is that lane (half its
        width each side). Interpolated linearly between knots, except across a knot interval
        where the corridor steps (a new lane, lane change or junction lane starts inside it):
        there the narrower of the two sides holds for the whole interval (at most ``ds`` long),
        so a corridor is never reported wider than it is.

        :param s: arc length [m], clipped to ``[0, length]``
        :return: b_left, b_right [m]
        """
        sc = self._clip(s)
        b_left = np.interp(sc, self._s, self._b_left)
        b_right = np.interp(sc, self._s, self._b_right)
        if self._steps.any():
            i = np.clip(np.searchsorted(self._s, sc, side="right") - 1, 0, self._s.size - 2)
            step = self._steps[i]
            b_left = np.where(step, np.minimum(self._b_left[i], self._b_left[i + 1]), b_left)
            b_right = np.where(step, np.minimum(self._b_right[i], self._b_right[i + 1]), b_right)
        return b_left, b_right

    def _knot_index(self, s: ArrayLike) -> NDArray[np.intp]:
        sc = self._clip(s)
        return np.clip(np.searchsorted(self._s, sc, side="right") - 1, 0, self._s.size - 1)

    def speed_limit(self, s: ArrayLike) -> NDArray[np.float64]:
        """Speed limit of the lane at s [m/s] (piecewise constant, knot resolution).

        :param s: arc length [m], clipped to ``[0, length]``
        """
        return self._speed[self._knot_index(s)]

    def edge_at(self, s: float) -> str:
        """Id of the edge under arc length ``s`` [m]; junction-internal edges start with ':'."""
        return self._edge_names[int(self._edge_codes[self._knot_index(float(s))])]

    def lane_at(self, s: float) -> str:
        """Id of the lane under arc length ``s`` [m]; during a lane change the lane the path is
        nearer to."""
        return self._lane_names[int(self._lane_codes[self._knot_index(float(s))])]

    # ------------------------------------------------------------------ Frenet frame

    def to_xy(self, s: ArrayLike, d: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Cartesian point of Frenet coordinates.

        :param s: arc length [m], clipped to ``[0, length]``
        :param d: lateral offset [m], positive to the left of the path
        :return: x, y [m]
        """
        sc, da = np.broadcast_arrays(self._clip(s), np.asarray(d, dtype=float))
        r, r1, _ = self._eval(sc)
        norm = np.hypot(r1[..., 0], r1[..., 1])
        return r[..., 0] - da * r1[..., 1] / norm, r[..., 1] + da * r1[..., 0] / norm

    def project(
        self, x: ArrayLike, y: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Frenet coordinates of points: nearest knot (k-d tree), then Newton steps on s.

        Correct where the nearest knot lies on the right branch of the path, that is for points
        closer to the path than its local radius of curvature and than any other part of it.
        Beyond the ends s is clipped to 0 or ``length`` and d is the lateral part of the offset.

        :param x: x [m], scalar or array
        :param y: y [m], same shape
        :return: s [m], d [m] (positive left of the path)
        """
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        shape = xa.shape
        p = np.column_stack((xa.ravel(), ya.ravel()))
        _, idx = self._tree.query(p)
        s = self._s[idx].copy()
        max_step = 2.0 * self._h
        for _ in range(_NEWTON_ITERATIONS):
            r, r1, r2 = self._eval(s)
            e = r - p
            f = np.einsum("ij,ij->i", e, r1)
            g1 = np.einsum("ij,ij->i", r1, r1)
            fp = g1 + np.einsum("ij,ij->i", e, r2)
            fp = np.where(fp > 0.1 * g1, fp, g1)  # far inside a tight bend: gradient step
            step = np.clip(-f / fp, -max_step, max_step)
            s = np.clip(s + step, 0.0, self._length)
            if np.max(np.abs(step), initial=0.0) < 1e-9:
                break
        r, r1, _ = self._eval(s)
        e = p - r
        d = (r1[:, 0] * e[:, 1] - r1[:, 1] * e[:, 0]) / np.hypot(r1[:, 0], r1[:, 1])
        return s.reshape(shape), d.reshape(shape)

    # ------------------------------------------------------------------ sampling

    def sample(self, s0: float, s1: float, ds: float) -> dict[str, NDArray[np.float64]]:
        """Every quantity on the grid ``s0, s0 + ds, ...`` up to ``s1`` (inclusive when it falls
        on the grid), after clipping ``s0`` and ``s1`` to ``[0, length]`` (so a window that runs
        past the end of the path gives the samples up to the end, at least one).

        :param s0: first arc length [m]
        :param s1: last arc length [m], >= s0 after clipping
        :param ds: spacing [m], > 0
        :return: arrays under keys s [m], x [m], y [m], heading [rad], curvature [1/m],
            b_left [m], b_right [m], speed_limit [m/s]
        """
        if not (math.isfinite(ds) and ds > 0):
            raise PathError(f"ds must be a positive length [m], got {ds}")
        s0, s1 = (min(max(float(v), 0.0), self._length) for v in (s0, s1))
        if not s1 >= s0:
            raise PathError(f"s1 ({s1}) must not be below s0 ({s0})")
        n = int(math.floor((s1 - s0) / ds + 1e-9)) + 1
        s = self._clip(s0 + ds * np.arange(n))
        r, r1, r2 = self._eval(s)
        norm = np.hypot(r1[:, 0], r1[:, 1])
        raw = np.arctan2(r1[:, 1], r1[:, 0])
        ref = np.interp(s, self._s, self._heading_k)
        b_left, b_right = self.bounds(s)
        return {
            "s": s,
            "x": r[:, 0],
            "y": r[:, 1],
            "heading": raw + turn_offset(raw, ref),
            "curvature": (r1[:, 0] * r2[:, 1] - r1[:, 1] * r2[:, 0]) / norm**3,
            "b_left": b_left,
            "b_right": b_right,
            "speed_limit": self._speed[self._knot_index(s)],
        }

    # ------------------------------------------------------------------ helpers

    def _make_spans(self) -> tuple[LaneSpan, ...]:
        codes = self._lane_codes
        starts = np.flatnonzero(np.concatenate(([True], codes[1:] != codes[:-1])))
        s_end = np.concatenate((self._s[starts[1:]], [self._length]))
        return tuple(
            LaneSpan(
                lane_id=self._lane_names[int(codes[a])],
                edge_id=self._edge_names[int(self._edge_codes[a])],
                s_start=float(self._s[a]),
                s_end=float(b),
            )
            for a, b in zip(starts, s_end)
        )

    def __repr__(self) -> str:
        return (
            f"ReferencePath(length={self._length:.2f} m, knots={self._s.size}, "
            f"edges={self._edges!r})"
        )
