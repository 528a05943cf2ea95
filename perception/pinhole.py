"""Pinhole camera geometry on a vehicle: projection of bollards into image boxes and ground-plane
back-projection of boxes (EXP4, D4.2 section 4.2 steps 1 and 2).

Frames. World: the net's x east, y north, z up [m]. Vehicle: x forward, y left, z up, origin
at the vehicle's reference point on the ground, yaw psi [rad] from world x. Camera body: the
vehicle frame moved to the mount point (mount_x, mount_y, mount_z) and turned by yaw (about z,
left positive) then pitch (about y, nose down positive). Optical: x right, y down, z along the
optical axis; pixel u = fx X/Z + cx, v = fy Y/Z + cy (no lens distortion).

A bollard is a vertical cylinder (radius r, height h) standing on the ground. Its box is the
bounding box of its silhouette, computed from `RIM_POINTS` points on each of its bottom and top
rims. The ground point of a box is its bottom-centre pixel back-projected onto z = 0; that pixel
is the image of the rim's point nearest the camera, not of the axis, so
:meth:`PinholeCamera.locate` corrects the estimate by fixed-point iteration on the model
(predict the box of a cylinder at the estimate, back-project both, shift by the difference):
for a box the model itself made it converges to the axis within 0.1 mm in 3 iterations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RIM_POINTS = 16
"""Points on each rim of a bollard's silhouette model."""
_ANG = np.linspace(0.0, 2.0 * math.pi, RIM_POINTS, endpoint=False)
_COS, _SIN = np.cos(_ANG), np.sin(_ANG)


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics and mounting of a forward camera."""

    fx: float = 1000.0
    """Focal length in pixels along u [px]."""
    fy: float = 1000.0
    """Focal length in pixels along v [px]."""
    cx: float = 640.0
    """Principal point u [px]."""
    cy: float = 360.0
    """Principal point v [px]."""
    width: int = 1280
    """Image width [px]."""
    height: int = 720
    """Image height [px]."""
    mount_x: float = 1.5
    """Camera position ahead of the vehicle's reference point [m]."""
    mount_y: float = 0.0
    """... to its left [m]."""
    mount_z: float = 1.4
    """... above the ground [m]."""
    pitch: float = 0.03
    """Nose-down tilt of the optical axis [rad]."""
    yaw: float = 0.0
    """Left turn of the optical axis from the vehicle's x axis [rad]."""

    def __post_init__(self) -> None:
        if not (self.fx > 0 and self.fy > 0 and self.width > 0 and self.height > 0):
            raise ValueError("camera fx, fy, width and height must be > 0")
        if not self.mount_z > 0:
            raise ValueError(f"camera mount_z must be > 0 m (above the ground), got {self.mount_z}")

    @property
    def fov(self) -> float:
        """Horizontal field of view [rad]."""
        return 2.0 * math.atan(0.5 * self.width / self.fx)

    def _rot(self, psi: float) -> np.ndarray:
        """Rotation camera body -> world (3x3) for vehicle yaw psi [rad]."""
        c, s = math.cos(psi + self.yaw), math.sin(psi + self.yaw)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        return rz @ ry

    def centre(self, x: float, y: float, psi: float) -> np.ndarray:
        """Camera centre in the world [m] for the vehicle pose (x, y, psi)."""
        c, s = math.cos(psi), math.sin(psi)
        return np.array(
            [
                x + c * self.mount_x - s * self.mount_y,
                y + s * self.mount_x + c * self.mount_y,
                self.mount_z,
            ]
        )

    def project(
        self, points: np.ndarray, pose: tuple[float, float, float]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixels (u, v) [px] and depth Z [m] of world points (..., 3) seen from `pose`."""
        rot = self._rot(pose[2])
        rel = (np.asarray(points, dtype=float) - self.centre(*pose)) @ rot  # camera body
        z = rel[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.cx - self.fx * rel[..., 1] / z
            v = self.cy - self.fy * rel[..., 2] / z
        return u, v, z

    def ground_point(self, u, v, pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) [m] where the rays through pixels (u, v) meet the ground; NaN for rays
        at or above the horizon."""
        u = np.asarray(u, dtype=float)
        v = np.asarray(v, dtype=float)
        d_body = np.stack((np.ones_like(u), -(u - self.cx) / self.fx, -(v - self.cy) / self.fy), -1)
        d = d_body @ self._rot(pose[2]).T
        c = self.centre(*pose)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.where(d[..., 2] < -1e-9, -c[2] / d[..., 2], np.nan)
        return c[0] + lam * d[..., 0], c[1] + lam * d[..., 1]

    def boxes(
        self, bx, by, radius, height, pose: tuple[float, float, float], min_depth: float = 0.5
    ) -> tuple[np.ndarray, np.ndarray]:
        """Boxes (n, 4) = (u_min, v_min, u_max, v_max) [px] of cylinders at world (bx, by)
        with `radius`, `height` [m] (scalars or per cylinder), and a mask of the ones wholly in
        front of the camera (every rim point deeper than `min_depth` [m])."""
        bx = np.atleast_1d(np.asarray(bx, dtype=float))
        by = np.atleast_1d(np.asarray(by, dtype=float))
        r = np.broadcast_to(np.asarray(radius, dtype=float), bx.shape)
        h = np.broadcast_to(np.asarray(height, dtype=float), bx.shape)
        px = bx[:, None] + r[:, None] * _COS[None, :]
        py = by[:, None] + r[:, None] * _SIN[None, :]
        pts = np.empty((bx.size, 2 * RIM_POINTS, 3))
        pts[:, :RIM_POINTS, 0] = pts[:, RIM_POINTS:, 0] = px
        pts[:, :RIM_POINTS, 1] = pts[:, RIM_POINTS:, 1] = py
        pts[:, :RIM_POINTS, 2] = 0.0
        pts[:, RIM_POINTS:, 2] = h[:, None]
        u, v, z = self.project(pts, pose)
        front = np.all(z > min_depth, axis=1)
        box = np.stack((u.min(axis=1), v.min(axis=1), u.max(axis=1), v.max(axis=1)), axis=1)
        box[~front] = np.nan
        return box, front

    def locate(
        self,
        boxes: np.ndarray,
        radius: float,
        height: float,
        pose: tuple[float, float, float],
        iterations: int = 3,
    ) -> np.ndarray:
        """World ground positions (n, 2) [m] of the axes of bollards whose boxes (n, 4) were
        seen from `pose` (NaN where a box's bottom lies above the horizon)."""
        boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
        um = 0.5 * (boxes[:, 0] + boxes[:, 2])
        vm = boxes[:, 3]
        gx, gy = self.ground_point(um, vm, pose)
        ex, ey = gx.copy(), gy.copy()
        ok = np.isfinite(ex)
        for _ in range(iterations):
            if not ok.any():
                break
            pred, front = self.boxes(ex[ok], ey[ok], radius, height, pose)
            qx, qy = self.ground_point(0.5 * (pred[:, 0] + pred[:, 2]), pred[:, 3], pose)
            good = np.isfinite(qx)
            idx = np.flatnonzero(ok)[good]
            ex[idx] += gx[idx] - qx[good]
            ey[idx] += gy[idx] - qy[good]
        return np.column_stack((ex, ey))
