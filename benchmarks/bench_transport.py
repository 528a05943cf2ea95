"""PlanRequest -> Trajectory round trip over Zenoh, and the cost of V2X in a run.

1. Two peer sessions on loopback (a free port, multicast scouting off); a `PlannerServer` with a
   trivial planner (answers a fixed 2-sample trajectory) in a thread of this process, the
   co-simulator's `ZenohPlannerLink` in another: p50 / p99 / max of the round trip over N
   requests (the real PlanRequest of a scenario, about 13 kB with msgpack). Targets: p50 <= 0.5 ms.
   The same round trip in secure mode, in the same run: usrpwd + the per-run ACL on TCP (what
   a spawned planner gets by default), and mTLS + usrpwd + ACL on TLS (`cosim certs`).
2. A separate-process planner (`cosim planner serve` with lane-follow) for comparison.
3. roundabout-platoon, in-process lane-follow planners, with V2X on and off: wall-time ratio
   (target <= 1.3x).

    python benchmarks/bench_transport.py [--requests 2000] [--round-trip-only] [--quick] [--json FILE]

The round-trip target is judged on msgpack, plain; `--round-trip-only` leaves the V2X verdict
unreached (said, exit 1). `--quick`: 300 requests, V2X ratio over 20 s, 1 run each.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from verdict import Verdicts, add_arguments

from cosim.loop import CoSimulation
from cosim.remote_planners import remote_planners
from cosim.scenario import load_scenario
from cosim.zenoh_link import ZenohPlannerLink
from planners.base import Planner
from planners.server import PlannerServer
from v2x.plan import Trajectory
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
    base = request(objects=[obstacle(10.0 + i, oid=f"o{i}") for i in range(20)])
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
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.requests = 300
    v = Verdicts("bench_transport")
    for codec in ("msgpack", "json"):
        (p50, p99, mx), size = round_trip(args.requests, codec)
        b50, b99, _ = bare_echo(args.requests, size)
        print(
            f"round trip, trivial planner in a thread, {codec:7s} ({size} B request): "
            f"p50 {p50:.3f} ms  p99 {p99:.3f} ms  max {mx:.3f} ms  over {args.requests}  (target p50 <= 0.5 ms)"
        )
        print(
            f"    baseline in the same run, bare Zenoh echo of {size} B: p50 {b50:.3f} ms  "
            f"p99 {b99:.3f} ms; PlanRequest/Trajectory overhead x{p50 / b50:.2f} at p50"
        )
        if codec == "msgpack":
            v.check(
                "PlanRequest -> Trajectory round trip, msgpack: p50",
                "<= 0.5 ms",
                p50,
                "ms",
                p50 <= 0.5,
            )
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
