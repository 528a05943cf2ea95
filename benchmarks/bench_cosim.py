"""Co-simulation cost against bare SUMO (issue: target <= 1.5x).

Runs `roundabout-platoon` twice in this process, each for the same simulated time:

1. bare libsumo stepping the scenario's network and routes, the egos inserted as ordinary SUMO
   vehicles on their routes (same traffic, no external control, no snapshots);
2. the co-simulation with lane-follow egos (plant, PID, planner, recorder, clearances), without
   writing the run directory.

Prints simulated seconds per wall second for both and their ratio. Usage:

    python benchmarks/bench_cosim.py [--duration 60] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import libsumo

from cosim.loop import CoSimulation
from cosim.scenario import load_scenario
from cosim.world import SumoWorld


def bare_sumo(scen, duration: float) -> float:
    world = SumoWorld(scen.net_file, scen.route_files, scen.additional_files,
                      step_length=scen.sim.step_length, seed=scen.info.seed)
    cmd = world.command_line()
    libsumo.start(cmd)
    try:
        for ego in scen.egos:
            libsumo.route.add(f"r_{ego.id}", list(ego.route))
            libsumo.vehicle.add(ego.id, f"r_{ego.id}", depart=str(ego.depart),
                                departPos=str(ego.depart_pos), departSpeed=str(ego.depart_speed))
        steps = int(round(duration / scen.sim.step_length))
        t0 = time.perf_counter()
        for _ in range(steps):
            libsumo.simulationStep()
        return time.perf_counter() - t0
    finally:
        libsumo.close()


def cosim(scen, duration: float) -> float:
    import dataclasses

    scen = dataclasses.replace(scen.with_overrides(duration=duration),
                               sim=dataclasses.replace(scen.sim, end_when_egos_done=False))
    sim = CoSimulation(scen)
    t0 = time.perf_counter()
    sim.run()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated time per run [s]")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each, best taken")
    args = ap.parse_args()
    scen = load_scenario("roundabout-platoon")
    bare = min(bare_sumo(scen, args.duration) for _ in range(args.repeat))
    co = min(cosim(scen, args.duration) for _ in range(args.repeat))
    print(f"scenario roundabout-platoon, {args.duration:.0f} s simulated, best of {args.repeat}")
    print(f"bare libsumo : {args.duration / bare:8.1f} sim s / wall s  ({bare * 1e3 / (args.duration / 0.05):.3f} ms/step)")
    print(f"co-simulation: {args.duration / co:8.1f} sim s / wall s  ({co * 1e3 / (args.duration / 0.05):.3f} ms/step)")
    print(f"ratio (co-simulation wall time / bare SUMO wall time): {co / bare:.2f}x  (target <= 1.5x)")


if __name__ == "__main__":
    main()
