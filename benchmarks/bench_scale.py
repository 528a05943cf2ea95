"""City-size connected traffic (issue 17): the co-simulator's cost against bare libsumo as the
traffic grows, and its own overhead per ego-step on a small net against the TraCI floor.

1. A 10 x 10 grid (`netgenerate --grid`, 150 m blocks, 2 lanes) and, for each N in
   (100, 300, 1000, 3000), N cars from `randomTrips.py` + `duarouter` (the wheel's tools, through
   `cosim.traffic.generate_traffic`, the `cosim run --net --traffic-period --connected-share 1`
   path), every one a V2X station (vType param v2x="true"), departing over the first
   `--window` s. For each N, in a fresh child process each (peak memory is the process's
   ru_maxrss):

   - bare libsumo stepping the same net and routes, the ego inserted as an ordinary vehicle;
   - the TraCI floor: bare plus every road user's position, angle, speed and acceleration
     read each step by libsumo's getters, as the co-simulation reads them (`cosim.world`; the
     cheapest way measured, `--floors`; no Python logic);
   - the co-simulation: one lane-follow ego in process (`cosim.loop.CoSimulation`, the library
     side of `cosim run --net ... --traffic ...`), V2X on (every car sends CAMs, the ego CPMs),
     no run directory written;

   both over the same simulated time, timed in CPU seconds (time.process_time) from the end of
   the first step to the end of the last (SUMO's start is outside the clock). Prints CPU time,
   the ratios to bare, the peak memory, the mean and largest number of vehicles in the net, and the
   growth: the log-log slope of the co-simulation's time against vehicle-steps (1 = linear).
2. roundabout-platoon (`benchmarks/bench_cosim.py`'s method): bare libsumo, the TraCI floor
   (bare + reading every road user's state by the getters + moveToXY/setSpeed of the egos, no Python
   logic), and the co-simulation with lane-follow egos in process, V2X on. The overhead per
   ego-step is (co-sim - bare - planner time) / (steps x egos), the planner time being the CPU
   time of the planners' plan() calls; the floor is (floor - bare) / steps.

Before and after (issue 17's loop-cost work): each co-simulation runs twice, in separate child
processes, with the per-step paths as they are and with `cosim.cycle.set_legacy(True)` (the
code they replaced: every footprint and mask built per ego and call); the logs are the same
(tests/test_loopcost.py), only the cost differs. On the grid, a third co-simulation, in the
alternating rounds, watches every conflict area of the net for PET (`criticality.WATCH_ALL`,
before `route_watch`; the same PET, tests/test_pet_watch.py), and a fourth reads the road users'
state by subscription (`cosim.world.READ_BY_SUBSCRIPTION`, before the getters; the same
snapshots, tests/test_scale.py). `--no-before` runs only the current paths.

Targets (issue 17): co-sim / bare <= 1.5x at N = 1000, <= 1.3x at N = 3000, linear growth,
overhead per ego-step <= 3x the TraCI floor, peak memory at N = 3000 <= 2 GB. CPU time is
measured (the figures still move with the machine's load, printed with them). `--quick`:
N = 100, 300, 20 s simulated, roundabout-platoon 10 s (no verdicts on N = 1000 and 3000). Usage:

    python benchmarks/bench_scale.py [--duration 90] [--window 45] [--n 100,300,1000,3000] [--repeat 1] [--work DIR] [--platoon-duration 60] [--no-before] [--floors] [--quick] [--json FILE]

`--floors` prints only the ways of reading the stations' state against bare libsumo at each N.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from verdict import Verdicts, add_arguments  # noqa: E402

GRID = dict(number=10, length=150.0, lanes=2)
"""The issue's grid: 10 x 10 junctions, 150 m blocks, 2 lanes."""
SEED = 42


def _sumo_home() -> Path:
    import sumo

    return Path(sumo.SUMO_HOME)


