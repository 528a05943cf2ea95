"""`cosim tune ca-mpc`: the CLI of `tune`."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("tune", help="tune planner weights (Optuna TPE)")
    t = p.add_subparsers(dest="tune_command", required=True, metavar="PLANNER")
    q = t.add_parser(
        "ca-mpc",
        help="tune the CA-MPC weights on urban-vru variants",
        description="Optuna (TPE) over the CA-MPC weights against safety, comfort and "
        "time on seeded urban-vru variants around the zebra; writes the best "
        "weights as a weights file (planner option weights_file).",
    )
    q.add_argument(
        "--trials", type=int, default=20, metavar="N", help="Optuna trials (default: 20)"
    )
    q.add_argument(
        "--variants",
        type=int,
        default=4,
        metavar="N",
        help="urban-vru variants per trial (default: 4)",
    )
    q.add_argument(
        "--seed", type=int, default=0, metavar="N", help="variants' and sampler's seed (default: 0)"
    )
    q.add_argument(
        "--drive-time",
        type=float,
        default=5.0,
        metavar="S",
        help="simulated driving per variant [s] (default: 5)",
    )
    q.add_argument(
        "--out",
        default="ca-mpc-weights.toml",
        metavar="FILE",
        help="weights file to write (default: ca-mpc-weights.toml)",
    )
    q.set_defaults(func=_cmd_tune_ca_mpc)


def _cmd_tune_ca_mpc(args: argparse.Namespace) -> int:
    from .tune import tune_ca_mpc

    def progress(n: int, value: float) -> None:
        print(f"trial {n}: objective {value:.4f}", flush=True)

    res = tune_ca_mpc(
        Path(args.out),
        trials=args.trials,
        variants=args.variants,
        seed=args.seed,
        drive_time=args.drive_time,
        progress=progress,
    )
    print(
        f"best objective {res.best_value:.4f} (Table 1: {res.trials[0][1]:.4f}); weights written to {res.path}"
    )
    return 0
