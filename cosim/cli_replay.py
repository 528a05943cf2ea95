"""`cosim replay RUN_DIR`: re-drive a planner open loop on a run's recorded PlanRequests and
compare its trajectories with the recorded ones. The work is in `cosim.replay`. Exit status 0,
or 2 (cli.EXIT_ERROR) on bad input (no recording, an unknown planner or option) with nothing
written."""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def _options(items) -> dict:
    from .errors import CosimError

    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise CosimError(f"--planner-option takes KEY=VALUE, got '{item}'")
        out[key.strip()] = value.strip()  # text, typed by the planner's settings fields
    return out


def cmd_replay(args) -> int:
    from .replay import replay_run

    res = replay_run(
        Path(args.run_dir),
        planner=args.planner,
        options=_options(args.planner_option),
        egos=args.ego,
    )
    fmt = lambda v, unit: "-" if v is None or not math.isfinite(v) else f"{v:.3g} {unit}"
    for ego, s in res.summary().items():
        opts = ", ".join(f"{k}={v}" for k, v in s["options"].items()) or "no options"
        print(
            f"{ego}: {s['planner']} ({opts}): {s['identical']} of {s['cycles']} cycles identical; "
            f"max position diff {fmt(s['pos_max'], 'm')}, max speed diff "
            f"{fmt(s['speed_max'], 'm/s')}; median solve time recorded "
            f"{fmt(s['solve_time_recorded_median'], 's')}, replayed "
            f"{fmt(s['solve_time_replayed_median'], 's')}"
            + (f"; {s['errors']} planner errors" if s["errors"] else "")
        )
    print(f"replay: {res.out}")
    return 0


def add_parser(sub) -> None:
    p: argparse.ArgumentParser = sub.add_parser(
        "replay",
        help="re-drive a planner on a run's recorded requests and diff its trajectories",
        description="Read RUN_DIR/run.mcap, give each ego's recorded PlanRequests in order to a "
        "fresh planner (the run's own, or --planner), and write RUN_DIR/replay/PLANNER/ with "
        "diff.csv (per cycle: identical, position and speed differences over the horizon, solve "
        "times), summary.json and trajectories.mcap (recorded and replayed side by side).",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory with a run.mcap")
    p.add_argument("--planner", metavar="NAME", help="planner to replay (default: the run's)")
    p.add_argument(
        "--planner-option",
        action="append",
        metavar="K=V",
        help="a planner setting (repeatable; on top of the run's options when the planner is "
        "the run's; see `cosim planners`)",
    )
    p.add_argument("--ego", action="append", metavar="ID", help="replay only this ego (repeatable)")
    p.set_defaults(func=cmd_replay)
