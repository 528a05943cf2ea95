"""EXP2 trajectory generators (D4.2 section 3): geometric paths of fixed length (40 m) from the
follower's state along a guide path, and a `Planner` that runs any of them at a constant speed.

    from planners.trajgen import GENERATORS, make_generator_planner
    planner = make_generator_planner("bezier-opt")
    trajectory = planner.plan(request)

Modules: `base` (FollowerState, Guide, Generator), `guide` (polyline frame), `bezier` (curve
math, equidistant generators), `bezier_opt` (curvature-optimised), `spline`, `mpc`, `raw`,
`planner` (GeneratorPlanner), `catalog` (names).
"""

from .base import TRAJECTORY_LENGTH, FollowerState, GenerationInfo, Generator, Guide
from .bezier import (
    ACCEL_RULE,
    COMBINED_RULE,
    SPEED_RULE,
    EquidistantBezier,
    EquidistantSettings,
    bernstein,
    bezier,
    bezier_curvature,
    bezier_curvature_rate,
    bezier_derivative,
    curvature_rate_cost,
)
from .bezier_opt import BezierOptSettings, CurvatureOptimalBezier
from .catalog import (
    GENERATORS,
    MPC_WEIGHTS,
    SPLINE_SIGMAS,
    UnknownGeneratorError,
    generator_names,
    make_generator,
    make_generator_planner,
)
from .mpc import KinematicMpc, MpcSettings
from .planner import GeneratorPlanner, TimingSettings, reference_guide
from .raw import RawGuide
from .spline import SmoothingSpline, SplineSettings

__all__ = [
    "ACCEL_RULE",
    "BezierOptSettings",
    "COMBINED_RULE",
    "CurvatureOptimalBezier",
    "EquidistantBezier",
    "EquidistantSettings",
    "FollowerState",
    "GENERATORS",
    "GenerationInfo",
    "Generator",
    "GeneratorPlanner",
    "Guide",
    "KinematicMpc",
    "MPC_WEIGHTS",
    "MpcSettings",
    "RawGuide",
    "SPEED_RULE",
    "SPLINE_SIGMAS",
    "SmoothingSpline",
    "SplineSettings",
    "TRAJECTORY_LENGTH",
    "TimingSettings",
    "UnknownGeneratorError",
    "bernstein",
    "bezier",
    "bezier_curvature",
    "bezier_curvature_rate",
    "bezier_derivative",
    "curvature_rate_cost",
    "generator_names",
    "make_generator",
    "make_generator_planner",
    "reference_guide",
]
