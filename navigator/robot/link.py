"""What a robot is beyond its camera, odometry and drive: how the navigator's loop meets it.

A simulated robot's world advances with the navigator's steps and knows the true pose; a
robot on the wire paces the loop by its camera frames, reports each input's health and rate,
wants to know when its drive is in use, and measures the latency of its commands. ``Link`` is
that one protocol; ``NullLink`` is a robot with none of it, which the simulator's ``SimLink``
extends with its world."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from navigator.robot.protocols import Pose2D


@runtime_checkable
class Link(Protocol):
    simulated: bool  # the world advances with the navigator's steps (lock-step runs are possible)
    frame_paced: bool  # in real time the loop steps on each new camera frame, not on its own clock

    def advance(self, dt: float) -> None:
        """Step the robot's world ``dt`` seconds (a simulated robot; no-op elsewhere)."""
        ...

    def ground_truth(self) -> Pose2D | None:
        """The true pose, where the robot knows it (a simulator), else None."""
        ...

    def wait_frame(self, timeout: float) -> bool:
        """Block until a new camera frame (or the timeout); True when one came."""
        ...

    def health(self) -> str | None:
        """Why the robot cannot be driven now (a silent sensor), else None."""
        ...

    def sensors(self) -> list[dict] | None:
        """Each input's rate and age, for the operator (None: nothing to show)."""
        ...

    def engage(self, on: bool) -> None:
        """The drive is in use (auto, paused, manual): keep it fed; else it may fall silent."""
        ...

    def latency_ms(self) -> float | None:
        """Milliseconds from the stamp of the frame steered on to its command on the wire."""
        ...

    def awaiting(self) -> list[str]:
        """What a start must wait for, in words: the required inputs not heard (or silent) now."""
        ...

    @property
    def start_grace_s(self) -> float:
        """How long a start waits for them (discovery may take seconds) before it is refused."""
        ...

    def publish(self, state) -> None:
        """Tell the robot's own tools the navigator's state (ROS 2: /diagnostics, the planned path)."""
        ...

    def estop_request(self) -> str | None:
        """An e-stop asked for on the robot's side (a safety node, a button): its cause, once."""
        ...

    def place(self, row: int) -> str | None:
        """Set the robot down at the start of the field run's ``row``-th row (a simulator can);
        None when done, else why not, in words."""
        ...


class NullLink:
    """A robot with nothing beyond the protocols."""

    simulated = False
    frame_paced = False

    def advance(self, dt: float) -> None:
        return None

    def ground_truth(self) -> Pose2D | None:
        return None

    def wait_frame(self, timeout: float) -> bool:
        return False

    def health(self) -> str | None:
        return None

    def sensors(self) -> list[dict] | None:
        return None

    def engage(self, on: bool) -> None:
        return None

    def latency_ms(self) -> float | None:
        return None

    def awaiting(self) -> list[str]:
        return []

    start_grace_s = 0.0

    def publish(self, state) -> None:
        return None

    def estop_request(self) -> str | None:
        return None

    def place(self, row: int) -> str | None:
        return "only a simulated robot can be set down at a row: take over and drive it there"


class LinkWrapper:
    """A link that adds to another (a simulated fault's or disturbance's clock): everything but
    what it adds is the inner link's."""

    def __init__(self, inner: Link) -> None:
        self.inner = inner
        self.simulated, self.frame_paced = inner.simulated, inner.frame_paced

    def engage(self, on: bool) -> None:
        self.inner.engage(on)

    def advance(self, dt: float) -> None:
        self.inner.advance(dt)

    def ground_truth(self) -> Pose2D | None:
        return self.inner.ground_truth()

    def wait_frame(self, timeout: float) -> bool:
        return self.inner.wait_frame(timeout)

    def health(self) -> str | None:
        return self.inner.health()

    def sensors(self) -> list[dict] | None:
        return self.inner.sensors()

    def latency_ms(self) -> float | None:
        return self.inner.latency_ms()

    def awaiting(self) -> list[str]:
        return self.inner.awaiting()

    @property
    def start_grace_s(self) -> float:
        return self.inner.start_grace_s

    def publish(self, state) -> None:
        self.inner.publish(state)

    def estop_request(self) -> str | None:
        return self.inner.estop_request()

    def place(self, row: int) -> str | None:
        return self.inner.place(row)


class EngageNotifyingLink(LinkWrapper):
    """The robot's link, also telling ``on_engage`` when the drive is engaged (a simulated fault's or
    disturbance's clock starts with the run)."""

    def __init__(self, inner: Link, on_engage) -> None:
        super().__init__(inner)
        self.on_engage = on_engage

    def engage(self, on: bool) -> None:
        self.on_engage(on)
        self.inner.engage(on)
