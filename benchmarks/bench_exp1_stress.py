"""EXP1 under stress (issue 21): `cosim batch urban-vru --space stress` with the default ca-mpc,
and a verdict per target.

Runs N (default 50) variants of urban-vru's `[spaces.stress]` (1.5-3x traffic, walkers and
cyclists 1.2-1.8x faster, a walker stepping out over the junction's east arm, 30-60 % V2X loss,
0.1-0.3 s latency, 90 s each) on K jobs (default 2) through the batch machinery, keeping each
variant's run directory, and prints from the runs' metrics.json (`run.vru.EGO`):

- collisions (sum over the variants);
- the smallest VRU clearance while moving (`min_dist_vru_moving`, speed > 0.1 m/s);
- time to pass (the closest VRU encounter, 30 m before to 10 m after), median and p95 over the
  variants (a variant that never passed counts as infinite);
- emergency-braking cycles while moving and while standing (sums);
- planner time p50 / p99: the whole `plan()` call's wall clock per cycle (the log's
  solve_time), with the solver's share beside it (`solver_time_*`: the NLP solves alone); each
  the median over the variants of the per-variant percentile;

and one verdict line per target: 0 collisions; clearance while moving >= the planner's margin
(`vru_clearance`, 0.5 m) in every variant; time to pass p95 <= 30 s; 0 emergency cycles while
standing. Exit status (benchmarks/verdict.py): 0 once every verdict was reached, met or missed;
1 when one could not be (a variant failed to run). `--quick`: 2 variants.

    python benchmarks/bench_exp1_stress.py [--variants 50] [--jobs 2] [--seed 0] [--seeds S,S,...] [--out runs/bench-exp1-stress] [--resume] [--no-audit] [--quick] [--json FILE] [--planner-option KEY=VALUE ...] [--versus KEY=VALUE ...]

`--resume` completes a batch directory that was interrupted (the finished variants are kept).

Then an audit of every variant below the margin (`--no-audit`: none): the variant runs again in
process (the batch's own preparation and options: the same run), recording the planner's cycles,
and at the instant of its smallest clearance while moving the benchmark prints the VRU (SUMO id),
the ego's speed, the age of the newest report of her the planner held, the error of its
prediction, the planner's decision, and a class: K (known: a report no older than
`vru_track_timeout` put her within the margin of the executed motion, a planner defect), S
(stale: the tracker held a report of her, but its prediction kept her outside the margin or it
was too old to count: holding the margin needs an age-inflated reachable set), U (unseen: no
report of her in the tracker: no V2X-only planner holds the margin by construction).
Wall-clock figures depend on the machine's load, printed with them.

Rates, and a change judged on the same variants. The planner's outcomes on this space are
chaotic: a change to any rule moves most variants, fixes some misses and brings others. So the
benchmark also prints each miss's rate over the variants with its 95 % Wilson interval (a miss:
a collision, a clearance while moving below the margin, a zebra never passed); `--seeds 0,1`
runs 50 variants of each seed (the verdicts over all of them). `--versus KEY=VALUE`
(repeatable) runs a second configuration, the same options plus these, on the same variants,
and prints its figures and the paired table per miss: variants where only the first misses,
only the second, both, neither, with the exact two-sided McNemar p-value (the binomial test of
the discordant pairs): a small p says the two configurations differ by more than the
variants' chaos would give; a large one that these variants cannot tell them apart.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from cosim.batch.table import planner_faults

sys.path.insert(0, str(Path(__file__).resolve().parent))
from verdict import Verdicts, add_arguments  # noqa: E402

TTP_TARGET = 30.0
"""Time to pass, p95 over the variants, at most [s]."""

AUDIT_WINDOW = 2.0
"""The audit looks at the planner's cycles over this long before a miss's instant [s]."""
CLOSING = 0.05
"""The car's own motion closes the gap to a VRU when it shortens it faster than this [m/s]."""
MATCH_GATE = 1.5
"""A report is of the road user nearest to its position at its measurement time, within this
distance of it [m] (the sensors' noise is 0.2 m, clipped at 0.6 m)."""


