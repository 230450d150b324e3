"""Geometry shared by perception (back-projection), behaviour (lines on the ground) and the
simulator (projection): the bottom of the import graph."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Line2D:
    """A directed line on the ground (a row's centre line, a leg of a manoeuvre): a point on it
    and its heading. ``along`` and ``lateral`` give any point's coordinates in the line's frame:
    distance along the heading from ``point``, and signed distance to its left."""

    heading: float  # rad
    point: tuple[float, float]

    @property
    def direction(self) -> tuple[float, float]:
        return math.cos(self.heading), math.sin(self.heading)

    @property
    def normal(self) -> tuple[float, float]:
        """The left normal."""
        return -math.sin(self.heading), math.cos(self.heading)

    def along(self, p) -> float:
        """Distance of ``p`` (a pose or an (x, y) pair) along the line from its point."""
        x, y = p if isinstance(p, tuple) else (p.x, p.y)
        u = self.direction
        return (x - self.point[0]) * u[0] + (y - self.point[1]) * u[1]

    def lateral(self, p) -> float:
        """Signed distance of ``p`` (a pose or an (x, y) pair) left of the line."""
        x, y = p if isinstance(p, tuple) else (p.x, p.y)
        n = self.normal
        return (x - self.point[0]) * n[0] + (y - self.point[1]) * n[1]

    def at(self, along: float) -> tuple[float, float]:
        """The point ``along`` metres from the line's point."""
        u = self.direction
        return self.point[0] + along * u[0], self.point[1] + along * u[1]

    def shifted(self, left: float) -> Line2D:
        """The parallel line ``left`` metres to the left (negative: right)."""
        n = self.normal
        return Line2D(self.heading, (self.point[0] + left * n[0], self.point[1] + left * n[1]))

    def reversed(self) -> Line2D:
        return Line2D(wrap_angle(self.heading + math.pi), self.point)

    def moved_to(self, point: tuple[float, float]) -> Line2D:
        return Line2D(self.heading, point)


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels; the optical frame is x right, y down, z forward."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, vfov_deg: float | None = None) -> CameraIntrinsics:
        fx = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
        fy = fx if vfov_deg is None else (height / 2) / math.tan(math.radians(vfov_deg) / 2)
        return cls(width, height, fx, fy, (width - 1) / 2, (height - 1) / 2)

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5)

    def backproject(self, u: float, v: float, z: float) -> np.ndarray:
        """Pixel (u, v) with depth z (metres along the optical axis) -> 3D point in the optical frame."""
        return np.array([(u - self.cx) / self.fx * z, (v - self.cy) / self.fy * z, z])

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N,3) optical-frame points -> (N,2) pixels (NaN behind the camera)."""
        p = np.asarray(points, dtype=np.float64)
        z = np.where(p[:, 2] > 1e-6, p[:, 2], np.nan)
        return np.stack([self.fx * p[:, 0] / z + self.cx, self.fy * p[:, 1] / z + self.cy], axis=1)


@dataclass(frozen=True)
class CameraMount:
    """Camera pose on the robot (robot frame: x forward, y left, z up, origin at the centre
    on the ground): ahead of the centre, at a height, pitched down."""

    forward: float = 0.28
    lateral: float = 0.0
    height: float = 0.75
    pitch_deg: float = 17.0

    def ray(self, k: CameraIntrinsics, u: float, v: float) -> np.ndarray:
        """Robot-frame direction of pixel (u, v)'s ray (optical z component scaled to 1)."""
        x_c, y_c, z_c = self._axes()
        return (u - k.cx) / k.fx * x_c + (v - k.cy) / k.fy * y_c + z_c

    def ground_point(self, k: CameraIntrinsics, u: float, v: float) -> tuple[float, float] | None:
        """Where pixel (u, v)'s ray meets flat ground, robot frame (forward, left) metres;
        None at or above the horizon."""
        d = self.ray(k, u, v)
        if d[2] > -1e-6:
            return None
        t = self.height / -d[2]
        return float(self.forward + t * d[0]), float(self.lateral + t * d[1])

    def _axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = math.radians(self.pitch_deg)
        z_c = np.array([math.cos(p), 0.0, -math.sin(p)])
        x_c = np.array([0.0, -1.0, 0.0])
        return x_c, np.cross(z_c, x_c), z_c

    def ground_points(self, k: CameraIntrinsics, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``ground_point`` for arrays of pixels: (N, 2) robot-frame (forward, left) metres,
        NaN at or above the horizon."""
        x_c, y_c, z_c = self._axes()
        a = ((np.asarray(u, np.float64) - k.cx) / k.fx)[:, None]
        b = ((np.asarray(v, np.float64) - k.cy) / k.fy)[:, None]
        d = a * x_c + b * y_c + z_c
        t = np.where(d[:, 2] < -1e-6, self.height / np.maximum(-d[:, 2], 1e-9), np.nan)
        return np.stack([self.forward + t * d[:, 0], self.lateral + t * d[:, 1]], axis=1)

    def to_optical(self, point_robot: np.ndarray) -> np.ndarray:
        """Robot-frame points (N, 3) -> the camera's optical frame (the inverse of ``to_robot``)."""
        x_c, y_c, z_c = self._axes()
        r = np.asarray(point_robot, np.float64) - np.array([self.forward, self.lateral, self.height])
        return np.stack([r @ x_c, r @ y_c, r @ z_c], axis=1)

    def to_robot(self, point_optical: tuple[float, float, float] | np.ndarray) -> tuple[float, float, float]:
        """A camera optical-frame point (x right, y down, z forward) -> robot frame (x, y, z)."""
        x_c, y_c, z_c = self._axes()
        q = np.asarray(point_optical, dtype=np.float64)
        r = q[0] * x_c + q[1] * y_c + q[2] * z_c
        return float(r[0] + self.forward), float(r[1] + self.lateral), float(r[2] + self.height)


@dataclass(frozen=True)
class RowPose:
    """The robot relative to a row line on the ground."""

    heading_error: float  # rad, robot yaw minus the row's direction (positive: robot turned left of the row)
    lateral_offset: float  # m, signed distance of the robot centre from the row (positive: robot left of it)


def row_pose_from_image_line(
    k: CameraIntrinsics, mount: CameraMount, top_x: float, bottom_x: float, near_v: float | None = None, far_v: float | None = None
) -> RowPose | None:
    """Project an image line (x = top_x at y = 0 to bottom_x at y = H-1, in k's pixels) onto the
    ground and return the robot's pose relative to it; None if the line does not reach the ground."""
    H = k.height
    near_v = H - 1.0 if near_v is None else near_v
    horizon = k.cy - k.fy * math.tan(math.radians(mount.pitch_deg))
    far_v = max(horizon + 0.25 * (H - 1 - horizon), 0.45 * H) if far_v is None else far_v

    def x_at(v: float) -> float:
        return top_x + (bottom_x - top_x) * v / (H - 1)

    g_near = mount.ground_point(k, x_at(near_v), near_v)
    g_far = mount.ground_point(k, x_at(far_v), far_v)
    if g_near is None or g_far is None:
        return None
    dx, dy = g_far[0] - g_near[0], g_far[1] - g_near[1]
    n = math.hypot(dx, dy)
    if n < 1e-6:
        return None
    heading_error = -math.atan2(dy, dx)
    # left normal of the row direction; the robot centre (origin) relative to the line
    lateral = (-g_near[0] * (-dy / n)) + (-g_near[1] * (dx / n))
    return RowPose(heading_error, lateral)


def image_line_from_row_pose(
    k: CameraIntrinsics, mount: CameraMount, heading_error: float, lateral_offset: float, near: float = 1.5, far: float = 5.0
) -> tuple[float, float] | None:
    """The image line (x at y = 0, x at y = H-1, in k's pixels) of a straight row on flat ground
    seen with the robot at ``heading_error`` and ``lateral_offset`` from it (as ``RowPose``):
    the inverse of ``row_pose_from_image_line``. Two points of the row, ``near`` and ``far``
    metres along it from the robot, are projected. None if either is behind the camera."""
    c, s = math.cos(heading_error), math.sin(heading_error)
    normal = np.array([s, c])  # the row's left normal in the robot frame; its direction is (c, -s)
    foot = -lateral_offset * normal
    pts = np.array([[*(foot + t * np.array([c, -s])), 0.0] for t in (near, far)])
    px = k.project(mount.to_optical(pts))
    if not np.all(np.isfinite(px)) or abs(px[1, 1] - px[0, 1]) < 1e-6:
        return None
    slope = (px[1, 0] - px[0, 0]) / (px[1, 1] - px[0, 1])
    top_x = px[0, 0] - slope * px[0, 1]
    return float(top_x), float(top_x + slope * (k.height - 1))
