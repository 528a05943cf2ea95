"""DENM generation: the originating side of the DEN basic service (EN 302 637-3), as a roadside
unit runs it.

An application triggers an event (`trigger`), updates it (`update_event`) and terminates it
(`terminate`); each call returns the DENM to send now. `update` returns the repetitions due at a
time. The reading implemented here:

- every new event gets a new ActionID: (this station's id, the next sequence number, from 0,
  modulo 2^16);
- detectionTime is the trigger time (an update may set a new one); referenceTime is the time of
  the latest trigger / update / termination;
- an event is valid until detectionTime + validityDuration (the ASN.1 counts the validity from
  the detection time); an update may change either;
- the latest version of an active event is repeated every `repetition_interval` after its
  trigger or last update (repetition duration = the remaining validity), with its content and
  referenceTime unchanged; a repetition due at or after the expiry is not sent and the event is
  dropped;
- a termination (isCancellation for the station's own event, isNegation when the caller says
  so) is returned once and ends the repetitions of the event; it keeps the event's ActionID and
  content. Repeating the termination itself is left to the caller.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .messages import CauseCode, Denm, StationType, Termination

EPS = 1e-6
"""Tolerance of time comparisons [s]."""

_UPDATABLE = {
    "x": "x",
    "y": "y",
    "lat": "latitude",
    "lon": "longitude",
    "cause": "cause",
    "sub_cause": "sub_cause",
    "relevance_distance": "relevance_distance",
    "validity_duration": "validity_duration",
    "closed_lanes": "closed_lanes",
    "event_extent": "event_extent",
    "detection_time": "detection_time",
}
"""`update_event` keyword -> Denm field."""


@dataclass
class _Event:
    denm: Denm
    next_repetition: float


def _expiry(d: Denm) -> float:
    return d.detection_time + d.validity_duration


class DenmService:
    """The DEN basic service of one originating station.

    :param station_id: ItsPduHeader.stationID, also the ActionID's originatingStationID
    :param station_type: the station's StationType
    :param repetition_interval: time between repetitions of an active event [s]
    """

    def __init__(
        self,
        station_id: int,
        station_type: StationType = StationType.ROAD_SIDE_UNIT,
        repetition_interval: float = 1.0,
    ) -> None:
        if not 0 <= station_id < 2**32:
            raise ValueError(f"station_id must be in [0, 2^32), got {station_id}")
        if not repetition_interval > 0.0:
            raise ValueError(f"repetition_interval must be > 0 s, got {repetition_interval}")
        self.station_id = station_id
        self.station_type = station_type
        self.repetition_interval = repetition_interval
        self._next_seq = 0
        self._events: dict[tuple[int, int], _Event] = {}

    @property
    def active(self) -> tuple[tuple[int, int], ...]:
        """ActionIDs of the events still repeated (expiry checked at the last `update`)."""
        return tuple(self._events)

    def trigger(
        self,
        t: float,
        x: float,
        y: float,
        lat: float,
        lon: float,
        cause: CauseCode,
        sub_cause: int = 0,
        relevance_distance: float = 500.0,
        validity_duration: float = 600.0,
        closed_lanes: tuple[str, ...] = (),
        event_extent: float = 0.0,
    ) -> Denm:
        """A new event detected at time t [s]; its first DENM.

        :param x: event position in the net frame [m]
        :param y: [m]
        :param lat: event latitude [deg]
        :param lon: event longitude [deg]
        :param cause: causeCode
        :param sub_cause: subCauseCode
        :param relevance_distance: radius of the relevance area [m]
        :param validity_duration: how long the event is valid from t [s]
        :param closed_lanes: SUMO lane ids closed by the event
        :param event_extent: length of the event zone along the road [m]
        """
        if not validity_duration > 0.0:
            raise ValueError(f"validity_duration must be > 0 s, got {validity_duration}")
        action = (self.station_id, self._next_seq)
        self._next_seq = (self._next_seq + 1) % 65536
        if action in self._events:
            raise RuntimeError(f"sequence numbers exhausted: event {action} is still active")
        denm = Denm(
            station_id=self.station_id,
            station_type=self.station_type,
            originating_station=action[0],
            sequence_number=action[1],
            detection_time=t,
            reference_time=t,
            x=x,
            y=y,
            latitude=lat,
            longitude=lon,
            cause=CauseCode(cause),
            sub_cause=sub_cause,
            relevance_distance=relevance_distance,
            validity_duration=validity_duration,
            termination=Termination.NONE,
            closed_lanes=tuple(closed_lanes),
            event_extent=event_extent,
        )
        self._events[action] = _Event(denm, t + self.repetition_interval)
        return denm

    def update_event(self, action: tuple[int, int], t: float, **changes) -> Denm:
        """A new version of an active event at time t [s]: `changes` are `trigger`'s keywords
        (x, y, lat, lon, cause, sub_cause, relevance_distance, validity_duration, closed_lanes,
        event_extent) or detection_time; the repetitions restart from t."""
        ev = self._active_event(action, t)
        fields = {}
        for key, value in changes.items():
            if key not in _UPDATABLE:
                raise ValueError(f"unknown DENM update '{key}' (allowed: {', '.join(_UPDATABLE)})")
            fields[_UPDATABLE[key]] = value
        if "cause" in fields:
            fields["cause"] = CauseCode(fields["cause"])
        if "closed_lanes" in fields:
            fields["closed_lanes"] = tuple(fields["closed_lanes"])
        denm = dataclasses.replace(ev.denm, reference_time=t, **fields)
        if not t < _expiry(denm) - EPS:
            raise ValueError(
                f"the update makes event {action} expire at {_expiry(denm)} s <= t = {t} s"
            )
        self._events[action] = _Event(denm, t + self.repetition_interval)
        return denm

    def terminate(self, action: tuple[int, int], t: float, negation: bool = False) -> Denm:
        """End an active event at time t [s]: the termination DENM (isCancellation, or
        isNegation with `negation`); the event is no longer repeated."""
        ev = self._active_event(action, t)
        del self._events[action]
        return dataclasses.replace(
            ev.denm,
            reference_time=t,
            termination=Termination.IS_NEGATION if negation else Termination.IS_CANCELLATION,
        )

    def update(self, t: float) -> list[Denm]:
        """The repetitions due at time t [s] (at most one per event), by ActionID."""
        out = []
        for action in sorted(self._events):
            ev = self._events[action]
            if t >= _expiry(ev.denm) - EPS:
                del self._events[action]
                continue
            if t >= ev.next_repetition - EPS:
                out.append(ev.denm)
                ri = self.repetition_interval
                ev.next_repetition += ri * (math.floor((t - ev.next_repetition) / ri + EPS) + 1)
        return out

    def _active_event(self, action: tuple[int, int], t: float) -> _Event:
        action = tuple(action)
        ev = self._events.get(action)
        if ev is None or t >= _expiry(ev.denm) - EPS:
            self._events.pop(action, None)
            raise KeyError(f"no active DENM event with ActionID {action} at t = {t} s")
        return ev