def _footprint(ego):
    """The ego's footprint (shapely) from its EgoState (its reference point is the cog)."""
    from cosim.geometry import rectangles
    from planners.vehicle.footprint import cog_to_centre

    c = cog_to_centre(ego.cog_to_front, ego.length)
    cx, cy = ego.x + c * math.cos(ego.heading), ego.y + c * math.sin(ego.heading)
    return rectangles(np.array([cx]), np.array([cy]), np.array([ego.heading]),
                      np.array([ego.length]), np.array([ego.width]))[0]  # fmt: skip


def _record(request, planner, trajectory, events_before: int) -> dict:
    """What the audit keeps of one cycle: the ego, the VRUs' truth (the request's `objects`,
    which the planner never reads), every VRU report the tracker holds, the predictions the
    VRU hold and guard counted with the planner's own clearance of the executed motion to
    each (`keepout.clearances` of the prediction's mean over `vru_sweep_time`, at the stages
    the motion moves), and the planner's decision."""
    from planners.ca_mpc.keepout import VRU_CLASSES, clearances

    cfg = planner.settings
    n = planner._sweep_stages()
    k = np.minimum(np.arange(n) * int(round(cfg.dt / cfg.output_dt)), len(trajectory.t) - 1)
    xs, ys, hs = (
        np.asarray(a, dtype=float)[k] for a in (trajectory.x, trajectory.y, trajectory.heading)
    )
    moving = np.asarray(trajectory.speed, dtype=float)[k] > cfg.stand_speed
    moving[0] = request.ego.speed > cfg.stand_speed
    counted = {}
    for pr in planner.last_predictions + planner.lost_predictions:
        if pr.track.cls in VRU_CLASSES:
            gap = clearances(request, xs, ys, hs, pr)
            planned = float(np.min(gap[moving])) if np.any(moving) else math.inf
            tr = pr.track
            counted[tr.key] = (tr.t, tr.x, tr.y, float(pr.mu[0, 0]), float(pr.mu[0, 1]), planned)
    held = {
        key: (tr.t, tr.x, tr.y)
        for key, tr in planner.tracker.tracks.items()
        if tr.cls in VRU_CLASSES
    }
    truth = {o.id: o for o in request.objects if o.cls.is_vru}
    events = [e for _, e in planner.stats.events[events_before:]]
    return dict(t=float(request.t), ego=request.ego, truth=truth, held=held, counted=counted,
                decision=",".join(events) or "solve", status=trajectory.status.value)  # fmt: skip


def relative_position(ego, vru, foot) -> dict:
    """Where the VRU is against the ego's footprint at a miss: `side` ahead (beyond the front
    bumper's line), behind (beyond the rear's) or beside (between them, left or right), and
    `closing`, the speed [m/s] at which the car's own motion shortens the gap between their
    nearest points (negative: the car moves away from her; what she does is not in it)."""
    from shapely import ops
    from shapely.geometry import Point

    h = ego.heading
    centre = foot.centroid
    dx, dy = vru.x - centre.x, vru.y - centre.y
    lon = dx * math.cos(h) + dy * math.sin(h)
    lat = -dx * math.sin(h) + dy * math.cos(h)
    half = ego.length / 2.0
    if lon > half:
        side = "ahead"
    elif lon < -half:
        side = "behind"
    else:
        side = ("beside left" if lat > 0 else "beside right") + (
            ", rear half" if lon < 0 else ", front half"
        )
    p_car, _ = ops.nearest_points(foot, Point(vru.x, vru.y))
    ux, uy = vru.x - p_car.x, vru.y - p_car.y
    norm = math.hypot(ux, uy)
    closing = 0.0 if norm < 1e-9 else ego.speed * (math.cos(h) * ux + math.sin(h) * uy) / norm
    return dict(side=side, lon=lon, lat=lat, closing=closing)


