"""The co-simulation cycle (ARCHITECTURE.md, "One cycle of data"), in lockstep.

Every SUMO step (0.05 s), for each ego:

1. read the world (`WorldSnapshot`, ground truth at time t);
2. every planner period (0.1 s): send a `PlanRequest` through the ego's `PlannerLink`, validate
   the answer, fall back when there is none or it is invalid (follow the last valid trajectory
   shifted in time while it lasts, else stop at 2.4 m/s^2);
3. the tracking controller turns the trajectory into acceleration and steering;
4. record the ego's row at time t (state, errors, clearances);
5. the plant integrates the commands over the step, and the world places the ego (moveToXY);
6. SUMO steps.

A run is a pure function of (scenario, seed, planner settings): no wall clock enters the
simulation (lockstep), and every random draw comes from the run's seeded numpy Generator.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pandas as pd

from hdmap.crossings import route_crossings
from hdmap.network import RoadNetwork
from hdmap.polyline import project_on_polyline
from hdmap.refpath import ReferencePath
from planners.registry import make_planner
from v2x.cam_service import StationState
from v2x.plan import (
    Crossing,
    EgoState,
    ObjectClass,
    ObjectState,
    PlanRequest,
    ReferenceWindow,
    Trajectory,
)

from .clearance import ClearanceMonitor
from .control import TrackingController, wrap_angle
from .control_feedthrough import FeedThroughController, make_controller
from .links import InProcessLink, PlannerLink
from .plant import KinematicPlant, PlantState
from .plant_dynamic import DynamicPlant, make_plant
from .platoon import PlatoonMonitor
from .recorder import Recorder
from .roadworks import RoadworksStack
from .scenario import EgoSpec, Scenario
from .v2x_layer import V2xLayer
from .validation import braking_trajectory, trajectory_problem
from .world import SumoWorld, WorldSnapshot

WINDOW_BEHIND = 10.0
"""Reference window behind the ego in a PlanRequest [m]."""
WINDOW_AHEAD_TIME = 8.0
"""Reference window ahead of the ego: this many seconds at the target speed ... [s]."""
WINDOW_AHEAD_MIN = 60.0
"""... but at least this far [m]."""
WINDOW_DS = 1.0
"""Sample spacing of the reference window [m]."""
PERCEPTION_RANGE = 120.0
"""Objects within this distance of the ego go into its PlanRequest [m]."""
TRACK_DS = 0.5
"""Sample spacing of the reference polyline the ego's arc length is tracked on [m]."""
TRAFFIC_LOG_PERIOD = 0.5
"""Sampling period of the other road users' tracks in traffic.parquet [s]."""


@dataclass
class Event:
    """Something that happened to an ego (recorded in events.json, counted in metrics.json)."""

    t: float
    ego: str
    kind: str
    detail: str = ""


@dataclass
class EgoAgent:
    """One ego vehicle: its plan, plant, controller and planner link."""

    spec: EgoSpec
    ref: ReferencePath
    link: PlannerLink
    controller: "TrackingController | FeedThroughController"
    plant: "KinematicPlant | DynamicPlant | None" = None
    trajectory: Trajectory | None = None
    last_valid: Trajectory | None = None
    on_fallback: bool = False
    seq: int = 0
    status: str = "waiting"
    """"waiting" to depart, "active", or "done" (reached its goal)."""
    s: float = 0.0
    """Arc length of the ego along its reference path [m]."""
    d: float = 0.0
    """Lateral offset of the ego from its reference path [m]."""
    t_depart: float | None = None
    t_goal: float | None = None
    prev_accel: float = 0.0
    dense: tuple = ()
    route: tuple[str, ...] | None = None
    crossings: tuple = ()
    """The pedestrian crossings on the route (`v2x.plan.Crossing`), in route order."""
    """The ego's current route (edge ids); it may change at run time."""
    """(s, x, y) of the reference sampled every TRACK_DS metres, for tracking the ego's s."""


