"""EXP8 (D4.2 section 5): an evasive manoeuvre on a wet road when a pedestrian steps out.

The `[evasion]` table turns the feature on. Its metrics (`metrics.evasion_metrics`, under
`run.evasion.<ego>`) are the seed's: collision, clearance to the pedestrian, lateral
acceleration against mu g and the peak friction use, sideslip and yaw rate, road departure
against the carriageway read from the net, and the planner's solve times. Its variant key
`step_out_gap_share` (`variants`) times the ego so that braking alone cannot stop.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...batch.space import KeySpec
from ..base import Feature
from .metrics import DEPARTURE_TOLERANCE


@dataclass(frozen=True)
class EvasionSettings:
    """The `[evasion]` table."""

    departure_tolerance: float = DEPARTURE_TOLERANCE
    """A footprint corner this far off the carriageway [m] or less is no road departure."""
    person: str = "PED"
    """The SUMO person who steps out (for `step_out_gap_share`)."""
    step_out_lead: float = 2.5
    """With `step_out_gap_share`: the ego departs this long before the step-out [s] ..."""
    step_out_after: float = 4.0
    """... and the run ends this long after it [s]."""
    step_out_horizon: float = 60.0
    """The step-out is looked for in this much simulated time [s]."""

    def __post_init__(self) -> None:
        if self.departure_tolerance < 0.0:
            raise ValueError("departure_tolerance must be >= 0 m")
        if not (self.step_out_lead > 0.0 and self.step_out_after > 0.0):
            raise ValueError("step_out_lead and step_out_after must be > 0 s")


class EvasionFeature(Feature):
    name = "evasion"
    experiment = "EXP8"
    title = "evasion on a low-friction road: road departure, friction use, sideslip"
    Settings = EvasionSettings
    metric_units = {
        "friction": "-",
        "collisions": "-",
        "min_dist_vru": "m",
        "a_lat_max": "m/s^2",
        "a_lat_max_over_mu_g": "-",
        "friction_use_max": "-",
        "sideslip_max": "rad",
        "yaw_rate_max": "rad/s",
        "road_departure_max": "m",
        "road_departure": "-",
        "solve_time_median": "s",
        "solve_time_p99": "s",
        "solve_time_max": "s",
        "solves": "-",
    }
    wall_clock_metrics = frozenset({"solve_time_median", "solve_time_p99", "solve_time_max"})
    batch_columns = {
        "collisions": "ego collisions [-]",
        "min_dist_vru": "smallest clearance to the pedestrian [m]",
        "road_departure_max": "largest distance of a footprint corner off the carriageway [m]",
        "friction_use_max": "peak sqrt(a_lon^2 + a_lat^2) / (mu g) [-]",
        "a_lat_max_over_mu_g": "peak |a_lat| / (mu g) [-]",
        "sideslip_max": "largest sideslip angle [rad]",
    }
    variant_keys = {
        "step_out_gap_share": KeySpec(
            "-",
            0.0,
            1.0,
            "gap to the pedestrian's line at its step-out, as a share of the stopping distance",
            lo_open=True,
        ),
    }

    smaller_is_worse = frozenset({"min_dist_vru"})

    @classmethod
    def apply_variant(cls, scenario, params, workdir):
        if "step_out_gap_share" not in params:
            return scenario
        from .variants import apply_step_out

        return apply_step_out(
            scenario, float(params["step_out_gap_share"]), scenario.feature("evasion")
        )

    def metrics(self, result, egos) -> dict:
        from .metrics import evasion_metrics

        return evasion_metrics(result, egos, self.settings.departure_tolerance)
