"""Association and tracking of static bollards over camera frames (D4.2 section 4.2 step 2).

Bollards do not move, so a track is a position estimate fused in information form: the sum of
the inverse covariances of the ground points associated with it and of those points weighted
by them (a static Kalman filter). A ground point's covariance follows from the geometry of a
ground-plane back-projection from a camera at height z over range D: along the ray
sigma_r = sigma_px D^2 / (f z) (one pixel of the box's bottom edge moves the point by D^2 / (f z)
metres: 4.6 m at 80 m), across it sigma_t = sqrt((sigma_px D / f)^2 + (sigma_psi D)^2), plus
the GPS position error sigma_p on both axes. Far points fix the bollard's lateral offset well and
its distance poorly; as the ego approaches the near points take over.

Association is global nearest neighbour in the Mahalanobis metric (detection covariance plus
track covariance), greedy over the distance matrix in increasing order, within the chi-square
gate `gate_chi2` and at most `gate_max` metres (under half the bollard spacing of 3 m, so that
near, precise points never jump to a neighbour). A track is confirmed after `min_hits`
associated points; a tentative track not seen for `max_misses` frames is dropped (false
positives do not repeat at the same place), a confirmed one is kept (static world) unless it goes
undetected for `max_misses_expected` frames where the camera should plainly see it. After each
frame, tracks that are within the gate of each other are merged (a bollard first seen far away
with a range error of metres may have spawned a second track before the near points arrived);
for that test the Euclidean limit widens to 3 sigma of the pair's combined uncertainty, and two
tracks that were ever detected in the same frame are distinct bollards and never merged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrackerSettings:
    gate_chi2: float = 9.21
    """Mahalanobis gate (chi-square, 2 dof, 99 %) [-]."""
    gate_max: float = 1.4
    """Euclidean gate [m]."""
    min_hits: int = 3
    """Associated points that confirm a track."""
    max_misses: int = 3
    """Frames a tentative track may go undetected before it is dropped."""
    max_misses_expected: int = 8
    """Frames a confirmed track may go undetected while the camera should plainly see it
    (the caller's `expected` mask) before it is dropped: a ghost between two bollards, made by
    far, imprecise points, gets no more points once its neighbours' tracks are precise."""
    pixel_sigma: float = 1.0
    """Assumed pixel error of a box edge, 1 sigma [px]."""
    position_sigma: float = 0.12
    """Assumed GPS position error per axis, 1 sigma [m]."""
    heading_sigma: float = 0.003
    """Assumed GPS heading error, 1 sigma [rad]."""

    def __post_init__(self) -> None:
        if not (
            self.gate_chi2 > 0 and self.gate_max > 0 and self.min_hits >= 1 and self.max_misses >= 0
        ):
            raise ValueError("tracker gates must be > 0, min_hits >= 1, max_misses >= 0")
        if min(self.pixel_sigma, self.position_sigma, self.heading_sigma) <= 0:
            raise ValueError("tracker sigmas must be > 0")


def point_covariances(
    points: np.ndarray, camera_xyz: np.ndarray, fx: float, fy: float, settings: TrackerSettings
) -> np.ndarray:
    """Covariances (m, 2, 2) [m^2] of ground points back-projected from a camera at
    `camera_xyz` with focal lengths fx, fy [px] (see the module docstring)."""
    rel = points - camera_xyz[None, :2]
    dist = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-3)
    u = rel / dist[:, None]
    v = np.column_stack((-u[:, 1], u[:, 0]))
    sr = settings.pixel_sigma * dist**2 / (fy * camera_xyz[2])
    st2 = (settings.pixel_sigma * dist / fx) ** 2 + (settings.heading_sigma * dist) ** 2
    cov = (sr**2)[:, None, None] * u[:, :, None] * u[:, None, :] + st2[:, None, None] * v[
        :, :, None
    ] * v[:, None, :]
    cov[:, 0, 0] += settings.position_sigma**2
    cov[:, 1, 1] += settings.position_sigma**2
    return cov


