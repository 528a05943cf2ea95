"""EXP4 timings: the perception pipeline per camera frame and the MPC within dynamic boundaries.

1. Perception: 30 bollards in view (two staggered rows 1.8 m either side of the lane, 3 m apart,
   6-51 m ahead), the ego moving forward at 13.89 m/s, 10 frames/s, scenario noise;
   times `BollardPipeline.frame` (back-projection, association, tracking, boundary fit, map
   update). The simulated camera is timed apart (it is the sensor, not the pipeline).
   Target: <= 5 ms per frame.
2. MPC: the PlanRequests of a closed-loop `roadworks` run (camera + DENM, recorded in-process)
   replayed to a fresh `roadworks-mpc` (warm-started call after call, as in the run) and, as
   the baseline, to EXP2's `mpc-q1-r10` on the same requests (the same solver on the
   reference window alone); times the solve (`Trajectory.solve_time`). Target: median <= 10 ms.

Usage: python benchmarks/bench_exp4.py [--frames 300] [--duration 30]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def bench_perception(frames: int, occlusion: bool = True) -> None:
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
    tp = np.array(t_pipe[10:]) * 1e3
    tc = np.array(t_cam[10:]) * 1e3
    print(
        f"perception ({'with' if occlusion else 'without'} occlusion): {frames} frames, bollards in view {np.mean(n_view):.1f} (min {min(n_view)}), "
        f"boxes per frame {np.mean(n_box):.1f}, tracks at the end {len(pipe.tracker)}"
    )
    print(
        f"  pipeline per frame: median {np.median(tp):.2f} ms, p95 {np.percentile(tp, 95):.2f} ms, "
        f"max {tp.max():.2f} ms  (target <= 5 ms: {'met' if np.median(tp) <= 5.0 else 'NOT met'})"
    )
    print(f"  simulated camera per frame (not part of the pipeline): median {np.median(tc):.2f} ms")


def bench_mpc(duration: float) -> None:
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
        times, degraded = [], 0
        for req in requests:
            traj = planner.plan(req)
            times.append(traj.solve_time)
            degraded += traj.status.value != "ok"
        out[name] = np.array(times[1:]) * 1e3
        t = out[name]
        print(
            f"{name:>14}: {len(requests)} requests (map versions up to "
            f"{max(r.map_version for r in requests)}), solve median {np.median(t):.2f} ms, "
            f"p95 {np.percentile(t, 95):.2f} ms, max {t.max():.2f} ms, not ok {degraded}"
        )
    ratio = np.median(out["roadworks-mpc"]) / np.median(out["mpc-q1-r10"])
    med = np.median(out["roadworks-mpc"])
    print(
        f"  roadworks-mpc / EXP2 mpc-q1-r10 median: {ratio:.2f}  (target <= 10 ms: "
        f"{'met' if med <= 10.0 else 'NOT met'})"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300, help="camera frames (default 300)")
    ap.add_argument("--duration", type=float, default=30.0, help="roadworks run for the MPC [s]")
    args = ap.parse_args()
    bench_perception(args.frames, occlusion=True)
    bench_perception(args.frames, occlusion=False)
    bench_mpc(args.duration)


if __name__ == "__main__":
    main()
