"""A robot as the navigator sees it: the protocol twins, its limits and footprint, and the
``Link`` to what lies beyond them (a simulated world, or a robot on the wire)."""

from __future__ import annotations

from dataclasses import dataclass, field

from navigator.robot.body import HEXMAN, RobotBody
from navigator.robot.link import Link, NullLink
from navigator.robot.protocols import Camera, Clock, Drive, Odometry

MAX_LINEAR, MAX_ANGULAR = 1.0, 1.5  # m/s, rad/s: a robot's limits unless it says its own


@dataclass
class Robot:
    camera: Camera
    odometry: Odometry
    drive: Drive
    clock: Clock
    max_linear: float = MAX_LINEAR
    max_angular: float = MAX_ANGULAR
    length: float = HEXMAN.length  # m, for the headland manoeuvre
    width: float = HEXMAN.width  # m
    link: Link = field(default_factory=NullLink)
    name: str = "robot"  # the robot's kind, as the state shows it: sim, ros2, replay

    @property
    def body(self) -> RobotBody:
        return RobotBody(self.length, self.width)
