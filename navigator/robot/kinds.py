"""Robot kinds as plug-ins: one protocol for a kind of robot, and a registry by name.

A kind says how to make its robot for a run, which zero-velocity writer keeps it safe from
outside the navigator process, which command-line options and profile it takes, and whether
it has ground truth and a field map. The simulator (``sim``), a ROS 2 robot over DDS
(``ros2``) and a recording replayed in shadow mode (``replay``) are the built-in entries,
each beside its own implementation; ``register`` adds another (a test's toy robot, a
package's own transport). Nothing outside a kind compares a kind's name."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from navigator.robot.robot import Robot

BUILTIN = {  # name -> the module whose ``KIND`` it is (imported on first use: ros2 needs cyclonedds)
    "sim": "navigator.robot.sim.kind",
    "ros2": "navigator.robot.ros2.kind",
    "replay": "navigator.robot.replay.kind",
}


class KindOptionError(ValueError):
    """A kind's option that cannot be used: one line for the user."""


class UnknownKindError(KeyError):
    def __str__(self) -> str:
        return f"unknown robot kind {self.args[0]!r}; known: {', '.join(kind_names())}"


@dataclass(frozen=True)
class KindOption:
    """One command-line option of a kind, as ``argparse.add_argument`` takes it."""

    flag: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def dest(self) -> str:
        return self.kwargs.get("dest", self.flag.lstrip("-").replace("-", "_"))

    @property
    def default(self) -> Any:
        return self.kwargs.get("default")


@dataclass(frozen=True)
class RobotJob:
    """What a run asks of whichever robot: the simulated field behind it (where there is one),
    the corner it starts from, and the simulated camera's size and look."""

    field: str = "paper-sugar-beet"
    seed: int = 0
    corner: str = "S1"
    camera: tuple[int, int] = (480, 360)
    look: str = "stylised"
    start_row: int = 1  # the row of the field run (from the corner) the simulated robot is set down at


@dataclass
class RobotSetup:
    """A robot made for a run. ``field`` is the simulated field behind it (its map and figures;
    None in a real field); ``world`` the simulator's own truth where it runs in this process."""

    robot: Robot
    field: object | None = None  # navigator.robot.sim.field.Field
    world: object | None = None  # navigator.robot.sim.world.SimWorld
    close: Callable[[], None] = lambda: None


class SafetyWriter(Protocol):
    """Zero velocity from outside the navigator process, for when it dies, hangs or is told to stop."""

    stops: list[tuple[float, str]]

    def stop(self, why: str, wait: bool = False) -> None: ...


class InProcessSafety:
    """A robot that lives in the navigator's own process stops with it: nothing to send, but
    every stop is noted as for any robot."""

    def __init__(self) -> None:
        self.stops: list[tuple[float, str]] = []

    def stop(self, why: str, wait: bool = False) -> None:
        import time

        self.stops.append((time.time(), why))


@runtime_checkable
class RobotKind(Protocol):
    name: str
    help: str  # one line, for --help
    servable: bool  # ``rownav serve --robot NAME`` drives it
    simulated_camera: bool  # its camera is the simulator's renderer (``--look`` applies)
    options: tuple[KindOption, ...]
    profile_schema: type | None  # the pydantic model of its profile, if it takes one

    def check(self, options: dict[str, Any]) -> None:
        """Raise ``KindOptionError`` for options that cannot be used (a bad profile, a bad spec)."""
        ...

    def describe(self, options: dict[str, Any]) -> str:
        """What the robot is, in a few words, for the terminal."""
        ...

    def has_field_map(self, options: dict[str, Any]) -> bool:
        """Whether a run knows its field (ground truth and a map): the simulator, or a robot that
        publishes its true pose."""
        ...

    def make(self, job: RobotJob, options: dict[str, Any]) -> RobotSetup:
        """The robot for a run, in the navigator's process."""
        ...

    def safety(self, options: dict[str, Any]) -> SafetyWriter:
        """The supervisor's own zero-velocity writer for this robot."""
        ...


_registry: dict[str, RobotKind] = {}


def register(kind: RobotKind) -> RobotKind:
    """Add (or replace) a kind under its name."""
    if not isinstance(kind, RobotKind):
        raise TypeError(f"{kind!r} is not a RobotKind")
    _registry[kind.name] = kind
    return kind


def robot_kind(name: str, module: str | None = None) -> RobotKind:
    """The kind named ``name``: a registered one, a built-in, or one that importing ``module``
    registers (how a kind registered in the parent reaches a spawned navigator process)."""
    if name not in _registry:
        source = BUILTIN.get(name) or module
        if source is not None:
            mod = importlib.import_module(source)
            if name not in _registry and getattr(mod, "KIND", None) is not None:
                register(mod.KIND)
    if name not in _registry:
        raise UnknownKindError(name)
    return _registry[name]


def kind_names(servable: bool = False) -> list[str]:
    """Every kind's name (built-ins first), or only those ``serve`` drives."""
    for name in BUILTIN:
        robot_kind(name)
    return [n for n, k in _registry.items() if k.servable or not servable]


def kind_module(kind: RobotKind) -> str:
    """The module to import for ``kind`` in another process."""
    return type(kind).__module__


def check_profile(load, options: dict[str, Any], what: str) -> None:
    """A kind's ROS 2 robot profile, loaded by ``load(options)`` to check it: a missing package or
    a bad profile is a ``KindOptionError`` in one line (``what`` needs the ROS 2 packages)."""
    try:
        from navigator.robot.ros2.profile import ProfileError
    except ImportError as exc:
        raise KindOptionError(f"{what} needs the ROS 2 packages ({exc.name}): run ./scripts/setup.sh") from exc
    try:
        load(options)
    except ProfileError as exc:
        raise KindOptionError(str(exc)) from exc
