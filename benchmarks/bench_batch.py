"""Batch throughput: the local pool with 1 and 2 jobs, and a Dask LocalCluster against the pool.

1. The same batch (N variants of a scenario, in-process planners) on `LocalPool(1)` and
   `LocalPool(2)`: the throughput ratio (target >= 1.8x on a 2-core machine).
2. The same batch on a Dask LocalCluster on loopback (2 worker processes, 1 thread each, Dask's
   default configuration): Dask's overhead per run against `LocalPool(2)`, in % of the pool's
   wall time per run (target <= 5 %).
3. For reference: the 2-job pool starting every child as a fresh interpreter (`start="exec"`)
   instead of forking it from a warm zygote.

Every executor is warmed up first (zygotes started, Dask workers up) with a batch of 2 variants
that is not timed; the tables of all timed batches are checked to be identical, exactly. The
machine is shared, so all four configurations (the fresh-interpreter pool included) are timed
in the same interleaved rounds (`--repeat`), and each one's fastest round is reported (the least
disturbed by other load), next to its median; the targets are judged on the fastest rounds.
`--quick`: 4 variants x 3 s, 1 round.

    python benchmarks/bench_batch.py [--scenario urban-vru] [--variants 8] [--duration 20] [--seed 0] [--repeat 3] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
from verdict import Verdicts, add_arguments

from cosim.batch.execute import DaskCluster, LocalPool
from cosim.batch.run import BatchConfig, run_batch


def timed(
    executor, cfg: BatchConfig, out: Path, name: str, warm: bool = True
) -> tuple[float, pd.DataFrame]:
    if warm:
        run_batch(
            BatchConfig(cfg.scenario, 2, out / f"{name}-warm", seed=cfg.seed + 1, duration=1.0),
            executor,
        )
    t0 = time.perf_counter()
    result = run_batch(
        BatchConfig(cfg.scenario, cfg.variants, out / name, seed=cfg.seed, duration=cfg.duration),
        executor,
    )
    wall = time.perf_counter() - t0
    assert (result.table["status"] == "ok").all(), result.table["error"].tolist()
    return wall, result.table


class ExecPool(LocalPool):
    """The local pool, every child a fresh `python -m cosim.batch.child`."""

    def run(self, tasks, on_done):
        import threading
        from concurrent.futures import ThreadPoolExecutor, as_completed

        from cosim.batch.task import run_isolated

        stop = threading.Event()
        with ThreadPoolExecutor(self.jobs) as pool:
            futures = {pool.submit(run_isolated, t, stop, "exec"): t for t in tasks}
            for fut in as_completed(futures):
                on_done(futures[fut], fut.result())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="urban-vru")
    ap.add_argument("--variants", type=int, default=8)
    ap.add_argument("--duration", type=float, default=20.0, help="simulated time per run [s]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds per configuration")
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.variants, args.duration, args.repeat = 4, 3.0, 1
    v = Verdicts("bench_batch")
    cfg = BatchConfig(
        args.scenario, args.variants, Path("."), seed=args.seed, duration=args.duration
    )
    out = Path(tempfile.mkdtemp(prefix="bench-batch-"))
    load0 = os.getloadavg()[0]
    walls: dict[str, list[float]] = {"local1": [], "local2": [], "dask": [], "exec2": []}
    tables = []
    try:
        from distributed import LocalCluster

        with LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster:
            dask_ex = DaskCluster(cluster.scheduler_address)
            executors = {
                "local1": LocalPool(1),
                "local2": LocalPool(2),
                "dask": dask_ex,
                "exec2": ExecPool(2),
            }
            try:
                for r in range(args.repeat):
                    for name, ex in executors.items():
                        wall, table = timed(ex, cfg, out, f"{name}-{r}", warm=r == 0)
                        walls[name].append(wall)
                        tables.append(table)
            finally:
                dask_ex.close()
        for t in tables[1:]:
            pd.testing.assert_frame_equal(tables[0], t, check_exact=True)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    n = args.variants
    best = {k: min(v) for k, v in walls.items()}
    med = {k: statistics.median(v) for k, v in walls.items()}
    print(
        f"load average (1 min) at the start {load0:.2f}, at the end {os.getloadavg()[0]:.2f} "
        f"on {os.cpu_count()} cores"
    )
    sim = tables[0]["sim_time"].iloc[0]
    print(
        f"batch: {n} variants of {args.scenario}, {sim:g} s simulated each, in-process planners; "
        f"tables identical across all executors; best (median) of {args.repeat} rounds"
    )
    for k, label in (
        ("local1", "local pool, 1 job "),
        ("local2", "local pool, 2 jobs"),
        ("dask", "Dask, 2 workers x 1 thread"),
    ):
        print(
            f"{label}: {best[k]:6.2f} s ({med[k]:.2f} s)  {best[k] / n:.3f} s per run, "
            f"{n / best[k]:.2f} runs/s"
        )
    ratio = best["local1"] / best["local2"]
    print(
        f"throughput 2 jobs / 1 job: {ratio:.2f}x "
        f"(median {med['local1'] / med['local2']:.2f}x; target >= 1.8x)"
    )
    v.check("batch throughput 2 jobs / 1 job", ">= 1.8x", ratio, "x", ratio >= 1.8)
    over, over_m = (best["dask"] - best["local2"]) / n, (med["dask"] - med["local2"]) / n
    print(
        f"Dask overhead per run vs the 2-job pool: {over * 1e3:+.0f} ms = "
        f"{over / (best['local2'] / n) * 100:+.1f} % (median {over_m * 1e3:+.0f} ms = "
        f"{over_m / (med['local2'] / n) * 100:+.1f} %; target <= 5 %)"
    )
    pct = over / (best["local2"] / n) * 100
    v.check("Dask overhead per run vs the 2-job pool", "<= 5 %", pct, "%", pct <= 5.0)
    we, wm = best["exec2"], med["exec2"]
    print(
        f"local pool, 2 jobs, a fresh interpreter per run: {we:6.2f} s ({wm:.2f} s), "
        f"{we / n:.2f} s per run; the warm zygote saves {(we - best['local2']) / n:.2f} s per run"
    )
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
