"""PlanRequest -> Trajectory round trip over Zenoh, and the cost of V2X in a run.

1. Two peer sessions on loopback (a free port, multicast scouting off); a `PlannerServer` with a
   trivial planner (answers a fixed 2-sample trajectory) in a thread of this process, the
   co-simulator's `ZenohPlannerLink` in another: p50 / p99 / max of the round trip over N
   requests (the real PlanRequest of a scenario, about 14 kB with msgpack). Target (issue 17):
   p50 <= 0.3 ms. Each codec is timed with the reference converters of `v2x.codec_convert` (the
   codec before `v2x.codec_fast`, "before") and with the fast ones ("after"), alternately, in
   the same run, beside a bare Zenoh echo of the same bytes (no codec, no planner); the CPU time
   of one encode + decode of the request and of the answer (this thread's, best of rounds,
   both converters alternately) is printed for both. The same round
   trip in secure mode: usrpwd + the per-run ACL on TCP (what a spawned planner gets by
   default), and mTLS + usrpwd + ACL on TLS (`cosim certs`).
2. A separate-process planner (`cosim planner serve` with lane-follow) for comparison.
3. roundabout-platoon, in-process lane-follow planners, with V2X on and off: wall-time ratio
   (target <= 1.3x).

    python benchmarks/bench_transport.py [--requests 2000] [--converters both] [--round-trip-only] [--quick] [--json FILE]

`--converters` is both, fast or reference. The round-trip target is judged on msgpack, plain,
with the fast converters (unless `--converters reference`); `--round-trip-only` leaves the V2X
verdict unreached (said, exit 1).
`--quick`: 300 requests, V2X ratio over 20 s, 1 run each.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from verdict import Verdicts, add_arguments

import planners.server as server_module
from cosim.loop import CoSimulation
from cosim.remote_planners import remote_planners
from cosim.scenario import load_scenario
from cosim.zenoh_link import ZenohPlannerLink
from planners.base import Planner
from planners.server import PlannerServer
from v2x import codec as codec_module
from v2x.plan import PlanRequest, Trajectory
from v2x.security import RunCredentials, load_credentials, make_certs, run_acl
from v2x.transport import (
    Keys,
    LivelinessMonitor,
    ZenohSecurity,
    ZenohSettings,
    free_tcp_endpoint,
    open_session,
    wait_connected,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_lane_follow import obstacle, request  # noqa: E402


class Trivial(Planner):
    name = "trivial"

    def plan(self, req):
        e = req.ego
        return Trajectory(
            t=[req.t, req.t + 1.0],
            x=[e.x, e.x + 8.0],
            y=[e.y, e.y],
            heading=[0.0, 0.0],
            speed=[8.0, 8.0],
            accel=[0.0, 0.0],
            curvature=[0.0, 0.0],
            planner_id=self.name,
            ego_id=req.ego_id,
            seq=req.seq,
        )


def _replaced_answer(traj, req, solve_time, cycle):
    """The server's answer as it was made before `planners.server.answered`."""
    return dataclasses.replace(
        traj, seq=req.seq, ego_id=req.ego_id, solve_time=solve_time, cycle=cycle
    )


_FAST_ANSWER = server_module.answered


def converters(which: str) -> None:
    """Select the codec's converters: "reference" (the codec before v2x.codec_fast, and the
    server's answer by `dataclasses.replace`) or "fast"."""
    reference = which == "reference"
    codec_module.use_reference_converters(reference)
    server_module.answered = _replaced_answer if reference else _FAST_ANSWER


def codec_cpu(codec: str, n: int = 500, rounds: int = 5) -> float:
    """CPU time of this thread for one encode + decode of the request and of a trivial answer
    [us], the best of `rounds` rounds of n (thread time: Zenoh's own threads left out)."""
    from v2x.codec import decode, encode

    req = base_request()
    traj = Trivial().plan(req)
    for _ in range(50):
        decode(encode(req, codec), codec, expect=PlanRequest)
    best = float("inf")
    for _ in range(rounds):
        c0 = time.thread_time()
        for _ in range(n):
            decode(encode(req, codec), codec, expect=PlanRequest)
            decode(encode(traj, codec), codec, expect=Trajectory)
        best = min(best, (time.thread_time() - c0) / n * 1e6)
    return best


def base_request():
    return request(objects=[obstacle(10.0 + i, oid=f"o{i}") for i in range(20)])


