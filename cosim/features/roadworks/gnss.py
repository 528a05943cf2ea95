"""Noisy GPS position and heading of the ego, as the EXP4 perception pipeline gets them.

Per axis the position error is a first-order Gauss-Markov bias (stationary 1 sigma
`bias_sigma`, correlation time `bias_tau`) plus white noise (`sigma`); the heading error is
white (`heading_sigma`). A bias shifts every back-projected bollard alike, and averaging over
frames does not remove it: it is what bounds the boundary error from below. Draws come from the
Generator passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GnssSettings:
    """The `[roadworks.gnss]` table."""

    sigma: float = 0.1
    """White position noise per axis, 1 sigma [m]."""
    bias_sigma: float = 0.05
    """Stationary 1 sigma of the slowly varying position bias per axis [m]."""
    bias_tau: float = 30.0
    """Correlation time of the bias [s]."""
    heading_sigma: float = 0.003
    """White heading noise, 1 sigma [rad] (0.17 deg)."""

    def __post_init__(self) -> None:
        if min(self.sigma, self.bias_sigma, self.heading_sigma) < 0 or not self.bias_tau > 0:
            raise ValueError("GNSS sigmas must be >= 0 and bias_tau > 0 s")


class Gnss:
    """One receiver's error state."""

    def __init__(self, settings: GnssSettings, rng: np.random.Generator) -> None:
        self.settings = settings
        self.rng = rng
        self.bias = (
            rng.normal(0.0, settings.bias_sigma, 2) if settings.bias_sigma > 0 else np.zeros(2)
        )
        self._t: float | None = None

    def measure(self, t: float, x: float, y: float, psi: float) -> tuple[float, float, float]:
        """(x [m], y [m], heading [rad]) as measured at time t [s] of the true pose."""
        cfg, rng = self.settings, self.rng
        if self._t is not None and t > self._t and cfg.bias_sigma > 0:
            phi = math.exp(-(t - self._t) / cfg.bias_tau)
            self.bias = phi * self.bias + rng.normal(
                0.0, cfg.bias_sigma * math.sqrt(1 - phi * phi), 2
            )
        self._t = t
        n = rng.normal(0.0, 1.0, 3) * (cfg.sigma, cfg.sigma, cfg.heading_sigma)
        return x + self.bias[0] + n[0], y + self.bias[1] + n[1], psi + n[2]
