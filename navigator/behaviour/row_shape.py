"""The row's near stretch remembered as the robot drives over it (see ``tangent_with_memory``)."""

from __future__ import annotations

import math

import numpy as np

from navigator.perception.bend import BendConfig, RowBend
from navigator.robot.protocols import Pose2D


class RowShapeMemory:
    """Each frame's nearest row pixels on the ground, kept in the odometry frame until the robot
    has passed them; handed back in the robot's frame of the moment."""

    def __init__(self, config: BendConfig) -> None:
        self.config = config
        self._points = np.zeros((0, 2))  # odometry frame

    def reset(self) -> None:
        self._points = np.zeros((0, 2))

    def add(self, pose: Pose2D, bend: RowBend) -> None:
        near = bend.near_points(self.config.memory_near_m)
        if len(near) == 0:
            return
        step = max(1, len(near) // self.config.memory_per_frame)
        near = near[::step][: self.config.memory_per_frame]
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        world = np.stack([pose.x + c * near[:, 0] - s * near[:, 1], pose.y + s * near[:, 0] + c * near[:, 1]], axis=1)
        self._points = np.concatenate([self._points, world])

    def in_robot_frame(self, pose: Pose2D) -> np.ndarray | None:
        """The remembered points not yet left ``memory_behind_m`` behind, robot frame; None if
        none. Those left behind are forgotten."""
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        dx, dy = self._points[:, 0] - pose.x, self._points[:, 1] - pose.y
        fx, fy = c * dx + s * dy, -s * dx + c * dy
        ahead = fx >= -self.config.memory_behind_m
        self._points = self._points[ahead]
        return np.stack([fx[ahead], fy[ahead]], axis=1) if ahead.any() else None


class BendStreak:
    """How many frames running the row was seen bending the same way."""

    def __init__(self) -> None:
        self.frames = 0
        self._sign = 0.0

    def add(self, bend: RowBend | None) -> None:
        """A frame's bend (None: no bend seen, or not clearly)."""
        if bend is None:
            self.frames, self._sign = 0, 0.0
            return
        sign = math.copysign(1.0, bend.curvature)
        self.frames = self.frames + 1 if sign == self._sign else 1
        self._sign = sign
