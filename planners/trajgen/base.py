"""What every EXP2 trajectory generator sees and returns (D4.2 section 3).

A generator turns the follower's state and a guide path (the leader's breadcrumbs, or the
reference centreline) into a geometric path of fixed length (the seed's 40 m) that starts at the
follower. Speed is not its business: every generator of the benchmark runs at the same speed
set-point, and :class:`planners.trajgen.planner.GeneratorPlanner` time-parameterises the path.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

TRAJECTORY_LENGTH = 40.0
"""Length of every generated path [m] (D4.2 3.1: "the length of every trajectory will be fixed
to 40 m")."""


@dataclass(frozen=True)
class FollowerState:
    """State of the follower vehicle's reference point, SI units."""

    x: float
    """Position x [m]."""
    y: float
    """Position y [m]."""
    heading: float
    """Direction of travel of the reference point [rad] (course: yaw plus slip angle)."""
    speed: float
    """Speed [m/s]."""
    a_lat: float = 0.0
    """Lateral acceleration [m/s^2], positive to the left (for eqs. 3.5 and 3.6)."""


def _float_array(value, name: str) -> np.ndarray:
    arr = np.array(value, dtype=np.float64, copy=True).reshape(-1)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Guide:
    """The path the follower is to follow, ordered in driving direction, starting at or behind
    the follower."""

    x: np.ndarray
    """Point x [m]."""
    y: np.ndarray
    """Point y [m]."""
    b_left: np.ndarray | None = None
    """Lateral room from each point to the left road edge [m]; None: unconstrained."""
    b_right: np.ndarray | None = None
    """Lateral room from each point to the right road edge [m]; None: unconstrained."""

    def __post_init__(self) -> None:
        x = _float_array(self.x, "x")
        y = _float_array(self.y, "y")
        if x.size != y.size:
            raise ValueError(f"Guide.y has {y.size} points, x has {x.size}")
        if x.size < 2:
            raise ValueError("a Guide needs at least 2 points")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("Guide.x / Guide.y hold non-finite values")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)
        for name in ("b_left", "b_right"):
            value = getattr(self, name)
            if value is None:
                continue
            arr = _float_array(value, name)
            if arr.size != x.size:
                raise ValueError(f"Guide.{name} has {arr.size} entries, x has {x.size}")
            object.__setattr__(self, name, arr)


@dataclass(frozen=True)
class GenerationInfo:
    """How the last `generate` call went."""

    status: Literal["ok", "fallback"] = "ok"
    """"fallback": the method failed and a simpler one produced the path."""
    message: str = ""
    """Solver return status or the reason for the fallback."""
    iterations: int = 0
    """Solver iterations (0 for closed-form generators)."""
    cost: float = math.nan
    """Objective value at the returned path (method-specific units), NaN if none."""
    extra: dict = field(default_factory=dict)


class Generator(ABC):
    """A geometric path generator. Subclasses implement `generate`; they may keep warm-start
    state between calls (forget it in `reset`)."""

    name: str = "generator"
    """Name in :data:`planners.trajgen.GENERATORS`, reported as the trajectory's planner_id."""

    last_info: GenerationInfo = GenerationInfo()
    """Outcome of the most recent `generate` call."""

    @abstractmethod
    def generate(
        self, state: FollowerState, guide: Guide, length: float = TRAJECTORY_LENGTH
    ) -> np.ndarray:
        """A path of about `length` [m] along `guide`, as an (M, 2) array of points [m] in
        driving order; the first point is the follower's position."""

    def reset(self) -> None:
        """Forget warm-start state."""
