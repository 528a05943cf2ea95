"""`cosim`: the command line. A thin layer over typed functions; the only place that turns
library errors into one-line messages and exit codes."""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path

from hdmap.errors import MapError
from planners.errors import PlannerError
from v2x.transport import TransportError

from . import cli_batch, cli_replay, cli_search
from .errors import CosimError, ScenarioError
from .links import LOCKSTEP_DEADLINE

EXIT_ERROR = 2
EXIT_BROKEN_PIPE = 141
"""Exit status when the reader of the output went away (128 + SIGPIPE, as a shell reports it)."""
MCAP_BY_DEFAULT = False
"""`cosim run` records run.mcap only with --mcap. The recording runs in a child process
(`cosim.recording.ProcessRecorder`): its hooks cost the loop's process about 3.5 % of a run,
but the child adds about 30 % of the run's CPU elsewhere, so on a 2-core machine the main job's
wall time grows by a median of 4-12 % (12 pairs: +4.0 %, interval -1.1 to +14.2 %;
`benchmarks/bench_recording.py`, figures in docs/recording.md and docs/benchmarks.md), and a
recording takes 430 kB per simulated second: not by default."""
V2X_CODEC_CHOICES = ("etsi-uper", "msgpack", "json")
"""`--v2x-codec` choices (`v2x.v2x_codec.V2X_CODECS`, spelled here to keep `--help` import-light)."""


def _cmd_scenarios(args) -> int:
    from sumo_nets import scenario_names

    from .scenario import load_scenario

    names = scenario_names()
    width = max(len(n) for n in names)
    for name in names:
        scen = load_scenario(name)
        print(f"{name.ljust(width)}  {scen.info.description}")
    return 0


def _route_edges(text: str) -> tuple:
    """`--route`: comma-separated edge ids (a leading `-` as written), or a SUMO route file
    (plain or .gz): its first route's edge ids, or its first trip as (from, to, (via, ...)),
    which the caller routes."""
    from .routes import looks_like_file, parse_edge_list, route_from_file

    return route_from_file(Path(text)) if looks_like_file(text) else parse_edge_list(text)


def _user_scenario(args):
    """The one-ego scenario of `--net` with its route and generated traffic (no run yet)."""
    import tempfile

    from .routes import RouteInputError, random_route, read_sumo_net, shortest_route
    from .scenario import custom_scenario
    from .traffic import generate_traffic

    net_file = Path(args.net)
    net = read_sumo_net(net_file)
    seed = 42 if args.seed is None else args.seed
    duration = args.duration or 60.0
    given = [
        o
        for o, on in (
            ("--route", args.route is not None),
            ("--from/--to", args.from_edge is not None or args.to_edge is not None),
            ("--random-route", args.random_route is not None),
        )
        if on
    ]
    if len(given) != 1:
        raise RouteInputError(
            "--net needs exactly one of --route EDGE,EDGE,... (or a route file), "
            f"--from EDGE --to EDGE [--via EDGE ...], --random-route [M]; got {len(given)}"
            + (f" ({', '.join(given)})" if given else "")
        )
    how: dict = {}
    if args.route is not None:
        got = _route_edges(args.route)
        if len(got) == 3 and isinstance(got[2], tuple):
            route = shortest_route(net, got[0], got[1], got[2])
            how = {"trip": {"from": got[0], "to": got[1], "via": list(got[2])}}
        else:
            route = got
        how["route"] = args.route
    elif args.random_route is not None:
        route = random_route(net, seed, args.random_route)
        how = {"random_route": {"length": args.random_route, "seed": seed}}
    else:
        if args.from_edge is None or args.to_edge is None:
            raise RouteInputError("--from and --to go together")
        route = shortest_route(net, args.from_edge, args.to_edge, tuple(args.via or ()))
        how = {"from": args.from_edge, "to": args.to_edge, "via": list(args.via or ())}
    traffic = [Path(t) for t in args.traffic or ()]
    generated, recipe = None, None
    if args.traffic_period is not None:
        generated = Path(tempfile.mkdtemp(prefix=".generated-", dir=_out_dir(args)))
        try:
            files, recipe = generate_traffic(
                net_file,
                net,
                generated,
                period=args.traffic_period,
                seed=seed,
                end=duration,
                connected_share=args.connected_share,
                keep_clear=(route[0],),
            )
        except BaseException:
            _remove(generated)
            raise
        traffic.extend(files)
    elif args.connected_share:
        raise RouteInputError("--connected-share needs --traffic-period")
    try:
        scen = custom_scenario(
            net_file,
            route,
            tuple(traffic),
            duration=duration,
            seed=seed,
            target_speed=args.target_speed,
            net=net,
        )
    except BaseException:
        if generated is not None:
            _remove(generated)
        raise
    provenance = {"route_from": how, "route": list(route)}
    if recipe is not None:
        from .traffic import recipe_dict

        provenance["traffic"] = recipe_dict(recipe)
    return scen, generated, provenance


