"""A Foxglove WebSocket client for the live-server tests (tests/test_recording*.py): runs a
simulation in a thread while it subscribes to every advertised channel and counts the messages."""

from __future__ import annotations

import json
import struct
import threading
from collections import Counter

MAX_LOG_TIME = 3_000_000_000
"""The tests' runs are 3 s: no message's log time is later [ns]."""
DRAIN_S = 1.0
"""After the run, frames are read until the socket has been quiet this long [s]."""
UNKNOWN = "Unknown channel ID: "
"""The start of the status message of a refused subscription (foxglove-sdk)."""
MAX_RETRIES = 5
"""Subscriptions again to one channel the server refused as unknown."""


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
    channels, got, channel_of = {}, Counter(), {}

    retries: Counter = Counter()

    def subscribe(ids) -> None:
        subs = []
        for cid in ids:
            sub = len(channel_of) + 1
            subs.append({"id": sub, "channelId": cid})
            channel_of[sub] = cid
        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def take(frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "advertise":
                for ch in msg["channels"]:
                    channels[ch["id"]] = ch
                subscribe([ch["id"] for ch in msg["channels"]])
            elif msg["op"] == "status" and msg.get("message", "").startswith(UNKNOWN):
                # the SDK sends an advertisement before it records the channel for the client
                # (foxglove-sdk's ConnectedClient.advertise_channels): a subscription that
                # arrives in between is refused (seen once on a loaded machine); subscribe again
                cid = int(msg["message"][len(UNKNOWN) :])
                if cid in channels and retries[cid] < MAX_RETRIES:
                    retries[cid] += 1
                    subscribe([cid])
            return
        assert frame[0] == 0x01  # message data: sub id (u32), log time (u64), payload
        sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
        got[sub_id] += 1
        assert log_time <= MAX_LOG_TIME

    while thread.is_alive():
        try:
            take(ws.recv(timeout=1.0))
        except TimeoutError:
            continue
    thread.join()
    # what the server sent before the run ended but the socket had not delivered yet (on a
    # loaded machine the map, sent again on subscribe, can come after the run's last step)
    while True:
        try:
            take(ws.recv(timeout=DRAIN_S))
        except TimeoutError:
            break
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
