"""A Foxglove WebSocket client for the live-server tests (tests/test_recording*.py): runs a
simulation in a thread while it subscribes to every advertised channel and counts the messages."""

from __future__ import annotations

import json
import struct
import threading
from collections import Counter

MAX_LOG_TIME = 3_000_000_000
"""The tests' runs are 3 s: no message's log time is later [ns]."""


def watch_live(ws, sim) -> tuple[dict, Counter, dict]:
    """Run `sim` in a thread; subscribe to each channel `ws` advertises; count each
    subscription's messages (checking their log times) until the run ends. Returns (channels by
    id, messages per subscription id, channel id per subscription id); raises the run's error."""
    errors = []

    def run():
        try:
            sim.run()
        except BaseException as exc:  # noqa: BLE001 - raised again below
            errors.append(exc)

    thread = threading.Thread(target=run)
    thread.start()
    channels, got, channel_of, sub = {}, Counter(), {}, 0
    while thread.is_alive():
        try:
            frame = ws.recv(timeout=1.0)
        except TimeoutError:
            continue
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "advertise":
                subs = []
                for ch in msg["channels"]:
                    channels[ch["id"]] = ch
                    sub += 1
                    subs.append({"id": sub, "channelId": ch["id"]})
                    channel_of[sub] = ch["id"]
                ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            continue
        assert frame[0] == 0x01  # message data: sub id (u32), log time (u64), payload
        sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
        got[sub_id] += 1
        assert log_time <= MAX_LOG_TIME
    thread.join()
    if errors:
        raise errors[0]
    return channels, got, channel_of


def check_channels(channels: dict, got: Counter, channel_of: dict) -> None:
    """What a live viewer of a 3 s roundabout-platoon run must see: the map, the scenes, the
    events, the egos' locations and the CAMs advertised with their schemas, over a hundred
    messages on at least five subscriptions, the map among them (sent once more on subscribe:
    it went out before the viewer subscribed)."""
    from cosim.recording import topics as T

    topics = {ch["topic"] for ch in channels.values()}
    assert {T.MAP, T.EGOS, T.ROAD_USERS, T.EVENTS, T.ego_location("P1")} <= topics
    assert any(t.startswith("/v2x/cam/") for t in topics)
    assert {channels[c]["schemaName"] for c in channels} >= {"foxglove.SceneUpdate", "events.cam"}
    assert sum(got.values()) > 100 and len(got) >= 5
    received = {channels[channel_of[s]]["topic"] for s in got}
    assert {T.EGOS, T.ROAD_USERS, T.ego_location("P1"), T.MAP} <= received
