"""SUMO scenario data: one folder per scenario.

Each folder holds the plain-XML network sources (``<short>.nod.xml``, ``<short>.edg.xml``,
optionally ``<short>.con.xml``), the netconvert configuration ``<short>.netccfg``, the generated
``<short>.net.xml`` (committed; rebuild with :func:`cosim.nets.rebuild_nets`), SUMO route and
additional files, and ``scenario.toml``, which names all of them and the ego vehicles.

Coordinates are metres in the network frame (netconvert runs with
``offset.disable-normalization``, so the source coordinates are the network coordinates), and
traffic is right-hand.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["SCENARIO_ROOT", "SCENARIO_FILE", "scenario_names", "scenario_dir"]

SCENARIO_ROOT: Path = Path(__file__).resolve().parent
"""Folder holding one sub-folder per scenario."""

SCENARIO_FILE = "scenario.toml"
"""Name of the file that marks a folder as a scenario and describes it."""


def scenario_names() -> list[str]:
    """Names of the scenarios: the sorted names of the folders under
    :data:`SCENARIO_ROOT` that hold a ``scenario.toml``."""
    return sorted(
        p.name for p in SCENARIO_ROOT.iterdir() if p.is_dir() and (p / SCENARIO_FILE).is_file()
    )


def scenario_dir(name: str) -> Path:
    """Folder of scenario ``name`` (``SCENARIO_ROOT / name``).

    Not checked for existence (the scenario loader reports unknown names); ``name`` must be a
    single folder name, else :class:`ValueError`.
    """
    if not name or name in (".", "..") or Path(name).name != name:
        raise ValueError(f"not a scenario name: {name!r}")
    return SCENARIO_ROOT / name
