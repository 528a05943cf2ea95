"""Co-simulation cost against bare SUMO (issue: target <= 1.5x).

Runs `roundabout-platoon` twice in this process, each for the same simulated time:

1. bare libsumo stepping the scenario's network and routes, the egos inserted as ordinary SUMO
   vehicles on their routes (same traffic, no external control, no snapshots);
2. the co-simulation with the scenario's planners (plant, PID, planner, V2X, recorder, clearances), without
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


def cosim(scen, duration: float, processes: bool = False, v2x: bool = True) -> float:
    """Wall time of the co-simulation loop (planner start-up excluded)."""
    import dataclasses
    import tempfile
    from pathlib import Path

    from cosim.remote_planners import remote_planners

    scen = dataclasses.replace(scen.with_overrides(duration=duration, v2x=v2x),
                               sim=dataclasses.replace(scen.sim, end_when_egos_done=False))
    if not processes:
        sim = CoSimulation(scen)
        t0 = time.perf_counter()
        sim.run()
        return time.perf_counter() - t0
    from cosim.zenoh_link import V2xPublisher

    with tempfile.TemporaryDirectory() as tmp:
        with remote_planners(scen, "bench", Path(tmp)) as (factory, session, keys, _):
            pub = V2xPublisher(session, keys)
            sim = CoSimulation(scen, link_factory=factory, run_id="bench", v2x_publish=pub)
            t0 = time.perf_counter()
            sim.run()
            wall = time.perf_counter() - t0
            pub.close()
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated time per run [s]")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each, best taken")
    args = ap.parse_args()
    scen = load_scenario("roundabout-platoon")
    bare = min(bare_sumo(scen, args.duration) for _ in range(args.repeat))
    steps = args.duration / 0.05
    print(f"scenario roundabout-platoon (3 egos, the scenario's planners), {args.duration:.0f} s simulated, "
          f"best of {args.repeat}")
    print(f"bare libsumo                      : {args.duration / bare:8.1f} sim s / wall s  "
          f"({bare * 1e3 / steps:.3f} ms/step)")
    rows = [("co-simulation, in-process, V2X off", dict(processes=False, v2x=False)),
            ("co-simulation, in-process, V2X on ", dict(processes=False, v2x=True)),
            ("co-simulation, planner processes  ", dict(processes=True, v2x=True))]
    for label, kw in rows:
        co = min(cosim(scen, args.duration, **kw) for _ in range(args.repeat))
        print(f"{label}: {args.duration / co:8.1f} sim s / wall s  ({co * 1e3 / steps:.3f} ms/step)  "
              f"ratio to bare SUMO {co / bare:.1f}x  (target <= 1.5x)")


if __name__ == "__main__":
    main()
