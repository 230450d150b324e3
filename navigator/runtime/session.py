"""A navigator on the simulated robot, set down at a corner of a simulated field: the one way
``rownav trial`` and the supervisor's navigator process build a simulated session."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from navigator.behaviour.field import FieldNavigationConfig
from navigator.robot.protocols import Pose2D
from navigator.robot.robot import sim_robot
from navigator.runtime.navigator import Navigator, NavigatorConfig

CORNERS = ("S1", "S2", "S3", "S4")


def corner_start(f, corner: str) -> Pose2D:
    """The robot's start at a corner (S1: first row, start end; S2: last row, start end; S3:
    last row, far end; S4: first row, far end), facing into the row, 0.3 m before it."""
    c = f.config
    last = f.rows - 1
    row, at_start = {"S1": (0, True), "S2": (last, True), "S3": (last, False), "S4": (0, False)}[corner]
    x = -0.3 if at_start else c.row_length + 0.3
    xr = 0.0 if at_start else c.row_length
    return Pose2D(x, float(f.row_y(row, xr)), 0.0 if at_start else math.pi)


@dataclass
class SimSession:
    world: object  # navigator.robot.sim.world.SimWorld
    navigator: Navigator
    config: NavigatorConfig

    @property
    def field(self):
        return self.world.field


def sim_session(
    field: str,
    seed: int = 0,
    corner: str = "S1",
    camera: tuple[int, int] = (320, 240),
    fps: float = 10.0,
    direction: str | None = None,
    rows: int | None = None,
    always_capture: bool = False,
    recorder: Callable | None = None,
    look: str = "stylised",
) -> SimSession:
    """A simulated field (preset name or TOML) rendered in ``look``, its robot at ``corner`` and
    a navigator driving it; ``recorder(field)``, when given, makes the navigator's recorder."""
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld

    world = SimWorld.create(load_field_config(field), seed=seed, intrinsics=default_intrinsics(*camera), look=look)
    world.robot.pose = corner_start(world.field, corner)
    config = NavigatorConfig(
        period=1.0 / fps,
        always_capture=always_capture,
        navigation=FieldNavigationConfig(initial_turn=direction or "auto", rows=rows),
    )
    rec = recorder(world.field) if recorder is not None else None
    return SimSession(world, Navigator(sim_robot(world), config, recorder=rec), config)


@dataclass
class Ros2Session:
    """A navigator driving a ROS 2 robot over DDS. ``field`` is the simulated field behind a
    ``sim-ros2`` robot (its map and figures), None for a real one."""

    navigator: Navigator
    config: NavigatorConfig
    link: object  # navigator.robot.ros2.bridge.Ros2Link
    field: object | None = None

    def close(self) -> None:
        self.navigator.robot.drive.close()


def ros2_session(
    profile,
    domain_id: int = 0,
    interface: str | None = None,
    fps: float = 10.0,
    direction: str | None = None,
    rows: int | None = None,
    field: str | None = None,
    seed: int = 0,
    always_capture: bool = False,
    recorder: Callable | None = None,
) -> Ros2Session:
    """A navigator on the ROS 2 robot of ``profile`` (a ``RobotProfile``). ``field`` names the
    simulated field behind a simulated robot, for its map and figures; a real field has none."""
    from navigator.robot.ros2.bridge import ros2_robot

    robot, link = ros2_robot(profile, domain_id, interface)
    f = None
    if field is not None:
        from navigator.robot.sim.field import generate_field, load_field_config

        f = generate_field(load_field_config(field), seed)
    config = NavigatorConfig(
        period=1.0 / fps,
        always_capture=always_capture,
        navigation=FieldNavigationConfig(initial_turn=direction or "auto", rows=rows),
    )
    rec = recorder(f) if recorder is not None else None
    return Ros2Session(Navigator(robot, config, recorder=rec), config, link, f)