def _out_dir(args) -> Path:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    return out


def _remove(folder: Path) -> None:
    import shutil

    shutil.rmtree(folder, ignore_errors=True)


def _cmd_run(args) -> int:
    from .recording.live import check_free, parse_address
    from .rundir import check_writable
    from .scenario import load_scenario

    # bad output, live-view or scenario input: one line before anything is built or started,
    # and before the plug-ins, planners and solvers are imported (about 2 s)
    check_writable(Path(args.out))
    live = None if args.foxglove is None else parse_address(args.foxglove)
    if live is not None and live[1]:
        check_free(*live)
    generated, provenance = None, None
    if args.net is not None:
        scen, generated, provenance = _user_scenario(args)
    else:
        if args.scenario is None:
            raise ScenarioError("give a SCENARIO (see `cosim scenarios`) or --net with --route")
        for opt, val in (
            ("--route", args.route),
            ("--from", args.from_edge),
            ("--to", args.to_edge),
            ("--random-route", args.random_route),
            ("--traffic-period", args.traffic_period),
        ):
            if val is not None:
                raise ScenarioError(f"{opt} needs --net")
        scen = load_scenario(args.scenario)
    from tqdm import tqdm

    from .features import FEATURES
    from .metrics import summary_table
    from .recording import MCAP_NAME
    from .runner import EXIT_ARTEFACT_FAILED, run_scenario

    scen = scen.with_overrides(
        duration=args.duration if args.net is None else None,
        seed=args.seed if args.net is None else None,
        v2x_loss=args.v2x_loss,
        v2x_latency=None if args.v2x_latency_ms is None else args.v2x_latency_ms / 1e3,
        v2x=False if args.no_v2x else None,
        features={name: f.run_overrides(args) for name, f in FEATURES.items()},
    )
    bars: list = []

    def progress(t: float) -> None:
        # made on the first tick, once SUMO runs, so that a failed start prints only its error
        if not bars:
            bars.append(
                tqdm(
                    total=round(scen.info.duration, 2),
                    unit="sim s",
                    desc=scen.name,
                    bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} "
                    "sim s [{elapsed}<{remaining}]",
                    disable=args.quiet,
                )
            )
        bars[0].update(round(t, 2) - bars[0].n)

    planners = "in-process" if args.in_process else ("attach" if args.attach else "process")
    try:
        run_dir, result, metrics = run_scenario(
            scen,
            Path(args.out),
            gui=args.gui,
            planners=planners,
            zenoh_settings=_zenoh_settings(args),
            codec=args.codec,
            deadline=args.deadline,
            sync=args.sync,
            run_id=args.run_id,
            progress=progress,
            v2x_codec=args.v2x_codec,
            pcap=None if args.pcap is None else Path(args.pcap),
            generated=generated,
            provenance=provenance,
            mcap=args.mcap,
            foxglove=live,
        )
    finally:
        if bars:
            bars[0].close()
        if generated is not None:
            _remove(generated)  # moved into the run directory unless the run failed
    print(summary_table(metrics))
    failed = [e for e in result.events if e.kind == "artefact-failed"]
    for e in failed:
        print(f"cosim: warning: {e.detail} (the run directory is complete)", file=sys.stderr)
    if args.pcap is not None:
        print(f"pcap: {metrics['run']['v2x'].get('pcap_frames', 0)} frames in {args.pcap}")
    if args.mcap and (run_dir / MCAP_NAME).exists():
        print(f"recording: {run_dir / MCAP_NAME} (open it in Foxglove: docs/recording.md)")
    print(f"run directory: {run_dir}")
    return EXIT_ARTEFACT_FAILED if failed else 0


