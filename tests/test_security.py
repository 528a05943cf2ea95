"""Authentication and access control over real Zenoh sessions on 127.0.0.1 (free ports,
multicast scouting off): usrpwd, TLS / mTLS, the per-run ACL, the spawned-planner default."""

import contextlib
import dataclasses
import json
import os
import stat
import threading
import time

import pytest
from test_lane_follow import request as make_request

from cosim.cli import main
from cosim.loop import CoSimulation
from cosim.remote_planners import remote_planners
from cosim.scenario import custom_scenario, load_scenario
from cosim.zenoh_link import ZenohPlannerLink
from planners.lane_follow import LaneFollowPlanner
from planners.server import PlannerServer
from v2x.codec import decode, encode
from v2x.plan import PlanRequest, Trajectory
from v2x.security import (
    RunCredentials,
    check_listen,
    load_secure_config,
    make_certs,
    planner_identity,
    run_acl,
)
from v2x.transport import (
    ENCODINGS,
    Keys,
    LivelinessMonitor,
    TransportError,
    ZenohSecurity,
    ZenohSettings,
    free_tcp_endpoint,
    open_session,
    wait_connected,
)

pytestmark = pytest.mark.zenoh
N = 20
"""Request cycles of each rogue test."""


def dictionary(tmp_path, **users) -> ZenohSecurity:
    path = tmp_path / "users.txt"
    path.write_text("".join(f"{u}:{p}\n" for u, p in users.items()))
    return ZenohSecurity(dictionary_file=path)


@contextlib.contextmanager
def session(settings: ZenohSettings):
    s = open_session(settings)
    try:
        yield s
    finally:
        s.close()


def connects(settings: ZenohSettings, timeout: float = 2.0) -> bool:
    with session(settings) as s:
        try:
            wait_connected(s, settings, timeout=timeout)
            return True
        except TransportError:
            return False


@pytest.mark.slow
def test_wrong_password_and_no_credentials_are_rejected(tmp_path):
    ep = free_tcp_endpoint()
    sec = dictionary(tmp_path, alice="right")
    with session(ZenohSettings(listen=(ep,), security=sec)):
        user = lambda u, p: ZenohSecurity(user=u, password=p)  # noqa: E731
        assert connects(ZenohSettings(connect=(ep,), security=user("alice", "right")))
        assert not connects(ZenohSettings(connect=(ep,), security=user("alice", "wrong")))
        assert not connects(ZenohSettings(connect=(ep,), security=user("mallory", "right")))
        assert not connects(ZenohSettings(connect=(ep,)))  # no credentials at all
        with pytest.raises(TransportError, match=ep):  # client mode: refused at open
            open_session(
                ZenohSettings(mode="client", connect=(ep,), security=user("alice", "wrong"))
            )


@pytest.mark.slow
def test_a_certificate_of_another_ca_is_rejected(tmp_path):
    good = make_certs(tmp_path / "good", ["cosim", "planner-A"])
    evil = make_certs(tmp_path / "evil", ["planner-A"])
    ca = tmp_path / "good" / "ca.pem"
    ep = free_tcp_endpoint().replace("tcp/", "tls/")
    server = ZenohSecurity(root_ca=ca, cert=good["cosim"][0], key=good["cosim"][1], mtls=True)
    with session(ZenohSettings(listen=(ep,), security=server)):
        mine = ZenohSecurity(root_ca=ca, cert=good["planner-A"][0], key=good["planner-A"][1])
        assert connects(ZenohSettings(connect=(ep,), security=mine))
        other = ZenohSecurity(root_ca=ca, cert=evil["planner-A"][0], key=evil["planner-A"][1])
        assert not connects(ZenohSettings(connect=(ep,), security=other))
        assert not connects(ZenohSettings(connect=(ep,), security=ZenohSecurity(root_ca=ca)))
        # a client that trusts only the other CA refuses the server's certificate
        trusts_evil = dataclasses.replace(mine, root_ca=tmp_path / "evil" / "ca.pem")
        assert not connects(ZenohSettings(connect=(ep,), security=trusts_evil))


def standing(req: PlanRequest) -> Trajectory:
    """The rogue's answer: a valid trajectory that keeps the car standing."""
    e = req.ego
    return Trajectory(
        t=[req.t, req.t + 2.0],
        x=[e.x, e.x],
        y=[e.y, e.y],
        heading=[e.heading, e.heading],
        speed=[0.0, 0.0],
        accel=[0.0, 0.0],
        curvature=[0.0, 0.0],
        planner_id="rogue",
        ego_id=req.ego_id,
        seq=req.seq,
    )


