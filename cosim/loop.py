"""The co-simulation cycle (docs/architecture.md, "One cycle"), in lockstep.

Every SUMO step (0.05 s), for each ego:

1. read the world (`WorldSnapshot`, ground truth at time t);
2. every planner period (0.1 s): send a `PlanRequest` through the ego's `PlannerLink`, validate
   the answer, fall back when there is none or it is invalid (`cosim.fallback`);
3. the tracking controller turns the trajectory into acceleration and steering;
4. record the ego's row at time t (state, errors, clearances);
5. the plant integrates the commands over the step, and the world places the ego (moveToXY);
6. SUMO steps.

The scenario's features (`cosim.features`) take part through their hooks: a reference path of
their own, `start` once SUMO runs, `step` before the planners are asked, `shape_request` on each
request, and their metrics, tables and artefacts at the end.

A run is a pure function of (scenario, seed, planner settings): no wall clock enters the
simulation (lockstep), and every random draw comes from a generator seeded from the scenario.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from hdmap.network import RoadNetwork
from hdmap.refpath import ReferencePath
from planners.registry import make_planner

from .agent import EgoAgent, dense_path, path_crossings
from .clearance import ClearanceMonitor
from .control_feedthrough import make_controller
from .criticality import conflict_areas, route_watch
from .cycle import track_and_record_all
from .errors import ScenarioError
from .fallback import take_answer
from .features import FEATURES, FeatureContext, ZenohContext
from .links import InProcessLink, PlannerLink
from .observer import ObservedLink, RunObserver
from .plant import PlantState
from .plant_dynamic import make_plant
from .recorder import Recorder
from .requests import build_request
from .result import Event, RunResult
from .scenario import EgoSpec, Scenario
from .v2x_layer import V2xLayer
from .world import SumoWorld, WorldSnapshot

TRAFFIC_LOG_PERIOD = 0.5
"""Sampling period of the other road users' tracks in traffic.parquet [s]."""

__all__ = ["CoSimulation", "Event", "LinkFactory", "RunResult", "in_process_links"]


LinkFactory = Callable[[EgoSpec], PlannerLink]


def in_process_links(spec: EgoSpec) -> PlannerLink:
    """Default: each ego's planner runs inside the co-simulator's process."""
    return InProcessLink(make_planner(spec.planner, spec.planner_options))


