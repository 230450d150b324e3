"""A navigator on a robot of some kind: the one way ``rownav trial``, the replay and the
supervisor's navigator process put a navigator on a robot. The robot comes from its kind
(``navigator.robot.kinds``); the session holds it with its navigator."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from navigator.behaviour.field import FieldNavigationConfig
from navigator.robot.kinds import RobotJob, RobotKind, RobotSetup, robot_kind
from navigator.runtime.navigator import Navigator, NavigatorConfig


@dataclass
class Session:
    navigator: Navigator
    config: NavigatorConfig
    setup: RobotSetup

    @property
    def field(self):
        """The simulated field behind the robot (its map and figures), None in a real field."""
        return self.setup.field

    @property
    def world(self):
        """The simulator's world where it runs in this process (its truth: crop damage), else None."""
        return self.setup.world

    def close(self) -> None:
        self.setup.close()


def navigator_config(
    fps: float = 10.0,
    direction: str | None = None,
    rows: int | None = None,
    always_capture: bool = False,
    start_row: int = 1,
    speed: float | None = None,
) -> NavigatorConfig:
    """The navigator's configuration for a run at ``fps`` with a user-given first turn, row count,
    start row and in-row speed (a start's job may override them)."""
    nav = FieldNavigationConfig(initial_turn=direction or "auto", rows=rows, start_row=start_row)
    if speed is not None:
        nav = replace(nav, follow=replace(nav.follow, speed=speed), doubt_speed=min(nav.doubt_speed, speed))
    return NavigatorConfig(period=1.0 / fps, always_capture=always_capture, navigation=nav)


def open_session(
    kind: RobotKind,
    job: RobotJob,
    options: dict[str, Any] | None = None,
    config: NavigatorConfig | None = None,
    recorder: Callable | None = None,
) -> Session:
    """A navigator on a robot of ``kind`` made for ``job``; ``recorder(field)``, when given,
    makes the navigator's recorder."""
    setup = kind.make(job, options or {})
    config = config or navigator_config()
    rec = recorder(setup.field) if recorder is not None else None
    return Session(Navigator(setup.robot, config, recorder=rec), config, setup)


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
    start_row: int = 1,
) -> Session:
    """A simulated field (preset name or TOML) rendered in ``look``, its robot at ``corner`` (at the
    start of the field run's ``start_row``-th row) and a navigator driving it."""
    job = RobotJob(field=field, seed=seed, corner=corner, camera=camera, look=look, start_row=start_row)
    config = navigator_config(fps, direction, rows, always_capture, start_row=start_row)
    return open_session(robot_kind("sim"), job, {}, config, recorder)