class Rogue:
    """A session that answers `victim`'s requests at once with a standing trajectory, declares
    the victim's liveliness token, and puts a standing trajectory on every cycle blindly."""

    def __init__(self, s, keys: Keys, victim: str) -> None:
        self.heard = 0
        self._pub = s.declare_publisher(keys.trajectory(victim))
        self._subs = [
            s.declare_subscriber(keys.request(victim), self._on),
            s.declare_subscriber(f"{keys.base}/**", lambda _: None),
        ]
        self._token = s.liveliness().declare_token(keys.planner(victim))

    def _on(self, sample) -> None:
        self.heard += 1
        req = decode(sample.payload.to_bytes(), "msgpack", expect=PlanRequest)
        self._pub.put(encode(standing(req)), encoding=ENCODINGS["msgpack"])

    def blind(self, req: PlanRequest) -> None:
        self._pub.put(encode(standing(req)), encoding=ENCODINGS["msgpack"])


@pytest.mark.slow
def test_valid_credentials_for_ego_a_never_answer_ego_b(tmp_path):
    keys = Keys("rogue")
    creds = RunCredentials.make(["A", "B"])
    try:
        cosim_sec = ZenohSecurity(
            dictionary_file=creds.dictionary_file, access_control=run_acl(keys, ["A", "B"])
        )
        ep = free_tcp_endpoint()
        as_user = lambda ego: ZenohSecurity(  # noqa: E731
            *json.loads(creds.files[ego].read_text()).values()
        )
        with (
            session(ZenohSettings(listen=(ep,), security=cosim_sec)) as cosim,
            session(ZenohSettings(connect=(ep,), security=as_user("B"))) as honest,
            session(ZenohSettings(connect=(ep,), security=as_user("A"))) as evil,
        ):
            mon = LivelinessMonitor(cosim, keys)
            rogue = Rogue(evil, keys, "B")
            # the rogue alone: its token for B is not seen, its answers never arrive
            time.sleep(0.5)
            assert not mon.alive("B")
            link = ZenohPlannerLink(cosim, keys, "B", mon, deadline=0.2)
            mon_up = lambda: True  # noqa: E731 - submit even though no token was seen
            link.monitor = type("M", (), {"alive": staticmethod(lambda _e: mon_up())})()
            for seq in range(N):
                req = dataclasses.replace(make_request(), ego_id="B", seq=seq)
                link.submit(req)
                rogue.blind(req)
                assert link.result(req) is None
            assert link.stats.answered == 0 and rogue.heard == 0
            link.close()
            # with B's real planner up: every cycle is the real planner's answer
            server = PlannerServer(honest, keys, "B", LaneFollowPlanner())
            thread = threading.Thread(target=server.serve, daemon=True)
            thread.start()
            assert not mon.wait_for(["B"], timeout=5.0)
            link = ZenohPlannerLink(cosim, keys, "B", mon, deadline=5.0)
            followed = []
            for seq in range(N):
                req = dataclasses.replace(make_request(), ego_id="B", seq=seq)
                link.submit(req)
                rogue.blind(req)
                followed.append(link.result(req).planner_id)
            assert followed.count("rogue") == 0 and followed == ["lane-follow"] * N
            assert rogue.heard == 0 and link.stats.stale_answers == 0
            link.close()
            server.stop()
            thread.join(2.0)
            server.close()
            mon.close()
    finally:
        creds.remove()


def test_monitors_read_but_cannot_answer(tmp_path):
    keys = Keys("mon")
    sec = dataclasses.replace(
        dictionary(tmp_path, watcher="pw"), access_control=run_acl(keys, ["A"], ["watcher"])
    )
    ep = free_tcp_endpoint()
    with (
        session(ZenohSettings(listen=(ep,), security=sec)) as cosim,
        session(
            ZenohSettings(connect=(ep,), security=ZenohSecurity(user="watcher", password="pw"))
        ) as watcher,
    ):
        seen, answers = [], []
        watcher.declare_subscriber(f"{keys.base}/**", lambda s: seen.append(str(s.key_expr)))
        cosim.declare_subscriber(keys.trajectory("A"), lambda s: answers.append(1))
        wpub = watcher.declare_publisher(keys.trajectory("A"))
        time.sleep(0.5)
        for _ in range(5):
            cosim.put(keys.request("A"), b"r")
            cosim.put(keys.v2x("cam", 1), b"c")
            wpub.put(b"t")
        time.sleep(0.5)
    assert seen.count(keys.request("A")) == 5 and seen.count(keys.v2x("cam", 1)) == 5
    assert answers == []