def make_grid(folder: Path) -> Path:
    """`netgenerate --grid` into folder/grid.net.xml (kept when it is there)."""
    net = folder / "grid.net.xml"
    if net.is_file():
        return net
    folder.mkdir(parents=True, exist_ok=True)
    subprocess.run(
        [
            str(_sumo_home() / "bin" / "netgenerate"),
            "--grid",
            "--grid.number",
            str(GRID["number"]),
            "--grid.length",
            f"{GRID['length']:g}",
            "--default.lanenumber",
            str(GRID["lanes"]),
            "--seed",
            str(SEED),
            "-o",
            str(net),
        ],
        check=True,
        capture_output=True,
    )
    return net


def make_case(net_file: Path, n: int, window: float, duration: float, folder: Path) -> Path:
    """The scenario of one N (a JSON file: net, route, traffic), its traffic generated once."""
    from cosim.routes import random_route, read_sumo_net
    from cosim.traffic import generate_traffic

    case = folder / f"n{n}" / "case.json"
    if case.is_file():
        return case
    net = read_sumo_net(net_file)
    route = random_route(net, SEED, 500.0)
    files, _ = generate_traffic(
        net_file,
        net,
        case.parent / "traffic",
        period=window / n,
        seed=SEED,
        end=window,
        connected_share=1.0,
        keep_clear=(route[0],),
    )
    case.write_text(
        json.dumps(
            {
                "net": str(net_file),
                "route": list(route),
                "traffic": [str(f) for f in files],
                "duration": duration,
            }
        )
    )
    return case


def _scenario(case: dict):
    import dataclasses

    from cosim.scenario import custom_scenario

    scen = custom_scenario(
        Path(case["net"]),
        tuple(case["route"]),
        tuple(Path(t) for t in case["traffic"]),
        duration=case["duration"],
        seed=SEED,
    )
    return dataclasses.replace(
        scen.with_overrides(v2x=True),
        sim=dataclasses.replace(scen.sim, end_when_egos_done=False),
    )


FLOORS = {
    "ids": "every vehicle's id list read (getIDList)",
    "pos": "every vehicle's position alone, by subscription",
    "get": "position, angle, speed, acceleration by libsumo's getters (the floor)",
    "cam": "the same four by subscription (the floor before the getters)",
    "ctx": "the same four by one context subscription on the ego over the whole net",
}
"""`--floors`: ways of reading the stations' state, each timed like the floor."""


def child_bare(case: dict, floor: str | None = None) -> dict:
    """Bare libsumo on the case's routes, the ego an ordinary vehicle; CPU time after step 1.
    With `floor` "get": plus what any TraCI co-simulation needs, every road user's position,
    angle, speed and acceleration read every step by the getters the co-simulation uses (no
    Python logic on them); another key of `FLOORS` reads the state that way."""
    import libsumo

    from cosim.world import SumoWorld, _getters, read_by_getters

    scen = _scenario(case)
    world = SumoWorld(
        scen.net_file, scen.route_files, step_length=scen.sim.step_length, seed=scen.info.seed
    )
    libsumo.start(world.command_line())
    try:
        ego = scen.egos[0]
        libsumo.route.add("r_ego", list(ego.route))
        libsumo.vehicle.add(ego.id, "r_ego", depart="0")
        steps = int(math.floor(scen.info.duration / scen.sim.step_length + 1e-9))
        counts = []
        getters = _getters(libsumo)
        c = libsumo.constants
        wanted = (c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED, c.VAR_ACCELERATION)
        if floor == "pos":
            wanted = (c.VAR_POSITION,)
        t0 = None
        for k in range(steps):
            libsumo.simulationStep()
            counts.append(libsumo.vehicle.getIDCount())
            if floor in ("cam", "pos"):
                for vid in libsumo.simulation.getDepartedIDList():
                    libsumo.vehicle.subscribe(vid, wanted)
                libsumo.vehicle.getAllSubscriptionResults()
            elif floor == "ctx":
                if k == 0:
                    libsumo.vehicle.subscribeContext(
                        ego.id, c.CMD_GET_VEHICLE_VARIABLE, 1.0e6, wanted
                    )
                libsumo.vehicle.getContextSubscriptionResults(ego.id)
            elif floor == "ids":
                libsumo.vehicle.getIDList()
            elif floor == "get":
                read_by_getters(getters)
            if t0 is None:
                t0 = time.process_time()
        cpu = time.process_time() - t0
    finally:
        libsumo.close()
    return {
        "cpu": cpu,
        "steps": steps,
        "mean_vehicles": sum(counts) / len(counts),
        "max": max(counts),
    }


