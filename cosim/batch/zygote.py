"""A warm process that forks one child per variant: the fast start that works everywhere.

`python -m cosim.batch.zygote` imports the co-simulator once (`cosim.batch.preload`), then
reads one request per line on stdin (JSON: task, result file, log file, crash flag), forks a
child that runs `child.child_entry`, answers `{"pid": ...}`, waits for the child and answers
`{"exit": code}` (negative: killed by that signal). One request at a time; it exits when its
stdin closes. The zygote is single-threaded and started with `subprocess`, so it works where
multiprocessing may not start children (inside Dask's daemonic worker processes) and costs a
fork (milliseconds) instead of an interpreter start and imports (1.5-4 s) per variant.

`Zygote` is the client side; a `ZygotePool` lends one zygote to each variant that runs at a
time and starts another when none is free or one has died. A local pool owns its `ZygotePool`;
elsewhere (a Dask worker) the process-wide pool keeps its zygotes warm until the process exits.
"""

from __future__ import annotations

import atexit
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager


def serve() -> int:
    """The zygote's loop (in the zygote process)."""
    from . import preload  # noqa: F401
    from .child import child_entry

    for line in sys.stdin:
        if not line.strip():
            continue
        req = json.loads(line)
        pid = os.fork()
        if pid == 0:  # the child: never returns into this loop
            code = 1
            try:
                child_entry(req["task"], req["result"], req["log"], req["crash"])
                code = 0
            finally:
                os._exit(code)
        print(json.dumps({"pid": pid}), flush=True)
        _, status = os.waitpid(pid, 0)
        print(json.dumps({"exit": os.waitstatus_to_exitcode(status)}), flush=True)
    return 0


class Zygote:
    """Client of one zygote process."""

    def __init__(self) -> None:
        from .task import child_environment

        self._err = tempfile.TemporaryFile()  # its own errors (an import failing, ...)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "cosim.batch.zygote"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._err,
            start_new_session=True,
            env=child_environment(),
        )
        self._buf = b""
        self._broken = False

    def _reason(self) -> str:
        """': <last line of its stderr>', or ''."""
        try:
            self._err.seek(0)
            lines = [
                ln.strip()
                for ln in self._err.read().decode(errors="replace").splitlines()
                if ln.strip()
            ]
        except (OSError, ValueError):
            return ""
        return f": {lines[-1]}" if lines else ""

    def alive(self) -> bool:
        return not self._broken and self.proc.poll() is None

    def close(self) -> None:
        """Close its stdin (it exits) and reap it."""
        self._broken = True
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc.stdout.close()
        self._err.close()

    def _line(self, timeout: float | None) -> dict | None:
        """The next answer, or None if none came within `timeout` [s]."""
        deadline = None if timeout is None else time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        while b"\n" not in self._buf:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                return None
            chunk = os.read(fd, 65536)
            if not chunk:
                self._broken = True
                raise ChildProcessError(f"the batch zygote process exited{self._reason()}")
            self._buf += chunk
        line, self._buf = self._buf.split(b"\n", 1)
        return json.loads(line)

    def start(self, task: dict, result: str, log: str, crash: bool) -> "ZygoteChild":
        req = {"task": task, "result": result, "log": log, "crash": crash}
        try:
            self.proc.stdin.write((json.dumps(req) + "\n").encode())
            self.proc.stdin.flush()
        except OSError:  # BrokenPipeError: it is gone
            self._broken = True
            raise ChildProcessError(f"the batch zygote process exited{self._reason()}") from None
        answer = self._line(timeout=60.0)
        if answer is None or "pid" not in answer:
            self._broken = True
            raise ChildProcessError("the batch zygote did not fork a child")
        return ZygoteChild(self, answer["pid"])


class ZygoteChild:
    """A child forked by a zygote, with the interface of `task.run_isolated`'s handles."""

    def __init__(self, zygote: Zygote, pid: int) -> None:
        self.zygote, self.pid, self.exitcode = zygote, pid, None

    def wait(self, timeout: float) -> int | None:
        if self.exitcode is None:
            answer = self.zygote._line(timeout)
            if answer is not None:
                self.exitcode = int(answer["exit"])
        return self.exitcode

    def stop(self) -> None:
        if self.exitcode is not None or not self.zygote.alive():
            return
        for sig, grace in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 30.0)):
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass
            try:
                if self.wait(grace) is not None:
                    return
            except ChildProcessError:
                return


class ZygotePool:
    """Zygotes lent out one per running variant."""

    _default: "ZygotePool | None" = None
    _default_lock = threading.Lock()

    def __init__(self) -> None:
        self._free: list[Zygote] = []
        self._all: list[Zygote] = []
        self._lock = threading.Lock()
        atexit.register(self.close)  # a pool nobody closed still leaves no process behind

    @classmethod
    def process_default(cls) -> "ZygotePool":
        """This process's own pool (closed when the process exits)."""
        with cls._default_lock:
            if cls._default is None:
                cls._default = cls()
            return cls._default

    @contextmanager
    def lease(self):
        with self._lock:
            z = self._free.pop() if self._free else None
        if z is not None and not z.alive():
            z.close()
            z = None
        if z is None:
            z = Zygote()
            with self._lock:
                self._all.append(z)
        try:
            yield z
        finally:
            with self._lock:
                self._free.append(z)

    def close(self) -> None:
        with self._lock:
            zs, self._all, self._free = self._all, [], []
        for z in zs:
            z.close()


if __name__ == "__main__":
    sys.exit(serve())
