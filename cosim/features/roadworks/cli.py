"""`cosim run` options of the EXP4 roadworks stack (scenarios with a [roadworks] table)."""

from __future__ import annotations

import argparse


def add_run_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("EXP4 roadworks (scenarios with a [roadworks] table)")
    g.add_argument(
        "--no-perception",
        action="store_true",
        help="switch the camera + GPS bollard perception off (map updates from DENMs only)",
    )
    g.add_argument(
        "--no-denm-map",
        action="store_true",
        help="do not update the map from roadworks DENMs (camera only)",
    )


def run_overrides(args) -> dict:
    """Fields of `RoadworksSettings` that the options override (only those given)."""
    out = {}
    if getattr(args, "no_perception", False):
        out["perception"] = False
    if getattr(args, "no_denm_map", False):
        out["denm"] = False
    return out