class BollardTracker:
    """Tracks of static bollards in world coordinates."""

    def __init__(self, settings: TrackerSettings | None = None) -> None:
        self.settings = settings or TrackerSettings()
        self._info = np.zeros((0, 2, 2))  # sum of R^-1
        self._vec = np.zeros((0, 2))  # sum of R^-1 p
        self.hits = np.zeros(0, dtype=int)
        self.misses = np.zeros(0, dtype=int)
        self.misses_expected = np.zeros(0, dtype=int)
        self.first_seen = np.zeros(0)
        self.ids = np.zeros(0, dtype=int)
        """A unique id per track (kept through merges by the older track)."""
        self._next_id = 0
        self._together = np.zeros((0, 0), dtype=bool)
        """Pairs of tracks detected in the same frame (distinct bollards: never merged)."""

    def __len__(self) -> int:
        return self.hits.size

    @property
    def positions(self) -> np.ndarray:
        """Track positions (n, 2) [m]."""
        if not self.hits.size:
            return np.zeros((0, 2))
        return np.linalg.solve(self._info, self._vec[:, :, None])[:, :, 0]

    @property
    def covariances(self) -> np.ndarray:
        """Track covariances (n, 2, 2) [m^2]."""
        return np.linalg.inv(self._info) if self.hits.size else np.zeros((0, 2, 2))

    @property
    def confirmed(self) -> np.ndarray:
        return self.hits >= self.settings.min_hits

    def update(
        self,
        t: float,
        points: np.ndarray,
        covs: np.ndarray,
        active: np.ndarray | None = None,
        expected: np.ndarray | None = None,
    ) -> np.ndarray:
        """Associate ground points (m, 2) [m] with covariances (m, 2, 2) [m^2] at time t [s];
        return the track index each point went to (after merging). Only the tracks in the
        `active` mask (default: all) take part in association and merging: the others are out
        of the camera's view, frozen. Tracks in the `expected` mask should have been detected
        (near, in the image): confirmed ones missed too often there are dropped."""
        cfg = self.settings
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        m, n = points.shape[0], self.hits.size
        act = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        act_idx = np.flatnonzero(act)
        assigned = np.full(m, -1)
        seen = np.zeros(n, dtype=bool)
        if m and act_idx.size:
            pos, pcov = self.positions_of(act_idx), self.covariances_of(act_idx)
            na = act_idx.size
            dxy = points[:, None, :] - pos[None, :, :]
            euclid = np.hypot(dxy[..., 0], dxy[..., 1])
            near = euclid <= cfg.gate_max
            maha = np.full((m, na), np.inf)
            ii, jj = np.nonzero(near)
            if ii.size:
                s = covs[ii] + pcov[jj]
                dd = dxy[ii, jj]
                maha[ii, jj] = np.einsum("ki,kij,kj->k", dd, np.linalg.inv(s), dd)
            used = np.zeros(m, dtype=bool)
            for f in np.argsort(maha, axis=None, kind="stable"):
                i, ja = divmod(int(f), na)
                if maha[i, ja] > cfg.gate_chi2:
                    break
                j = act_idx[ja]
                if used[i] or seen[j]:
                    continue
                used[i] = seen[j] = True
                assigned[i] = j
        info = np.linalg.inv(covs) if m else np.zeros((0, 2, 2))
        vec = np.einsum("kij,kj->ki", info, points) if m else np.zeros((0, 2))
        hit = assigned >= 0
        if hit.any():
            j = assigned[hit]
            np.add.at(self._info, j, info[hit])
            np.add.at(self._vec, j, vec[hit])
            self.hits[j] += 1
            self.misses[j] = 0
            self.misses_expected[j] = 0
        self.misses[~seen] += 1
        if expected is not None and n:
            self.misses_expected[np.asarray(expected, dtype=bool) & ~seen] += 1
        new = np.flatnonzero(~hit)
        if new.size:
            self._info = np.concatenate((self._info, info[new]))
            self._vec = np.concatenate((self._vec, vec[new]))
            self.hits = np.concatenate((self.hits, np.ones(new.size, dtype=int)))
            self.misses = np.concatenate((self.misses, np.zeros(new.size, dtype=int)))
            self.misses_expected = np.concatenate(
                (self.misses_expected, np.zeros(new.size, dtype=int))
            )
            self.first_seen = np.concatenate((self.first_seen, np.full(new.size, t)))
            self.ids = np.concatenate((self.ids, self._next_id + np.arange(new.size)))
            self._next_id += new.size
            assigned[new] = n + np.arange(new.size)
            act = np.concatenate((act, np.ones(new.size, dtype=bool)))
        tog = np.zeros((self.hits.size, self.hits.size), dtype=bool)
        tog[:n, :n] = self._together
        now = assigned[assigned >= 0]
        tog[np.ix_(now, now)] = True
        self._together = tog
        conf = self.confirmed
        keep = ~(
            ((~conf) & (self.misses > cfg.max_misses))
            | (conf & (self.misses_expected > cfg.max_misses_expected))
        )
        remap = self._merge(keep, act)
        return np.where(assigned >= 0, remap[np.maximum(assigned, 0)], -1)

    def positions_of(self, idx: np.ndarray) -> np.ndarray:
        return np.linalg.solve(self._info[idx], self._vec[idx][:, :, None])[:, :, 0]

    def covariances_of(self, idx: np.ndarray) -> np.ndarray:
        return np.linalg.inv(self._info[idx])

    def _merge(self, keep: np.ndarray, active: np.ndarray) -> np.ndarray:
        """Drop the tracks not in `keep`, merge active tracks within the gate of each other;
        return the new index of every old track (-1: dropped)."""
        cfg = self.settings
        n = keep.size
        target = np.where(keep, np.arange(n), -1)
        idx = np.flatnonzero(keep & active)
        if idx.size > 1:
            pos, cov = self.positions_of(idx), self.covariances_of(idx)
            d = pos[:, None, :] - pos[None, :, :]
            euclid = np.hypot(d[..., 0], d[..., 1])
            # an uncertain track may be merged beyond gate_max, up to 3 sigma of the pair
            sig = np.sqrt(np.linalg.eigvalsh(cov)[:, 1])
            reach = np.maximum(cfg.gate_max, 3.0 * np.hypot(sig[:, None], sig[None, :]))
            apart = ~self._together[np.ix_(idx, idx)]
            ii, jj = np.nonzero(np.triu((euclid <= reach) & apart, 1))
            if ii.size:
                s = cov[ii] + cov[jj]
                maha = np.einsum("ki,kij,kj->k", d[ii, jj], np.linalg.inv(s), d[ii, jj])
                for a, b, q in sorted(zip(ii, jj, maha), key=lambda r: r[2]):
                    if q > cfg.gate_chi2:
                        break
                    ta, tb = idx[a], idx[b]
                    while target[ta] != ta:
                        ta = target[ta]
                    while target[tb] != tb:
                        tb = target[tb]
                    if ta == tb or self._together[ta, tb]:
                        continue
                    # fold the younger (later index) into the older
                    lo, hi = min(ta, tb), max(ta, tb)
                    self._info[lo] += self._info[hi]
                    self._vec[lo] += self._vec[hi]
                    self.hits[lo] += self.hits[hi]
                    self.misses[lo] = min(self.misses[lo], self.misses[hi])
                    self.misses_expected[lo] = min(
                        self.misses_expected[lo], self.misses_expected[hi]
                    )
                    self.first_seen[lo] = min(self.first_seen[lo], self.first_seen[hi])
                    self._together[lo] |= self._together[hi]
                    self._together[:, lo] |= self._together[:, hi]
                    target[hi] = lo
        while True:  # resolve chains of merges (pointer jumping)
            nxt = np.where(target >= 0, target[np.maximum(target, 0)], -1)
            if np.array_equal(nxt, target):
                break
            target = nxt
        alive = np.flatnonzero(target == np.arange(n))
        new_index = np.full(n, -1)
        new_index[alive] = np.arange(alive.size)
        remap = np.where(target >= 0, new_index[np.maximum(target, 0)], -1)
        for name in ("_info", "_vec", "hits", "misses", "misses_expected", "first_seen", "ids"):
            setattr(self, name, getattr(self, name)[alive])
        self._together = self._together[np.ix_(alive, alive)]
        return remap
