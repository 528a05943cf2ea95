"""Planners as separate processes, reached over Zenoh.

`remote_planners(...)` opens the co-simulator's Zenoh session, starts one
`cosim planner serve` process per ego (or, with `attach=True`, waits for planners started
elsewhere), waits for their liveliness tokens, and yields the link factory the loop uses. On the
way out -- normal end, an exception, Ctrl-C -- every process it started is stopped (SIGTERM,
then SIGKILL after a grace period) and reaped: no orphans. Each planner process also watches the
co-simulator's pid and exits by itself if the co-simulator dies without cleaning up.

Secure by default: in peer mode the co-simulator's listener accepts only peers that
authenticate (Zenoh usrpwd) and enforces a per-run ACL (`v2x.security.run_acl`): the planner
process of ego E gets credentials made for this run (`planner-E`, a random password, in a 0600
file passed with `--credentials`) and may put only on E's trajectory key, declare only E's
liveliness token, and receive only E's requests and the run's V2X keys. With `--mode client`
(a router) the planners join the same router, with the same endpoints and `--secure` config;
who may do what is then the router's ACL, not the co-simulator's.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

from v2x.security import RunCredentials, for_run
from v2x.transport import (
    Keys,
    LivelinessMonitor,
    ZenohSecurity,
    ZenohSettings,
    free_tcp_endpoint,
    open_session,
)

from .errors import CosimError
from .scenario import EgoSpec, Scenario
from .zenoh_link import LOCKSTEP_DEADLINE, ZenohPlannerLink


class PlannerStartError(CosimError):
    """A planner process did not come up (no liveliness token in time, or it exited)."""


@dataclass
class PlannerProcesses:
    """The planner processes of a run."""

    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    logs: dict[str, Path] = field(default_factory=dict)

    def start(
        self,
        ego: EgoSpec,
        run: str,
        endpoint: str | tuple[str, ...],
        codec: str,
        log_dir: Path,
        v2x_codec: str | None = None,
        *,
        mode: str = "peer",
        credentials: Path | None = None,
        secure: Path | None = None,
    ) -> None:
        """Start ego's planner process; it connects to `endpoint`(s) in Zenoh `mode`, with the
        usrpwd `credentials` file and the `--secure` config `secure` (TLS files) if given."""
        log_path = log_dir / f"planner-{ego.id}.log"
        cmd = [
            sys.executable,
            "-m",
            "cosim.cli",
            "planner",
            "serve",
            "--planner",
            ego.planner,
            "--ego",
            ego.id,
            "--run",
            run,
            "--mode",
            mode,
            *(
                a
                for ep in ((endpoint,) if isinstance(endpoint, str) else endpoint)
                for a in ("--connect", ep)
            ),
            "--codec",
            codec,
            "--parent-pid",
            str(os.getpid()),
        ]
        if v2x_codec is not None:
            cmd += ["--v2x-codec", v2x_codec]
        if secure is not None:
            cmd += ["--secure", str(secure)]
        if credentials is not None:
            cmd += ["--credentials", str(credentials)]
        for key, value in sorted(ego.planner_options.items()):
            cmd += [
                "--option",
                f"{key}={value!r}" if not isinstance(value, str) else f"{key}={value}",
            ]
        with open(log_path, "wb") as out:
            self.procs[ego.id] = subprocess.Popen(
                cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT
            )
        self.logs[ego.id] = log_path

    def exited(self) -> dict[str, int]:
        return {e: p.returncode for e, p in self.procs.items() if p.poll() is not None}

    def stop(self, grace: float = 3.0) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                try:
                    p.send_signal(signal.SIGCONT)  # a stopped process cannot act on SIGTERM
                    p.terminate()
                except ProcessLookupError:
                    pass
        end = time.monotonic() + grace
        for p in self.procs.values():
            try:
                p.wait(timeout=max(end - time.monotonic(), 0.01))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


STARTUP_TIMEOUT_ENV = "COSIM_PLANNER_STARTUP_TIMEOUT"
"""Environment variable: the planners' start-up timeout [s] when none is given (default 60; the
slow tests raise it, as a loaded machine builds a CasADi planner slowly)."""


@contextmanager
def remote_planners(
    scenario: Scenario,
    run: str,
    log_dir: Path,
    *,
    zenoh_settings: ZenohSettings | None = None,
    attach: bool = False,
    codec: str = "msgpack",
    deadline: float = LOCKSTEP_DEADLINE,
    startup_timeout: float | None = None,
    v2x_codec: str | None = None,
):
    """Yield `(link_factory, session, keys, processes)` for a run whose planners live in other
    processes. With `v2x_codec`, each planner process also listens to the run's V2X keys in that
    codec (`cosim planner serve --v2x-codec`).

    Security: `zenoh_settings.security` (a `--secure` config: usrpwd, TLS / mTLS, ACL file,
    monitors); without one, spawned planners in peer mode still get per-run credentials and the
    co-simulator's listener the per-run ACL.
    """
    if startup_timeout is None:  # how long the planners may take to come up [s]
        startup_timeout = float(os.environ.get(STARTUP_TIMEOUT_ENV, "60"))
    keys = Keys(run)
    settings = zenoh_settings or ZenohSettings()
    egos = [e.id for e in scenario.egos]
    given = settings.security
    creds: RunCredentials | None = None
    if settings.mode == "client":
        # the planners join the same router with the same credentials; the co-simulator's
        # only peer is the router, so an ACL here could not tell planners apart: the router's
        endpoints = settings.connect
    else:
        if not attach and not settings.listen:
            settings = replace(settings, listen=(free_tcp_endpoint(),))
        endpoints = tuple(ep.replace("0.0.0.0", "127.0.0.1") for ep in settings.listen[:1])
        if not attach or given is not None:
            sec, creds = for_run(given or ZenohSecurity(), keys, egos, planners_spawned=not attach)
            settings = replace(settings, security=sec)
    try:
        session = open_session(settings)
    except BaseException:
        if creds is not None:
            creds.remove()
        raise
    procs = PlannerProcesses()
    monitor = None
    try:
        monitor = LivelinessMonitor(session, keys)
        if not attach:
            for ego in scenario.egos:
                procs.start(
                    ego,
                    run,
                    endpoints,
                    codec,
                    log_dir,
                    v2x_codec,
                    mode=settings.mode,
                    credentials=None if creds is None else creds.files[ego.id],
                    secure=None if given is None else given.config_file,
                )
        missing = _wait(monitor, procs, [e.id for e in scenario.egos], startup_timeout)
        if missing:
            how = "started elsewhere with `cosim planner serve`" if attach else "started"
            raise PlannerStartError(
                f"no planner for ego(s) {', '.join(sorted(missing))} came up within "
                f"{startup_timeout:g} s (planners {how}, run id '{run}', key "
                f"{keys.planner('<ego>')}){_log_hint(procs, missing)}"
            )

        def factory(spec: EgoSpec):
            return ZenohPlannerLink(session, keys, spec.id, monitor, deadline=deadline, codec=codec)

        yield factory, session, keys, procs
    finally:
        procs.stop()
        if monitor is not None:
            monitor.close()
        session.close()
        if creds is not None:
            creds.remove()


def _wait(monitor: LivelinessMonitor, procs: PlannerProcesses, egos, timeout: float) -> set[str]:
    end = time.monotonic() + timeout
    missing = set(egos)
    while missing and time.monotonic() < end:
        missing = monitor.wait_for(egos, timeout=min(0.2, max(end - time.monotonic(), 0.0)))
        dead = set(procs.exited()) & missing
        if dead:
            return missing
    return missing


def _log_hint(procs: PlannerProcesses, missing) -> str:
    for ego in sorted(missing):
        path = procs.logs.get(ego)
        code = procs.exited().get(ego)
        if path is not None and path.is_file():
            lines = [l for l in path.read_text(errors="replace").splitlines() if l.strip()]
            last = lines[-1] if lines else "no output"
            state = f"exited with code {code}" if code is not None else "still running"
            return f"; planner of {ego} {state}: {last}"
    return ""
