"""etsi-uper codec throughput (issue: >= 10,000 CAM encode + decode per second) and message sizes
next to the MessagePack codec.

For each message -- a CAM (high-frequency containers), a CAM with its low-frequency container
(a 20-point path history), a roadworks DENM with closed lanes, a vehicle CPM with 10 perceived
objects and one sensor -- times encode followed by decode with etsi-uper and with msgpack (the
baseline, measured in the same run), and prints messages per second (the median of
``--repeat`` runs), the ratio to msgpack, and the payload sizes. Usage:

    python benchmarks/bench_uper.py [--messages 5000] [--repeat 5] [--quick] [--json FILE]

The target is judged on the CAM (high-frequency containers). `--quick`: 1000 messages, 3 runs.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

from bench_codec import sample_cam
from verdict import Verdicts, add_arguments

from v2x import codec, codec_uper
from v2x.messages import CauseCode, Cpm, Denm, PerceivedObject, SensorInfo, SensorType, StationType
from v2x.plan import ObjectClass


def sample_denm() -> Denm:
    return Denm(
        station_id=1001,
        station_type=StationType.ROAD_SIDE_UNIT,
        originating_station=1001,
        sequence_number=3,
        detection_time=10.0,
        reference_time=12.0,
        x=150.0,
        y=-1.6,
        latitude=48.1351,
        longitude=11.5831,
        cause=CauseCode.ROADWORKS,
        sub_cause=4,
        relevance_distance=300.0,
        validity_duration=120.0,
        closed_lanes=("works_0",),
        event_extent=40.0,
    )


def sample_cpm(objects: int = 10) -> Cpm:
    objs = tuple(
        PerceivedObject(
            object_id=k,
            measurement_delta_time=-0.02,
            x=512.0 + 5.0 * k,
            y=-88.0 + (-1) ** k * 2.0,
            vx=8.0,
            vy=0.1 * k,
            ax=0.2,
            ay=0.0,
            heading=0.01 * k,
            length=4.5,
            width=1.8,
            classification=ObjectClass.PEDESTRIAN if k % 3 == 0 else ObjectClass.VEHICLE,
            pos_cov=(0.04, 0.04, 0.0),
        )
        for k in range(objects)
    )
    sensor = SensorInfo(1, SensorType.FUSION, 514.3, -88.1, 80.0, math.pi / 4, math.radians(120))
    return Cpm(
        station_id=1,
        station_type=StationType.PASSENGER_CAR,
        generation_time=12.3,
        x=512.34,
        y=-88.1,
        latitude=48.1351253,
        longitude=11.5819805,
        heading=math.pi / 4,
        sensors=(sensor,),
        objects=objs,
    )


def _median_rate(fn, count: int, repeat: int) -> float:
    rates = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(count):
            fn()
        rates.append(count / (time.perf_counter() - t0))
    return statistics.median(rates)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=5000, help="round trips per timed run")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per figure (median)")
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.messages, args.repeat = 1000, 3
    v = Verdicts("bench_uper")
    t0 = time.perf_counter()
    codec_uper.spec()
    print(f"ASN.1 compiled in {time.perf_counter() - t0:.2f} s (once per process)")
    samples = [
        ("CAM", sample_cam()),
        ("CAM + low-frequency (20 points)", sample_cam(path_points=20)),
        ("DENM (roadworks)", sample_denm()),
        ("CPM (10 objects, 1 sensor)", sample_cpm()),
    ]
    print(
        f"{'message':34} {'UPER msg/s':>11} {'msgpack msg/s':>14} {'ratio':>6} "
        f"{'UPER B':>7} {'msgpack B':>10}"
    )
    for name, m in samples:
        kind = type(m)
        n = max(args.messages // (4 if kind is Cpm else 1), 200)
        uper_rate = _median_rate(
            lambda: codec_uper.decode(codec_uper.encode(m), kind), n, args.repeat
        )
        mp_rate = _median_rate(
            lambda: codec.decode(codec.encode(m, "msgpack"), "msgpack", expect=kind), n, args.repeat
        )
        if name == "CAM":
            cam_rate = uper_rate
        print(
            f"{name:34} {uper_rate:11,.0f} {mp_rate:14,.0f} {uper_rate / mp_rate:6.3f} "
            f"{len(codec_uper.encode(m)):7d} {len(codec.encode(m, 'msgpack')):10d}"
        )
    # the floor: asn1tools alone on the CAM's prepared value (no conversion from / to SI)
    spec, cam = codec_uper.spec(), samples[0][1]
    value = codec_uper.cam_value(cam)
    raw = _median_rate(
        lambda: spec.decode("CAM", spec.encode("CAM", value, check_types=False)),
        args.messages,
        args.repeat,
    )
    print(
        f"asn1tools alone, CAM encode + decode: {raw:,.0f} msg/s (the codec's CAM figure, "
        f"{cam_rate:,.0f} msg/s, adds the SI <-> ETSI conversion)"
    )
    v.check("CAM encode + decode, etsi-uper", ">= 10000 /s", cam_rate, "/s", cam_rate >= 10_000)
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