def child_cosim(case: dict, profile: str | None = None) -> dict:
    """The co-simulation of the case (one lane-follow ego in process, V2X on)."""
    from cosim.loop import CoSimulation

    scen = _scenario(case)
    clock = {"first": None, "last": None, "n": 0}

    def progress(t: float) -> None:
        clock["last"] = time.process_time()
        clock["n"] += 1
        if clock["first"] is None:
            clock["first"] = clock["last"]

    sim = CoSimulation(scen)
    if profile:
        from pyinstrument import Profiler

        prof = Profiler(interval=0.005)
        prof.start()
    result = sim.run(progress=progress)
    if profile:
        prof.stop()
        Path(profile).write_text(prof.output_text(unicode=False, color=False, show_all=False))
    v2x = result.v2x
    return {
        "cpu": clock["last"] - clock["first"],
        "steps": clock["n"],
        "sent": v2x["sent"],
        "delivered": v2x["delivered"],
    }


def _child(kind: str, case: Path, profile: str | None = None) -> dict:
    cmd = [sys.executable, __file__, CHILD, kind, str(case)]
    if profile:
        cmd += [profile]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def child_platoon(kind: str, duration: float) -> dict:
    """One roundabout-platoon measurement in CPU s: "bare", "floor" (bench_cosim's `bare_sumo`)
    or "cosim" (lane-follow egos in process, V2X on; with the planners' own time)."""
    import dataclasses

    from bench_cosim import bare_sumo, lane_follow

    from cosim.loop import CoSimulation
    from cosim.scenario import load_scenario

    scen = load_scenario("roundabout-platoon")
    steps = duration / scen.sim.step_length - 1  # timed: the steps after the first
    out = {"steps": steps, "egos": len(scen.egos), "planner": 0.0}
    if kind in ("bare", "floor"):
        clock_fn = time.perf_counter
        time.perf_counter = time.process_time  # bench_cosim's clock, in CPU time here
        try:
            out["cpu"] = bare_sumo(scen, duration, floor=kind == "floor")
        finally:
            time.perf_counter = clock_fn
        return out
    sc = lane_follow(scen)
    sc = dataclasses.replace(
        sc.with_overrides(duration=duration, v2x=True),
        sim=dataclasses.replace(sc.sim, end_when_egos_done=False),
    )
    from cosim.loop import in_process_links

    marks: list[float] = []
    planner = [0.0]

    def links(spec):
        """The in-process link, its planner's plan() timed in CPU s once the clock runs (each
        plan counted once; the log's solve_time repeats a plan's time on every step it is used)."""
        link = in_process_links(spec)
        plan = link.planner.plan

        def timed(req):
            t0 = time.process_time()
            try:
                return plan(req)
            finally:
                if marks:
                    planner[0] += time.process_time() - t0

        link.planner.plan = timed
        return link

    parts = _time_parts(marks) if kind == "parts" else None
    CoSimulation(sc, link_factory=links).run(progress=lambda t: marks.append(time.process_time()))
    out.update(cpu=marks[-1] - marks[0], planner=planner[0])
    if parts is not None:
        out["parts"] = dict(parts)
    return out


