"""The robot's pose estimate: wheel odometry for position, and a heading that fuses the
odometry's yaw rate with an IMU's absolute heading where the robot has one (a
complementary filter: odometry for the short term, the IMU against its drift and slip)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from navigator.robot.protocols import OdometryReading, Pose2D, wrap_angle


@dataclass(frozen=True)
class HeadingFilterConfig:
    imu_gain: float = 0.15  # share of the IMU-odometry disagreement corrected per reading (0 = odometry only)


class HeadingFilter:
    """Fused heading in the odometry frame. The IMU's heading is offset from the odometry
    frame by a constant fixed at the first reading; after that each reading moves the
    estimate by the odometry's yaw change, then ``imu_gain`` of the way to the IMU."""

    def __init__(self, config: HeadingFilterConfig = HeadingFilterConfig()) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self._yaw: float | None = None
        self._last_odom_yaw = 0.0
        self._imu_offset: float | None = None

    @property
    def yaw(self) -> float | None:
        return self._yaw

    def update(self, reading: OdometryReading) -> float:
        oy = reading.pose.yaw
        if self._yaw is None:
            self._yaw = oy
        else:
            self._yaw = wrap_angle(self._yaw + wrap_angle(oy - self._last_odom_yaw))
        self._last_odom_yaw = oy
        if reading.imu_yaw is not None and math.isfinite(reading.imu_yaw):
            if self._imu_offset is None:
                self._imu_offset = wrap_angle(reading.imu_yaw - self._yaw)
            imu = wrap_angle(reading.imu_yaw - self._imu_offset)
            self._yaw = wrap_angle(self._yaw + self.config.imu_gain * wrap_angle(imu - self._yaw))
        return self._yaw

    def pose(self, reading: OdometryReading) -> Pose2D:
        """The odometry position with the fused heading (call after ``update``)."""
        return Pose2D(reading.pose.x, reading.pose.y, self._yaw if self._yaw is not None else reading.pose.yaw)


class PoseEstimator:
    """Dead reckoning on the fused heading: each odometry reading's travelled distance (its
    displacement, taken in the odometry's own heading) is laid along the fused heading.
    Wheel odometry integrates position on its own yaw, which a slipping turn corrupts; with
    an IMU this keeps the position estimate in one consistent frame."""

    def __init__(self, config: HeadingFilterConfig = HeadingFilterConfig()) -> None:
        self.heading = HeadingFilter(config)
        self.reset()

    def reset(self) -> None:
        self.heading.reset()
        self._last: Pose2D | None = None
        self.pose: Pose2D | None = None

    def update(self, reading: OdometryReading) -> Pose2D:
        prev_yaw = self.heading.yaw
        yaw = self.heading.update(reading)
        o = reading.pose
        if self._last is None or self.pose is None or prev_yaw is None:
            self.pose = Pose2D(o.x, o.y, yaw)
        else:
            dx, dy = o.x - self._last.x, o.y - self._last.y
            c, s = math.cos(self._last.yaw), math.sin(self._last.yaw)
            fwd, side = c * dx + s * dy, -s * dx + c * dy  # in the odometry's previous heading
            mid = prev_yaw + 0.5 * wrap_angle(yaw - prev_yaw)
            cm, sm = math.cos(mid), math.sin(mid)
            self.pose = Pose2D(self.pose.x + cm * fwd - sm * side, self.pose.y + sm * fwd + cm * side, yaw)
        self._last = o
        return self.pose
