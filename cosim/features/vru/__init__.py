"""EXP1 (D4.2 section 2): an automated car among vulnerable road users in an urban street.

The `[vru]` table turns the feature on. Its metrics (`metrics`, under `run.vru.<ego>`) are the
seed's section 2.4 figures: safety (collisions, smallest clearance to a VRU), time efficiency
(time to pass the closest encounter), comfort (accelerations and jerks while moving), the
corridor kept, behaviour at the zebra (where the car stood, against the stripes) and planner
compute. Its variant keys (`variants`): `zebra_lead_time` places the ego before a zebra of its
route, `step_out_time` adds a walker who steps out onto a crossing of it; `cosim tune ca-mpc` (`tune`) tunes the CA-MPC weights on urban-vru's `[spaces.zebra]`.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...batch.space import KeySpec
from ..base import Feature


@dataclass(frozen=True)
class VruSettings:
    """The `[vru]` table."""

    pass_before: float = 30.0
    """time_to_pass starts this far before the closest VRU encounter [m] ..."""
    pass_after: float = 10.0
    """... and ends this far after it [m]."""
    zebra: int = 0
    """The crossing of the ego's route that `zebra_lead_time` refers to (0: the first)."""
    stop_zone: float = 15.0
    """A stand within this distance before a crossing's near edge is a stop at that crossing [m]."""
    step_out_zebra: int = 1
    """The crossing of the ego's route where the walker of `step_out_time` steps out (1: the
    second; urban-vru's east arm, which no other walker uses)."""

    def __post_init__(self) -> None:
        if self.pass_before < 0.0 or self.pass_after < 0.0 or self.stop_zone < 0.0:
            raise ValueError("pass_before, pass_after and stop_zone must be >= 0 m")
        if self.zebra < 0 or self.step_out_zebra < 0:
            raise ValueError(f"zebra and step_out_zebra must be >= 0, got {self.zebra}")


class VruFeature(Feature):
    name = "vru"
    experiment = "EXP1"
    title = "safety, time to pass and zebra behaviour among pedestrians and cyclists"
    Settings = VruSettings
    metric_units = {
        "collisions": "-",
        "min_dist_vru": "m",
        "time_to_pass": "s",
        "a_lon_max": "m/s^2",
        "a_lat_max": "m/s^2",
        "jerk_lon_max": "m/s^3",
        "jerk_lat_max": "m/s^3",
        "boundary_violations": "steps",
        "boundary_excess_max": "m",
        "zebra_stops": "-",
        "stripe_stand_steps": "steps",
        "stop_margin_min": "m",
        "cycles": "-",
        "solved_in_period": "-",
        "solve_time_p50": "s",
        "solve_time_p99": "s",
        "solve_time_max": "s",
        "failed_cycles": "-",
        "solver_status": "cycles per solver status",
        "homotopy_chosen": "cycles per homotopy class chosen",
        "min_dist_vru_moving": "m",
        "emergency_moving": "cycles",
        "emergency_standing": "cycles",
        "hold_cycles": "cycles",
        "solver_time_p50": "s",
        "solver_time_p99": "s",
    }
    wall_clock_metrics = frozenset(
        {
            "solved_in_period",
            "solve_time_p50",
            "solve_time_p99",
            "solve_time_max",
            "solver_status",
            "homotopy_chosen",
            "failed_cycles",
            "solver_time_p50",
            "solver_time_p99",
        }
    )
    batch_columns = {
        "collisions": "ego collisions [-]",
        "min_dist_vru": "smallest clearance to a pedestrian or cyclist [m]",
        "time_to_pass": "time over the closest VRU encounter [s]",
        "stripe_stand_steps": "steps the ego stood with its front past a zebra's near edge [-]",
        "stop_margin_min": "smallest front-bumper distance to a zebra's near edge at a stop [m]",
        "boundary_violations": "steps with the footprint outside the corridor [-]",
        "min_dist_vru_moving": "smallest clearance to a VRU while the ego moved [m]",
        "emergency_moving": "planner cycles of emergency braking while the ego moved [-]",
        "emergency_standing": "planner cycles of emergency braking while the ego stood [-]",
    }
    variant_keys = {
        "zebra_lead_time": KeySpec(
            "s",
            0.0,
            60.0,
            "each ego departs this long (at its departure speed) before a zebra of its route",
        ),
        "step_out_time": KeySpec(
            "s",
            0.0,
            3600.0,
            "a pedestrian steps onto a crossing of the ego's route without pausing at this time",
        ),
    }

    smaller_is_worse = frozenset({"min_dist_vru", "stop_margin_min", "min_dist_vru_moving"})

    @classmethod
    def add_commands(cls, commands, bench) -> None:
        from .cli import add_parser

        add_parser(commands)

    @classmethod
    def check_variant(cls, scenario, space) -> None:
        if "zebra_lead_time" in space.keys:
            from .variants import zebra_s

            for e in scenario.egos:
                zebra_s(scenario, e.route, scenario.feature("vru").zebra)
        if "step_out_time" in space.keys:
            from .variants import _crossing_arms

            for e in scenario.egos:
                _crossing_arms(
                    str(scenario.net_file), tuple(e.route), scenario.feature("vru").step_out_zebra
                )

    @classmethod
    def apply_variant(cls, scenario, params, workdir):
        from .variants import apply_step_out, apply_zebra_lead

        if "zebra_lead_time" in params:
            scenario = apply_zebra_lead(
                scenario, float(params["zebra_lead_time"]), scenario.feature("vru").zebra
            )
        if "step_out_time" in params:
            scenario = apply_step_out(
                scenario,
                float(params["step_out_time"]),
                scenario.feature("vru").step_out_zebra,
                workdir,
            )
        return scenario

    def metrics(self, result, egos) -> dict:
        from .metrics import vru_metrics

        return vru_metrics(result, self.settings)
