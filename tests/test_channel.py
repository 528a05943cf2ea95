"""Channel model statistics against the configured loss and latency; mailbox ordering."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from v2x.channel import Channel, ChannelSettings, Mailbox
from v2x.messages import Delivery, Denm, StationType

N = 10_000


def ring(radius: float, n: int = N) -> np.ndarray:
    """n receiver positions at `radius` [m] around the origin."""
    phi = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(phi), radius * np.sin(phi)])


def loss_rate(settings: ChannelSettings, distance: float, seed: int = 1) -> float:
    arrivals = Channel(settings, np.random.default_rng(seed)).deliver(
        0.0, (0.0, 0.0), ring(distance)
    )
    return float(np.isnan(arrivals).mean())


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_constant_loss_rate(seed):
    assert loss_rate(ChannelSettings(loss=0.2), 100.0, seed) == pytest.approx(0.2, abs=0.02)


@pytest.mark.slow
def test_loss_rate_one_receiver_many_messages():
    ch = Channel(ChannelSettings(loss=0.2), np.random.default_rng(5))
    lost = sum(math.isnan(ch.deliver(0.01 * k, (0.0, 0.0), [[50.0, 0.0]])[0]) for k in range(N))
    assert lost / N == pytest.approx(0.2, abs=0.02)


def test_distance_dependent_loss_at_mid_range():
    s = ChannelSettings(range=300.0, loss=0.1, loss_at_range=0.5)
    assert float(s.loss_probability(150.0)) == pytest.approx(0.3)
    assert loss_rate(s, 150.0) == pytest.approx(0.3, abs=0.02)
    assert loss_rate(s, 0.0) == pytest.approx(0.1, abs=0.02)
    assert loss_rate(s, 299.0) == pytest.approx(0.1 + 0.4 * 299 / 300, abs=0.02)


def test_nothing_beyond_range():
    ch = Channel(ChannelSettings(range=300.0), np.random.default_rng(0))
    d = np.linspace(300.001, 2000.0, 500)
    assert np.isnan(
        ch.deliver(0.0, (10.0, -5.0), np.column_stack([10.0 + d, np.full_like(d, -5.0)]))
    ).all()
    assert np.isfinite(ch.deliver(0.0, (0.0, 0.0), ring(299.999, 100))).all()  # no loss within


def test_latency_statistics():
    s = ChannelSettings(latency=0.005, latency_jitter=0.002)
    t0 = 12.3
    arr = Channel(s, np.random.default_rng(11)).deliver(t0, (0.0, 0.0), ring(100.0))
    lat = arr - t0
    assert np.isfinite(lat).all() and (lat > 0.0).all()
    assert lat.mean() == pytest.approx(0.005, abs=1e-4)
    assert lat.std() == pytest.approx(0.002, abs=1e-4)


def test_constant_latency_without_jitter():
    arr = Channel(
        ChannelSettings(latency=0.01, latency_jitter=0.0), np.random.default_rng(0)
    ).deliver(1.0, (0.0, 0.0), ring(10.0, 50))
    assert arr == pytest.approx(np.full(50, 1.01))


def test_same_seed_same_outcomes():
    s = ChannelSettings(loss=0.1, loss_at_range=0.6)
    rx = np.random.default_rng(99).uniform(-400, 400, size=(200, 2))

    def run(seed):
        ch = Channel(s, np.random.default_rng(seed))
        return np.stack([ch.deliver(0.1 * k, (0.0, 0.0), rx) for k in range(20)])

    np.testing.assert_array_equal(run(4), run(4))
    assert not np.array_equal(run(4), run(5), equal_nan=True)


@given(
    loss=st.floats(0, 1), far=st.floats(0, 1), rng_=st.floats(1.0, 1000.0), d=st.floats(0.0, 1.0)
)
def test_loss_probability_interpolates(loss, far, rng_, d):
    s = ChannelSettings(range=rng_, loss=loss, loss_at_range=far)
    p = float(s.loss_probability(d * rng_))
    assert min(loss, far) - 1e-12 <= p <= max(loss, far) + 1e-12
    assert float(s.loss_probability(0.0)) == pytest.approx(loss)
    assert float(s.loss_probability(rng_)) == pytest.approx(far)
    assert float(s.loss_probability(rng_ * 1.001 + 1e-6)) == 1.0


def test_settings_rejected():
    with pytest.raises(ValueError, match="loss"):
        ChannelSettings(loss=1.5)
    with pytest.raises(ValueError, match="latency_jitter"):
        ChannelSettings(latency=0.0, latency_jitter=0.001)


# -- Mailbox ------------------------------------------------------------------------------------
MSG = Denm(
    station_id=1,
    station_type=StationType.ROAD_SIDE_UNIT,
    originating_station=1,
    sequence_number=0,
    detection_time=0.0,
    reference_time=0.0,
    x=0.0,
    y=0.0,
    latitude=0.0,
    longitude=0.0,
)


def dl(sender, t_sent, t_received):
    return Delivery(message=MSG, sender=sender, t_sent=t_sent, t_received=t_received)


def test_mailbox_order_and_exact_times():
    box = Mailbox()
    items = [
        dl(3, 0.10, 0.107),
        dl(2, 0.10, 0.104),
        dl(5, 0.09, 0.104),
        dl(2, 0.095, 0.104),
        dl(1, 0.15, 0.153),
    ]
    for d in items:
        box.post(d)
    assert box.collect(0.1039) == []
    got = box.collect(0.107)  # t_received == t is collected
    assert [(d.sender, d.t_sent, d.t_received) for d in got] == [
        (2, 0.095, 0.104),
        (2, 0.10, 0.104),
        (5, 0.09, 0.104),
        (3, 0.10, 0.107),
    ]
    assert len(box) == 1
    assert box.collect(0.107) == []
    assert [d.sender for d in box.collect(1.0)] == [1]
    assert len(box) == 0


def test_mailbox_rejects_lost():
    with pytest.raises(ValueError, match="lost"):
        Mailbox().post(dl(1, 0.0, float("nan")))


def test_channel_into_mailboxes():
    ch = Channel(
        ChannelSettings(loss=0.0, latency=0.004, latency_jitter=0.001), np.random.default_rng(2)
    )
    rx = np.array([[50.0, 0.0], [500.0, 0.0], [0.0, 120.0]])
    boxes = [Mailbox() for _ in rx]
    for k in range(10):
        t = 0.1 * k
        for box, ta in zip(boxes, ch.deliver(t, (0.0, 0.0), rx)):
            if np.isfinite(ta):
                box.post(dl(9, t, float(ta)))
    assert len(boxes[1]) == 0
    got = boxes[0].collect(10.0)
    assert [d.t_sent for d in got] == pytest.approx([0.1 * k for k in range(10)])
    assert all(0.0 < d.t_received - d.t_sent < 0.05 for d in got)
