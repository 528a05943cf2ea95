"""The recording's topics (docs/recording.md lists them with their schemas).

Everything spatial is in the net's frame, `FRAME` (x east, y north, metres, as SUMO's net
coordinates); timestamps are simulation time (nanoseconds from the run's t = 0).
"""

from __future__ import annotations

FRAME = "map"
"""The frame of every scene entity: the SUMO net's x/y."""
MAP = "/map"
"""SceneUpdate, once at t = 0: lane outlines, crossings, static objects."""
ROAD_USERS = "/scene/road_users"
"""SceneUpdate each step: every road user other than the egos (cubes, per class colour)."""
EGOS = "/scene/egos"
"""SceneUpdate each step: the egos' footprints (from their plants)."""
EVENTS = "/events"
"""Log: the run's events (depart, goal, fallback, collision, ...)."""
RUN_INFO = "/run"
"""JSON, once: scenario, seed, codec, projection, the egos and their planners."""


def ego_location(ego: str) -> str:
    """LocationFix of one ego, each step."""
    return f"/ego/{ego}/location"


def ego_planned_path(ego: str) -> str:
    """SceneUpdate: the trajectory the ego follows as a line strip, each time it changes."""
    return f"/ego/{ego}/planned_path"


def ego_reference(ego: str) -> str:
    """SceneUpdate: the request's reference window (centre line and corridor) as line strips."""
    return f"/ego/{ego}/reference_window"


def plan_request(ego: str) -> str:
    """PlanRequest in the JSON codec (docs/schemas/plan_request.schema.json)."""
    return f"/ego/{ego}/plan_request"


def trajectory(ego: str) -> str:
    """The planner's Trajectory in the JSON codec (docs/schemas/trajectory.schema.json)."""
    return f"/ego/{ego}/trajectory"


def v2x(kind: str, station: int) -> str:
    """A decoded V2X message (JSON codec, docs/schemas/KIND.schema.json) of one station."""
    return f"/v2x/{kind}/{station}"
