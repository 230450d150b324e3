import inspect
import math

import numpy as np
import pytest

from navigator.core.clock import SimClock
from navigator.robot.protocols import Camera, Drive, Odometry, Pose2D, VelocityCommand
from navigator.robot.sim.field import load_field_config
from navigator.robot.sim.kinematics import SkidSteerRobot, SlipConfig
from navigator.robot.sim.world import SimCamera, SimDrive, SimOdometry, SimWorld, start_pose

EXACT = SlipConfig(linear_noise=0, angular_noise=0, slip=0, headland_slip=0, imu=False)


def drive(robot, v, w, seconds, dt=1 / 60, headland=False):
    robot.set_command(VelocityCommand(v, w))
    for _ in range(int(round(seconds / dt))):
        robot.step(dt, on_headland=headland)


def test_without_slip_odometry_is_the_truth():
    r = SkidSteerRobot(Pose2D(0, 0, 0), slip=EXACT)
    drive(r, 0.5, 0.2, 6.0)
    assert r.odom_pose.x == pytest.approx(r.pose.x, abs=1e-9)
    assert r.odom_pose.y == pytest.approx(r.pose.y, abs=1e-9)
    assert r.odom_pose.yaw == pytest.approx(r.pose.yaw, abs=1e-9)


def test_acceleration_and_velocity_limits():
    r = SkidSteerRobot(Pose2D(0, 0, 0), slip=EXACT)
    r.set_command(VelocityCommand(5.0, 0.0))
    r.step(0.1)
    assert r.linear == pytest.approx(r.config.max_linear_accel * 0.1)
    drive(r, 5.0, 0.0, 5.0)
    assert r.linear == pytest.approx(r.config.max_linear)


def test_slip_makes_odometry_overestimate_distance():
    errs = []
    for seed in range(5):
        r = SkidSteerRobot(Pose2D(0, 0, 0), slip=SlipConfig(slip=0.05, imu=False), seed=seed)
        drive(r, 0.5, 0.0, 10.0)
        errs.append((r.odom_pose.x - r.pose.x) / r.pose.x)
    assert 0.03 < np.mean(errs) < 0.08


def test_headland_slip_is_larger_and_turns_drift_sideways():
    def turn(headland, drift):
        r = SkidSteerRobot(Pose2D(0, 0, 0), slip=SlipConfig(turn_drift=drift, imu=False), seed=1)
        drive(r, 0.0, 1.0, math.pi / 2, headland=headland)
        return r

    rows, head = turn(False, 0.05), turn(True, 0.05)
    assert abs(rows.pose.yaw - rows.odom_pose.yaw) < abs(head.pose.yaw - head.odom_pose.yaw)
    assert math.hypot(head.pose.x, head.pose.y) > 0.01  # a turn on the spot also translates
    assert math.hypot(rows.pose.x, rows.pose.y) < 1e-6


def test_noise_only_drift_grows_with_distance():
    spread = []
    for dist in (2.0, 8.0):
        ends = []
        for seed in range(8):
            r = SkidSteerRobot(Pose2D(0, 0, 0), slip=SlipConfig(slip=0.0, angular_noise=0.05, imu=False), seed=seed)
            drive(r, 0.5, 0.0, dist / 0.5)
            ends.append(r.odom_pose.x - r.pose.x)
        spread.append(np.std(ends))
    assert spread[1] > spread[0]


def test_imu_heading_is_close_to_truth():
    r = SkidSteerRobot(Pose2D(0, 0, 0), slip=SlipConfig(imu=True), seed=2)
    drive(r, 0.3, 0.3, 5.0)
    assert abs(r.imu_yaw() - r.pose.yaw) < math.radians(3)


def test_sim_twins_implement_the_protocols_and_clock_is_simulated():
    w = SimWorld.create(load_field_config("tiny"), seed=0)
    cam, odo, drv = SimCamera(w), SimOdometry(w), SimDrive(w)
    for twin, protocol in ((cam, Camera), (odo, Odometry), (drv, Drive)):
        # every member of the protocol, with the protocol's parameters (isinstance on a
        # runtime_checkable protocol only checks that the names exist)
        for name in (n for n in vars(protocol) if not n.startswith("_")):
            want, have = inspect.getattr_static(protocol, name), inspect.getattr_static(type(twin), name, None)
            assert have is not None, f"{type(twin).__name__} lacks {name}"
            if callable(want):
                assert list(inspect.signature(have).parameters) == list(inspect.signature(want).parameters), name
    drv.send(VelocityCommand(0.3, 0.0))
    w.step(10.0)  # ten simulated seconds, no waiting
    assert w.clock.now() == pytest.approx(10.0)
    reading = odo.read()
    assert reading.stamp == pytest.approx(10.0) and reading.pose.x > 2.5
    frame = cam.capture()
    assert frame.rgb.shape == (480, 640, 3) and frame.depth.shape == (480, 640)
    drv.stop()
    assert w.robot.command == VelocityCommand(0.0, 0.0)
    with pytest.raises(ValueError):
        SimClock().advance(-1)


def test_crop_damage_is_counted_when_a_wheel_runs_over_a_row():
    cfg = load_field_config("tiny")
    straddling = SimWorld.create(cfg, seed=0)
    straddling.robot.pose = start_pose(straddling.field, row=1, x=0.0)
    on_row = SimWorld.create(cfg, seed=0)
    on_row.robot.pose = start_pose(on_row.field, row=1, x=0.0, lateral=on_row.robot.config.track / 2)
    for w in (straddling, on_row):
        SimDrive(w).send(VelocityCommand(0.4, 0.0))
        w.step(6.0)
    assert len(straddling.damaged) == 0
    assert len(on_row.damaged) > 5