def classify(cycles: list[dict], t_miss: float, margin: float, track_timeout: float) -> dict:
    """The audit of one miss from the recorded cycles (`_record`): at the cycle of the miss
    (the last at or before `t_miss`), the VRU nearest the footprint, and over the
    `AUDIT_WINDOW` before it, what the planner knew of her. Class K (known): a counted report
    no older than `track_timeout` whose prediction the executed motion (not an emergency
    stop) brings within `margin` while moving -- the planner's own check should have caught
    it; S (stale): the tracker held a report of her, but its prediction kept her outside the
    margin (or it was too old to be counted); U (unseen): no report of her in the tracker."""
    times = np.array([c["t"] for c in cycles])
    j = int(np.searchsorted(times, t_miss + 1e-9)) - 1
    c = cycles[max(j, 0)]
    foot = _footprint(c["ego"])
    from cosim.geometry import rectangles

    def dist(o, poly):
        return float(poly.distance(rectangles(np.array([o.x]), np.array([o.y]), np.array([o.heading]),
                                              np.array([max(o.length, 0.3)]), np.array([max(o.width, 0.3)]))[0]))  # fmt: skip

    if not c["truth"]:
        raise ValueError(f"no VRU in the world at t = {c['t']:.2f} s")
    vid = min(c["truth"], key=lambda i: dist(c["truth"][i], foot))

    def who(t_report, x, y):
        k = int(np.argmin(np.abs(times - t_report)))
        truth = cycles[k]["truth"]
        if not truth:
            return None
        best = min(truth, key=lambda i: math.hypot(truth[i].x - x, truth[i].y - y))
        return best if math.hypot(truth[best].x - x, truth[best].y - y) <= MATCH_GATE else None

    known = False
    for cy in cycles:
        if not (t_miss - AUDIT_WINDOW <= cy["t"] <= c["t"]) or "emergency" in cy["decision"]:
            continue
        for t_rep, x, y, _, _, planned in cy["counted"].values():
            if who(t_rep, x, y) == vid and cy["t"] - t_rep <= track_timeout and planned < margin:
                known = True
    mine = [
        (c["t"] - t_rep, mx, my)
        for t_rep, x, y, mx, my, _ in c["counted"].values()
        if who(t_rep, x, y) == vid
    ]
    held = [
        (c["t"] - t_rep, key) for key, (t_rep, x, y) in c["held"].items() if who(t_rep, x, y) == vid
    ]
    last = None
    for cy in cycles[: max(j, 0) + 1]:
        for t_rep, x, y in cy["held"].values():
            if (last is None or t_rep > last) and who(t_rep, x, y) == vid:
                last = t_rep
    truth = c["truth"][vid]
    out = dict(vru=vid, t=c["t"], speed=float(c["ego"].speed), decision=c["decision"],
               last_report=None if last is None else c["t"] - last)  # fmt: skip
    out.update(relative_position(c["ego"], truth, foot))
    if mine:
        age, mx, my = min(mine)
        out.update(age=age, error=math.hypot(mx - truth.x, my - truth.y), counted=True)
    elif held:
        out.update(age=min(held)[0], error=None, counted=False)
    else:
        out.update(age=None, error=None, counted=False)
    out["class"] = "K" if known else ("S" if (mine or held) else "U")
    return out


def audit_variant(
    seed: int,
    index: int,
    options: dict,
    margin: float,
    workdir: Path,
    drive_time: float | None = None,
) -> dict:
    """Run stress variant `index` of the batch seeded `seed` again in process (the batch's own
    scenario preparation, the same planner options), recording the planner's cycles, and
    `classify` its smallest clearance while moving. The rerun is the batch's run (lockstep,
    deterministic); its figure is returned beside the class to show it. `drive_time`: a
    shorter run (the same up to its end)."""
    from cosim.batch.task import VariantTask, prepare_scenario
    from cosim.features.vru.metrics import MOVING_SPEED
    from cosim.links import InProcessLink
    from cosim.loop import CoSimulation
    from cosim.scenario import load_scenario
    from planners.registry import make_planner

    base = load_scenario("urban-vru")
    params = base.space("stress").draw(seed, index)
    if drive_time is not None:
        params["drive_time"] = drive_time
    task = VariantTask(scenario="urban-vru", index=index, params=params,
                       planner_options=dict(options), space="stress")  # fmt: skip
    scen = prepare_scenario(base, task, workdir)
    spec = scen.egos[0]
    planner = make_planner(spec.planner, spec.planner_options)
    cycles: list[dict] = []
    plan = planner.plan

    def recorded(request):
        before = len(planner.stats.events)
        trajectory = plan(request)
        cycles.append(_record(request, planner, trajectory, before))
        return trajectory

    planner.plan = recorded
    res = CoSimulation(scen, link_factory=lambda _spec: InProcessLink(planner)).run()
    log = res.log[res.log["ego"] == spec.id]
    moving = log[log.speed > MOVING_SPEED]
    i = int(np.argmin(moving.d_vru.to_numpy(float)))
    out = classify(cycles, float(moving.t.iloc[i]), margin, planner.settings.vru_track_timeout)
    out["rerun_clearance"] = float(moving.d_vru.iloc[i])
    return out


