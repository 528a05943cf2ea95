"""`SumoWorld`: the one object that holds libsumo (or TraCI, for sumo-gui).

Nothing else in the project calls SUMO. The world starts a simulation in a context manager, adds
and moves the ego vehicles (`moveToXY` with keepRoute=2 every step, so SUMO traffic reacts to
them), and turns each step into a `WorldSnapshot` of ground truth in SI units.

With libsumo, the road users' state is read by getters each step (libsumo's compiled getter
functions, one call per variable and road user): on the 10 x 10 grid with 1000 cars that added
0.09x to bare SUMO's time, against 0.45x for the same variables by subscription, whose results
SUMO computes inside every step whether they are read or not (`benchmarks/bench_scale.py
--floors`, docs/scale.md). The values are the same doubles and the road
users come in the same order (SUMO's id order, what a subscription read gives too), so a run's
log is the same either way. Under sumo-gui (TraCI, a socket per call) and with
`READ_BY_SUBSCRIPTION`, the state is read by subscription.

libsumo runs one simulation per process and is not thread-safe: a process has one `SumoWorld` at
a time (the constructor refuses a second one).
"""

from __future__ import annotations

import math
import os
import shutil
import sys
from dataclasses import dataclass
from itertools import chain
from pathlib import Path
from typing import Sequence

import numpy as np

from planners.models import VehicleParams
from v2x.plan import ObjectClass

from .errors import DisplayError, SimulationError

_VARS = None  # filled lazily with the libsumo constants

READ_BY_SUBSCRIPTION = False
"""Read the road users' state by subscription, as before the getters (issue 17): the
benchmarks' "before", and the tests that compare both. TraCI (sumo-gui) always subscribes."""


@dataclass(frozen=True)
class _Getters:
    """One domain's state getters: the id list, and per road user position, angle, speed and
    (vehicles) acceleration."""

    ids: object
    position: object
    angle: object
    speed: object
    accel: object | None


def _getters(module) -> tuple[_Getters, _Getters]:
    """The vehicle and person getters of libsumo: its compiled functions where the Python
    wrappers only forward to them (one Python frame less per call), else the wrappers."""
    compiled = getattr(getattr(module, "libsumo", None), "_libsumo", None)
    v, p = module.vehicle, module.person

    def pick(domain, name, wrapper):
        fn = getattr(compiled, f"{domain}_{name}", None)
        return wrapper if fn is None else fn

    vehicles = _Getters(
        ids=v.getIDList,
        position=pick("vehicle", "getPosition", v.getPosition),  # 2-D: includeZ's default
        angle=pick("vehicle", "getAngle", v.getAngle),
        speed=pick("vehicle", "getSpeed", v.getSpeed),
        accel=pick("vehicle", "getAcceleration", v.getAcceleration),
    )
    persons = _Getters(
        ids=p.getIDList,
        position=pick("person", "getPosition", p.getPosition),
        angle=pick("person", "getAngle", p.getAngle),
        speed=pick("person", "getSpeed", p.getSpeed),
        accel=None,  # persons have no acceleration variable
    )
    return vehicles, persons


def read_by_getters(getters: tuple[_Getters, _Getters]) -> tuple[list[str], list[list]]:
    """Every vehicle's, then every person's id, and the columns of their position, angle,
    speed and acceleration (0.0 for persons), by `getters` (`_getters`): what `SumoWorld`
    reads each step, and the benchmarks' TraCI floor."""
    ids: list[str] = []
    cols: list[list] = [[], [], [], []]  # position, angle, speed, acceleration
    for g in getters:
        rid = g.ids()  # an ego taken out (`SumoWorld.remove_ego`) is no more listed
        if not rid:
            continue
        ids += rid
        cols[0] += map(g.position, rid)
        cols[1] += map(g.angle, rid)
        cols[2] += map(g.speed, rid)
        cols[3] += [0.0] * len(rid) if g.accel is None else map(g.accel, rid)
    return ids, cols


def nav_to_math(angle_deg: float) -> float:
    """SUMO's navigational angle (deg, 0 = north, clockwise) to a math yaw (rad, 0 = east, ccw)."""
    return math.radians(90.0 - angle_deg)


def math_to_nav(psi: float) -> float:
    """Math yaw (rad) to SUMO's navigational angle (deg)."""
    return (90.0 - math.degrees(psi)) % 360.0