def _zenoh_settings(args):
    """The Zenoh settings of `args`, with `--secure` / `--credentials`; refuses a listener off
    loopback without authentication unless `--insecure` (then warns)."""
    from dataclasses import replace

    from v2x.security import check_listen, load_credentials, load_secure_config
    from v2x.transport import ZenohSecurity, ZenohSettings

    sec = None if args.secure is None else load_secure_config(Path(args.secure))
    if args.credentials is not None:
        user, password = load_credentials(Path(args.credentials))
        sec = replace(sec or ZenohSecurity(), user=user, password=password)
    settings = ZenohSettings(
        mode=args.mode,
        listen=tuple(args.listen or ()),
        connect=tuple(args.connect or ()),
        multicast_scouting=args.multicast_scouting,
        security=sec,
    )
    warning = check_listen(settings, insecure=args.insecure)
    if warning:
        print(f"cosim: warning: {warning}", file=sys.stderr)
    return settings


def _add_zenoh_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("Zenoh network (default: peer on loopback, no router, no multicast)")
    g.add_argument(
        "--mode", choices=("peer", "client"), default="peer", help="Zenoh mode (default: peer)"
    )
    g.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help="endpoint to connect to, e.g. tcp/10.0.0.5:7447 or tls/host:7447 (repeatable)",
    )
    g.add_argument(
        "--listen",
        action="append",
        metavar="ENDPOINT",
        help="endpoint to listen on, e.g. tls/0.0.0.0:7447 (repeatable; off loopback only "
        "with --secure authentication, or --insecure)",
    )
    g.add_argument(
        "--multicast-scouting", action="store_true", help="discover peers by UDP multicast"
    )
    g.add_argument(
        "--secure",
        metavar="CONFIG",
        help="TOML with this process's user/password, TLS / mTLS files, ACL and monitors "
        "(`cosim certs DIR` writes them; see docs/planners.md)",
    )
    g.add_argument(
        "--credentials",
        metavar="FILE",
        help='JSON {"user": ..., "password": ...}: this process\'s Zenoh usrpwd identity',
    )
    g.add_argument(
        "--insecure",
        action="store_true",
        help="allow listening off loopback without authentication (prints a warning)",
    )


def _cmd_certs(args) -> int:
    from v2x.security import write_setup

    egos = list(args.ego or ())
    if args.scenario is not None:
        from .scenario import load_scenario

        egos += [e.id for e in load_scenario(args.scenario).egos if e.id not in egos]
    if not egos:
        raise ScenarioError("cosim certs needs --ego ID (repeatable) or --scenario NAME")
    hosts = ("localhost", "127.0.0.1", *(args.host or ()))
    monitors = tuple(args.monitor or ("monitor",))
    for path in write_setup(Path(args.dir), egos, monitors, hosts, run=args.run):
        print(f"wrote {path}")
    print(f"CA: {Path(args.dir) / 'ca.pem'} (keep {Path(args.dir) / 'ca.key'} private)")
    return 0


def _cmd_planner_serve(args) -> int:
    import logging
    import signal

    from planners.registry import make_planner
    from planners.server import PlannerServer
    from v2x.transport import Keys, open_session, wait_connected

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    options = {}
    for item in args.option or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError(f"--option takes KEY=VALUE, got '{item}'")
        options[key.strip()] = value.strip()  # text, typed by the planner's settings fields
    # typed (or refused: PlannerOptionError) before any Zenoh session opens
    planner = make_planner(args.planner, options)
    keys = Keys(args.run)
    settings = _zenoh_settings(args)
    session = open_session(settings)
    try:
        if settings.security is not None:  # refused credentials: an error, not a silent wait
            wait_connected(session, settings, timeout=args.connect_timeout)
        with PlannerServer(
            session, keys, args.ego, planner, codec=args.codec, v2x_codec=args.v2x_codec
        ) as server:
            signal.signal(signal.SIGTERM, lambda *_: server.stop())
            print(
                f"serving planner '{args.planner}' for ego '{args.ego}' on {keys.request(args.ego)}",
                flush=True,
            )
            try:
                server.serve(parent_pid=args.parent_pid)
            except KeyboardInterrupt:
                pass
            s = server.stats
            print(
                f"answered {s.answered} of {s.requests} requests; dropped {s.dropped_malformed} "
                f"malformed, rejected {s.rejected_version} of unknown version, skipped "
                f"{s.skipped_stale} stale, planner errors {s.planner_errors}",
                flush=True,
            )
            if server.v2x is not None:
                counts = ", ".join(
                    f"{n} {k.upper()}" for k, n in sorted(server.v2x.received.items())
                )
                print(f"V2X ({args.v2x_codec}): received {counts or 'nothing'}", flush=True)
    finally:
        session.close()
    return 0