def percentiles(samples):
    a = np.sort(np.asarray(samples)) * 1e3
    return a[len(a) // 2], a[int(len(a) * 0.99)], a[-1]


def secured_pair(keys: Keys, how: str, tmp: Path) -> tuple[ZenohSettings, ZenohSettings]:
    """(co-simulator, planner) settings: "plain", "usrpwd+acl" (TCP) or "mtls+usrpwd+acl"."""
    ep = free_tcp_endpoint()
    if how == "plain":
        return ZenohSettings(listen=(ep,)), ZenohSettings(connect=(ep,))
    creds = RunCredentials.make(["EGO"], directory=tmp)
    user, password = load_credentials(creds.files["EGO"])
    server = ZenohSecurity(
        dictionary_file=creds.dictionary_file, access_control=run_acl(keys, ["EGO"])
    )
    client = ZenohSecurity(user=user, password=password)
    if how == "mtls+usrpwd+acl":
        ep = ep.replace("tcp/", "tls/")
        certs = make_certs(tmp, ["cosim", user])
        ca = tmp / "ca.pem"
        server = dataclasses.replace(
            server, root_ca=ca, cert=certs["cosim"][0], key=certs["cosim"][1], mtls=True
        )
        client = dataclasses.replace(client, root_ca=ca, cert=certs[user][0], key=certs[user][1])
    return ZenohSettings(listen=(ep,), security=server), ZenohSettings(
        connect=(ep,), security=client
    )


def round_trip(n: int, codec: str, how: str = "plain") -> tuple:
    keys = Keys("bench")
    with tempfile.TemporaryDirectory() as tmp:  # the files are read when the sessions open
        sa, sb = secured_pair(keys, how, Path(tmp))
        a = open_session(sa)
        b = open_session(sb)
        wait_connected(b, sb, timeout=5.0)  # refused credentials fail here, not as a hang
    server = PlannerServer(b, keys, "EGO", Trivial(), codec=codec)
    th = threading.Thread(target=server.serve, daemon=True)
    th.start()
    mon = LivelinessMonitor(a, keys)
    mon.wait_for(["EGO"], 5.0)
    link = ZenohPlannerLink(a, keys, "EGO", mon, deadline=1.0, codec=codec)
    base = base_request()
    lat = []
    for seq in range(n + 50):
        req = dataclasses.replace(base, seq=seq)
        t0 = time.perf_counter()
        traj = link.request(req)
        dt = time.perf_counter() - t0
        assert traj is not None and traj.seq == seq
        if seq >= 50:
            lat.append(dt)
    server.stop()
    th.join(2.0)
    for x in (link, mon, server):
        x.close()
    b.close()
    a.close()
    from v2x.codec import encode

    return percentiles(lat), len(encode(base, codec))


def bare_echo(n: int, size: int) -> tuple:
    """Baseline in the same run: the same payload size echoed by a bare Zenoh subscriber in a
    thread (no codec, no planner, no validation)."""
    import queue

    ep = free_tcp_endpoint()
    a = open_session(ZenohSettings(listen=(ep,)))
    b = open_session(ZenohSettings(connect=(ep,)))
    back = b.declare_publisher("bench/echo/back")
    b.declare_subscriber("bench/echo/out", lambda s: back.put(s.payload.to_bytes()))
    answers: queue.Queue = queue.Queue()
    a.declare_subscriber("bench/echo/back", lambda s: answers.put(s.payload.to_bytes()))
    out = a.declare_publisher("bench/echo/out")
    time.sleep(0.3)
    payload = bytes(size)
    lat = []
    for i in range(n + 50):
        t0 = time.perf_counter()
        out.put(payload)
        answers.get(timeout=2.0)
        if i >= 50:
            lat.append(time.perf_counter() - t0)
    b.close()
    a.close()
    return percentiles(lat)


def process_planner(n: int) -> tuple:
    scen = load_scenario("urban-vru")
    with tempfile.TemporaryDirectory() as tmp:
        with remote_planners(scen, "bench-proc", Path(tmp)) as (factory, *_):
            link = factory(scen.egos[0])
            base = request()
            lat = []
            for seq in range(n + 50):
                t0 = time.perf_counter()
                traj = link.request(dataclasses.replace(base, ego_id="EGO", seq=seq))
                dt = time.perf_counter() - t0
                assert traj is not None
                if seq >= 50:
                    lat.append(dt)
            link.close()
    return percentiles(lat)


def v2x_ratio(repeat: int = 3, duration: float = 60.0) -> tuple[float, float]:
    def wall(on: bool) -> float:
        scen = load_scenario("roundabout-platoon").with_overrides(duration=duration, v2x=on)
        scen = dataclasses.replace(
            scen, sim=dataclasses.replace(scen.sim, end_when_egos_done=False)
        )
        t0 = time.perf_counter()
        CoSimulation(scen).run()
        return time.perf_counter() - t0

    off = min(wall(False) for _ in range(repeat))
    on = min(wall(True) for _ in range(repeat))
    return off, on


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=2000)
    ap.add_argument(
        "--round-trip-only", action="store_true", help="only part 1 (plain and secure round trips)"
    )
    ap.add_argument(
        "--converters",
        choices=("both", "fast", "reference"),
        default="both",
        help="the codec's PlanRequest / Trajectory converters to time: before (reference), "
        "after (fast) or both, alternately in this run (default)",
    )
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.requests = 300
    v = Verdicts("bench_transport")
    impls = ("reference", "fast") if args.converters == "both" else (args.converters,)
    judged = impls[-1]
    for codec in ("msgpack", "json"):
        fast = {}
        for impl in impls:
            converters(impl)
            (p50, p99, mx), size = round_trip(args.requests, codec)
            b50, b99, _ = bare_echo(args.requests, size)
            cpu = codec_cpu(codec)
            fast[impl] = p50
            label = "before (reference converters)" if impl == "reference" else "after (fast)"
            print(
                f"round trip, trivial planner in a thread, {codec:7s} ({size} B request), "
                f"{label}: p50 {p50:.3f} ms  p99 {p99:.3f} ms  max {mx:.3f} ms  over "
                f"{args.requests}  (target p50 <= 0.3 ms)"
            )
            print(
                f"    bare Zenoh echo of {size} B, same run: p50 {b50:.3f} ms  p99 {b99:.3f} ms; "
                f"round trip x{p50 / b50:.2f} of the echo at p50; codec CPU per round trip "
                f"(encode + decode of request and answer) {cpu:.1f} us"
            )
        if len(impls) == 2:
            cpu = {}
            for _ in range(3):  # alternately: a change of the machine's speed hits both
                for impl in impls:
                    converters(impl)
                    cpu[impl] = min(cpu.get(impl, float("inf")), codec_cpu(codec))
            print(
                f"    {codec}: after / before at p50 {fast['fast'] / fast['reference']:.2f}; "
                f"codec CPU per round trip, alternately: before {cpu['reference']:.1f} us, "
                f"after {cpu['fast']:.1f} us (x{cpu['fast'] / cpu['reference']:.2f})"
            )
        converters(judged)
        if codec == "msgpack":
            v.check(
                f"PlanRequest -> Trajectory round trip, msgpack ({judged} converters): p50",
                "<= 0.3 ms",
                fast[judged],
                "ms",
                fast[judged] <= 0.3,
                note=f"load {os.getloadavg()[0]:.2f}",
            )
        p50 = fast[judged]
        for how in ("usrpwd+acl", "mtls+usrpwd+acl"):
            (s50, s99, smx), _ = round_trip(args.requests, codec, how)
            print(
                f"    secure, {how:15s}: p50 {s50:.3f} ms  p99 {s99:.3f} ms  max {smx:.3f} ms; "
                f"x{s50 / p50:.2f} of plain at p50"
            )
    if args.round_trip_only:
        v.unreached("V2X on / off wall time", "<= 1.3x", "not run (--round-trip-only)")
        return v.finish(args.json)
    p50, p99, mx = process_planner(min(args.requests, 500))
    print(
        f"round trip, lane-follow in its own process, msgpack: p50 {p50:.3f} ms  p99 {p99:.3f} ms  "
        f"max {mx:.3f} ms  over {min(args.requests, 500)}"
    )
    dur = 20.0 if args.quick else 60.0
    off, on = v2x_ratio(1 if args.quick else 3, dur)
    print(
        f"roundabout-platoon {dur:g} s, in-process planners: V2X off {off:.2f} s, on {on:.2f} s "
        f"wall; ratio {on / off:.2f}x  (target <= 1.3x)"
    )
    v.check("V2X on / off wall time, roundabout-platoon", "<= 1.3x", on / off, "x", on / off <= 1.3)
    return v.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
