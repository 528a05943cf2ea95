"""Every EXP2 generator variant by name, and the planners made from them.

| name | method |
|---|---|
| raw | the guide itself (the leader's breadcrumbs), unsmoothed |
| bezier-eq-v / -a / -va | quintic Bezier, equidistant control points, d_s by eq. 3.4 / 3.5 / 3.6 |
| bezier-opt | quintic Bezier minimising the integral of (dkappa/ds)^2 in the road (eq. 3.8) |
| spline-3-s<sigma>, spline-5-s<sigma> | cubic / quintic smoothing spline, RMS tolerance sigma [m] |
| mpc-q<Q>-r<R> | kinematic Ackermann MPC (eqs. 3.9, 3.10) with weights Q, R |

Spline tolerances: 0.05 m (about GNSS-grade breadcrumb noise: the spline follows the guide's
shape and drops its jitter) and 0.25 m (a stronger smoothing that may cut the guide by a
quarter metre RMS). MPC weights (per 2 m stage): Q/R from 10 (the steering-rate limit binds) to
0.01 (steering changes of < 0.01 rad per stage), measured on a follower 0.3 m off a 22 m arc:
mean lateral error 0.016, 0.020, 0.032, 0.050 m for (10, 1), (1, 1), (1, 10), (1, 100).
"""

from __future__ import annotations

from typing import Callable

from .base import Generator
from .bezier import ACCEL_RULE, COMBINED_RULE, SPEED_RULE, EquidistantBezier
from .bezier_opt import CurvatureOptimalBezier
from .mpc import KinematicMpc, MpcSettings
from .planner import GeneratorPlanner
from .raw import RawGuide
from .spline import SmoothingSpline, SplineSettings

SPLINE_SIGMAS = (0.05, 0.25)
"""Smoothing tolerances of the spline variants [m]."""
MPC_WEIGHTS = ((10.0, 1.0), (1.0, 1.0), (1.0, 10.0), (1.0, 100.0))
"""(Q, R) of the MPC variants."""


class UnknownGeneratorError(KeyError):
    """No generator is registered under that name."""

    def __str__(self) -> str:
        return self.args[0]


def _fmt(value: float) -> str:
    return f"{value:g}"


def _catalog() -> dict[str, Callable[[], Generator]]:
    out: dict[str, Callable[[], Generator]] = {"raw": RawGuide}
    for suffix, rule in (("v", SPEED_RULE), ("a", ACCEL_RULE), ("va", COMBINED_RULE)):
        name = f"bezier-eq-{suffix}"
        out[name] = lambda name=name, rule=rule: EquidistantBezier(name, rule)
    out["bezier-opt"] = CurvatureOptimalBezier
    for degree in (3, 5):
        for sigma in SPLINE_SIGMAS:
            name = f"spline-{degree}-s{_fmt(sigma)}"
            out[name] = lambda name=name, d=degree, s=sigma: SmoothingSpline(
                name, SplineSettings(degree=d, sigma=s)
            )
    for q, r in MPC_WEIGHTS:
        name = f"mpc-q{_fmt(q)}-r{_fmt(r)}"
        out[name] = lambda name=name, q=q, r=r: KinematicMpc(name, MpcSettings(q=q, r=r))
    return out


GENERATORS: dict[str, Callable[[], Generator]] = _catalog()
"""Factory of every generator variant, by name."""


def generator_names() -> list[str]:
    return list(GENERATORS)


def make_generator(name: str) -> Generator:
    """A new generator registered under `name`."""
    try:
        factory = GENERATORS[name]
    except KeyError:
        raise UnknownGeneratorError(
            f"unknown generator '{name}'; valid generators: {', '.join(GENERATORS)}"
        ) from None
    return factory()


def make_generator_planner(name: str, speed: float | None = None) -> GeneratorPlanner:
    """A `GeneratorPlanner` running a new `name` generator at `speed` [m/s] (None: the
    request's target speed)."""
    return GeneratorPlanner(make_generator(name), speed=speed)