def _cmd_planners(args) -> int:
    from planners.registry import planner_names, planner_options

    for name in planner_names():
        print(f"{name}: {', '.join(planner_options(name)) or '(no options)'}")
    return 0


def _cmd_schema(args) -> int:
    import json

    from v2x.codec import json_schema

    print(json.dumps(json_schema(args.kind), indent=2, sort_keys=True))
    return 0


def _cmd_features(args) -> int:
    from .batch.space import VARIANT_KEYS
    from .features import FEATURES

    for name, f in FEATURES.items():
        label = f" ({f.experiment})" if f.experiment else ""
        print(f"[{name}]{label}: {f.title}")
        cols = ", ".join(f"{name}_{c}" for c in f.batch_columns) or "-"
        print(f"  batch columns: {cols}")
        if f.variant_keys:
            print(f"  variant keys: {', '.join(f.variant_keys)}")
    print(f"core variant keys: {', '.join(VARIANT_KEYS)}")
    return 0


def _cmd_nets_rebuild(args) -> int:
    from .nets import rebuild_nets

    for path in rebuild_nets(args.names or None):
        print(f"rebuilt {path}")
    return 0


def _cmd_nets_check(args) -> int:
    from .netcheck import check_net

    rep = check_net(Path(args.net))
    print("\n".join(rep.lines()))
    return 0 if rep.usable else EXIT_ERROR