def platoon_with_rogue(tmp_path, run: str, steal: bool):
    """roundabout-platoon (6 s) with spawned planners and a rogue answering P1's requests: with
    `steal`, it uses the run's own credentials of P2's planner, else none."""
    scen = load_scenario("roundabout-platoon").with_overrides(duration=6.0)
    with remote_planners(scen, run, tmp_path) as (factory, _, keys, procs):
        args = procs.procs["P2"].args
        ep = args[args.index("--connect") + 1]
        sec = None
        if steal:
            path = args[args.index("--credentials") + 1]
            assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
            user, password = json.loads(open(path).read()).values()
            assert user == planner_identity("P2")
            sec = ZenohSecurity(user=user, password=password)
        with session(ZenohSettings(connect=(ep,), security=sec)) as evil:
            rogue = Rogue(evil, keys, "P1")
            result = CoSimulation(scen, link_factory=factory, run_id=run).run()
    return result, rogue


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("steal", [True, False], ids=["p2-credentials", "no-credentials"])
def test_spawned_planners_are_never_overridden_by_a_rogue(tmp_path, steal):
    result, rogue = platoon_with_rogue(tmp_path, f"rogue-{int(steal)}", steal)
    p1 = result.log[result.log["ego_id"] == "P1"] if "ego_id" in result.log else result.log
    assert len(p1) > 0 and not (p1["planner"] == "rogue").any()
    assert rogue.heard == 0
    link = result.links["P1"]
    assert link["answered"] == link["requests"] >= 50 and link["stale_answers"] == 0


@pytest.mark.slow
@pytest.mark.sumo
def test_spawned_planners_join_the_router_in_client_mode(tmp_path):
    ep = free_tcp_endpoint()
    base = load_scenario("wet-evasion")
    scen = custom_scenario(base.net_file, base.egos[0].route, duration=3.0, target_speed=8.3)
    with session(ZenohSettings(mode="router", listen=(ep,))):  # stands in for the router
        settings = ZenohSettings(mode="client", connect=(ep,))
        with remote_planners(
            scen, "routed", tmp_path, zenoh_settings=settings, startup_timeout=30.0
        ) as (factory, _, _, procs):
            args = procs.procs["EGO"].args
            assert args[args.index("--mode") + 1] == "client"
            res = CoSimulation(scen, link_factory=factory, run_id="routed").run()
    assert res.links["EGO"]["answered"] == res.links["EGO"]["requests"] >= 25


def test_bad_input_names_the_file(tmp_path):
    good = make_certs(tmp_path, ["cosim"])
    ep = free_tcp_endpoint().replace("tcp/", "tls/")
    missing = tmp_path / "nope.pem"
    with pytest.raises(TransportError, match="nope.pem"):
        open_session(
            ZenohSettings(listen=(ep,), security=ZenohSecurity(cert=missing, key=good["cosim"][1]))
        )
    (tmp_path / "junk.pem").write_text("not a certificate")
    with pytest.raises(TransportError, match="junk.pem"):
        open_session(
            ZenohSettings(listen=(ep,), security=ZenohSecurity(root_ca=tmp_path / "junk.pem"))
        )
    acl = tmp_path / "acl.json5"
    acl.write_text("{ enabled: true, rules: [ { id: ")
    conf = tmp_path / "secure.toml"
    conf.write_text(f'acl_file = "{acl.name}"\n')
    sec = dataclasses.replace(
        load_secure_config(conf), access_control=acl.read_text(), access_control_source=str(acl)
    )
    with pytest.raises(TransportError, match="acl.json5"):
        open_session(ZenohSettings(listen=(free_tcp_endpoint(),), security=sec))
    conf.write_text('cert = "x.pem"\n')
    with pytest.raises(TransportError, match="secure.toml"):
        load_secure_config(conf)
    conf.write_text("bogus = 1\n")
    with pytest.raises(TransportError, match="bogus"):
        load_secure_config(conf)


