"""A robot as the navigator sees it: the protocol twins bundled with its limits. A simulated
robot also steps its world (``advance``) and knows its true pose; a real one does neither."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from navigator.robot.protocols import Camera, Clock, Drive, Odometry, Pose2D


@dataclass(frozen=True)
class RobotBody:
    """A robot's footprint: what the headland manoeuvre clears and what every view draws."""

    length: float = 0.526  # m, Hexman Mark-1 (the paper's robot)
    width: float = 0.507  # m


HEXMAN = RobotBody()


@dataclass
class Robot:
    camera: Camera
    odometry: Odometry
    drive: Drive
    clock: Clock
    max_linear: float = 1.0  # m/s
    max_angular: float = 1.5  # rad/s
    length: float = HEXMAN.length  # m, for the headland manoeuvre
    width: float = HEXMAN.width  # m
    advance: Callable[[float], None] | None = None  # simulation only: step the world dt seconds
    ground_truth: Callable[[], Pose2D | None] | None = None  # simulation only
    name: str = "robot"  # the robot's kind, as the state shows it: sim, ros2, replay
    # a robot on the wire (ROS 2) also has these; the simulated twin needs none of them
    wait_frame: Callable[[float], bool] | None = None  # block until a new camera frame (or the timeout): paces real time
    health: Callable[[], str | None] | None = None  # why the robot cannot be driven now (a silent sensor), else None
    sensors: Callable[[], list[dict]] | None = None  # each input's rate and age, for the operator
    engage: Callable[[bool], None] | None = None  # the drive is in use (auto, paused, manual): publish; else stay silent
    latency: Callable[[], float | None] | None = None  # ms from the stamp of the frame steered on to its command on the wire


def sim_robot(world) -> Robot:
    """The simulated twin of a robot in a ``SimWorld``."""
    from navigator.robot.sim.world import SimCamera, SimDrive, SimOdometry

    c = world.robot.config
    return Robot(
        camera=SimCamera(world),
        odometry=SimOdometry(world),
        drive=SimDrive(world),
        clock=world.clock,
        max_linear=c.max_linear,
        max_angular=c.max_angular,
        length=c.length,
        width=c.width,
        advance=world.step,
        ground_truth=lambda: world.robot.pose,
        name="sim",
    )
