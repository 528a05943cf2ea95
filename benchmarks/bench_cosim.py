"""Co-simulation cost against bare SUMO (issue: target <= 1.5x).

Runs `roundabout-platoon` in this process, each run for the same simulated time:

1. bare libsumo stepping the scenario's network and routes, the egos inserted as ordinary SUMO
   vehicles on their routes (same traffic, no external control, no snapshots): the baseline;
2. the floor of any TraCI co-simulation: bare libsumo plus, every step, reading every road user's
   position, angle, speed and acceleration by libsumo's getters (as `cosim.world` reads them;
   cheaper than subscriptions) and placing each ego with moveToXY + setSpeed, with no Python
   logic at all;
3. the co-simulation with lane-follow egos (the issue's configuration), then with the scenario's
   own platoon planners, in-process and as planner processes over Zenoh (plant, PID, planner,
   V2X, recorder, clearances), without writing the run directory.

Prints simulated seconds per wall second for each and the ratio to the baseline. Every row is
timed the same way: from the end of the first simulation step to the end of the last, so SUMO's
start, the planners' construction and start-up (in-process or as processes) and the first step
are outside every clock alike. The target (<= 1.5x) is judged on the issue's configuration,
lane-follow egos in-process without V2X. `--quick`: 10 s simulated, 1 run each. Usage:

    python benchmarks/bench_cosim.py [--duration 60] [--repeat 3] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import sys
import time

import libsumo
from verdict import Verdicts, add_arguments

from cosim.loop import CoSimulation
from cosim.scenario import load_scenario
from cosim.world import SumoWorld, _getters, read_by_getters


def bare_sumo(scen, duration: float, floor: bool = False) -> float:
    """Wall time of stepping SUMO from the end of the first step to the end of the last; with
    `floor`, plus the reads and ego moves a co-sim needs."""
    world = SumoWorld(
        scen.net_file,
        scen.route_files,
        scen.additional_files,
        step_length=scen.sim.step_length,
        seed=scen.info.seed,
    )
    cmd = world.command_line()
    libsumo.start(cmd)
    try:
        for ego in scen.egos:
            libsumo.route.add(f"r_{ego.id}", list(ego.route))
            libsumo.vehicle.add(
                ego.id,
                f"r_{ego.id}",
                depart=str(ego.depart),
                departPos=str(ego.depart_pos),
                departSpeed=str(ego.depart_speed),
            )
        steps = int(round(duration / scen.sim.step_length))
        egos = [e.id for e in scen.egos]
        getters = _getters(libsumo)
        t0 = None
        for _ in range(steps):
            libsumo.simulationStep()
            if t0 is None:
                t0 = time.perf_counter()
            if not floor:
                continue
            ids, (pos, angle, speed, _) = read_by_getters(getters)
            row = {oid: j for j, oid in enumerate(ids)}
            for ego in egos:
                j = row.get(ego)
                if j is not None:
                    x, y = pos[j]
                    libsumo.vehicle.moveToXY(ego, "", 0, x, y, angle[j], 2)
                    libsumo.vehicle.setSpeed(ego, speed[j])
        return time.perf_counter() - t0
    finally:
        libsumo.close()


def lane_follow(scen):
    """The scenario with every ego on the plain lane-follow planner and no platoon roles."""
    import dataclasses

    egos = tuple(
        dataclasses.replace(e, planner="lane-follow", planner_options={}, role="none")
        for e in scen.egos
    )
    return dataclasses.replace(scen, egos=egos, features={})


class _StepClock:
    """The wall clock at the end of the first and of the last step (the loop's `progress`)."""

    def __init__(self) -> None:
        self.first = self.last = None

    def __call__(self, t: float) -> None:
        self.last = time.perf_counter()
        if self.first is None:
            self.first = self.last

    @property
    def wall(self) -> float:
        return self.last - self.first


def cosim(scen, duration: float, processes: bool = False, v2x: bool = True) -> float:
    """Wall time of the co-simulation loop from the end of its first step to the end of its last
    (SUMO's start, planner construction and start-up, the first step excluded, as in
    `bare_sumo`)."""
    import dataclasses
    import tempfile
    from pathlib import Path

    from cosim.remote_planners import remote_planners

    scen = dataclasses.replace(
        scen.with_overrides(duration=duration, v2x=v2x),
        sim=dataclasses.replace(scen.sim, end_when_egos_done=False),
    )
    clock = _StepClock()
    if not processes:
        CoSimulation(scen).run(progress=clock)
        return clock.wall
    from cosim.zenoh_link import V2xPublisher

    with tempfile.TemporaryDirectory() as tmp:
        with remote_planners(scen, "bench", Path(tmp)) as (factory, session, keys, _):
            pub = V2xPublisher(session, keys)
            sim = CoSimulation(scen, link_factory=factory, run_id="bench", v2x_publish=pub)
            sim.run(progress=clock)
            pub.close()
    return clock.wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated time per run [s]")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each, best taken")
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.duration, args.repeat = 10.0, 1
    v = Verdicts("bench_cosim")
    scen = load_scenario("roundabout-platoon")
    bare = min(bare_sumo(scen, args.duration) for _ in range(args.repeat))
    floor = min(bare_sumo(scen, args.duration, floor=True) for _ in range(args.repeat))
    steps = args.duration / scen.sim.step_length - 1  # timed: the steps after the first
    print(
        f"scenario roundabout-platoon ({len(scen.egos)} egos), {args.duration:.0f} s simulated, "
        f"best of {args.repeat}"
    )

    def line(label: str, wall: float) -> float:
        print(
            f"{label:<46}: {args.duration / wall:8.1f} sim s / wall s  ({wall * 1e3 / steps:.4f} ms/step)"
            f"  ratio to bare SUMO {wall / bare:6.2f}x  (target <= 1.5x)"
        )
        return wall / bare

    line("bare libsumo (baseline)", bare)
    line("floor: + read all, moveToXY/setSpeed egos", floor)
    rows = [
        (
            "lane-follow egos, in-process, V2X off",
            lane_follow(scen),
            dict(processes=False, v2x=False),
        ),
        (
            "lane-follow egos, in-process, V2X on",
            lane_follow(scen),
            dict(processes=False, v2x=True),
        ),
        ("lane-follow egos, planner processes", lane_follow(scen), dict(processes=True, v2x=True)),
        ("platoon planners, in-process, V2X on", scen, dict(processes=False, v2x=True)),
        ("platoon planners, planner processes", scen, dict(processes=True, v2x=True)),
    ]
    ratios = {
        label: line(label, min(cosim(sc, args.duration, **kw) for _ in range(args.repeat)))
        for label, sc, kw in rows
    }
    r = ratios["lane-follow egos, in-process, V2X off"]
    v.check(
        "co-simulation / bare SUMO, lane-follow in-process, V2X off", "<= 1.5x", r, "x", r <= 1.5
    )
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
