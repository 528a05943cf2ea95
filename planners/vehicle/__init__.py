"""EXP8 vehicle models (D4.2 section 5.3): the extended Fiala tyre, the dynamic and kinematic
single-track models in the same nine states, and their blend, as CasADi functions shared by the
MPCC planner and the co-simulator's dynamic plant."""

from .params import SingleTrackParams, TyreParams
from .single_track import INPUT_NAMES, STATE_NAMES, SingleTrackModel, blend_weight
from .tyre import combined_stiffness, cornering_stiffness, fiala_lateral_force

__all__ = [
    "SingleTrackParams",
    "TyreParams",
    "SingleTrackModel",
    "STATE_NAMES",
    "INPUT_NAMES",
    "blend_weight",
    "fiala_lateral_force",
    "cornering_stiffness",
    "combined_stiffness",
]
