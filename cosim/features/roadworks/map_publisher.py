"""Puts the EXP4 map updates of a run on Zenoh: `events/RUN/map/update` (`v2x.transport.Keys`).

Each new map version of an ego's roadworks stack is published once, in the run's codec
(`hdmap.map_update.MapUpdate.encode`, msgpack or JSON, the Zenoh encoding naming it), as soon
as it is made: a planner process, a logger or a dashboard subscribed to the key sees every
version in order.
"""

from __future__ import annotations

from hdmap.map_update import MapUpdate
from v2x.transport import ENCODINGS, Keys


class MapUpdatePublisher:
    """publish(update) for `CoSimulation.map_publish`."""

    def __init__(self, session, keys: Keys, codec: str = "msgpack") -> None:
        self.codec = codec
        self.key = keys.map_update()
        self._pub = session.declare_publisher(self.key)
        self.published = 0

    def __call__(self, update: MapUpdate) -> None:
        self._pub.put(update.encode(self.codec), encoding=ENCODINGS[self.codec])
        self.published += 1

    def close(self) -> None:
        try:
            self._pub.undeclare()
        except Exception:
            pass
