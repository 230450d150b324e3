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
    ground_truth: Callable[[], Pose2D] | None = None  # simulation only
    name: str = "robot"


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
