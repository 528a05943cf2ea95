"""EXP8 vehicle models (D4.2 section 5.3): the extended Fiala tyre, the dynamic and kinematic
single-track models in the same nine states, and their blend, as CasADi functions shared by the
MPCC planner and the co-simulator's dynamic plant; and the vehicle footprint (`footprint`).

The names below are imported on first use (PEP 562), so that `params` (gravity `G`, the
parameter dataclasses) and `footprint` load without CasADi.
"""

from __future__ import annotations

import importlib
from typing import Any

_HOMES = {
    "SingleTrackParams": "params",
    "TyreParams": "params",
    "SingleTrackModel": "single_track",
    "STATE_NAMES": "single_track",
    "INPUT_NAMES": "single_track",
    "blend_weight": "single_track",
    "fiala_lateral_force": "tyre",
    "cornering_stiffness": "tyre",
    "combined_stiffness": "tyre",
}

__all__ = list(_HOMES)


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    globals()[name] = value
    return value
