"""Skid-steer robot on a simulated clock: velocity commands with acceleration limits, wheel
slip, wheel odometry that drifts with it, an optional IMU heading, and crop damage.

The wheels measure what they turn, not what the robot does: slip (more on an uneven
headland, where turning on the spot also shifts the robot sideways, as the paper saw)
separates the ground-truth pose from the odometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from navigator.robot.body import HEXMAN
from navigator.robot.protocols import Pose2D, VelocityCommand, wrap_angle


@dataclass(frozen=True)
class RobotConfig:
    length: float = HEXMAN.length
    width: float = HEXMAN.width
    wheel_width: float = 0.08
    wheelbase: float = 0.34  # front-rear wheel distance
    track: float = 0.42  # left-right wheel centre distance
    max_linear: float = 1.0
    max_angular: float = 1.5
    max_linear_accel: float = 0.8
    max_angular_accel: float = 3.0


@dataclass(frozen=True)
class SlipConfig:
    linear_noise: float = 0.01  # relative std of wheel-measured linear speed
    angular_noise: float = 0.02  # relative std of measured angular speed
    slip: float = 0.02  # relative loss of true motion against the wheels in the rows
    headland_slip: float = 0.08  # the same on the headland
    turn_drift: float = 0.0  # sideways drift per radian turned on the headland, metres
    imu: bool = True
    imu_noise_deg: float = 0.3
    imu_bias_deg_per_min: float = 0.5


@dataclass
class SkidSteerRobot:
    pose: Pose2D
    config: RobotConfig = field(default_factory=RobotConfig)
    slip: SlipConfig = field(default_factory=SlipConfig)
    seed: int = 0
    linear: float = 0.0  # actual commanded-and-limited wheel speed, m/s
    angular: float = 0.0
    odom_pose: Pose2D = field(default_factory=lambda: Pose2D(0.0, 0.0, 0.0))
    distance: float = 0.0  # true path length travelled
    time: float = 0.0
    command: VelocityCommand = field(default_factory=VelocityCommand.stop)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed + 104729)
        self._imu_bias = 0.0
        self.meas_linear = 0.0
        self.meas_angular = 0.0

    def place(self, pose: Pose2D) -> None:
        """Set down at ``pose``, standing still (the odometry goes on from where it was: it only
        ever measures motion)."""
        self.pose, self.linear, self.angular, self.command = pose, 0.0, 0.0, VelocityCommand.stop()

    def set_command(self, cmd: VelocityCommand) -> None:
        c = self.config
        self.command = VelocityCommand(
            float(np.clip(cmd.linear, -c.max_linear, c.max_linear)), float(np.clip(cmd.angular, -c.max_angular, c.max_angular))
        )

    def step(self, dt: float, on_headland: bool = False, ground_unevenness: float = 0.0) -> None:
        """Advance dt seconds: accelerate towards the command, move the true pose with slip,
        integrate odometry from the wheels."""
        c, s = self.config, self.slip
        dv = np.clip(self.command.linear - self.linear, -c.max_linear_accel * dt, c.max_linear_accel * dt)
        dw = np.clip(self.command.angular - self.angular, -c.max_angular_accel * dt, c.max_angular_accel * dt)
        self.linear += float(dv)
        self.angular += float(dw)
        slip = s.headland_slip * (1 + 2 * ground_unevenness) if on_headland else s.slip
        rng = self._rng
        true_v = self.linear * (1 - slip * abs(rng.normal(1.0, 0.3)))
        true_w = self.angular * (1 - slip * abs(rng.normal(1.0, 0.3)))
        lateral = 0.0
        if on_headland and s.turn_drift > 0:
            lateral = s.turn_drift * (1 + 2 * ground_unevenness) * abs(self.angular) * float(rng.normal(1.0, 0.3))
        mid = self.pose.yaw + 0.5 * true_w * dt
        x = self.pose.x + (true_v * math.cos(mid) - lateral * math.sin(mid)) * dt
        y = self.pose.y + (true_v * math.sin(mid) + lateral * math.cos(mid)) * dt
        self.pose = Pose2D(x, y, wrap_angle(self.pose.yaw + true_w * dt))
        self.distance += abs(true_v) * dt
        # wheel odometry: what the wheels turned, with encoder noise
        mv = self.linear * (1 + rng.normal(0, s.linear_noise))
        mw = self.angular * (1 + rng.normal(0, s.angular_noise))
        omid = self.odom_pose.yaw + 0.5 * mw * dt
        self.odom_pose = Pose2D(
            self.odom_pose.x + mv * math.cos(omid) * dt,
            self.odom_pose.y + mv * math.sin(omid) * dt,
            wrap_angle(self.odom_pose.yaw + mw * dt),
        )
        self.meas_linear, self.meas_angular = float(mv), float(mw)
        self._imu_bias += math.radians(s.imu_bias_deg_per_min) / 60 * dt * float(rng.normal(0, 1))
        self.time += dt

    def imu_yaw(self) -> float | None:
        if not self.slip.imu:
            return None
        noise = math.radians(self.slip.imu_noise_deg) * float(self._rng.normal())
        return wrap_angle(self.pose.yaw + self._imu_bias + noise)

    def wheel_positions(self) -> np.ndarray:
        """(4,2) world positions of the wheel contact centres."""
        c = self.config
        pts = []
        for fx in (c.wheelbase / 2, -c.wheelbase / 2):
            for fy in (c.track / 2, -c.track / 2):
                p = self.pose.compose(fx, fy)
                pts.append((p.x, p.y))
        return np.array(pts)
