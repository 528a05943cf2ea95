"""Typed errors of the planners package. Library code raises these; only the CLI prints them
(one line, exit code 2: `cosim.cli.main` catches `PlannerError`)."""

from __future__ import annotations


class PlannerError(Exception):
    """Base class of every error a planner raises on bad input (a name, an option, a file)."""


class UnknownPlannerError(PlannerError):
    """No planner is registered under that name."""


class PlannerOptionError(PlannerError, ValueError):
    """A planner option of the wrong type, out of its choices or range, or a settings file an
    option names that cannot be read. The message is one line naming the planner and option."""


class UnknownOptionError(PlannerOptionError, UnknownPlannerError):
    """The planner has no option of that name (the message lists the ones it has).

    Also an `UnknownPlannerError`, since callers that wrap an unknown option into their own
    error with a location (`cosim.scenario`: the scenario file and ego) catch that one."""
