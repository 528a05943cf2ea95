"""`raw`: the guide itself from the follower's projection on (the benchmark's baseline: the
leader's breadcrumb path, unsmoothed)."""

from __future__ import annotations

import numpy as np

from .base import TRAJECTORY_LENGTH, FollowerState, GenerationInfo, Generator, Guide
from .guide import GuideFrame

MIN_GAP = 0.2
"""Guide points closer than this ahead of the follower's projection are skipped [m]."""


class RawGuide(Generator):
    """The follower's position, then the guide's own points out to `length` metres of guide arc
    beyond the follower's projection (the last point interpolated; straight beyond the guide's
    end). A follower off the guide joins it at the next guide point."""

    def __init__(self, name: str = "raw") -> None:
        self.name = name
        self.last_info = GenerationInfo()

    def generate(
        self, state: FollowerState, guide: Guide, length: float = TRAJECTORY_LENGTH
    ) -> np.ndarray:
        frame = GuideFrame(guide)
        s0, _ = frame.project_point(state.x, state.y)
        s1 = s0 + length
        inner = (frame.s > s0 + MIN_GAP) & (frame.s < s1 - MIN_GAP)
        x1, y1 = frame.point(s1)
        return np.concatenate(
            ([[state.x, state.y]], np.column_stack((frame.x[inner], frame.y[inner])), [[x1, y1]])
        )
