"""Background traffic for a bare network, generated with SUMO's own tools from the wheel:
`randomTrips.py` (seeded trips at a fixed period) routed by `duarouter`, a share of the cars
made V2X stations (vType param v2x="true", read by `cosim.world`), and pedestrians' person
trips where the net has sidewalks. A pure function of (net, seed, period, end, share)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from .routes import RouteInputError

CONNECTED_TYPE, PLAIN_TYPE = "cosim_connected", "cosim_car"
"""vType ids of the generated cars with and without V2X."""

KEEP_CLEAR_S = 10.0
"""No generated car departs from the ego's first edge in the first 10 s of a run."""


class TrafficGenerationError(RouteInputError):
    """randomTrips.py or duarouter failed or is missing (one line with the tool's first error)."""


@dataclass(frozen=True)
class TrafficRecipe:
    """How the background traffic of a run was generated (stored in settings.json)."""

    period: float
    """Mean time between two car departures [s] (randomTrips `--period`)."""
    seed: int
    """randomTrips and duarouter `--seed`; the V2X draw's seed too."""
    end: float
    """Last departure [s]."""
    connected_share: float
    """Share of the cars whose vType carries v2x="true" [0..1]."""
    pedestrian_period: float | None
    """Time between two person trips [s]; None: no pedestrians (no sidewalks)."""
    keep_clear: tuple[str, ...] = ()
    """Edges no car departs from before `keep_clear_until` [s]."""
    keep_clear_until: float = KEEP_CLEAR_S


def _sumo_home() -> Path:
    import sumo

    return Path(sumo.SUMO_HOME)


def _run(cmd: list[str], what: str, cwd: Path) -> None:
    env = dict(os.environ, SUMO_HOME=str(_sumo_home()))
    try:
        proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise TrafficGenerationError(f"{what} did not run: {exc}") from None
    if proc.returncode != 0:
        lines = [ln for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
        err = next((ln for ln in lines if "rror" in ln), lines[-1] if lines else "no output")
        raise TrafficGenerationError(f"{what} failed (exit {proc.returncode}): {err.strip()}")


def _count(net: Any, vclass: str) -> int:
    return sum(
        1
        for e in net.getEdges()
        if e.getFunction() == "" and any(ln.allows(vclass) for ln in e.getLanes())
    )


def _sidewalks(net: Any) -> int:
    """Edges with a pedestrian-only lane next to a car lane, or footpaths."""
    return sum(
        1
        for e in net.getEdges()
        if e.getFunction() == ""
        and any(ln.allows("pedestrian") and not ln.allows("passenger") for ln in e.getLanes())
    )


def _vtypes(path: Path, share: float, seed: int) -> None:
    root = ET.Element("additional")
    dist = ET.SubElement(root, "vTypeDistribution", id="cosim_traffic")
    for vid, prob, v2x in ((CONNECTED_TYPE, share, "true"), (PLAIN_TYPE, 1.0 - share, "false")):
        if prob <= 0.0:
            continue
        vt = ET.SubElement(dist, "vType", id=vid, vClass="passenger", probability=f"{prob:.6g}")
        ET.SubElement(vt, "param", key="v2x", value=v2x)
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="unicode", xml_declaration=True)


def generate_traffic(
    net_file: Path,
    net: Any,
    folder: Path,
    *,
    period: float,
    seed: int,
    end: float,
    connected_share: float = 0.0,
    keep_clear: tuple[str, ...] = (),
    keep_clear_until: float = KEEP_CLEAR_S,
) -> tuple[tuple[Path, ...], TrafficRecipe]:
    """Write `vtypes.add.xml`, `trips.trips.xml`, `traffic.rou.xml` (and `persons.rou.xml`
    where the net has sidewalks) into `folder` and return the route files SUMO loads, in load
    order, with the recipe.

    :param net_file: the .net.xml(.gz) the tools read
    :param net: the same net read by sumolib (for the permission checks)
    :param period: mean time between car departures [s], > 0
    :param seed: the tools' seed
    :param end: last departure [s]
    :param connected_share: share of V2X-connected cars [0..1]
    :param keep_clear: edges (the ego's first) no generated car departs from before
        `keep_clear_until` [s]: a car inserted where the ego enters would overlap it
    :raises RouteInputError: a bad option or a net without passenger edges
    :raises TrafficGenerationError: a tool failed
    """
    # the tools run in `folder`: every path they get must not be relative to this process's cwd
    net_file, folder = Path(net_file).resolve(), Path(folder).resolve()
    if not (math.isfinite(period) and period > 0):
        raise RouteInputError(f"--traffic-period must be > 0 s, got {period}")
    if not 0.0 <= connected_share <= 1.0:
        raise RouteInputError(f"--connected-share must be in [0, 1], got {connected_share}")
    if _count(net, "passenger") == 0:
        raise RouteInputError(
            f"--traffic-period: net '{net_file.name}' has no edge that passenger cars may use"
        )
    folder.mkdir(parents=True, exist_ok=True)
    tools, binary = _sumo_home() / "tools", _sumo_home() / "bin" / "duarouter"
    vtypes, trips, routes = (
        folder / "vtypes.add.xml",
        folder / "trips.trips.xml",
        folder / "traffic.rou.xml",
    )
    _vtypes(vtypes, connected_share, seed)
    _run(
        [
            sys.executable,
            str(tools / "randomTrips.py"),
            "-n",
            str(net_file),
            "-o",
            str(trips),
            "--seed",
            str(seed),
            "--begin",
            "0",
            "--end",
            f"{end:g}",
            "--period",
            f"{period:g}",
            "--vclass",
            "passenger",
            "--validate",
            "--prefix",
            "bg",
            "--trip-attributes",
            'type="cosim_traffic" departLane="best" departSpeed="max"',
        ],
        "randomTrips.py",
        folder,
    )
    _drop_trips(trips, set(keep_clear), keep_clear_until)
    _run(
        [
            str(binary),
            "-n",
            str(net_file),
            "--route-files",
            str(trips),
            "--additional-files",
            str(vtypes),
            "-o",
            str(routes),
            "--seed",
            str(seed),
            "--ignore-errors",
            "--no-step-log",
            "--no-warnings",
        ],
        "duarouter",
        folder,
    )
    files = [routes]  # duarouter copies the vTypes it used into its output
    ped_period = None
    if _sidewalks(net) > 0:
        ped_period = 2.0 * period
        persons = folder / "persons.rou.xml"
        _run(
            [
                sys.executable,
                str(tools / "randomTrips.py"),
                "-n",
                str(net_file),
                "-o",
                str(persons),
                "--seed",
                str(seed + 1),
                "--begin",
                "0",
                "--end",
                f"{end:g}",
                "--period",
                f"{ped_period:g}",
                "--pedestrians",
                "--prefix",
                "ped",
            ],
            "randomTrips.py --pedestrians",
            folder,
        )
        files.append(persons)
    recipe = TrafficRecipe(
        period, seed, end, connected_share, ped_period, tuple(keep_clear), keep_clear_until
    )
    return tuple(files), recipe


def _drop_trips(path: Path, edges: set[str], until: float) -> None:
    """Remove the trips that depart from `edges` before `until` [s] (in place)."""
    if not edges:
        return
    tree = ET.parse(path)
    root = tree.getroot()
    for trip in list(root.iter("trip")):
        if trip.get("from") in edges and float(trip.get("depart", "0")) < until:
            root.remove(trip)
    tree.write(path, encoding="unicode", xml_declaration=True)


def recipe_dict(recipe: TrafficRecipe) -> dict:
    """The recipe as a plain dict (settings.json)."""
    return asdict(recipe)
