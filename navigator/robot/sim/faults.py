"""Sensor faults injected into the simulated robot (``rownav serve --fault SPEC``, and tests):
the camera falling silent, frames black, saturated or of the wrong size, depth all NaN or
zero, odometry frozen. Off unless asked for.

SPEC is a comma-separated list of ``KIND@START+DURATION``: seconds after the drive was engaged
(the run's start), e.g. ``no-frames@20+0.5,black@40+2,odom-frozen@60+1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from navigator.robot.link import EngageNotifyingLink
from navigator.robot.protocols import CameraFrame, CameraWrapper, OdometryReading

FAULT_KINDS = ("no-frames", "black", "saturated", "wrong-size", "depth-nan", "depth-zero", "odom-frozen")


class FaultSpecError(ValueError):
    """A --fault SPEC that cannot be read: one line naming the part."""


class CameraSilentError(RuntimeError):
    """No frame: the camera is silent (injected)."""


@dataclass(frozen=True)
class Fault:
    kind: str
    start: float  # s after the drive was engaged
    duration: float  # s

    def active(self, t: float | None) -> bool:
        return t is not None and self.start <= t < self.start + self.duration


def parse_faults(spec: str) -> list[Fault]:
    faults = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        kind, _, when = part.partition("@")
        if kind not in FAULT_KINDS:
            raise FaultSpecError(f"--fault {part!r}: unknown kind {kind!r}; kinds: {', '.join(FAULT_KINDS)}")
        start, _, duration = when.partition("+")
        try:
            s, d = float(start or 10.0), float(duration or 2.0)
        except ValueError:
            raise FaultSpecError(f"--fault {part!r}: give KIND@START+DURATION in seconds, e.g. black@20+2") from None
        if not (math.isfinite(s) and math.isfinite(d)) or s < 0 or d <= 0:
            raise FaultSpecError(f"--fault {part!r}: START must be >= 0 and DURATION > 0 seconds")
        faults.append(Fault(kind, s, d))
    if not faults:
        raise FaultSpecError("--fault: no fault given (e.g. black@20+2)")
    return faults


class FaultClock:
    """Time since the drive was engaged (the run's start): what the fault times count from."""

    def __init__(self, clock) -> None:
        self.clock = clock
        self.t0: float | None = None

    def engage(self, on: bool) -> None:
        if on and self.t0 is None:
            self.t0 = self.clock.now()
        elif not on:
            self.t0 = None

    def now(self) -> float | None:
        return None if self.t0 is None else self.clock.now() - self.t0


class FaultyCamera(CameraWrapper):
    def __init__(self, inner, faults: list[Fault], when: FaultClock) -> None:
        super().__init__(inner)
        self.faults, self.when = faults, when

    def _on(self, kind: str) -> bool:
        t = self.when.now()
        return any(f.kind == kind and f.active(t) for f in self.faults)

    def capture(self) -> CameraFrame:
        if self._on("no-frames"):
            raise CameraSilentError("no frames from the camera")
        f = self.inner.capture()
        rgb, depth = f.rgb, f.depth
        if self._on("black"):
            rgb = np.zeros_like(rgb)
        if self._on("saturated"):
            rgb = np.full_like(rgb, 255)
        if self._on("wrong-size"):
            rgb = cv2.resize(rgb, (rgb.shape[1] // 2, rgb.shape[0] // 2))
        if depth is not None and self._on("depth-nan"):
            depth = np.full_like(depth, np.nan)
        if depth is not None and self._on("depth-zero"):
            depth = np.zeros_like(depth)
        return replace(f, rgb=rgb, depth=depth)


class FaultyOdometry:
    def __init__(self, inner, faults: list[Fault], when: FaultClock) -> None:
        self.inner, self.faults, self.when = inner, faults, when
        self._frozen: OdometryReading | None = None

    def read(self) -> OdometryReading:
        t = self.when.now()
        r = self.inner.read()
        if any(f.kind == "odom-frozen" and f.active(t) for f in self.faults):
            if self._frozen is None:
                self._frozen = r
            return self._frozen
        self._frozen = None
        return r


def with_faults(robot, faults: list[Fault]):
    """The simulated robot with ``faults`` injected into its camera and odometry."""
    when = FaultClock(robot.clock)
    robot.camera = FaultyCamera(robot.camera, faults, when)
    robot.odometry = FaultyOdometry(robot.odometry, faults, when)
    robot.link = EngageNotifyingLink(robot.link, when.engage)  # the faults are timed from the drive's engagement
    return robot