@dataclass
class RunResult:
    scenario: Scenario
    log: "object"
    """pandas DataFrame, one row per ego per step (recorder.LOG_COLUMNS)."""
    traffic: "object"
    """pandas DataFrame of every road user's track, thinned to TRAFFIC_LOG_PERIOD."""
    events: list[Event]
    egos: dict[str, EgoAgent]
    statics: tuple
    background_collisions: int
    """SUMO collisions between non-ego road users."""
    t_end: float
    network: RoadNetwork
    v2x: dict = field(default_factory=dict)
    """V2X summary (messages sent, delivered, received per ego, measured loss)."""
    links: dict = field(default_factory=dict)
    """Per ego: the planner link's counters (deadline misses, planner down, dropped), if any."""
    platoon: dict | None = None
    """Platoon metrics (gap errors, split, reconnection), for scenarios with a [platoon]."""
    platoon_log: "object" = None
    """pandas DataFrame: per step and follower, gap, desired gap, gap error, intruder."""
    roadworks: dict = field(default_factory=dict)
    """Per ego running the EXP4 stack: its `RoadworksStack` (map versions, frames, tracks)."""


LinkFactory = Callable[[EgoSpec], PlannerLink]


def _dense(ref: ReferencePath) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, x, y) of a reference path every TRACK_DS metres."""
    ss = np.append(np.arange(0.0, ref.length, TRACK_DS), ref.length)
    xs, ys = ref.position(ss)
    return ss, np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)


def _crossings(network: RoadNetwork, ref: ReferencePath) -> tuple[Crossing, ...]:
    """The route's pedestrian crossings as wire `Crossing`s."""
    out = []
    for c in route_crossings(network, ref):
        x, y = c.outline()
        out.append(Crossing(s_in=c.s_in, s_out=c.s_out, x=x, y=y))
    return tuple(out)


def in_process_links(spec: EgoSpec) -> PlannerLink:
    """Default: each ego's planner runs inside the co-simulator's process."""
    return InProcessLink(make_planner(spec.planner, spec.planner_options))


