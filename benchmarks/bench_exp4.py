"""EXP4 timings: the perception pipeline per camera frame and the MPC within dynamic boundaries.

1. Perception: 30 bollards in view (two staggered rows 1.8 m either side of the lane, 3 m apart,
   6-51 m ahead), the ego moving forward at 13.89 m/s, 10 frames/s, scenario noise;
   times `BollardPipeline.frame` (back-projection, association, tracking, boundary fit, map
   update). The simulated camera is timed apart (it is the sensor, not the pipeline).
   Target: <= 5 ms per frame, judged on the p99 over every frame (the first ones included);
   the median, the max and the number of frames over 5 ms are printed beside it.
2. MPC: the PlanRequests of a closed-loop `roadworks` run (camera + DENM, recorded in-process)
   replayed to a fresh `roadworks-mpc` (warm-started call after call, as in the run) and, as
   the baseline, to EXP2's `mpc-q1-r10` on the same requests (the same solver on the
   reference window alone); times the planner time, the whole `plan()` of every request (the
   first, cold one included, for both), with the planner's own `Trajectory.solve_time` beside it.
   Target: median <= 10 ms.

`--quick`: 100 frames, a 12 s roadworks run.

Usage: python benchmarks/bench_exp4.py [--frames 300] [--duration 30] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from verdict import Verdicts, add_arguments


def bench_perception(v: Verdicts, frames: int, occlusion: bool = True) -> None:
    from cosim.features.roadworks.camera import BollardCamera, CameraSettings
    from cosim.features.roadworks.gnss import Gnss, GnssSettings
    from hdmap.refpath import ReferencePath
    from perception.pipeline import BollardPipeline

    rng = np.random.default_rng(1)
    xs = np.arange(0.0, 600.0, 3.0)
    bx = np.concatenate((xs, xs + 1.5))
    by = np.concatenate((np.full(xs.size, 1.8), np.full(xs.size, -1.8)))
    cs = CameraSettings() if occlusion else CameraSettings(min_visible=0.0)
    cam = BollardCamera(cs, bx, by, 0.15, 1.0)
    road = ReferencePath.from_points(
        np.array([-100.0, 700.0]), np.zeros(2), b_left=3.5, b_right=3.5, smoothing=0.0, ds=1.0
    )
    gnss = Gnss(GnssSettings(), rng)
    pipe = BollardPipeline(cs.model(), road)
    t_cam, t_pipe, n_box, n_view = [], [], [], []
    for k in range(frames):
        t = 0.1 * k
        x = 13.89 * t
        c0 = time.perf_counter()
        ahead = (bx > x + 6.0) & (bx <= x + 51.0)  # 30 in view, the rest culled
        cam.bx, cam.by = bx[ahead], by[ahead]
        cam.radius = np.full(cam.bx.size, 0.15)
        cam.height = np.full(cam.bx.size, 1.0)
        det = cam.frame((x, 0.0, 0.0), rng)
        c1 = time.perf_counter()
        pipe.frame(t, det.boxes, gnss.measure(t, x, 0.0, 0.0), k + 1)
        c2 = time.perf_counter()
        t_cam.append(c1 - c0)
        t_pipe.append(c2 - c1)
        n_box.append(det.boxes.shape[0])
        n_view.append(int(ahead.sum()))
    tp = np.array(t_pipe) * 1e3
    tc = np.array(t_cam) * 1e3
    print(
        f"perception ({'with' if occlusion else 'without'} occlusion): {frames} frames, bollards in view {np.mean(n_view):.1f} (min {min(n_view)}), "
        f"boxes per frame {np.mean(n_box):.1f}, tracks at the end {len(pipe.tracker)}"
    )
    p99 = float(np.percentile(tp, 99))
    print(
        f"  pipeline per frame (all {tp.size} frames): median {np.median(tp):.2f} ms, p95 "
        f"{np.percentile(tp, 95):.2f} ms, p99 {p99:.2f} ms, max {tp.max():.2f} ms, "
        f"{int(np.sum(tp > 5.0))} frames over 5 ms  (target <= 5 ms per frame, on the p99: "
        f"{'met' if p99 <= 5.0 else 'NOT met'})"
    )
    label = "with" if occlusion else "without"
    v.check(f"EXP4 perception per frame, {label} occlusion: p99", "<= 5 ms", p99, "ms", p99 <= 5)
    print(f"  simulated camera per frame (not part of the pipeline): median {np.median(tc):.2f} ms")


def bench_mpc(v: Verdicts, duration: float) -> None:
    from cosim.links import InProcessLink
    from cosim.loop import CoSimulation
    from cosim.scenario import load_scenario
    from planners.registry import make_planner

    requests = []

    class Recording(InProcessLink):
        def submit(self, req):
            requests.append(req)
            super().submit(req)

    scen = load_scenario("roadworks").with_overrides(duration=duration)
    CoSimulation(scen, link_factory=lambda spec: Recording(make_planner(spec.planner))).run()
    out = {}
    for name in ("roadworks-mpc", "mpc-q1-r10"):
        planner = make_planner(name)
        times, own, degraded = [], [], 0
        for req in requests:
            t0 = time.perf_counter()
            traj = planner.plan(req)
            times.append(time.perf_counter() - t0)
            own.append(traj.solve_time)
            degraded += traj.status.value != "ok"
        out[name] = np.array(times) * 1e3
        t = out[name]
        print(
            f"{name:>14}: {len(requests)} requests (map versions up to "
            f"{max(r.map_version for r in requests)}), planner time median {np.median(t):.2f} ms, "
            f"p95 {np.percentile(t, 95):.2f} ms, max {t.max():.2f} ms (the planner's own "
            f"solve_time median {np.median(own) * 1e3:.2f} ms), not ok {degraded}"
        )
    ratio = np.median(out["roadworks-mpc"]) / np.median(out["mpc-q1-r10"])
    med = np.median(out["roadworks-mpc"])
    print(
        f"  roadworks-mpc / EXP2 mpc-q1-r10 median: {ratio:.2f}  (target <= 10 ms: "
        f"{'met' if med <= 10.0 else 'NOT met'})"
    )
    v.check("EXP4 roadworks-mpc: planner time median", "<= 10 ms", med, "ms", med <= 10)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300, help="camera frames (default 300)")
    ap.add_argument("--duration", type=float, default=30.0, help="roadworks run for the MPC [s]")
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.frames, args.duration = 100, 12.0
    v = Verdicts("bench_exp4", planner_time=True)
    bench_perception(v, args.frames, occlusion=True)
    bench_perception(v, args.frames, occlusion=False)
    bench_mpc(v, args.duration)
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
