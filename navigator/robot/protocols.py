"""Robot-facing interfaces: small typed protocols with a simulated twin now and a real-robot
bridge later. Perception and behaviours see only these, never which robot is behind them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from navigator.core.geometry import CameraIntrinsics, CameraMount, wrap_angle

__all__ = ["Camera", "CameraFrame", "Clock", "Drive", "Odometry", "OdometryReading", "Pose2D", "VelocityCommand", "wrap_angle"]


@dataclass(frozen=True)
class Pose2D:
    x: float
    y: float
    yaw: float  # radians, counter-clockwise from +x

    def compose(self, dx: float, dy: float, dyaw: float = 0.0) -> Pose2D:
        """This pose moved by (dx, dy) in its own frame and turned by dyaw."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(self.x + c * dx - s * dy, self.y + s * dx + c * dy, wrap_angle(self.yaw + dyaw))

    def distance_to(self, other: Pose2D) -> float:
        return math.hypot(other.x - self.x, other.y - self.y)


@dataclass(frozen=True)
class CameraFrame:
    """One RGB-D frame. ``depth`` is metres along the optical axis (NaN = no return)."""

    index: int
    stamp: float  # seconds on the robot's clock
    rgb: np.ndarray  # (H,W,3) uint8
    depth: np.ndarray | None
    intrinsics: CameraIntrinsics


@dataclass(frozen=True)
class OdometryReading:
    stamp: float
    pose: Pose2D  # integrated wheel odometry in the odometry frame (drifts)
    linear: float  # m/s measured by the wheels
    angular: float  # rad/s
    imu_yaw: float | None = None  # heading from an IMU, where fitted
    motion_known: bool = True  # False: nothing measures how the robot moves (a replayed video): the pose stands still


@dataclass(frozen=True)
class VelocityCommand:
    linear: float  # m/s, forward positive
    angular: float  # rad/s, counter-clockwise (left) positive

    @staticmethod
    def stop() -> VelocityCommand:
        return VelocityCommand(0.0, 0.0)


@runtime_checkable
class Clock(Protocol):
    def now(self) -> float: ...


@runtime_checkable
class Camera(Protocol):
    @property
    def intrinsics(self) -> CameraIntrinsics: ...

    @property
    def mount(self) -> CameraMount:
        """Where the camera sits on the robot (the extrinsic calibration)."""
        ...

    def capture(self) -> CameraFrame: ...


class CameraWrapper:
    """A camera that alters another's frames (a simulated fault, mud on the lens): its geometry
    is the inner camera's."""

    def __init__(self, inner: Camera) -> None:
        self.inner = inner

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self.inner.intrinsics

    @property
    def mount(self) -> CameraMount:
        return self.inner.mount

    def capture(self) -> CameraFrame:
        return self.inner.capture()


@runtime_checkable
class Odometry(Protocol):
    def read(self) -> OdometryReading: ...


@runtime_checkable
class Drive(Protocol):
    def send(self, command: VelocityCommand) -> None: ...

    def stop(self) -> None: ...