def audit_line(index: int, batch_clearance: float, a: dict) -> str:
    """One printed line of a miss's audit."""
    age = "no report" if a["age"] is None else f"newest report {a['age']:.2f} s old"
    if a["age"] is not None and not a["counted"]:
        age += " (held by the tracker, not counted)"
    if a["age"] is None and a["last_report"] is not None:
        age += f" (last {a['last_report']:.1f} s before)"
    err = "" if a["error"] is None else f", prediction error {a['error']:.2f} m"
    same = "" if abs(a["rerun_clearance"] - batch_clearance) < 1e-6 else (
        f" (rerun {a['rerun_clearance']:.3f} m: not the batch's run)")  # fmt: skip
    where = (f"; {a['side']} (lon {a['lon']:+.2f} m, lat {a['lat']:+.2f} m from the footprint's centre), "
             f"the car's motion closing {a['closing']:+.2f} m/s")  # fmt: skip
    return (f"  v{index} {batch_clearance:.3f} m{same}: {a['class']} {a['vru']} at t {a['t']:.1f} s, "
            f"ego {a['speed']:.2f} m/s, {age}{err}; planner: {a['decision']}{where}")  # fmt: skip


def _metrics(directory: Path) -> dict[int, dict]:
    """{variant: run.vru.EGO of its metrics.json} of the batch's kept runs; None for a variant
    that failed to run or whose planner did not answer every cycle (`cosim.batch.table.
    planner_faults`: a planner that raised leaves the car standing, which is no safe run)."""
    out = {}
    for row in sorted((directory / "rows").glob("v*.json")):
        r = json.loads(row.read_text(encoding="utf-8"))
        if r.get("status") != "ok":
            out[int(r["variant"])] = None
            continue
        m = json.loads((Path(r["run_dir"]) / "metrics.json").read_text(encoding="utf-8"))
        faults = planner_faults(m["run"])
        if faults:
            print(f"variant {r['variant']} of {directory}: planner faults {faults}: failed")
            out[int(r["variant"])] = None
            continue
        out[int(r["variant"])] = m["run"]["vru"]["EGO"]
    return out


def _run_walls(directory: Path) -> list[float]:
    """Wall clock of each finished variant [s] (its row's wall_s)."""
    out = []
    for row in (directory / "rows").glob("v*.json"):
        w = json.loads(row.read_text(encoding="utf-8")).get("wall_s")
        if w is not None:
            out.append(float(w))
    return out


