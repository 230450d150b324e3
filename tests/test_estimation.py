"""Pose estimate: fused heading and dead reckoning on it; ground projection of image lines."""

from __future__ import annotations

import math

import pytest

from navigator.core.geometry import CameraMount, row_pose_from_image_line
from navigator.robot.protocols import OdometryReading, Pose2D
from navigator.robot.sim.field import FieldConfig, generate_field
from navigator.robot.sim.render import FieldRenderer, default_intrinsics
from navigator.robot.sim.world import start_pose
from navigator.runtime.estimation import HeadingFilter, HeadingFilterConfig, PoseEstimator


def reading(x, y, yaw, imu=None, t=0.0):
    return OdometryReading(t, Pose2D(x, y, yaw), 0.0, 0.0, imu)


def test_heading_filter_follows_odometry_without_imu():
    f = HeadingFilter()
    f.update(reading(0, 0, 0.0))
    assert f.update(reading(0, 0, 0.3)) == pytest.approx(0.3)


def test_heading_filter_converges_to_the_imu_against_odometry_drift():
    f = HeadingFilter(HeadingFilterConfig(imu_gain=0.2))
    f.update(reading(0, 0, 0.0, imu=1.0))  # IMU frame offset 1 rad from odometry's: fixed once
    # odometry over-reads a turn by 10 %: 0.1 rad/step against a true 0.091
    yaw = 0.0
    for k in range(1, 30):
        yaw = f.update(reading(0, 0, 0.1 * k, imu=1.0 + 0.0909 * k))
    assert yaw == pytest.approx(0.0909 * 29, abs=0.05)  # a first-order filter lags a little while turning
    for _ in range(30):  # once the turn is over it settles on the IMU's heading
        yaw = f.update(reading(0, 0, 0.1 * 29, imu=1.0 + 0.0909 * 29))
    assert yaw == pytest.approx(0.0909 * 29, abs=0.002)


def test_dead_reckoning_lays_distance_along_the_fused_heading():
    est = PoseEstimator(HeadingFilterConfig(imu_gain=1.0))
    est.update(reading(0, 0, 0.0, imu=0.0))
    # odometry believes it turned 90° and drove 1 m along its own +y; the IMU says it turned 80°
    est.update(reading(0, 0, math.pi / 2, imu=math.radians(80)))
    p = est.update(reading(0, 1.0, math.pi / 2, imu=math.radians(80)))
    assert math.degrees(p.yaw) == pytest.approx(80, abs=1e-6)
    assert p.x == pytest.approx(math.cos(math.radians(80)), abs=1e-6)
    assert p.y == pytest.approx(math.sin(math.radians(80)), abs=1e-6)


@pytest.mark.parametrize("lateral,heading_deg", [(0.0, 0.0), (0.05, 0.0), (-0.08, 3.0), (0.03, -5.0)])
def test_row_pose_from_the_ground_truth_line(lateral, heading_deg):
    k = default_intrinsics(320, 240)
    f = generate_field(FieldConfig(rows=3, row_length=8.0), 0)
    r = FieldRenderer(f, k)
    pose = start_pose(f, row=1, x=2.0, heading=math.radians(heading_deg), lateral=lateral)
    top, bottom, _ = r.ground_truth(pose)
    rp = row_pose_from_image_line(k, CameraMount(), top, bottom)
    assert rp is not None
    assert math.degrees(rp.heading_error) == pytest.approx(heading_deg, abs=0.3)
    # the robot left of the row (positive lateral in the world, row along +x) is positive
    assert rp.lateral_offset == pytest.approx(lateral, abs=0.01)
