"""`cosim`: the command line. A thin layer over typed functions; the only place that turns
library errors into one-line messages and exit codes."""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from hdmap.errors import MapError
from planners.registry import UnknownPlannerError

from .errors import CosimError, ScenarioError

EXIT_ERROR = 2


def _cmd_scenarios(args) -> int:
    from sumo_nets import scenario_names

    from .scenario import load_scenario

    names = scenario_names()
    width = max(len(n) for n in names)
    for name in names:
        scen = load_scenario(name)
        print(f"{name.ljust(width)}  {scen.info.description}")
    return 0


def _route_edges(text: str) -> tuple[str, ...]:
    """`--route`: comma-separated edge ids, or a SUMO route file whose first route is used."""
    p = Path(text)
    if text.endswith(".xml") or p.is_file():
        if not p.is_file():
            raise ScenarioError(f"route file '{p}' does not exist")
        try:
            root = ET.parse(p).getroot()
        except ET.ParseError as exc:
            raise ScenarioError(f"route file '{p}' does not parse: {exc}") from None
        for el in root.iter("route"):
            if el.get("edges"):
                return tuple(el.get("edges").split())
        raise ScenarioError(f"route file '{p}' holds no <route edges=...>")
    edges = tuple(e.strip() for e in text.split(",") if e.strip())
    if not edges:
        raise ScenarioError("--route needs at least one edge id")
    return edges


def _cmd_run(args) -> int:
    from tqdm import tqdm

    from .metrics import summary_table
    from .runner import run_scenario
    from .scenario import custom_scenario, load_scenario

    if args.net is not None:
        if args.route is None:
            raise ScenarioError("--net needs --route EDGE,EDGE,... (or a route file)")
        scen = custom_scenario(Path(args.net), _route_edges(args.route), tuple(args.traffic or ()),
                               duration=args.duration or 60.0, seed=args.seed or 42,
                               target_speed=args.target_speed)
    else:
        if args.scenario is None:
            raise ScenarioError("give a SCENARIO (see `cosim scenarios`) or --net with --route")
        scen = load_scenario(args.scenario).with_overrides(duration=args.duration, seed=args.seed)
    bars: list = []

    def progress(t: float) -> None:
        # made on the first tick, once SUMO runs, so that a failed start prints only its error
        if not bars:
            bars.append(tqdm(total=round(scen.info.duration, 2), unit="sim s", desc=scen.name,
                             bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} "
                                        "sim s [{elapsed}<{remaining}]", disable=args.quiet))
        bars[0].update(round(t, 2) - bars[0].n)

    try:
        run_dir, _, metrics = run_scenario(scen, Path(args.out), gui=args.gui, progress=progress)
    finally:
        if bars:
            bars[0].close()
    print(summary_table(metrics))
    print(f"run directory: {run_dir}")
    return 0


def _cmd_nets_rebuild(args) -> int:
    from .nets import rebuild_nets

    for path in rebuild_nets(args.names or None):
        print(f"rebuilt {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cosim", description="SUMO co-simulation for automated-vehicle motion planning "
                                  "(EVENTS D4.2 experiments).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=_cmd_scenarios)

    p = sub.add_parser("run", help="run a scenario and write a run directory",
                       description="Run a scenario to its end (or --duration) and write "
                                   "OUT/<scenario>-<timestamp>/ with log.parquet, metrics.json, "
                                   "plot.png and settings.json.")
    p.add_argument("scenario", nargs="?", metavar="SCENARIO",
                   help="built-in scenario name (see `cosim scenarios`) or a folder with a scenario.toml")
    p.add_argument("--duration", type=float, metavar="S", help="simulated time [s] (default: the scenario's)")
    p.add_argument("--seed", type=int, metavar="N", help="SUMO and random seed (default: the scenario's)")
    p.add_argument("--out", default="runs", metavar="DIR", help="parent of the run directory (default: runs)")
    p.add_argument("--gui", action="store_true", help="show the run in sumo-gui (needs a display)")
    p.add_argument("--net", metavar="PATH", help="run one ego on your own SUMO network instead of a scenario")
    p.add_argument("--route", metavar="EDGES", help="with --net: the ego's route as EDGE,EDGE,... or a route file")
    p.add_argument("--traffic", action="append", metavar="FILE",
                   help="with --net: a SUMO route file with the network's own traffic (repeatable)")
    p.add_argument("--target-speed", type=float, default=8.3, metavar="M/S",
                   help="with --net: the ego's cruise speed [m/s] (default: 8.3)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("nets", help="SUMO network sources")
    nets = p.add_subparsers(dest="nets_command", required=True, metavar="NETS_COMMAND")
    q = nets.add_parser("rebuild", help="regenerate the scenario nets with netconvert")
    q.add_argument("names", nargs="*", metavar="SCENARIO", help="scenarios to rebuild (default: all)")
    q.set_defaults(func=_cmd_nets_rebuild)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (CosimError, MapError, UnknownPlannerError) as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