def _label(key) -> str:
    """A variant's name: its index, or s<seed>:v<index> in a run of several seeds."""
    return f"s{key[0]}:v{key[1]}" if isinstance(key, tuple) else str(key)


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion k / n (95 % by default)."""
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if k == 0 else max(centre - half, 0.0)  # exact at the ends (no rounding past them)
    hi = 1.0 if k == n else min(centre + half, 1.0)
    return (lo, hi)


def mcnemar(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar p-value: the binomial test (p = 1/2) of the discordant pairs."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    k = min(only_a, only_b)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


MISSES = ("collision", "below margin", "never passed")
"""The per-variant misses whose rates the benchmark prints."""


def misses(m: dict | None, margin: float) -> dict[str, bool]:
    """Which misses a variant's metrics (`run.vru.EGO`) show; a variant that failed to run
    misses all."""
    if m is None:
        return {k: True for k in MISSES}
    clear = m["min_dist_vru_moving"]
    return {
        "collision": int(m["collisions"]) > 0,
        "below margin": clear is not None and clear < margin,
        "never passed": m["time_to_pass"] is None,
    }


def rate_lines(per: dict, margin: float) -> list[str]:
    """Each miss's rate over the variants, with its 95 % Wilson interval."""
    n = len(per)
    out = [f"rates over {n} variants (95 % Wilson interval):"]
    for kind in MISSES:
        k = sum(misses(m, margin)[kind] for m in per.values())
        lo, hi = wilson(k, n)
        out.append(
            f"  {kind}: {k} of {n}, {100 * k / max(n, 1):.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"
        )
    k = sum(any(misses(m, margin).values()) for m in per.values())
    lo, hi = wilson(k, n)
    out.append(
        f"  any of them: {k} of {n}, {100 * k / max(n, 1):.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"
    )
    return out


def paired_lines(a: dict, b: dict, margin: float, name_a: str, name_b: str) -> list[str]:
    """The paired table of two configurations on the same variants, per miss."""
    keys = sorted(set(a) & set(b), key=lambda k: k if isinstance(k, tuple) else (0, k))
    out = [f"paired on {len(keys)} variants: {name_a} (A) against {name_b} (B):"]
    for kind in (*MISSES, "any"):

        def hit(m, kind=kind):
            got = misses(m, margin)
            return any(got.values()) if kind == "any" else got[kind]

        only_a = [k for k in keys if hit(a[k]) and not hit(b[k])]
        only_b = [k for k in keys if hit(b[k]) and not hit(a[k])]
        both = sum(hit(a[k]) and hit(b[k]) for k in keys)
        out.append(
            f"  {kind}: both {both}, only A {len(only_a)} {[_label(k) for k in only_a]}, "
            f"only B {len(only_b)} {[_label(k) for k in only_b]}, neither "
            f"{len(keys) - both - len(only_a) - len(only_b)}; McNemar p = "
            f"{mcnemar(len(only_a), len(only_b)):.3f}"
        )
    return out


def _s(v: float) -> str:
    return "inf" if v >= 1e9 else f"{v:.1f} s"


def _median(values) -> float:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else float("nan")


def summary(per: dict[int, dict], margin: float, verdicts: Verdicts | None = None) -> list[str]:
    """The printed lines; each target's verdict into `verdicts`."""
    ok_runs = {i: m for i, m in per.items() if m is not None}
    failed = sorted(i for i, m in per.items() if m is None)
    coll = sum(int(m["collisions"]) for m in ok_runs.values())
    clear = {
        i: (m["min_dist_vru_moving"] if m["min_dist_vru_moving"] is not None else math.inf)
        for i, m in ok_runs.items()
    }
    worst = min(clear, key=clear.get) if clear else None
    ttp = np.array(
        [m["time_to_pass"] if m["time_to_pass"] is not None else math.inf for m in ok_runs.values()]
    )
    em_mov = sum(int(m["emergency_moving"] or 0) for m in ok_runs.values())
    em_std = sum(int(m["emergency_standing"] or 0) for m in ok_runs.values())
    below = sorted(i for i, c in clear.items() if c < margin)
    finite = np.where(np.isfinite(ttp), ttp, 1e9)  # a variant that never passed: above all
    pct = {q: float(np.percentile(finite, q, method="higher")) for q in (50, 95)}
    p95 = pct[95] if ttp.size else math.nan
    lines = [
        f"variants: {len(per)} ({len(failed)} failed to run{': ' + str([_label(k) for k in failed]) if failed else ''})",
        f"collisions: {coll}",
        f"min VRU clearance while moving: {clear[worst]:.3f} m (variant {_label(worst)}); "
        f"variants below {margin:g} m: {len(below)} {[_label(k) for k in below] if below else ''}".rstrip(),
        f"time to pass: median {_s(pct[50])}, p95 {_s(p95)}, max {_s(float(np.max(finite)))}"
        f" (never passed: {[_label(i) for i in sorted(i for i, m in ok_runs.items() if m['time_to_pass'] is None)]})",
        f"emergency-braking cycles: {em_mov} while moving, {em_std} while standing",
        f"hold cycles (vru-hold, standing-hold): {sum(int(m['hold_cycles'] or 0) for m in ok_runs.values())}",
        "planner time = the whole plan() call's wall clock per cycle; solver = its NLP solves "
        "alone (medians over the variants of each variant's percentile):",
        f"  planner time p50 {_median(m['solve_time_p50'] for m in ok_runs.values()) * 1e3:.1f} ms, "
        f"p99 {_median(m['solve_time_p99'] for m in ok_runs.values()) * 1e3:.1f} ms; "
        f"solver p50 {_median(m['solver_time_p50'] for m in ok_runs.values()) * 1e3:.1f} ms, "
        f"p99 {_median(m['solver_time_p99'] for m in ok_runs.values()) * 1e3:.1f} ms",
    ]
    if verdicts is not None:
        v = verdicts
        v.check("collisions", "0", coll, "", coll == 0)
        worst_clear = clear[worst] if clear else math.nan
        v.check(
            "min VRU clearance while moving",
            f">= {margin:g} m in every variant",
            worst_clear,
            "m",
            not below,
            f"{len(below)} variants below",
        )
        v.check("time to pass p95", f"<= {TTP_TARGET:g} s", min(p95, 1e9), "s", p95 <= TTP_TARGET)
        v.check("emergency cycles while standing", "0", em_std, "", em_std == 0)
        if failed:
            v.unreached(
                "every variant ran", "all", f"variants {[_label(k) for k in failed]} failed to run"
            )
    return lines


