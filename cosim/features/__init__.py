"""The registry of experiment plug-ins (`cosim.features.base.Feature`).

A new experiment is one folder `cosim/features/<name>/` whose `__init__.py` defines its Feature
subclass, plus one line in `_FEATURES` below.
"""

from __future__ import annotations

from .base import EgoView, Feature, FeatureContext, ZenohContext
from .evasion import EvasionFeature
from .platoon import PlatoonFeature
from .roadworks import RoadworksFeature
from .vru import VruFeature

_FEATURES: tuple[type[Feature], ...] = (
    VruFeature,  # EXP1
    PlatoonFeature,  # EXP2
    RoadworksFeature,  # EXP4
    EvasionFeature,  # EXP8
)

FEATURES: dict[str, type[Feature]] = {f.name: f for f in _FEATURES}
"""Every registered feature by its table name."""


def feature_names() -> list[str]:
    return list(FEATURES)


def experiment_labels() -> dict[str, str]:
    """{experiment label: feature name}."""
    return {f.experiment: f.name for f in _FEATURES if f.experiment}


__all__ = ["FEATURES", "EgoView", "Feature", "FeatureContext", "ZenohContext", "feature_names"]
