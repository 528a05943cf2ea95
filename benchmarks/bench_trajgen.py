"""Computation time of the EXP2 trajectory generators (D4.2 Table 2: t_avg, t_max).

For every generator in `planners.trajgen.GENERATORS`: `--calls` warm-started calls on the 22 m
roundabout, the follower moving along it at 8.3 m/s (0.1 s between calls) with a +-0.1 m lateral
wobble, each call with a fresh reference window (10 m behind to 66 m ahead, 1 m samples,
1.6 m to each edge) as a PlanRequest would bring, stitching off (each call starts from the
ego itself, so the wobble reaches the generator). Times the planner time, the whole
`GeneratorPlanner.plan` (the generator plus the follower state and the time parameterisation),
and the generator's share (`generate`, what the generator reports). Targets: equidistant
Bezier <= 0.1 ms, splines <= 1 ms, curvature-optimised Bezier and MPC <= 10 ms median, judged
on the planner time over every call (the first, cold one included). `--quick`: 50 calls. Usage:

    python benchmarks/bench_trajgen.py [--calls 200] [--radius 22] [--speed 8.3] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
from verdict import Verdicts, add_arguments

from planners.models import VehicleParams
from planners.trajgen import GENERATORS, GeneratorPlanner, TimingSettings, make_generator
from v2x.plan import EgoState, PlanRequest, ReferenceWindow

TARGET_MS = {"bezier-eq-": 0.1, "spline-": 1.0, "bezier-opt": 10.0, "mpc-": 10.0}
"""Median time targets per generator family [ms]."""


def target_for(name: str) -> float | None:
    for prefix, ms in TARGET_MS.items():
        if name.startswith(prefix):
            return ms
    return None


def requests(calls: int, radius: float, speed: float, dt: float = 0.1):
    """PlanRequests of a follower driving round the roundabout."""
    p = VehicleParams()
    out = []
    for k in range(calls):
        s_ego = 20.0 + speed * dt * k
        s = np.arange(s_ego - 10.0, s_ego + 66.5, 1.0)
        x, y = radius * np.sin(s / radius), radius - radius * np.cos(s / radius)
        n = s.size
        ref = ReferenceWindow(
            s=s,
            x=x,
            y=y,
            heading=s / radius,
            curvature=np.full(n, 1 / radius),
            b_left=np.full(n, 1.6),
            b_right=np.full(n, 1.6),
            speed_limit=np.full(n, 13.9),
        )
        h = s_ego / radius
        wobble = 0.1 * math.sin(k / 5.0)
        ex = radius * math.sin(h) - wobble * math.sin(h)
        ey = radius - radius * math.cos(h) + wobble * math.cos(h)
        ego = EgoState(
            x=ex,
            y=ey,
            heading=h,
            speed=speed,
            accel=0.0,
            steer=0.0,
            length=p.length,
            width=p.width,
            wheelbase=p.wheelbase,
            rear_to_cog=p.l_r,
            cog_to_front=p.cog_to_front,
        )
        out.append(
            PlanRequest(
                run="bench",
                ego_id="follower",
                seq=k,
                t=dt * k,
                ego=ego,
                target_speed=speed,
                reference=ref,
            )
        )
    return out


def bench(name: str, reqs) -> dict:
    t0 = time.perf_counter()
    # no stitching: every call starts from the wobbling ego (the harder case for warm starts)
    planner = GeneratorPlanner(make_generator(name), timing=TimingSettings(stitch_distance=0.0))
    build = time.perf_counter() - t0
    solve, total, degraded = [], [], 0
    for req in reqs:
        t0 = time.perf_counter()
        traj = planner.plan(req)
        total.append(time.perf_counter() - t0)
        solve.append(traj.solve_time)
        degraded += traj.status.value != "ok"
    solve = np.array(solve) * 1e3
    total = np.array(total) * 1e3
    return {
        "name": name,
        "build": build * 1e3,
        "cold": total[0],
        "median": np.median(total),
        "p95": np.percentile(total, 95),
        "max": total.max(),
        "generate": np.median(solve),
        "degraded": degraded,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=200, help="calls per generator [-]")
    ap.add_argument("--radius", type=float, default=22.0, help="roundabout radius [m]")
    ap.add_argument("--speed", type=float, default=8.3, help="follower speed [m/s]")
    add_arguments(ap)
    a = ap.parse_args(argv)
    if a.quick:
        a.calls = 50
    calls, radius, speed = a.calls, a.radius, a.speed
    v = Verdicts("bench_trajgen", planner_time=True)
    reqs = requests(calls, radius, speed)
    print(
        f"{calls} calls, R = {radius:g} m, v = {speed:g} m/s; times in ms; planner time (whole "
        f"plan()) median/p95/max over all {calls} calls, the first (cold) one beside; the "
        f"generator's share (generate) median"
    )
    header = (
        f"{'generator':16s} {'target':>7s} {'median':>8s} {'p95':>8s} {'max':>8s} "
        f"{'cold':>8s} {'generate':>8s} {'build':>8s} {'degr.':>5s}  ok"
    )
    print(header)
    print("-" * len(header))
    for name in GENERATORS:
        r = bench(name, reqs)
        target = target_for(name)
        verdict = "-" if target is None else ("yes" if r["median"] <= target else "NO")
        tgt = "-" if target is None else f"{target:g}"
        print(
            f"{name:16s} {tgt:>7s} {r['median']:8.3f} {r['p95']:8.3f} {r['max']:8.3f} "
            f"{r['cold']:8.3f} {r['generate']:8.3f} {r['build']:8.1f} {r['degraded']:5d}  {verdict}"
        )
        if target is not None:
            v.check(
                f"EXP2 {name}: planner time median",
                f"<= {target:g} ms",
                r["median"],
                "ms",
                r["median"] <= target,
            )
    return v.finish(a.json)


if __name__ == "__main__":
    sys.exit(main())
