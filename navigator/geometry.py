"""Camera geometry shared by perception (back-projection) and the simulator (projection)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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
