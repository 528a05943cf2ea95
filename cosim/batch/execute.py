"""Where the variants run: a local pool, or a Dask distributed cluster.

Both run every variant through `task.run_isolated` -- one child process per simulation -- so a
crash is an error row in both, and both give the same rows: a run is a pure function of its task.

- `LocalPool(jobs)`: `jobs` threads, each waiting on one child process at a time (the threads
  only wait; the simulations run in the children, one per core by default), forked from warm
  zygote processes (by default the process's own, kept from one batch to the next).
- `DaskCluster(address)`: a `distributed.Client` on a running scheduler; each variant is one
  task, and each task starts its simulation's child process on the worker that runs it (from a
  zygote that the worker keeps warm). Give the workers one thread each (`--nthreads 1`) for one
  simulation per worker process; with more threads a worker runs that many simulations at
  once, each still in its own process. The workers need this package installed (and a
  scenario given by path must exist there).

Ctrl-C: the local pool stops its children and returns at once; on Dask the pending tasks are
cancelled (a simulation already running on a worker runs to its end, its result is dropped).
"""

from __future__ import annotations

import threading
import uuid
from concurrent.futures import ThreadPoolExecutor, as_completed
from typing import Callable, Protocol, Sequence

from .errors import BatchError
from .task import VariantTask, error_row, run_isolated
from .zygote import ZygotePool

OnDone = Callable[[VariantTask, dict], None]


class Executor(Protocol):
    """Runs tasks and reports each finished one through `on_done` in the calling thread."""

    description: str

    def run(self, tasks: Sequence[VariantTask], on_done: OnDone) -> None: ...

    def close(self) -> None: ...


class LocalPool:
    """`jobs` simulations at a time on this machine."""

    def __init__(self, jobs: int, zygotes: ZygotePool | None = None) -> None:
        if jobs < 1:
            raise BatchError(f"--jobs must be >= 1, got {jobs}")
        self.jobs = jobs
        self.zygotes = zygotes or ZygotePool.process_default()
        """Where the children are forked from: the caller's pool (the caller closes it), or this
        process's own (closed when the process exits, warm for the next batch until then)."""
        self.description = f"local pool, {jobs} job{'s' if jobs > 1 else ''}"

    def run(self, tasks: Sequence[VariantTask], on_done: OnDone) -> None:
        stop = threading.Event()
        pool = ThreadPoolExecutor(max_workers=self.jobs, thread_name_prefix="cosim-batch")
        try:
            futures = {pool.submit(run_isolated, t, stop, zygotes=self.zygotes): t for t in tasks}
            for fut in as_completed(futures):
                try:
                    row = fut.result()
                except Exception as exc:  # not the run's failure: the machinery around it
                    row = error_row(futures[fut], f"{type(exc).__name__}: {exc}".splitlines()[0])
                if row is not None:
                    on_done(futures[fut], row)
        except BaseException:
            stop.set()  # children are stopped by their threads; queued tasks never start
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)

    def close(self) -> None:
        pass  # the zygotes belong to the caller or to the process, not to this pool


class DaskCluster:
    """A Dask distributed scheduler at `address` (e.g. tcp://10.0.0.5:8786)."""

    def __init__(self, address: str, timeout: float = 10.0) -> None:
        from distributed import Client

        if "://" not in address:
            raise BatchError(
                f"--dask-scheduler takes an address like tcp://HOST:PORT, got '{address}'"
            )
        try:
            self.client = Client(address, timeout=timeout, set_as_default=False)
        except Exception as exc:  # OSError, TimeoutError, ValueError from distributed
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise BatchError(f"cannot reach the Dask scheduler at {address}: {msg}") from None
        workers = self.client.scheduler_info().get("workers", {})
        self.description = f"Dask scheduler {address}, {len(workers)} workers"

    def run(self, tasks: Sequence[VariantTask], on_done: OnDone) -> None:
        from distributed import as_completed as dask_completed

        token = uuid.uuid4().hex[:8]
        futures = {
            self.client.submit(
                run_isolated, t, key=f"cosim-{t.variant_id}-{token}", pure=False, retries=0
            ): t
            for t in tasks
        }
        try:
            for fut in dask_completed(list(futures), loop=self.client.loop):
                task = futures[fut]
                try:
                    row = fut.result()
                except Exception as exc:  # KilledWorker, a lost worker, ...
                    row = error_row(task, f"Dask: {type(exc).__name__}: {exc}".splitlines()[0])
                if row is not None:
                    on_done(task, row)
        except BaseException:
            self.client.cancel(list(futures))
            raise

    def close(self) -> None:
        self.client.close()
