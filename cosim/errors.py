"""Typed errors of the co-simulator. Library code raises these; only the CLI prints them."""


class CosimError(Exception):
    """Base class of every error the co-simulator raises on bad input or a failed run."""


class ScenarioError(CosimError):
    """A scenario is unknown, or its `scenario.toml` is malformed or holds an unknown key."""


class NetBuildError(CosimError):
    """`netconvert` failed or is missing while rebuilding the scenario networks."""


class SimulationError(CosimError):
    """SUMO refused to start or failed while stepping."""


class DisplayError(CosimError):
    """`--gui` was asked for but no display is available."""