PARTS = (
    ("cosim.world", "SumoWorld", "snapshot", "snapshot (the state read, columns made)"),
    ("cosim.world", "SumoWorld", "step", "SUMO's step"),
    ("cosim.v2x_layer", "V2xLayer", "step", "V2X (CAMs, CPMs, channel, deliveries)"),
    ("cosim.loop", "CoSimulation", "_request", "building the PlanRequests"),
    ("cosim.loop", None, "take_answer", "taking the answers (the planner's own time excluded)"),
    ("cosim.loop", None, "track_and_record_all", "control, plant, log row, moveToXY"),
    ("cosim.clearance", "ClearanceMonitor", "assess_all", "safety measures (clearance, TTC, PET)"),
)
"""The parts of a co-simulation step that `--parts`'s extra run times (CPU s, the calls
wrapped in that run only: the verdict's runs are never wrapped)."""


def _time_parts(marks: list) -> dict:
    """Wrap the `PARTS` (once the clock runs: after the first step) to sum their CPU time."""
    import importlib

    got: dict[str, float] = {}
    for module, cls, name, label in PARTS:
        owner = importlib.import_module(module)
        owner = getattr(owner, cls) if cls else owner
        real = getattr(owner, name)
        got[label] = 0.0

        def timed(*a, _real=real, _label=label, **kw):
            if not marks:
                return _real(*a, **kw)
            c0 = time.process_time()
            try:
                return _real(*a, **kw)
            finally:
                got[_label] += time.process_time() - c0

        setattr(owner, name, timed)
    return got


def platoon(duration: float, repeat: int = 3, before: bool = False) -> dict:
    """roundabout-platoon: bare, floor, co-sim (and with `before` the co-sim on the legacy
    paths, key "before"), each the best of `repeat` child processes; the co-sim runs alternate
    with the legacy ones so that both see the same load."""
    kinds = ["bare", "floor", "cosim"] + (["cosim-legacy"] if before else [])
    runs: dict[str, list] = {k: [] for k in kinds}
    for _ in range(repeat):
        for kind in kinds:
            runs[kind].append(_child(f"platoon-{kind}", Path(f"{duration}")))
    got = {k: min(r, key=lambda r: r["cpu"] - r["planner"]) for k, r in runs.items()}
    c = got["cosim"]
    out = {
        "bare": got["bare"]["cpu"],
        "floor": got["floor"]["cpu"],
        "cosim": c["cpu"],
        "planner": c["planner"],
        "steps": c["steps"],
        "egos": c["egos"],
    }
    if before:
        out["before"] = {
            "cosim": got["cosim-legacy"]["cpu"],
            "planner": got["cosim-legacy"]["planner"],
        }
    out["parts_run"] = _child("platoon-parts", Path(f"{duration}"))  # apart from the verdict's
    return out


def parts_lines(p: dict, floor: float) -> list[str]:
    """The extra run's parts per ego-step [us] (`PARTS`; nested calls subtracted: the planner
    from the answers, the safety measures from the control), beside 3x the TraCI floor."""
    r = p["parts_run"]
    per = r["steps"] * r["egos"]
    parts = dict(r["parts"])
    labels = [label for *_, label in PARTS]
    answers, control, safety = labels[4], labels[5], labels[6]
    parts[answers] -= r["planner"]
    parts[control] -= parts[safety]
    rest = r["cpu"] - r["planner"] - sum(parts.values())
    out = [
        f"  where a co-simulation step goes (one more run, these calls timed; {r['cpu']:.2f} s "
        f"CPU of which planner {r['planner']:.2f} s), per ego-step, against the target's budget "
        f"of 3x the floor = {3e6 * floor:.1f} us (the floor itself {1e6 * floor:.1f} us per step):"
    ]
    for label in labels:
        out.append(f"    {1e6 * parts[label] / per:8.1f} us  {label}")
    out.append(f"    {1e6 * rest / per:8.1f} us  the rest of the loop (features, observers, glue)")
    return out