DEFAULT_HEIGHT = {
    ObjectClass.PEDESTRIAN: 1.7,
    ObjectClass.CYCLIST: 1.7,
    ObjectClass.VEHICLE: 1.5,
}
"""The height of an actor of a snapshot without heights (`ActorArrays.height` None), by class
[m]: the 2.5-D sensors' occluders and the recording's cubes."""


def actor_heights(a) -> np.ndarray:
    """The height of each actor of an `ActorArrays` [m]: its own, or `DEFAULT_HEIGHT` of its
    class when the snapshot has none."""
    if a.height is not None:
        return np.asarray(a.height, dtype=float)
    return np.array([DEFAULT_HEIGHT.get(c, DEFAULT_HEIGHT[ObjectClass.VEHICLE]) for c in a.cls])


@dataclass(frozen=True, eq=False)
class ActorArrays:
    """Moving road users at one instant, one entry per actor (footprint centres)."""

    ids: tuple[str, ...]
    cls: tuple[ObjectClass, ...]
    x: np.ndarray
    """Footprint centre x [m]."""
    y: np.ndarray
    """[m]."""
    heading: np.ndarray
    """[rad]."""
    speed: np.ndarray
    """[m/s]."""
    accel: np.ndarray
    """[m/s^2]."""
    length: np.ndarray
    """[m]."""
    width: np.ndarray
    """[m]."""
    is_vru: np.ndarray
    """bool per actor."""
    uid: np.ndarray | None = None
    """`SumoWorld`'s integer id of each actor (int64, unique in a run, never reused; index into
    per-actor tables of a consumer, e.g. the V2X stations); None: a snapshot not from SumoWorld."""
    height: np.ndarray | None = None
    """[m] (SUMO's vType height); None: unknown (a snapshot not from SumoWorld)."""


@dataclass(frozen=True, eq=False)
class StaticObject:
    """A static obstacle in the world: a bollard (disc) or an occluder (polygon)."""

    id: str
    kind: str
    """SUMO POI / polygon type, e.g. "bollard", "occluder"."""
    x: float
    """Centre [m]."""
    y: float
    """[m]."""
    radius: float
    """Disc radius [m] (bollards); 0 for polygons."""
    shape: tuple[tuple[float, float], ...] = ()
    """Outline of a polygon object [m]."""
    height: float = 1.0
    """[m]."""


@dataclass(frozen=True, eq=False)
class Collision:
    """A collision SUMO reported (junctions included)."""

    t: float
    collider: str
    victim: str
    kind: str
    """SUMO's collision type, e.g. "collision", "frontal", "sharedLane"."""


@dataclass(frozen=True, eq=False)
class WorldSnapshot:
    """Ground truth at simulation time t."""

    t: float
    actors: ActorArrays
    """Every vehicle and person in the network (egos included)."""
    statics: tuple[StaticObject, ...]
    collisions: tuple[Collision, ...]
    """Collisions SUMO reported in the step that ended at t."""
    ego_front: dict[str, tuple[float, float]]
    """SUMO's own front-bumper position of each ego [m] (what moveToXY placed)."""


def _sumo_binary(gui: bool) -> str:
    import sumo

    name = "sumo-gui" if gui else "sumo"
    path = Path(sumo.SUMO_HOME) / "bin" / name
    if path.is_file():
        return str(path)
    found = shutil.which(name)
    if not found:
        raise SimulationError(f"cannot find the '{name}' binary (install eclipse-sumo)")
    return found


