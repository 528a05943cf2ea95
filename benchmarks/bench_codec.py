"""Codec throughput (issue: >= 100,000 CAM encode + decode per second with msgpack).

For each codec, times encode followed by decode of

- a CAM (high-frequency containers only), and a CAM with its low-frequency container (a
  20-point path history);
- a PlanRequest with 40 objects and a 100-sample reference window (and, with ``--deliveries``,
  that many received CAMs);
- a Trajectory of 50 samples with two control channels;

and prints messages per second (the median of ``--repeat`` runs) and payload sizes. Usage:

    python benchmarks/bench_codec.py [--messages 20000] [--requests 2000] [--repeat 5] [--deliveries 0] [--quick] [--json FILE]

The target is judged on the CAM (high-frequency containers) with msgpack. `--quick`: 5000 CAMs,
500 requests, 3 runs.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import numpy as np
from verdict import Verdicts, add_arguments

from v2x.codec import CODECS, decode, encode
from v2x.messages import Cam, CamLowFrequency, Delivery, PathPoint, StationType
from v2x.plan import EgoState, ObjectClass, ObjectState, PlanRequest, ReferenceWindow, Trajectory


def sample_cam(i: int = 0, path_points: int = 0) -> Cam:
    """A passenger car driving north-east at 8.3 m/s near Munich."""
    lf = None
    if path_points:
        lf = CamLowFrequency(
            path_history=tuple(
                PathPoint(dx=-3.1 * k, dy=-3.1 * k, dt=0.5 * k) for k in range(1, path_points + 1)
            )
        )
    return Cam(
        station_id=1000 + i,
        station_type=StationType.PASSENGER_CAR,
        generation_time=12.3 + 0.1 * i,
        x=512.34 + i,
        y=-88.1,
        latitude=48.1351253,
        longitude=11.5819805,
        heading=math.pi / 4,
        speed=8.3,
        longitudinal_acceleration=0.4,
        curvature=0.002,
        yaw_rate=0.0166,
        low_frequency=lf,
    )


def sample_request(objects: int = 40, samples: int = 100, deliveries: int = 0) -> PlanRequest:
    """A PlanRequest of the given size, with made-up but realistic values."""
    rng = np.random.default_rng(0)
    s = np.linspace(0.0, 99.0, samples)
    ref = ReferenceWindow(
        s=s,
        x=s + 0.1,
        y=np.sin(s / 20.0),
        heading=np.cos(s / 20.0) / 20.0,
        curvature=-np.sin(s / 20.0) / 400.0,
        b_left=np.full(samples, 1.75),
        b_right=np.full(samples, 1.75),
        speed_limit=np.full(samples, 13.89),
    )
    ego = EgoState(
        x=0.1,
        y=0.0,
        heading=0.05,
        speed=8.3,
        accel=0.2,
        steer=0.01,
        length=4.5,
        width=1.8,
        wheelbase=2.7,
        rear_to_cog=1.3,
        cog_to_front=2.5,
    )
    objs = tuple(
        ObjectState(
            id=f"veh{k}",
            cls=ObjectClass.VEHICLE,
            x=float(rng.uniform(-50, 50)),
            y=float(rng.uniform(-10, 10)),
            heading=float(rng.uniform(-3, 3)),
            speed=float(rng.uniform(0, 15)),
            accel=0.0,
            length=4.5,
            width=1.8,
            pos_var=0.04,
        )
        for k in range(objects)
    )
    v2x = tuple(
        Delivery(message=sample_cam(k), sender=1000 + k, t_sent=12.3, t_received=12.31)
        for k in range(deliveries)
    )
    return PlanRequest(
        run="bench",
        ego_id="EGO",
        seq=7,
        t=12.3,
        ego=ego,
        target_speed=13.89,
        reference=ref,
        objects=objs,
        v2x=v2x,
    )


def sample_trajectory(samples: int = 50) -> Trajectory:
    t = 12.3 + 0.1 * np.arange(samples)
    return Trajectory(
        t=t,
        x=8.3 * (t - 12.3),
        y=np.zeros(samples),
        heading=np.zeros(samples),
        speed=np.full(samples, 8.3),
        accel=np.zeros(samples),
        curvature=np.zeros(samples),
        planner_id="bench",
        ego_id="EGO",
        seq=7,
        controls={"steer": np.zeros(samples), "accel": np.zeros(samples)},
    )


def rate(obj: object, codec: str, count: int, repeat: int) -> float:
    """Median encode + decode round trips per second [1/s]."""
    kind = type(obj)

    def run() -> float:
        t0 = time.perf_counter()
        for _ in range(count):
            decode(encode(obj, codec), codec, expect=kind)
        return count / (time.perf_counter() - t0)

    run()  # warm-up
    return statistics.median(run() for _ in range(repeat))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--messages", type=int, default=20_000, help="CAMs per timed run (default: 20000)"
    )
    p.add_argument(
        "--requests",
        type=int,
        default=2_000,
        help="PlanRequests / Trajectories per timed run (default: 2000)",
    )
    p.add_argument("--repeat", type=int, default=5, help="timed runs; the median is printed")
    p.add_argument(
        "--deliveries", type=int, default=0, help="received CAMs in the PlanRequest (default: 0)"
    )
    add_arguments(p)
    args = p.parse_args(argv)
    if args.quick:
        args.messages, args.requests, args.repeat = 5000, 500, 3
    v = Verdicts("bench_codec")

    cases: list[tuple[str, object, int]] = [
        ("CAM", sample_cam(), args.messages),
        ("CAM + low-frequency (20 path points)", sample_cam(path_points=20), args.messages),
        (
            f"PlanRequest (40 objects, 100 samples, {args.deliveries} CAMs)",
            sample_request(deliveries=args.deliveries),
            args.requests,
        ),
        ("Trajectory (50 samples, 2 controls)", sample_trajectory(), args.requests),
    ]
    print(f"encode + decode, median of {args.repeat} runs")
    print(f"{'payload':48s} {'codec':8s} {'msgs/s':>12s} {'us/msg':>9s} {'bytes':>8s}")
    for name, obj, count in cases:
        for codec in CODECS:
            r = rate(obj, codec, count, args.repeat)
            size = len(encode(obj, codec))
            print(f"{name:48s} {codec:8s} {r:12,.0f} {1e6 / r:9.2f} {size:8d}")
            if name == "CAM" and codec == "msgpack":
                v.check("CAM encode + decode, msgpack", ">= 100000 /s", r, "/s", r >= 100_000)
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