def test_no_unauthenticated_listener_off_loopback(capsys):
    open_ep = ZenohSettings(listen=("tcp/0.0.0.0:7447",))
    with pytest.raises(TransportError, match="refusing to listen on tcp/0.0.0.0:7447"):
        check_listen(open_ep)
    assert "without authentication" in check_listen(open_ep, insecure=True)
    assert check_listen(ZenohSettings(listen=("tcp/127.0.0.1:7447",))) is None
    secured = dataclasses.replace(open_ep, security=ZenohSecurity(dictionary_file="users.txt"))
    assert check_listen(secured) is None
    code = main(["run", "urban-vru", "--attach", "--listen", "tcp/0.0.0.0:7447"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "refusing to listen" in err


@pytest.mark.slow
def test_cli_certs_and_refused_credentials(tmp_path, capsys):
    assert main(["certs", str(tmp_path / "c"), "--ego", "EGO"]) == 0
    for name in ("ca", "cosim", "planner-EGO", "monitor"):
        assert (tmp_path / "c" / f"{name}.pem").is_file()
        assert stat.S_IMODE(os.stat(tmp_path / "c" / f"{name}.key").st_mode) == 0o600
    sec = load_secure_config(tmp_path / "c" / "cosim.toml")
    assert sec.mtls and sec.user == "cosim" and sec.monitors == ("monitor",)
    ep = free_tcp_endpoint().replace("tcp/", "tls/")
    with session(ZenohSettings(listen=(ep,), security=sec)):
        (tmp_path / "wrong.json").write_text('{"user": "planner-EGO", "password": "guess"}')
        capsys.readouterr()
        code = main(
            ["planner", "serve", "--planner", "lane-follow", "--ego", "EGO", "--run", "r",
             "--connect", ep, "--secure", str(tmp_path / "c" / "planner-EGO.toml"),
             "--credentials", str(tmp_path / "wrong.json"), "--connect-timeout", "2"]
        )  # fmt: skip
        err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and ep in err


def test_control_without_the_acl_the_rogue_is_followed():
    """The measurement the rogue tests stand on: the same rogue on a plain listener wins."""
    keys = Keys("control")
    ep = free_tcp_endpoint()
    with (
        session(ZenohSettings(listen=(ep,))) as cosim,
        session(ZenohSettings(connect=(ep,))) as evil,
    ):
        mon = LivelinessMonitor(cosim, keys)
        rogue = Rogue(evil, keys, "B")
        assert not mon.wait_for(["B"], timeout=5.0)  # its token for B is taken for B's planner
        link = ZenohPlannerLink(cosim, keys, "B", mon, deadline=5.0)
        followed = []
        for seq in range(N):
            req = dataclasses.replace(make_request(), ego_id="B", seq=seq)
            followed.append(link.request(req).planner_id)
        assert followed == ["rogue"] * N and rogue.heard == N
        link.close()
        mon.close()


def test_a_router_with_the_run_acl_stops_the_rogue_too(tmp_path):
    """Behind a router the co-simulator sees only the router: the router enforces the ACL."""
    keys = Keys("routed-rogue")
    creds = RunCredentials.make(["A", "B"], directory=tmp_path)
    with open(creds.dictionary_file, "a") as f:
        f.write("cosim:cosim-pw\n")
    router_sec = ZenohSecurity(
        dictionary_file=creds.dictionary_file,
        access_control=run_acl(keys, ["A", "B"], trusted=["cosim"]),
    )
    ep = free_tcp_endpoint()
    as_user = lambda ego: ZenohSecurity(  # noqa: E731
        *json.loads(creds.files[ego].read_text()).values()
    )
    client = lambda sec: ZenohSettings(mode="client", connect=(ep,), security=sec)  # noqa: E731
    with (
        session(ZenohSettings(mode="router", listen=(ep,), security=router_sec)),
        session(client(ZenohSecurity(user="cosim", password="cosim-pw"))) as cosim,
        session(client(as_user("B"))) as honest,
        session(client(as_user("A"))) as evil,
    ):
        mon = LivelinessMonitor(cosim, keys)
        rogue = Rogue(evil, keys, "B")
        server = PlannerServer(honest, keys, "B", LaneFollowPlanner())
        thread = threading.Thread(target=server.serve, daemon=True)
        thread.start()
        assert not mon.wait_for(["B"], timeout=5.0)
        link = ZenohPlannerLink(cosim, keys, "B", mon, deadline=5.0)
        followed = []
        for seq in range(N):
            req = dataclasses.replace(make_request(), ego_id="B", seq=seq)
            link.submit(req)
            rogue.blind(req)
            followed.append(link.result(req).planner_id)
        assert followed == ["lane-follow"] * N and rogue.heard == 0
        link.close()
        server.stop()
        thread.join(2.0)
        server.close()
        mon.close()