def build_parser() -> argparse.ArgumentParser:
    from .features import FEATURES

    parser = argparse.ArgumentParser(
        prog="cosim",
        description="SUMO co-simulation for automated-vehicle motion planning "
        "(EVENTS D4.2 experiments).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=_cmd_scenarios)

    p = sub.add_parser(
        "run",
        help="run a scenario and write a run directory",
        description="Run a scenario to its end (or --duration) and write "
        "OUT/<scenario>-<timestamp>/ with log.parquet, metrics.json, "
        "plot.png and settings.json.",
    )
    p.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO",
        help="built-in scenario name (see `cosim scenarios`) or a folder with a scenario.toml",
    )
    p.add_argument(
        "--duration", type=float, metavar="S", help="simulated time [s] (default: the scenario's)"
    )
    p.add_argument(
        "--seed", type=int, metavar="N", help="SUMO and random seed (default: the scenario's)"
    )
    p.add_argument(
        "--out", default="runs", metavar="DIR", help="parent of the run directory (default: runs)"
    )
    p.add_argument("--gui", action="store_true", help="show the run in sumo-gui (needs a display)")
    p.add_argument(
        "--net", metavar="PATH", help="run one ego on your own SUMO network instead of a scenario"
    )
    p.add_argument(
        "--route",
        metavar="EDGES",
        help="with --net: the ego's route as EDGE,EDGE,... (ids may start with '-') or a route "
        "file (.xml, .xml.gz; its first <route> or <trip>)",
    )
    p.add_argument(
        "--from", dest="from_edge", metavar="EDGE", help="with --net: shortest route from EDGE"
    )
    p.add_argument("--to", dest="to_edge", metavar="EDGE", help="with --net: ... to EDGE")
    p.add_argument(
        "--via", action="append", metavar="EDGE", help="with --from/--to: through EDGE (repeatable)"
    )
    p.add_argument(
        "--random-route",
        type=float,
        nargs="?",
        const=500.0,
        metavar="M",
        help="with --net: a random route of at least M m (default 500) drawn with --seed",
    )
    p.add_argument(
        "--traffic",
        action="append",
        metavar="FILE",
        help="with --net: a SUMO route file with the network's own traffic (repeatable)",
    )
    p.add_argument(
        "--traffic-period",
        type=float,
        metavar="S",
        help="with --net: generate background cars every S s (randomTrips + duarouter, seeded "
        "by --seed) and pedestrians where the net has sidewalks",
    )
    p.add_argument(
        "--connected-share",
        type=float,
        default=0.0,
        metavar="P",
        help="with --traffic-period: share of the generated cars that are V2X stations [0..1]",
    )
    p.add_argument(
        "--target-speed",
        type=float,
        default=8.3,
        metavar="M/S",
        help="with --net: the ego's cruise speed [m/s] (default: 8.3)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("V2X")
    g.add_argument(
        "--v2x-loss",
        type=float,
        metavar="P",
        help="message loss probability [0..1] (default: the scenario's)",
    )
    g.add_argument(
        "--v2x-latency-ms",
        type=float,
        metavar="MS",
        help="mean one-way V2X latency [ms] (default: the scenario's)",
    )
    g.add_argument("--no-v2x", action="store_true", help="run without V2X services")
    g.add_argument(
        "--v2x-codec",
        choices=V2X_CODEC_CHOICES,
        metavar="CODEC",
        help="codec of the V2X messages on Zenoh: etsi-uper (ETSI CAM/DENM/CPM in "
        "UPER), msgpack or json (default: the --codec of the planner wire)",
    )
    g.add_argument(
        "--pcap",
        metavar="FILE",
        help="write every V2X message as ITS-G5 frames (GeoNetworking + BTP-B + "
        "UPER) with simulation timestamps to a pcap that Wireshark decodes",
    )
    for f in FEATURES.values():
        f.add_run_options(p)
    g = p.add_argument_group("recording (Foxglove; docs/recording.md)")
    g.add_argument(
        "--mcap",
        action=argparse.BooleanOptionalAction,
        default=MCAP_BY_DEFAULT,
        help="record the run to RUN_DIR/run.mcap: map, road users, egos, V2X, requests, "
        f"trajectories, events (default: {'on' if MCAP_BY_DEFAULT else 'off'})",
    )
    g.add_argument(
        "--foxglove",
        nargs="?",
        const="",
        metavar="HOST:PORT",
        help="serve the recording's channels live over the Foxglove WebSocket protocol while "
        "the run goes (default address 127.0.0.1:8765; loopback unless a HOST is given)",
    )
    g = p.add_argument_group("planners")
    g.add_argument(
        "--in-process",
        action="store_true",
        help="call the planners inside the co-simulator (default: one process per ego over Zenoh)",
    )
    g.add_argument(
        "--attach",
        action="store_true",
        help="wait for planners started elsewhere with `cosim planner serve` instead of starting them",
    )
    g.add_argument(
        "--run-id",
        metavar="ID",
        help="run id in the key expressions (default: the run directory's name)",
    )
    g.add_argument(
        "--codec",
        choices=("msgpack", "json"),
        default="msgpack",
        help="wire codec (default: msgpack)",
    )
    g.add_argument(
        "--deadline",
        type=float,
        default=LOCKSTEP_DEADLINE,
        metavar="S",
        help="lockstep: longest wall-clock wait for a trajectory, a hang guard (a planner "
        f"whose liveliness is lost is given up at once) [s] (default: {LOCKSTEP_DEADLINE:g})",
    )
    g.add_argument(
        "--sync",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep: wait for every trajectory (reproducible); realtime: paced to the "
        "wall clock, a trajectory late for its 0.1 s cycle is a miss",
    )
    _add_zenoh_options(p)
    # edge ids such as -142575684#4 are values, not options: argparse takes a word that starts
    # with '-' for an option unless it "looks like a negative number"; make every word that
    # starts with a single '-' and is no option of `run` look like one (no option of `run`
    # looks like a negative number, so argparse then takes such words as values)
    p._negative_number_matcher = re.compile(r"^-[^-\s]")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("planner", help="planner processes")
    pl = p.add_subparsers(dest="planner_command", required=True, metavar="PLANNER_COMMAND")
    q = pl.add_parser(
        "serve",
        help="serve a planner for one ego over Zenoh",
        description="Serve a registered planner for one ego: subscribe to its "
        "PlanRequests, answer with Trajectories, hold its liveliness token.",
    )
    q.add_argument("--planner", required=True, metavar="NAME", help="registered planner name")
    q.add_argument("--ego", required=True, metavar="ID", help="ego vehicle id")
    q.add_argument(
        "--run", required=True, metavar="ID", help="run id of the co-simulation to serve"
    )
    q.add_argument(
        "--codec",
        choices=("msgpack", "json"),
        default="msgpack",
        help="wire codec (default: msgpack)",
    )
    q.add_argument("--parent-pid", type=int, metavar="PID", help="exit when this process is gone")
    q.add_argument(
        "--v2x-codec",
        choices=V2X_CODEC_CHOICES,
        metavar="CODEC",
        help="also listen to the run's V2X messages (events/RUN/v2x/**), expecting "
        "etsi-uper, msgpack or json; the count is printed at exit",
    )
    q.add_argument(
        "--option",
        action="append",
        metavar="KEY=VALUE",
        help="a planner setting, e.g. time_gap=2.0 (repeatable; see `cosim planners`)",
    )
    q.add_argument(
        "--connect-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="with --secure / --credentials: fail if no peer accepts this session within S "
        "seconds (default: 30)",
    )
    _add_zenoh_options(q)
    q.set_defaults(func=_cmd_planner_serve)

    p = sub.add_parser(
        "certs",
        help="make a CA, certificates, passwords and --secure configs for a secured run",
        description="Write into DIR a CA, a certificate + key per identity (cosim, "
        "planner-EGO per ego, the monitors), a user/password dictionary and one --secure "
        "TOML per identity.",
    )
    p.add_argument("dir", metavar="DIR", help="output folder (created)")
    p.add_argument("--ego", action="append", metavar="ID", help="an ego id (repeatable)")
    p.add_argument("--scenario", metavar="NAME", help="take the ego ids of this scenario")
    p.add_argument("--monitor", action="append", metavar="NAME", help="read-only identity")
    p.add_argument(
        "--host", action="append", metavar="HOST", help="extra certificate name or IP address"
    )
    p.add_argument(
        "--run", metavar="ID", help="also write acl-ID.json5, the run's ACL for a Zenoh router"
    )
    p.set_defaults(func=_cmd_certs)

    p = sub.add_parser("features", help="list the experiment plug-ins, their columns and keys")
    p.set_defaults(func=_cmd_features)
    bench = sub.add_parser("bench", help="benchmarks").add_subparsers(
        dest="bench_command", required=True, metavar="BENCH_COMMAND"
    )
    for f in FEATURES.values():  # the experiments' own commands
        f.add_commands(sub, bench)

    p = sub.add_parser("planners", help="list the registered planners and their options")
    p.set_defaults(func=_cmd_planners)

    p = sub.add_parser("schema", help="print the JSON Schema of a wire type (JSON codec)")
    p.add_argument(
        "kind", choices=("plan_request", "trajectory", "cam", "cpm", "denm"), help="wire type"
    )
    p.set_defaults(func=_cmd_schema)

    p = sub.add_parser("nets", help="SUMO networks: check a net, rebuild the scenario nets")
    nets = p.add_subparsers(dest="nets_command", required=True, metavar="NETS_COMMAND")
    q = nets.add_parser("rebuild", help="regenerate the scenario nets with netconvert")
    q.add_argument(
        "names", nargs="*", metavar="SCENARIO", help="scenarios to rebuild (default: all)"
    )
    q.set_defaults(func=_cmd_nets_rebuild)
    q = nets.add_parser(
        "check",
        help="what the co-simulator will use of a SUMO net, and what is wrong with it",
        description="Read a .net.xml(.gz) as a run would and print its passenger and pedestrian "
        "edges and lanes, crossings, projection and traffic lights, and its problems; exit 2 "
        "when no ego can run on it.",
    )
    q.add_argument("net", metavar="NET", help="a .net.xml or .net.xml.gz file")
    q.set_defaults(func=_cmd_nets_check)
    cli_batch.add_parser(sub)
    cli_search.add_parser(sub)
    cli_replay.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        code = args.func(args)
        sys.stdout.flush()  # a reader that left fails here, inside the handlers below
        return code
    except (CosimError, MapError, PlannerError, TransportError) as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `cosim scenarios | head`: the reader left; no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