CHILD = "__child__"
"""First argument of the script's own child processes: KIND CASE [PROFILE] (one measurement, its
figures as one JSON line on stdout, the process's peak memory with them)."""


def child_main(kind: str, case: str, profile: str | None = None) -> int:
    if kind.endswith("-legacy"):  # the per-step code before the loop-cost work
        from cosim.cycle import set_legacy

        set_legacy(True)
        kind = kind[: -len("-legacy")]
    if kind.endswith("-subscribed"):  # the road users' state by subscription
        from cosim import world

        world.READ_BY_SUBSCRIPTION = True
        kind = kind[: -len("-subscribed")]
    if kind.endswith("-allareas"):  # PET's occupancy in every conflict area of the net
        from cosim import criticality

        criticality.WATCH_ALL = True
        kind = kind[: -len("-allareas")]
    if kind.startswith("platoon-"):
        got = child_platoon(kind.split("-", 1)[1], float(case))
    else:
        c = json.loads(Path(case).read_text())
        if kind == "cosim":
            got = child_cosim(c, profile)
        else:  # "bare", "floor" (= "floor-get") or "floor-KEY"
            floor = "get" if kind == "floor" else kind.partition("-")[2] or None
            got = child_bare(c, floor)
    got["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps(got))
    return 0


def report_platoon(v: Verdicts, p: dict, duration: float) -> None:
    """Print roundabout-platoon's figures and give the per-ego-step verdict."""
    floor = (p["floor"] - p["bare"]) / p["steps"]
    over = (p["cosim"] - p["bare"] - p["planner"]) / (p["steps"] * p["egos"])
    if "before" in p:
        b = p["before"]
        was = (b["cosim"] - p["bare"] - b["planner"]) / (p["steps"] * p["egos"])
        print(
            f"roundabout-platoon before (cosim.cycle.set_legacy(True)), the same runs: co-sim "
            f"{b['cosim'] * 1e3 / p['steps']:.4f} ms/step of which planner "
            f"{b['planner'] * 1e3 / p['steps']:.4f} ms/step; overhead {was * 1e3:.4f} ms per "
            f"ego-step = {was / floor:.1f}x the floor; before -> after: {was * 1e3:.4f} -> "
            f"{over * 1e3:.4f} ms per ego-step ({was / over:.2f}x less)"
        )
    print(
        f"roundabout-platoon ({p['egos']} egos), {duration:g} s, CPU, best of 3: "
        f"bare {p['bare'] * 1e3 / p['steps']:.4f} ms/step, TraCI floor +{floor * 1e3:.4f} ms/step, "
        f"co-sim (lane-follow, V2X on) {p['cosim'] * 1e3 / p['steps']:.4f} ms/step of which planner "
        f"{p['planner'] * 1e3 / p['steps']:.4f} ms/step; overhead {over * 1e3:.4f} ms per ego-step "
        f"= {over / floor:.1f}x the floor"
    )
    if "parts_run" in p:
        for line in parts_lines(p, floor):
            print(line)
    v.check(
        "co-sim overhead per ego-step (planner excluded) / TraCI floor per step",
        "<= 3x",
        over / floor,
        "x",
        over / floor <= 3.0,
    )


def slope(xs, ys) -> float:
    """Least-squares slope of log(y) against log(x)."""
    lx = [math.log(x) for x in xs]
    ly = [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)


def floors(ns: list[int], args, net: Path, folder: Path) -> int:
    """`--floors`: bare libsumo and each of `FLOORS` at each N, CPU s, best of the rounds."""
    for n in ns:
        case = make_case(net, n, args.window, args.duration, folder)
        kinds = ["bare"] + [f"floor-{k}" for k in FLOORS]
        runs: dict[str, list] = {k: [] for k in kinds}
        for _ in range(args.repeat):
            for kind in kinds:
                runs[kind].append(_child(kind, case)["cpu"])
        bare = min(runs["bare"])
        print(f"N = {n}: bare libsumo {bare:.2f} s (rounds {[round(x, 2) for x in runs['bare']]})")
        for k, text in FLOORS.items():
            got = min(runs[f"floor-{k}"])
            print(f"  {got:8.2f} s = {got / bare:.2f}x bare  {text}")
        print(f"  (load {os.getloadavg()[0]:.2f})", flush=True)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=90.0, help="simulated time per run [s]")
    ap.add_argument("--window", type=float, default=45.0, help="departures over [0, W] s")
    ap.add_argument("--n", default="100,300,1000,3000", help="the numbers of cars")
    ap.add_argument("--work", default=None, help="folder for the nets and traffic (kept)")
    ap.add_argument(
        "--platoon-duration", type=float, default=60.0, help="roundabout-platoon's time [s]"
    )
    ap.add_argument(
        "--no-before",
        action="store_true",
        help="do not also run the co-simulations on the legacy per-step paths",
    )
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="rounds of bare / floor / co-sim at each N, alternating (each kind's best is kept)",
    )
    ap.add_argument(
        "--floors",
        action="store_true",
        help="only the ways of reading the stations' state against bare libsumo, at each N "
        "(best of --repeat alternating rounds; no co-simulation, no verdict)",
    )
    add_arguments(ap)
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == [CHILD]:
        return child_main(*argv[1:])
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat needs at least 1, got {args.repeat}")
    if args.quick:
        args.duration, args.window, args.n, args.platoon_duration = 20.0, 10.0, "100,300", 10.0
    ns = [int(x) for x in args.n.split(",")]
    v = Verdicts("bench_scale")
    print(f"load (uptime): {os.getloadavg()}")
    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="bench-scale-"))
    net = make_grid(work)
    tag = f"d{args.duration:g}-w{args.window:g}"
    print(
        f"grid {GRID['number']}x{GRID['number']}, {GRID['length']:g} m blocks, {GRID['lanes']} "
        f"lanes; {args.duration:g} s simulated, departures over {args.window:g} s; CPU seconds"
        + (f", best of {args.repeat} alternating rounds" if args.repeat > 1 else "")
    )
    if args.floors:
        return floors(ns, args, net, work / tag)
    print(
        f"{'N':>5} {'mean veh':>8} {'max':>5} {'bare s':>8} {'floor s':>8} {'co-sim s':>9} "
        f"{'floor':>6} {'co-sim':>6} {'bare MB':>8} {'co-sim MB':>9}  CAMs sent, delivered"
    )
    rows = {}
    for n in ns:
        case = make_case(net, n, args.window, args.duration, work / tag)
        runs: dict[str, list] = {"bare": [], "floor": [], "cosim": []}
        if not args.no_before:
            runs["cosim-allareas"] = []
            runs["cosim-subscribed"] = []
        for _ in range(args.repeat):  # alternating, so that each kind sees the same load
            for kind in runs:
                runs[kind].append(_child(kind, case))
        best = {k: min(r, key=lambda r: r["cpu"]) for k, r in runs.items()}
        bare, floor, co = best["bare"], best["floor"], best["cosim"]
        rows[n] = (bare, co, floor)
        print(
            f"{n:>5} {bare['mean_vehicles']:>8.0f} {bare['max']:>5} {bare['cpu']:>8.2f} "
            f"{floor['cpu']:>8.2f} {co['cpu']:>9.2f} {floor['cpu'] / bare['cpu']:>5.2f}x "
            f"{co['cpu'] / bare['cpu']:>5.2f}x {bare['peak_mb']:>8.0f} {co['peak_mb']:>9.0f}  "
            f"{co['sent'].get('cam', 0)}, {co['delivered']}   (load {os.getloadavg()[0]:.2f})",
            flush=True,
        )
        if not args.no_before:
            sub = best["cosim-subscribed"]
            print(
                f"{'':>5} before the getters (cosim.world.READ_BY_SUBSCRIPTION: the state by "
                f"subscription): co-sim {sub['cpu']:.2f} s = {sub['cpu'] / bare['cpu']:.2f}x "
                f"bare; before -> after {sub['cpu']:.2f} -> {co['cpu']:.2f} s "
                f"({sub['cpu'] / co['cpu']:.2f}x less)   (load {os.getloadavg()[0]:.2f})",
                flush=True,
            )
            every = best["cosim-allareas"]
            print(
                f"{'':>5} before the route watch (criticality.WATCH_ALL: every road user in "
                f"every conflict area of the net): co-sim {every['cpu']:.2f} s = "
                f"{every['cpu'] / bare['cpu']:.2f}x bare; before -> after {every['cpu']:.2f} -> "
                f"{co['cpu']:.2f} s ({every['cpu'] / co['cpu']:.2f}x less)   "
                f"(load {os.getloadavg()[0]:.2f})",
                flush=True,
            )
            was = _child("cosim-legacy", case)
            print(
                f"{'':>5} before (cosim.cycle.set_legacy(True)): co-sim {was['cpu']:.2f} s = "
                f"{was['cpu'] / bare['cpu']:.2f}x bare; co-sim minus floor "
                f"{was['cpu'] - floor['cpu']:.2f} -> {co['cpu'] - floor['cpu']:.2f} s   "
                f"(load {os.getloadavg()[0]:.2f})",
                flush=True,
            )
    for n, target in ((1000, 1.5), (3000, 1.3)):
        if n in rows:
            r = rows[n][1]["cpu"] / rows[n][0]["cpu"]
            f = rows[n][2]["cpu"] / rows[n][0]["cpu"]
            note = (
                f"the TraCI floor alone (reading every station's state, no Python logic) is "
                f"{f:.2f}x bare in this run: the target is "
                + ("below it" if f > target else f"{target - f:.2f}x above it")
            )
            print(f"N = {n}: {note}")
            v.check(
                f"co-sim / bare libsumo, N = {n}", f"<= {target}x", r, "x", r <= target, note=note
            )
        elif args.quick:
            print(f"--quick: N = {n} not run, no verdict on it")
        else:
            v.unreached(f"co-sim / bare libsumo, N = {n}", f"<= {target}x", "N not run")
    big = [n for n in ns if n >= 300] if len([n for n in ns if n >= 300]) >= 2 else ns
    if len(big) >= 2:
        vsteps = [rows[n][0]["mean_vehicles"] * rows[n][0]["steps"] for n in big]
        s_co = slope(vsteps, [rows[n][1]["cpu"] for n in big])
        s_bare = slope(vsteps, [rows[n][0]["cpu"] for n in big])
        over = [max(rows[n][1]["cpu"] - rows[n][0]["cpu"], 1e-9) for n in big]
        s_over = slope(vsteps, over)
        print(
            f"growth, log-log slope against vehicle-steps over N = {big}: co-sim {s_co:.2f}, "
            f"bare {s_bare:.2f}, co-sim minus bare {s_over:.2f} (1 = linear)"
        )
        v.check(
            "growth of the co-sim's own cost (co-sim - bare) with vehicle-steps, log-log slope",
            "<= 1.1 (linear)",
            s_over,
            "",
            s_over <= 1.1,
        )
    if 3000 in rows:
        mb = max(rows[3000][1]["peak_mb"], rows[3000][0]["peak_mb"])
        v.check("peak memory, co-sim, N = 3000", "<= 2048 MB", mb, "MB", mb <= 2048)
    elif args.quick:
        print("--quick: N = 3000 not run, no verdict on its memory")
    else:
        v.unreached("peak memory, co-sim, N = 3000", "<= 2048 MB", "N = 3000 not run")
    report_platoon(
        v, platoon(args.platoon_duration, before=not args.no_before), args.platoon_duration
    )
    print(f"load (uptime) at the end: {os.getloadavg()}")
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