class SumoWorld:
    """The SUMO simulation of one run.

    :param net: SUMO network file
    :param routes: route files (traffic, persons)
    :param additional: additional files (POIs, polygons)
    :param step_length: SUMO step [s]
    :param seed: SUMO --seed
    :param gui: run sumo-gui through TraCI (needs a display)
    :param log_file: where SUMO writes its messages (warnings, collisions)
    """

    _active = False

    def __init__(
        self,
        net: Path,
        routes: Sequence[Path] = (),
        additional: Sequence[Path] = (),
        step_length: float = 0.05,
        seed: int = 42,
        gui: bool = False,
        log_file: Path | None = None,
        friction: float = 1.0,
    ) -> None:
        self.net = Path(net)
        self.routes = tuple(Path(r) for r in routes)
        self.additional = tuple(Path(a) for a in additional)
        self.step_length = step_length
        self.seed = seed
        self.gui = gui
        self.log_file = log_file
        self.friction = friction
        self._sumo = None
        self._egos: dict[str, VehicleParams] = {}
        self._dims: dict[str, tuple[float, float, ObjectClass]] = {}
        self._statics: tuple[StaticObject, ...] = ()
        self._collisions: tuple[Collision, ...] = ()
        self._quiet = _Quiet(False)
        self.arrived_egos: set[str] = set()
        """Egos SUMO removed because they reached the end of their SUMO route."""
        self._live: set[str] = set()
        self._subscribed = True
        """Whether the state is read by subscription (`READ_BY_SUBSCRIPTION`, TraCI) or by
        getters (libsumo)."""
        self._getters: tuple[_Getters, _Getters] = ()
        self._uid: dict[str, int] = {}
        """Road user id -> its uid (in order of departure, egos and persons included)."""
        self._table = np.zeros((0, 4))
        """uid -> (length [m], width [m], ObjectClass code, height [m]) of every road user so
        far."""
        self._height: dict[str, float] = {}
        """Road user id -> its height when it departed [m]."""
        self._cls_of_uid: list[ObjectClass] = []
        self.connected: dict[str, bool] = {}
        """SUMO vehicle id -> whether its vType declares it connected (param v2x = "true")."""

    # -- life cycle -------------------------------------------------------------------------
    def command_line(self) -> list[str]:
        cmd = [
            _sumo_binary(self.gui),
            "-n",
            str(self.net),
            "--step-length",
            repr(self.step_length),
            "--seed",
            str(self.seed),
            "--collision.check-junctions",
            "true",
            "--collision.action",
            "warn",
            "--no-step-log",
            "true",
            "--duration-log.disable",
            "true",
            "--device.rerouting.threads",
            "0",
            "--threads",
            "1",
        ]
        if self.routes:
            cmd += ["-r", ",".join(str(r) for r in self.routes)]
        if self.additional:
            cmd += ["-a", ",".join(str(a) for a in self.additional)]
        if self.log_file is not None:
            cmd += ["--log", str(self.log_file), "--no-warnings", "false"]
        if self.gui:
            cmd += ["--start", "true", "--quit-on-end", "true"]
        return cmd

    def __enter__(self) -> "SumoWorld":
        if SumoWorld._active:
            raise SimulationError(
                "a SumoWorld is already running in this process (libsumo allows one)"
            )
        if self.gui:
            if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
                raise DisplayError(
                    "--gui needs a display, but DISPLAY is not set "
                    "(run without --gui, or under xvfb-run)"
                )
            import traci as module
        else:
            import libsumo as module
        global _VARS
        c = module.constants
        _VARS = (c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED, c.VAR_ACCELERATION)
        if not self.net.is_file():
            raise SimulationError(f"net file '{self.net}' does not exist")
        self._quiet = _Quiet(self.log_file is not None and not self.gui)
        try:
            with self._quiet:
                module.start(self.command_line())
        except Exception as exc:  # libsumo raises its own TraCIException / FatalTraCIError
            raise SimulationError(
                f"SUMO did not start on {self.net.name}: {_one_line(exc)}"
            ) from None
        self._sumo = module
        self._subscribed = READ_BY_SUBSCRIPTION or self.gui
        self._getters = _getters(module)
        SumoWorld._active = True
        self._statics = self._read_statics()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._sumo is not None:
            try:
                with self._quiet:
                    self._sumo.close()
            except Exception:
                pass
            self._sumo = None
            SumoWorld._active = False
            self._quiet.close()

    @property
    def sumo(self):
        if self._sumo is None:
            raise SimulationError("the SumoWorld is not running (use it as a context manager)")
        return self._sumo

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return self.sumo.simulation.getTime()

    # -- egos -------------------------------------------------------------------------------
    def add_ego(
        self,
        ego_id: str,
        edges: Sequence[str],
        params: VehicleParams,
        lane: int | None = None,
        depart_pos: float = 0.0,
        speed: float = 0.0,
    ) -> None:
        """Insert an externally controlled ego on a route of `edges`."""
        s = self.sumo
        type_id = f"ego_type_{ego_id}"
        try:
            s.vehicletype.copy("DEFAULT_VEHTYPE", type_id)
            s.vehicletype.setLength(type_id, params.length)
            s.vehicletype.setWidth(type_id, params.width)
            s.vehicletype.setMinGap(type_id, 0.5)
            s.vehicletype.setMaxSpeed(type_id, 70.0)
            s.vehicletype.setAccel(type_id, params.max_accel)
            s.vehicletype.setDecel(type_id, params.max_decel)
            s.vehicletype.setColor(type_id, (255, 40, 40, 255))
            s.route.add(f"ego_route_{ego_id}", list(edges))
            s.vehicle.add(
                ego_id,
                f"ego_route_{ego_id}",
                typeID=type_id,
                depart="now",
                departLane="first" if lane is None else str(lane),
                departPos=f"{depart_pos:.3f}",
                departSpeed=f"{speed:.3f}",
            )
            s.vehicle.setSpeedMode(ego_id, 0)
            s.vehicle.setLaneChangeMode(ego_id, 0)
        except Exception as exc:
            raise SimulationError(f"cannot add ego '{ego_id}': {_one_line(exc)}") from None
        self._egos[ego_id] = params
        self._dims[ego_id] = (params.length, params.width, ObjectClass.VEHICLE)

    def move_ego(
        self, ego_id: str, front_x: float, front_y: float, psi: float, speed: float
    ) -> None:
        """Place the ego's front bumper at (front_x, front_y) [m] with yaw psi [rad]."""
        if ego_id not in self._egos:
            return  # SUMO already let it arrive
        s = self.sumo
        s.vehicle.moveToXY(ego_id, "", 0, front_x, front_y, math_to_nav(psi), 2)
        s.vehicle.setSpeed(ego_id, max(speed, 0.0))

    def remove_ego(self, ego_id: str) -> None:
        """Take an ego out of the simulation (it reached its goal)."""
        if ego_id in self._egos:
            try:
                if self._subscribed:
                    self.sumo.vehicle.unsubscribe(ego_id)
                self.sumo.vehicle.remove(ego_id)
            except Exception:
                pass  # already gone
            del self._egos[ego_id]
            self._live.discard(ego_id)

    # -- stepping ---------------------------------------------------------------------------
    def step(self) -> None:
        """Advance SUMO by one step; register (and when reading by subscription, subscribe
        to) every road user that departed in it."""
        s = self.sumo
        try:
            with self._quiet:
                s.simulationStep()
        except Exception as exc:
            # An ego that SUMO let arrive within the step (its front passed its route's end)
            # makes libsumo complain about the pending moveToXY of an unknown vehicle.
            gone = [e for e in self._egos if f"'{e}'" in str(exc) and "not known" in str(exc)]
            if not gone:
                raise SimulationError(
                    f"SUMO failed at t={self.time:.2f} s: {_one_line(exc)}"
                ) from None
            for g in gone:
                del self._egos[g]
                self.arrived_egos.add(g)
        t = s.simulation.getTime()
        subscribed = self._subscribed
        for vid in s.simulation.getDepartedIDList():
            if subscribed:
                s.vehicle.subscribe(vid, _VARS)
            self._live.add(vid)
            if vid not in self._egos:
                flag = s.vehicletype.getParameter(s.vehicle.getTypeID(vid), "v2x")
                self.connected[vid] = flag.strip().lower() == "true"
            self._height[vid] = s.vehicle.getHeight(vid)
            if vid not in self._dims:
                vclass = s.vehicle.getVehicleClass(vid)
                cls = ObjectClass.CYCLIST if vclass in ("bicycle", "moped") else ObjectClass.VEHICLE
                self._dims[vid] = (s.vehicle.getLength(vid), s.vehicle.getWidth(vid), cls)
            self._register(vid)
        for pid in s.simulation.getDepartedPersonIDList():
            if subscribed:
                s.person.subscribe(pid, _VARS[:3])  # persons have no acceleration variable
            self._live.add(pid)
            self._height[pid] = s.person.getHeight(pid)
            self._dims[pid] = (
                s.person.getLength(pid),
                s.person.getWidth(pid),
                ObjectClass.PEDESTRIAN,
            )
            self._register(pid)
        for pid in s.simulation.getArrivedPersonIDList():
            self._live.discard(pid)
        for vid in s.simulation.getArrivedIDList():
            self._live.discard(vid)
            if vid in self._egos:  # SUMO let the ego leave at its route's end
                del self._egos[vid]
                self.arrived_egos.add(vid)
        cols = []
        for c in s.simulation.getCollisions():
            cols.append(Collision(t=t, collider=c.collider, victim=c.victim, kind=c.type))
        self._collisions = tuple(cols)

    def _register(self, oid: str) -> None:
        """Give a road user that departed its uid and its row of the dimension table (the
        dimensions SUMO had when it departed, or the ego's own)."""
        length, width, c = self._dims[oid]
        uid = self._uid.get(oid)
        if uid is None:
            uid = self._uid[oid] = len(self._uid)
            self._cls_of_uid.append(c)
            if uid >= len(self._table):
                grown = np.zeros((max(64, 2 * len(self._table)), 4))
                grown[: len(self._table)] = self._table
                self._table = grown
        self._cls_of_uid[uid] = c
        self._table[uid] = (length, width, _CLASS_CODE[c], self._height[oid])

    def snapshot(self) -> WorldSnapshot:
        """Ground truth now: every vehicle and person, static objects, this step's collisions.

        Each domain's state read in one pass (`read_state`: getters, or one read of the
        subscription results), turned into columns (the footprint centres as array
        arithmetic)."""
        s = self.sumo
        ids, cols = self.read_state()
        n = len(ids)
        uid = np.fromiter(map(self._uid.__getitem__, ids), dtype=np.int64, count=n)
        table = self._table[uid]
        length, width, code = table[:, 0], table[:, 1], table[:, 2]
        # the (x, y) tuples flattened by iteration: the same floats as np.array of the list
        pos = np.fromiter(_chain(cols[0]), dtype=float, count=2 * n).reshape(n, 2)
        # nav_to_math as array arithmetic (the same two IEEE operations as math.radians); cos
        # and sin by the math module, element by element: numpy's SIMD cos / sin may differ
        # from libm in the last bit, and the snapshot stays bit for bit what it always was
        psi = (90.0 - np.array(cols[1], dtype=float)) * _DEG
        psi_list = psi.tolist()
        cos = np.fromiter(map(math.cos, psi_list), dtype=float, count=n)
        sin = np.fromiter(map(math.sin, psi_list), dtype=float, count=n)
        ped = code == _CLASS_CODE[ObjectClass.PEDESTRIAN]
        # a vehicle's position is its front-bumper centre, a person's its centre
        half = 0.5 * length
        cx = np.where(ped, pos[:, 0], pos[:, 0] - half * cos)
        cy = np.where(ped, pos[:, 1], pos[:, 1] - half * sin)
        cls = tuple(map(self._cls_of_uid.__getitem__, uid.tolist()))
        front = {}
        for e in self._egos:
            j = _index(ids, e)
            if j is not None:
                front[e] = (float(pos[j, 0]), float(pos[j, 1]))
        actors = ActorArrays(
            ids=tuple(ids),
            cls=cls,
            x=cx,
            y=cy,
            heading=psi,
            speed=np.array(cols[2], dtype=float),
            accel=np.array(cols[3], dtype=float),
            length=length.copy(),
            width=width.copy(),
            is_vru=np.isin(code, _VRU_CODES),
            uid=uid,
            height=table[:, 3].copy(),
        )
        return WorldSnapshot(
            t=s.simulation.getTime(),
            actors=actors,
            statics=self._statics,
            collisions=self._collisions,
            ego_front=front,
        )

    def read_state(self, subscribed: bool | None = None) -> tuple[list[str], list[list]]:
        """Every vehicle's, then every person's id, and the columns of their position,
        angle, speed and acceleration (0.0 for persons), as SUMO gives them.

        :param subscribed: read the subscription results (True) or by getters (False);
            None: the world's way (the tests read both ways in one world, subscribing
            themselves)
        """
        if subscribed is None:
            subscribed = self._subscribed
        return self._read_subscribed() if subscribed else read_by_getters(self._getters)

    def _read_subscribed(self) -> tuple[list[str], list[list]]:
        """`read_state` from one read of each domain's subscription results."""
        s = self.sumo
        pos_k, ang_k, spd_k, acc_k = _VARS
        ids: list[str] = []
        cols: list[list] = [[], [], [], []]
        live = self._live
        for results, has_acc in (
            (s.vehicle.getAllSubscriptionResults(), True),
            (s.person.getAllSubscriptionResults(), False),
        ):
            if not results:
                continue
            if all(oid in live for oid in results):
                rid, rows = list(results), list(results.values())
            else:  # libsumo keeps results of an earlier simulation in this process
                rid = [oid for oid in results if oid in live]
                rows = [results[oid] for oid in rid]
            ids += rid
            cols[0] += [r[pos_k] for r in rows]
            cols[1] += [r[ang_k] for r in rows]
            cols[2] += [r[spd_k] for r in rows]
            cols[3] += [r[acc_k] for r in rows] if has_acc else [0.0] * len(rows)
        return ids, cols

    def snapshot_per_actor(self) -> WorldSnapshot:
        """`snapshot` as it was built before, one actor after the other (the reference the
        tests compare `snapshot` with)."""
        s = self.sumo
        pos_k, ang_k, spd_k, acc_k = _VARS
        ids, cls, rows = [], [], []
        front: dict[str, tuple[float, float]] = {}
        for results in (
            s.vehicle.getAllSubscriptionResults(),
            s.person.getAllSubscriptionResults(),
        ):
            for oid, r in results.items():
                if oid not in self._live:
                    continue  # libsumo keeps results of an earlier simulation in this process
                length, width, c = self._dims[oid]
                fx, fy = r[pos_k]
                psi = nav_to_math(r[ang_k])
                if oid in self._egos:
                    front[oid] = (fx, fy)
                if c is ObjectClass.PEDESTRIAN:  # a person's position is its centre
                    cx, cy = fx, fy
                else:  # a vehicle's position is its front-bumper centre
                    cx = fx - 0.5 * length * math.cos(psi)
                    cy = fy - 0.5 * length * math.sin(psi)
                ids.append(oid)
                cls.append(c)
                rows.append((cx, cy, psi, r[spd_k], r.get(acc_k, 0.0), length, width))
        arr = np.array(rows, dtype=float).reshape(-1, 7)
        actors = ActorArrays(
            ids=tuple(ids),
            cls=tuple(cls),
            x=arr[:, 0],
            y=arr[:, 1],
            heading=arr[:, 2],
            speed=arr[:, 3],
            accel=arr[:, 4],
            length=arr[:, 5],
            width=arr[:, 6],
            is_vru=np.array([c.is_vru for c in cls], dtype=bool),
        )
        return WorldSnapshot(
            t=s.simulation.getTime(),
            actors=actors,
            statics=self._statics,
            collisions=self._collisions,
            ego_front=front,
        )

    def _read_statics(self) -> tuple[StaticObject, ...]:
        s = self.sumo
        out = []
        for pid in s.poi.getIDList():
            x, y = s.poi.getPosition(pid)
            kind = s.poi.getType(pid)
            radius = float(s.poi.getParameter(pid, "radius") or 0.15)
            height = float(s.poi.getParameter(pid, "height") or 1.0)
            out.append(StaticObject(id=pid, kind=kind, x=x, y=y, radius=radius, height=height))
        for qid in s.polygon.getIDList():
            shape = tuple((float(px), float(py)) for px, py in s.polygon.getShape(qid))
            if len(shape) < 3:
                continue
            xs, ys = zip(*shape)
            height = float(s.polygon.getParameter(qid, "height") or 1.0)
            out.append(
                StaticObject(
                    id=qid,
                    kind=s.polygon.getType(qid),
                    x=sum(xs) / len(xs),
                    y=sum(ys) / len(ys),
                    radius=0.0,
                    shape=shape,
                    height=height,
                )
            )
        return tuple(sorted(out, key=lambda o: o.id))