@dataclass
class CoSimulation:
    """One run of a scenario.

    :param scenario: the loaded scenario (with CLI overrides applied)
    :param link_factory: makes each ego's planner link
    :param rng: the run's random generator (sensor noise, channel); seeded from the scenario
    :param gui: run sumo-gui
    :param sumo_log: file for SUMO's messages
    """

    scenario: Scenario
    link_factory: LinkFactory = in_process_links
    rng: np.random.Generator | None = None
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
    events: list[Event] = field(default_factory=list)
    map_publish: Callable | None = None
    """publish(update): puts each EXP4 map update on Zenoh (None: not published)."""

    def __post_init__(self) -> None:
        if self.rng is None:
            self.rng = np.random.default_rng(self.scenario.info.seed)
        self.network = RoadNetwork.from_file(self.scenario.net_file)
        self.platoon = None
        seed = self.scenario.info.seed
        self.v2x = V2xLayer(
            self.scenario,
            self.network,
            np.random.default_rng([seed, 1]),
            publish=self.v2x_publish,
            tap=self.v2x_tap,
        )
        self.egos: dict[str, EgoAgent] = {}
        rw = self.scenario.roadworks
        for spec in self.scenario.egos:
            if rw is not None and rw.applies_to(spec.id) and rw.prior_map == "open":
                from hdmap.prior_map import lane_keeping_path  # EXP4: the map before the works

                ref = lane_keeping_path(self.network, spec.route, rw.lane_index)
            else:
                ref = self.network.reference_path(spec.route)
            if spec.depart_pos >= ref.length:
                from .errors import ScenarioError

                raise ScenarioError(
                    f"ego '{spec.id}': depart_pos {spec.depart_pos} m is beyond "
                    f"its route's length {ref.length:.1f} m"
                )
            self.egos[spec.id] = EgoAgent(
                spec=spec,
                ref=ref,
                link=None,  # links are made in run(), after validation
                controller=make_controller(
                    self.scenario.plant, self.scenario.vehicle, self.scenario.control
                ),
                dense=_dense(ref),
                route=spec.route,
                crossings=_crossings(self.network, ref),
            )
        if self.scenario.platoon is not None:
            self.platoon = PlatoonMonitor(self.scenario.platoon, self)

    # -- the run ----------------------------------------------------------------------------
    def run(self, progress: Callable[[float], None] | None = None) -> RunResult:
        scen, sim = self.scenario, self.scenario.sim
        dt = sim.step_length
        rec = Recorder()
        self._sumo_hits: set[tuple[str, str]] = set()
        background = 0
        n_steps = int(math.floor(scen.info.duration / dt + 1e-9))
        traffic_every = max(int(round(TRAFFIC_LOG_PERIOD / dt)), 1)
        try:
            for agent in self.egos.values():
                agent.link = self.link_factory(agent.spec)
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
                self._clearance = ClearanceMonitor(statics)
                self._roadworks = self._roadworks_stacks(statics)
                t = 0.0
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
                    self.v2x.step(
                        t,
                        snap,
                        {a.spec.id: self._station_state(a, t) for a in active},
                        world.connected,
                    )
                    if sim.end_when_egos_done and all(
                        a.status == "done" for a in self.egos.values()
                    ):
                        break
                    if k == n_steps:
                        break
                    active = [a for a in active if not self._arrived(world, a, t)]
                    if self.platoon is not None:
                        self.platoon.step(t, snap)
                    # every due request goes out before any answer is awaited: planners in
                    # separate processes plan at the same time
                    due = [a for a in active if k % sim.steps_per_plan == 0 or a.trajectory is None]
                    requests = {a.spec.id: self._request(a, snap, t) for a in due}
                    for a in due:
                        a.link.submit(requests[a.spec.id])
                    for a in due:
                        self._plan(a, requests[a.spec.id], t)
                    for agent in active:
                        self._cycle(world, agent, snap, rec, k, t, dt)
                    world.step()
                    if self.sync == "realtime":
                        lag = wall0 + world.time - time.perf_counter()
                        if lag > 0.0:
                            time.sleep(lag)
                    if progress is not None:
                        progress(world.time)
        finally:
            for agent in self.egos.values():
                if agent.link is not None:
                    agent.link.close()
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
            platoon=self.platoon.metrics() if self.platoon else None,
            platoon_log=pd.DataFrame(self.platoon.rows) if self.platoon else None,
            roadworks=getattr(self, "_roadworks", {}),
        )

    def _roadworks_stacks(self, statics) -> dict[str, RoadworksStack]:
        """The EXP4 stack of every ego the scenario's [roadworks] table names."""
        rw = self.scenario.roadworks
        if rw is None:
            return {}
        seed = self.scenario.info.seed
        return {
            eid: RoadworksStack(
                rw,
                eid,
                a.ref,
                self.network,
                statics,
                np.random.default_rng([seed, 4, i]),
                self.map_publish,
            )
            for i, (eid, a) in enumerate(self.egos.items())
            if rw.applies_to(eid)
        }

    # -- pieces of a cycle ------------------------------------------------------------------
    def _depart(self, world: SumoWorld, agent: EgoAgent, t: float) -> None:
        spec, ref = agent.spec, agent.ref
        s0 = spec.depart_pos
        (x,), (y,) = ref.position(np.array([s0]))
        (psi,) = ref.heading(np.array([s0]))
        agent.plant = make_plant(
            self.scenario.plant,
            self.scenario.vehicle,
            PlantState(x=float(x), y=float(y), psi=float(psi), v=spec.depart_speed),
            substeps=self.scenario.sim.plant_substeps,
            friction=self.scenario.info.friction,
        )
        agent.s = s0
        world.add_ego(
            spec.id, spec.route, self.scenario.vehicle, depart_pos=s0, speed=spec.depart_speed
        )
        fx, fy = agent.plant.front_bumper()
        world.move_ego(spec.id, fx, fy, agent.plant.state.psi, agent.plant.state.v)
        agent.status = "active"
        agent.t_depart = t
        self.events.append(Event(t, spec.id, "depart"))

    def _station_state(self, agent: EgoAgent, t: float) -> StationState:
        st, plant = agent.plant.state, agent.plant
        lat, lon = self.v2x.project(st.x, st.y)
        return StationState(
            t=t,
            x=st.x,
            y=st.y,
            latitude=lat,
            longitude=lon,
            heading=st.psi,
            speed=st.v,
            accel=st.a,
            yaw_rate=plant.yaw_rate,
            curvature=plant.yaw_rate / st.v if st.v > 0.1 else 0.0,
            length=plant.params.length,
            width=plant.params.width,
        )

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
                    self.events.append(Event(snap.t, ego, "collision-sumo", f"{other} ({c.kind})"))
            else:
                others += 1
        self._sumo_hits = now
        return others

    def _track_s(self, agent: EgoAgent, x: float, y: float) -> tuple[float, float]:
        """Arc length and lateral offset of (x, y) near the ego's last s (robust on loops)."""
        ss, xs, ys = agent.dense
        i0 = max(int((agent.s - 5.0) / TRACK_DS), 0)
        i1 = min(int((agent.s + 30.0) / TRACK_DS) + 2, ss.size)
        (s,), (d,) = project_on_polyline(xs[i0:i1], ys[i0:i1], ss[i0:i1], [x], [y])
        return float(s), float(d)

    def _request(self, agent: EgoAgent, snap: WorldSnapshot, t: float) -> PlanRequest:
        p, st, spec, ref = self.scenario.vehicle, agent.plant.state, agent.spec, agent.ref
        ahead = max(WINDOW_AHEAD_TIME * spec.target_speed, WINDOW_AHEAD_MIN)
        s0 = max(agent.s - WINDOW_BEHIND, 0.0)
        s1 = min(agent.s + ahead, ref.length)
        if s1 - s0 < 2.0 * WINDOW_DS:
            s0 = max(s1 - 2.0 * WINDOW_DS, 0.0)
        w = ref.sample(s0, s1, WINDOW_DS)
        deliveries = self.v2x.collect(spec.id, t)
        b_left, b_right, map_version = w["b_left"], w["b_right"], 0
        stack = self._roadworks.get(spec.id)
        if stack is not None:  # EXP4: this request's corridor from the current map version
            stack.before_request(t, (st.x, st.y, st.psi), deliveries)
            (b_left, b_right), map_version = stack.corridor(w), stack.version
        window = ReferenceWindow(
            s=w["s"],
            x=w["x"],
            y=w["y"],
            heading=w["heading"],
            curvature=w["curvature"],
            b_left=b_left,
            b_right=b_right,
            speed_limit=w["speed_limit"],
            route_length=ref.length,
            crossings=[c for c in agent.crossings if c.s_out >= w["s"][0] and c.s_in <= w["s"][-1]],
        )
        a = snap.actors
        objects = []
        if a.ids:
            near = np.flatnonzero(np.hypot(a.x - st.x, a.y - st.y) < PERCEPTION_RANGE)
            for i in near:
                oid = a.ids[i]
                if oid == spec.id:
                    continue
                objects.append(
                    ObjectState(
                        id=oid,
                        cls=a.cls[i],
                        x=float(a.x[i]),
                        y=float(a.y[i]),
                        heading=float(a.heading[i]),
                        speed=float(a.speed[i]),
                        accel=float(a.accel[i]),
                        length=float(a.length[i]),
                        width=float(a.width[i]),
                    )
                )
        for o in snap.statics:
            if math.hypot(o.x - st.x, o.y - st.y) < PERCEPTION_RANGE:
                if o.shape:
                    xs, ys = zip(*o.shape)
                    length, width = max(xs) - min(xs), max(ys) - min(ys)
                else:
                    length = width = 2.0 * o.radius
                objects.append(
                    ObjectState(
                        id=o.id,
                        cls=ObjectClass.STATIC,
                        x=o.x,
                        y=o.y,
                        heading=0.0,
                        speed=0.0,
                        accel=0.0,
                        length=length,
                        width=width,
                    )
                )
        ego = EgoState(
            x=st.x,
            y=st.y,
            heading=st.psi,
            speed=st.v,
            accel=st.a,
            steer=st.delta,
            length=p.length,
            width=p.width,
            wheelbase=p.wheelbase,
            rear_to_cog=p.l_r,
            cog_to_front=p.cog_to_front,
            yaw_rate=agent.plant.yaw_rate,
            lateral_speed=agent.plant.lateral_speed,
        )
        req = PlanRequest(
            run=self.run_id,
            ego_id=spec.id,
            seq=agent.seq,
            t=t,
            ego=ego,
            target_speed=spec.target_speed,
            reference=window,
            objects=tuple(objects),
            friction=self.scenario.planner_friction,
            v2x=deliveries,
            map_version=map_version,
        )
        agent.seq += 1
        return req

    def _plan(self, agent: EgoAgent, req: PlanRequest, t: float) -> None:
        """Take the planner's answer to `req`, or fall back."""
        traj = agent.link.result(req)
        problem = (
            "no trajectory: " + (agent.link.last_error or "planner gave none")
            if traj is None
            else trajectory_problem(traj, req)
        )
        if problem is None:
            agent.trajectory = agent.last_valid = traj
            agent.on_fallback = False
            return
        self.events.append(Event(t, agent.spec.id, "invalid-trajectory", problem))
        horizon = t + self.scenario.sim.planner_period
        if (
            agent.last_valid is not None
            and agent.last_valid.t[-1] >= horizon
            and agent.trajectory is agent.last_valid
        ):
            agent.trajectory = agent.last_valid.shifted(t)
            agent.last_valid = agent.trajectory
            agent.on_fallback = True
            self.events.append(Event(t, agent.spec.id, "fallback-last-valid"))
            return
        if not (
            agent.on_fallback
            and agent.trajectory is not None
            and agent.trajectory.planner_id == "fallback-stop"
        ):
            agent.trajectory = braking_trajectory(req)
            self.events.append(Event(t, agent.spec.id, "fallback-stop"))
        agent.on_fallback = True

    def reroute(self, ego: str, edges: tuple[str, ...], t: float) -> None:
        """Give an ego a new route at run time (its driven part must be the same)."""
        agent = self.egos[ego]
        ref = self.network.reference_path(edges)
        agent.ref, agent.route, agent.dense = ref, tuple(edges), _dense(ref)
        agent.crossings = _crossings(self.network, ref)
        self.events.append(Event(t, ego, "reroute", " ".join(edges)))

    def _arrived(self, world: SumoWorld, agent: EgoAgent, t: float) -> bool:
        """Track the ego's arc length; True (and the ego leaves) once it reached its goal."""
        st, params = agent.plant.state, agent.plant.params
        agent.s, agent.d = self._track_s(agent, st.x, st.y)
        if (
            agent.s + params.cog_to_front < agent.ref.length - self.scenario.sim.goal_tolerance
            and agent.spec.id not in world.arrived_egos
        ):
            return False
        agent.status = "done"
        agent.t_goal = t
        world.remove_ego(agent.spec.id)
        self.events.append(Event(t, agent.spec.id, "goal"))
        return True

    def _cycle(
        self,
        world: SumoWorld,
        agent: EgoAgent,
        snap: WorldSnapshot,
        rec: Recorder,
        k: int,
        t: float,
        dt: float,
    ) -> None:
        spec, plant = agent.spec, agent.plant
        st = plant.state
        d = agent.d
        accel, steer, err = agent.controller.command(agent.trajectory, st, t, dt)
        # clearances at time t
        cx, cy = plant.footprint_centre()
        clear = self._clearance.measure(
            spec.id, cx, cy, st.psi, plant.params.length, plant.params.width, snap
        )
        for other, kind in clear.new_overlaps:
            self.events.append(Event(t, spec.id, "collision-overlap", f"{other} ({kind})"))
        fx, fy = plant.front_bumper()
        sumo_front = snap.ego_front.get(spec.id)
        offset = math.hypot(sumo_front[0] - fx, sumo_front[1] - fy) if sumo_front else math.nan
        (href,) = agent.ref.heading(np.array([agent.s]))
        jerk = (st.a - agent.prev_accel) / dt if k > 0 else 0.0
        agent.prev_accel = st.a
        rec.ego_row(
            t=t,
            ego=spec.id,
            x=st.x,
            y=st.y,
            heading=st.psi,
            speed=st.v,
            a_lon=st.a,
            a_lat=plant.lateral_accel,
            jerk=jerk,
            yaw_rate=plant.yaw_rate,
            steer=st.delta,
            beta=plant.beta,
            s=agent.s,
            e_lat=d,
            e_ang=wrap_angle(st.psi - float(href)),
            e_lat_traj=err.e_lat,
            e_ang_traj=err.e_ang,
            v_ref=err.v_ref,
            d_nearest=clear.nearest,
            nearest=clear.nearest_id,
            d_vru=clear.vru,
            sumo_offset=offset,
            planner=agent.trajectory.planner_id,
            solve_time=agent.trajectory.solve_time,
            fallback=agent.on_fallback,
        )
        plant.step(accel, steer, dt)
        fx, fy = plant.front_bumper()
        world.move_ego(spec.id, fx, fy, plant.state.psi, plant.state.v)