def audit_header(margin: float) -> str:
    return (
        f"audit of the variants below {margin:g} m (each run again in process; class K: a "
        "fresh report put her within the margin of the executed motion, S: only a report whose "
        "prediction missed her or too old to count, U: no report in the tracker):"
    )


def audit_misses(per: dict, margin: float, seed: int, options: dict, workdir: Path):
    """The audit line of every variant below the margin (`audit_variant`), in order. `per`'s
    keys: variant indices of `seed`, or (seed, index) pairs."""
    audited = []
    for key in sorted(per, key=lambda k: k if isinstance(k, tuple) else (seed, k)):
        m = per[key]
        if m is None or m["min_dist_vru_moving"] is None or m["min_dist_vru_moving"] >= margin:
            continue
        s, i = key if isinstance(key, tuple) else (seed, key)
        where = workdir / (f"s{s}-v{i:05d}" if isinstance(key, tuple) else f"v{i:05d}")
        try:
            a = audit_variant(s, i, options, margin, where)
        except Exception as exc:  # the audit is a measurement beside the verdicts: keep them
            yield f"  v{i}: the audit failed: {type(exc).__name__}: {exc}"
            continue
        audited.append(a)
        line = audit_line(i, float(m["min_dist_vru_moving"]), a)
        yield line.replace(f"  v{i} ", f"  {_label(key)} ", 1) if isinstance(key, tuple) else line
    if audited:
        yield where_line(audited)


def where_line(audited: list[dict]) -> str:
    """How many of the audited misses had the car moving towards the VRU, and where she was."""
    away = sum(1 for a in audited if a["closing"] <= CLOSING)
    sides: dict[str, int] = {}
    for a in audited:
        sides[a["side"]] = sides.get(a["side"], 0) + 1
    return (
        f"  where: of {len(audited)} misses, the car's own motion closed the gap in "
        f"{len(audited) - away} (faster than {CLOSING:g} m/s) and not in {away}; the VRU "
        + ", ".join(f"{side} {n}" for side, n in sorted(sides.items()))
    )