class _Quiet:
    """Sends SUMO's console output (fd 1 and 2) to /dev/null while it runs a call, when its
    messages also go to a log file; Python's own output and the progress bar are untouched.

    SUMO writes every warning both to its --log file and to the console; on the console they
    would tear through the progress bar and the summary.
    """

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._null = os.open(os.devnull, os.O_WRONLY) if enabled else -1

    def __enter__(self):
        if self.enabled:
            sys.stdout.flush()
            sys.stderr.flush()
            self._saved = (os.dup(1), os.dup(2))
            os.dup2(self._null, 1)
            os.dup2(self._null, 2)
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled:
            for fd, saved in zip((1, 2), self._saved):
                os.dup2(saved, fd)
                os.close(saved)

    def close(self) -> None:
        if self._null >= 0:
            os.close(self._null)
            self._null = -1


_DEG = math.pi / 180.0
_CLASSES = tuple(ObjectClass)
_CLASS_CODE = {c: float(i) for i, c in enumerate(_CLASSES)}
_VRU_CODES = np.array([_CLASS_CODE[c] for c in _CLASSES if c.is_vru])


_chain = chain.from_iterable


def _index(ids: list[str], oid: str) -> int | None:
    try:
        return ids.index(oid)
    except ValueError:
        return None


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