@dataclass
class CoSimulation:
    """One run of a scenario.

    :param scenario: the loaded scenario (with CLI overrides applied)
    :param link_factory: makes each ego's planner link
    :param gui: run sumo-gui
    :param sumo_log: file for SUMO's messages
    """

    scenario: Scenario
    link_factory: LinkFactory = in_process_links
    gui: bool = False
    sumo_log: object = None
    sync: str = "lockstep"
    """"lockstep": as fast as the planners answer; "realtime": paced to the wall clock."""
    run_id: str = "local"
    """Run id in PlanRequests and key expressions."""
    v2x_publish: Callable | None = None
    """publish(kind, station, message): puts each V2X message on Zenoh (None: not published)."""
    v2x_tap: Callable | None = None
    """tap(t, kind, station, message, lat, lon): sees each V2X message sent (e.g. a pcap)."""
    zenoh: ZenohContext | None = None
    """The run's Zenoh session, for features that publish (None: no session)."""
    observer: RunObserver | None = None
    """Watches the run (`cosim.observer`; e.g. the MCAP recording); None: nobody."""
    events: list[Event] = field(default_factory=list)

    def __post_init__(self) -> None:
        scen = self.scenario
        self.network = RoadNetwork.from_file(scen.net_file)
        tap = self.v2x_tap
        if self.observer is not None:
            taps = [f for f in (self.v2x_tap, self.observer.v2x) if f is not None]
            tap = taps[0] if len(taps) == 1 else lambda *a: [f(*a) for f in taps]
        self.v2x = V2xLayer(
            scen,
            self.network,
            np.random.default_rng([scen.info.seed, 1]),
            publish=self.v2x_publish,
            tap=tap,
        )
        self.egos: dict[str, EgoAgent] = {}
        self.ctx = FeatureContext(
            scen, self.network, self.egos, self._emit, self.reroute, zenoh=self.zenoh
        )
        self.features = {n: FEATURES[n](s, self.ctx) for n, s in scen.features.items()}
        self._sumo_hits: set[tuple[str, str]] = set()
        """SUMO collisions of egos in the last step (an episode is counted once)."""
        self._clearance: ClearanceMonitor | None = None
        """Footprint clearances; made once SUMO runs (it needs the static objects)."""
        for spec in scen.egos:
            own = [f.reference_path(spec) for f in self.features.values()]
            ref = next((r for r in own if r is not None), None)
            ref = self._path(spec.route) if ref is None else ref
            if spec.depart_pos >= ref.length:
                raise ScenarioError(
                    f"ego '{spec.id}': depart_pos {spec.depart_pos} m is beyond "
                    f"its route's length {ref.length:.1f} m"
                )
            self.egos[spec.id] = EgoAgent(
                spec=spec,
                ref=ref,
                link=None,  # links are made in run(), after validation
                controller=make_controller(scen.plant, scen.vehicle, scen.control),
                dense=dense_path(ref),
                route=spec.route,
                crossings=path_crossings(self.network, ref),
            )

    def _path(self, edges) -> ReferencePath:
        """The network's reference path along `edges`, its curvature capped at what the
        scenario's vehicle can drive (its minimum turning radius, tan(max_steer) / wheelbase)."""
        v = self.scenario.vehicle
        return self.network.reference_path(edges, max_curvature=math.tan(v.max_steer) / v.wheelbase)

    def _emit(self, t: float, ego: str, kind: str, detail: str = "") -> None:
        self.events.append(Event(t, ego, kind, detail))
        if self.observer is not None:
            self.observer.event(t, ego, kind, detail)

    # -- the run ----------------------------------------------------------------------------
    def run(self, progress: Callable[[float], None] | None = None) -> RunResult:
        scen, sim = self.scenario, self.scenario.sim
        dt = sim.step_length
        rec = Recorder()
        background = 0
        n_steps = int(math.floor(scen.info.duration / dt + 1e-9))
        traffic_every = max(int(round(TRAFFIC_LOG_PERIOD / dt)), 1)
        t = 0.0
        try:
            for agent in self.egos.values():
                agent.link = self.link_factory(agent.spec)
                if self.observer is not None:
                    agent.link = ObservedLink(agent.link, agent.spec.id, self.observer)
            with SumoWorld(
                scen.net_file,
                scen.route_files,
                scen.additional_files,
                step_length=dt,
                seed=scen.info.seed,
                gui=self.gui,
                log_file=self.sumo_log,
                friction=scen.info.friction,
            ) as world:
                statics = world.snapshot().statics
                self.ctx.statics = statics
                areas = conflict_areas(self.network)
                for f in self.features.values():
                    areas += f.conflict_areas(self.ctx)
                self._clearance = ClearanceMonitor(
                    statics,
                    areas,
                    dt,
                    {e.id: (e.planner, dict(e.planner_options)) for e in scen.egos},
                    scen.sim.vru_conflict_margin,
                    route_watch(areas, self.network, [e.route for e in scen.egos]),
                )
                for f in self.features.values():
                    f.start()
                if self.observer is not None:
                    self.observer.start(self.network, statics, self.egos)
                wall0 = time.perf_counter()
                for k in range(n_steps + 1):
                    t = round(k * dt, 9)
                    snap = world.snapshot()
                    background += self._count_collisions(snap)
                    if k % traffic_every == 0 and snap.actors.ids:
                        a = snap.actors
                        rec.traffic(t, a.ids, a.cls, a.x, a.y, a.speed)
                    for agent in self.egos.values():
                        if agent.status == "waiting" and t >= agent.spec.depart - 1e-9:
                            self._depart(world, agent, t)
                    active = [a for a in self.egos.values() if a.status == "active"]
                    stations = {a.spec.id: a.station_state(t, self.v2x.project) for a in active}
                    self.v2x.step(t, snap, stations, world.connected)
                    if sim.end_when_egos_done and all(
                        a.status == "done" for a in self.egos.values()
                    ):
                        break
                    if k == n_steps:
                        break
                    active = [a for a in active if not self._arrived(world, a, t)]
                    for f in self.features.values():
                        f.step(t, snap)
                    # every due request goes out before any answer is awaited: planners in
                    # separate processes plan at the same time
                    due = [a for a in active if k % sim.steps_per_plan == 0 or a.trajectory is None]
                    requests = {a.spec.id: self._request(a, snap, t) for a in due}
                    for a in due:
                        a.link.submit(requests[a.spec.id])
                        self._clearance.audit.request(requests[a.spec.id], snap)
                    for a in due:
                        take_answer(a, requests[a.spec.id], t, sim.planner_period, self._emit)
                    if self.observer is not None:  # the egos' plants at t, their plans made
                        self.observer.step(t, snap, active)
                    track_and_record_all(
                        world, active, snap, self._clearance, rec, k, t, dt, self._emit
                    )
                    world.step()
                    if self.sync == "realtime":
                        lag = wall0 + world.time - time.perf_counter()
                        if lag > 0.0:
                            time.sleep(lag)
                    if progress is not None:
                        progress(world.time)
        finally:
            if self.observer is not None:
                self.observer.finish(t)
            for agent in self.egos.values():
                if agent.link is not None:
                    agent.link.close()
            for f in self.features.values():
                f.close()
        links = {
            eid: dict(a.link.stats.__dict__)
            for eid, a in self.egos.items()
            if a.link is not None and hasattr(a.link, "stats")
        }
        return RunResult(
            scenario=scen,
            log=rec.log_frame(),
            traffic=rec.traffic_frame(),
            events=self.events,
            egos=self.egos,
            statics=statics,
            background_collisions=background,
            t_end=t,
            network=self.network,
            v2x=self.v2x.summary(),
            links=links,
            features=self.features,
            clearance=self._clearance,
        )

    # -- pieces of a cycle ------------------------------------------------------------------
    def _depart(self, world: SumoWorld, agent: EgoAgent, t: float) -> None:
        spec, ref, scen = agent.spec, agent.ref, self.scenario
        s0 = spec.depart_pos
        (x,), (y,) = ref.position(np.array([s0]))
        (psi,) = ref.heading(np.array([s0]))
        agent.plant = make_plant(
            scen.plant,
            scen.vehicle,
            PlantState(x=float(x), y=float(y), psi=float(psi), v=spec.depart_speed),
            substeps=scen.sim.plant_substeps,
            friction=scen.info.friction,
        )
        agent.s = s0
        world.add_ego(spec.id, spec.route, scen.vehicle, depart_pos=s0, speed=spec.depart_speed)
        fx, fy = agent.plant.front_bumper()
        world.move_ego(spec.id, fx, fy, agent.plant.state.psi, agent.plant.state.v)
        agent.status = "active"
        agent.t_depart = t
        self._emit(t, spec.id, "depart")

    def _count_collisions(self, snap: WorldSnapshot) -> int:
        """Record SUMO collisions involving egos (once per pair and episode); count the rest."""
        others = 0
        now = set()
        for c in snap.collisions:
            pair = (c.collider, c.victim)
            if c.collider in self.egos or c.victim in self.egos:
                now.add(pair)
                if pair not in self._sumo_hits:
                    ego = c.collider if c.collider in self.egos else c.victim
                    other = c.victim if ego == c.collider else c.collider
                    self._emit(snap.t, ego, "collision-sumo", f"{other} ({c.kind})")
            else:
                others += 1
        self._sumo_hits = now
        return others

    def _request(self, agent: EgoAgent, snap: WorldSnapshot, t: float):
        deliveries = self.v2x.collect(agent.spec.id, t)
        req = build_request(agent, snap, t, self.scenario, self.run_id, deliveries)
        for f in self.features.values():
            req = f.shape_request(self.ctx.ego(agent.spec.id), t, req)
        return req

    def reroute(self, ego: str, edges: tuple[str, ...], t: float) -> None:
        """Give an ego a new route at run time (its driven part must be the same)."""
        self.egos[ego].set_path(self.network, self._path(edges), edges)
        if self._clearance is not None:  # PET's occupancy along the new route, from now on
            occ = self._clearance.occupancy
            kept = route_watch(occ.areas, self.network, [edges])
            if kept is not None:
                occ.watch(kept.tolist(), t)
        self._emit(t, ego, "reroute", " ".join(edges))

    def _arrived(self, world: SumoWorld, agent: EgoAgent, t: float) -> bool:
        """Track the ego's arc length; True (and the ego leaves) once it reached its goal."""
        st, params = agent.plant.state, agent.plant.params
        agent.s, agent.d = agent.track(st.x, st.y)
        if (
            agent.s + params.cog_to_front < agent.ref.length - self.scenario.sim.goal_tolerance
            and agent.spec.id not in world.arrived_egos
        ):
            return False
        agent.status = "done"
        agent.t_goal = t
        world.remove_ego(agent.spec.id)
        self._emit(t, agent.spec.id, "goal")
        return True
