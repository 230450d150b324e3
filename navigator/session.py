"""A navigator on the simulated robot, set down at a corner of a simulated field: the one way
``rownav trial`` and the supervisor's navigator process build a simulated session."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from navigator.behaviour.field import FieldNavigationConfig
from navigator.robot.protocols import Pose2D
from navigator.robot.robot import sim_robot
from navigator.runtime import Navigator, NavigatorConfig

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
) -> SimSession:
    """A simulated field (preset name or TOML), its robot at ``corner`` and a navigator driving
    it; ``recorder(field)``, when given, makes the navigator's recorder."""
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld

    world = SimWorld.create(load_field_config(field), seed=seed, intrinsics=default_intrinsics(*camera))
    world.robot.pose = corner_start(world.field, corner)
    config = NavigatorConfig(
        period=1.0 / fps,
        always_capture=always_capture,
        navigation=FieldNavigationConfig(initial_turn=direction or "auto", rows=rows),
    )
    rec = recorder(world.field) if recorder is not None else None
    return SimSession(world, Navigator(sim_robot(world), config, recorder=rec), config)