def _options(ap, items) -> dict:
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--planner-option / --versus need KEY=VALUE, got '{item}'")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def _batches(options: dict, seeds: list[int], variants: int, out: Path, jobs: int, resume: bool):
    """Run the stress batch of each seed (its own directory under `out` when there are several)
    and return ({variant key: run.vru.EGO or None}, per-variant walls, wall [s])."""
    from cosim.batch.execute import LocalPool
    from cosim.batch.run import BatchConfig, run_batch

    per: dict = {}
    walls: list[float] = []
    wall0 = time.perf_counter()
    pool = LocalPool(jobs)
    try:
        for seed in seeds:
            where = out if len(seeds) == 1 else out / f"seed{seed}"
            cfg = BatchConfig(scenario="urban-vru", planner_options=options, variants=variants,
                              out=where, seed=seed, space="stress", keep_runs=True,
                              resume=resume)  # fmt: skip
            run_batch(cfg, pool)
            got = _metrics(where)
            per.update(got if len(seeds) == 1 else {(seed, i): m for i, m in got.items()})
            walls += _run_walls(where)
    finally:
        pool.close()
    return per, walls, time.perf_counter() - wall0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=50)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--seeds",
        default=None,
        metavar="S,S,...",
        help="several batch seeds, --variants each (overrides --seed); the verdicts over all",
    )
    ap.add_argument("--out", default="runs/bench-exp1-stress")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument(
        "--no-audit",
        dest="audit",
        action="store_false",
        help="skip the audit of the variants below the margin (each run again in process)",
    )
    ap.add_argument(
        "--planner-option",
        action="append",
        metavar="KEY=VALUE",
        help="a ca-mpc option over the scenario's (VALUE as JSON: true, 0.5, ...); repeatable",
    )
    ap.add_argument(
        "--versus",
        action="append",
        metavar="KEY=VALUE",
        help="a second configuration: the --planner-option set plus these; run on the same "
        "variants and compared pair by pair (McNemar); repeatable",
    )
    add_arguments(ap)
    args = ap.parse_args(argv)
    if args.quick:
        args.variants = 2
    try:
        seeds = [args.seed] if args.seeds is None else [int(x) for x in args.seeds.split(",")]
    except ValueError:
        ap.error(f"--seeds needs integers separated by commas, got '{args.seeds}'")
    if not seeds or len(set(seeds)) != len(seeds):
        ap.error(f"--seeds needs distinct integers, got '{args.seeds}'")

    from planners.ca_mpc.settings import CaMpcSettings

    options = _options(ap, args.planner_option)
    versus = {**options, **_options(ap, args.versus)} if args.versus else None
    load0 = os.getloadavg()
    per, runs, wall = _batches(options, seeds, args.variants, Path(args.out), args.jobs,
                               args.resume)  # fmt: skip
    verdicts = Verdicts("bench_exp1_stress", planner_time=True)
    margin = CaMpcSettings().vru_clearance
    lines = summary(per, margin, verdicts)
    seed_text = f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {','.join(map(str, seeds))}"
    print(
        f"bench_exp1_stress: urban-vru --space stress, {args.variants} variants ({seed_text}), "
        f"{args.jobs} jobs{f', planner options {options}' if options else ''}: wall {wall:.0f} s (per variant: median "
        f"{_median(runs):.0f} s, max {max(runs, default=float('nan')):.0f} s); load "
        f"{load0[0]:.2f} at start, {os.getloadavg()[0]:.2f} at end"
    )
    for line in lines + rate_lines(per, margin):
        print(line)
    if args.audit:
        print(audit_header(margin))
        for line in audit_misses(per, margin, seeds[0], options, Path(args.out) / "audit"):
            print(line, flush=True)
    if versus is not None:
        load1 = os.getloadavg()
        per_b, runs_b, wall_b = _batches(versus, seeds, args.variants,
                                         Path(str(args.out) + "-versus"), args.jobs, args.resume)  # fmt: skip
        print(
            f"versus: planner options {versus}, the same variants: wall {wall_b:.0f} s; load "
            f"{load1[0]:.2f} at start, {os.getloadavg()[0]:.2f} at end (not judged: the "
            "verdicts are the first configuration's)"
        )
        for line in summary(per_b, margin) + rate_lines(per_b, margin):
            print(line)
        for line in paired_lines(per, per_b, margin, f"options {options}", f"options {versus}"):
            print(line)
    return verdicts.finish(args.json)


if __name__ == "__main__":
    sys.exit(main())
