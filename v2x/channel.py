"""Channel model: range cut-off, distance-dependent loss and random latency; per-station mailboxes.

The model, per message and receiver, independently:

- a receiver farther than `range` from the sender gets nothing;
- within range, the message is lost with probability
  `p(d) = loss + (loss_at_range - loss) * d / range` (linear in the distance d [m]);
- otherwise it arrives after a latency drawn from a gamma distribution with mean `latency` and
  standard deviation `latency_jitter` (shape k = (mean / std)^2, scale = std^2 / mean). The gamma
  is positive by construction, so no truncation is needed and the mean and standard deviation
  are exactly the configured ones; with zero jitter the latency is constant. (Propagation delay,
  ~1 us over 300 m, is neglected.)

Randomness comes only from the `numpy.random.Generator` passed in; each `deliver` call draws a
fixed number of variates for its number of receivers (independent of the outcomes), so the same
settings, seed and call sequence give the same arrival times.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass

import numpy as np

from .messages import Delivery


@dataclass(frozen=True)
class ChannelSettings:
    """Parameters of the channel model."""

    range: float = 300.0
    """Hard communication range [m]: nothing is received beyond it."""
    loss: float = 0.0
    """Loss probability at zero distance [-], in [0, 1]."""
    loss_at_range: float | None = None
    """Loss probability at `range` [-], linear in between; None: the same as `loss`."""
    latency: float = 0.005
    """Mean one-way latency [s]."""
    latency_jitter: float = 0.002
    """Standard deviation of the latency [s] (gamma distributed)."""

    def __post_init__(self) -> None:
        if not self.range > 0.0:
            raise ValueError(f"range must be > 0 m, got {self.range}")
        if not 0.0 <= self.loss <= 1.0:
            raise ValueError(f"loss must be in [0, 1], got {self.loss}")
        if self.loss_at_range is not None and not 0.0 <= self.loss_at_range <= 1.0:
            raise ValueError(f"loss_at_range must be in [0, 1], got {self.loss_at_range}")
        if not self.latency >= 0.0:
            raise ValueError(f"latency must be >= 0 s, got {self.latency}")
        if not self.latency_jitter >= 0.0:
            raise ValueError(f"latency_jitter must be >= 0 s, got {self.latency_jitter}")
        if self.latency_jitter > 0.0 and self.latency == 0.0:
            raise ValueError(
                "a latency_jitter > 0 needs a latency > 0 (the latency is never negative)"
            )

    def loss_probability(self, distance) -> np.ndarray:
        """Loss probability at each distance [m] (1 beyond the range)."""
        d = np.asarray(distance, dtype=float)
        far = self.loss if self.loss_at_range is None else self.loss_at_range
        p = self.loss + (far - self.loss) * np.clip(d / self.range, 0.0, 1.0)
        return np.where(d > self.range, 1.0, p)


class Channel:
    """A broadcast channel shared by all stations of a run.

    :param settings: the channel model's parameters
    :param rng: the run's random generator (the only source of randomness)
    """

    def __init__(self, settings: ChannelSettings, rng: np.random.Generator) -> None:
        self.settings = settings
        self.rng = rng
        s = settings
        if s.latency_jitter > 0.0:
            self._shape = (s.latency / s.latency_jitter) ** 2
            self._scale = s.latency_jitter**2 / s.latency
        else:
            self._shape = 0.0
            self._scale = 0.0

    def deliver(self, t_sent: float, sender_xy, receiver_xys) -> np.ndarray:
        """Arrival times [s] at each receiver of a message sent at t_sent [s] from sender_xy [m];
        NaN where it is lost or out of range.

        :param receiver_xys: receiver positions, shape (n, 2) [m] (the sender excluded)
        """
        rx = np.asarray(receiver_xys, dtype=float).reshape(-1, 2)
        n = rx.shape[0]
        sx, sy = (float(v) for v in sender_xy)
        d = np.hypot(rx[:, 0] - sx, rx[:, 1] - sy)
        u = self.rng.random(n)
        if self._shape > 0.0:
            latency = self.rng.gamma(self._shape, self._scale, n)
        else:
            latency = np.full(n, self.settings.latency)
        ok = (d <= self.settings.range) & (u >= self.settings.loss_probability(d))
        return np.where(ok, t_sent + latency, np.nan)


class Mailbox:
    """The deliveries on their way to one receiving station, until their arrival time."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, float, int, Delivery]] = []
        self._count = itertools.count()

    def __len__(self) -> int:
        return len(self._heap)

    def post(self, delivery: Delivery) -> None:
        """Hold a delivery until its `t_received`."""
        if not math.isfinite(delivery.t_received):
            raise ValueError(
                f"cannot post a delivery with t_received = {delivery.t_received} "
                "(a lost message is not posted)"
            )
        heapq.heappush(
            self._heap,
            (delivery.t_received, delivery.sender, delivery.t_sent, next(self._count), delivery),
        )

    def collect(self, t: float) -> list[Delivery]:
        """Every delivery with t_received <= t [s], removed from the box, in arrival order (ties:
        by sender id, then by send time, then in posting order)."""
        out = []
        heap = self._heap
        while heap and heap[0][0] <= t:
            out.append(heapq.heappop(heap)[-1])
        return out
