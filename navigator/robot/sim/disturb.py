"""Disturbances of the simulated robot and its field (``rownav trial|serve --disturb SPEC``), so
that a robot deviates and the deviation monitor can be measured. None of them reaches the
odometry: a slope's sideslip moves the true pose, not the wheels' count.

SPEC is ``KIND@START+DURATION[:MAGNITUDE]``, seconds after the run's start, repeatable:

    push     a lateral sideslip of the true pose, MAGNITUDE cm over DURATION (a slope, wet soil)
    slip     the wheels slip: the true motion is MAGNITUDE (a share) of what the odometry counts
    yaw      a heading kick of MAGNITUDE degrees over DURATION
    occlude  MAGNITUDE percent of the image covered, as by mud on the lens
    weeds    a dense weed patch across the rows, MAGNITUDE m long, starting 1.5 m ahead of the robot
    gap      the followed row's plants missing over MAGNITUDE m, starting 1.5 m ahead
    kink     a stretch of the followed row sown MAGNITUDE cm off its line, 1.5 m ahead

Each is deterministic: where it lands follows from the robot's true pose at its start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from navigator.robot.link import EngageNotifyingLink
from navigator.robot.protocols import CameraFrame, CameraWrapper, Pose2D, wrap_angle

KINDS = {"push": 20.0, "slip": 0.5, "yaw": 15.0, "occlude": 40.0, "weeds": 2.0, "gap": 2.0, "kink": 15.0}  # kind -> default magnitude
UNITS = {"push": "cm", "slip": "share", "yaw": "deg", "occlude": "%", "weeds": "m", "gap": "m", "kink": "cm"}
FIELD_KINDS = ("weeds", "gap", "kink")
AHEAD_M = 1.5  # where a field disturbance begins, ahead of the robot's centre
PATCH_DENSITY = 0.7  # weeds: the probability a 10 cm cell of the patch holds a weed


class DisturbSpecError(ValueError):
    """A --disturb SPEC that cannot be read: one line naming the part."""


@dataclass(frozen=True)
class Disturbance:
    kind: str
    start: float  # s after the run's start
    duration: float  # s
    magnitude: float

    def active(self, t: float | None) -> bool:
        return t is not None and self.start <= t < self.start + self.duration

    def __str__(self) -> str:
        return f"{self.kind}@{self.start:g}+{self.duration:g}:{self.magnitude:g}"


def parse_disturbances(specs: list[str] | str) -> list[Disturbance]:
    out = []
    for part in (p.strip() for s in ([specs] if isinstance(specs, str) else specs) for p in s.split(",")):
        if not part:
            continue
        kind, _, rest = part.partition("@")
        if kind not in KINDS:
            raise DisturbSpecError(f"--disturb {part!r}: unknown kind {kind!r}; kinds: {', '.join(KINDS)}")
        when, _, mag = rest.partition(":")
        start, _, duration = when.partition("+")
        try:
            s, d, m = float(start or 10.0), float(duration or 1.0), float(mag) if mag else KINDS[kind]
        except ValueError:
            raise DisturbSpecError(f"--disturb {part!r}: give KIND@START+DURATION[:MAGNITUDE], e.g. push@20+1:20") from None
        if not all(math.isfinite(v) for v in (s, d, m)) or s < 0 or d <= 0 or m <= 0:
            raise DisturbSpecError(f"--disturb {part!r}: START must be >= 0, DURATION and MAGNITUDE > 0")
        if kind == "slip" and m > 1:
            raise DisturbSpecError(f"--disturb {part!r}: slip's MAGNITUDE is the share of the counted motion that is real (0-1)")
        if kind == "occlude" and m > 90:
            raise DisturbSpecError(f"--disturb {part!r}: occlude covers at most 90 % of the image")
        out.append(Disturbance(kind, s, d, m))
    if not out:
        raise DisturbSpecError("--disturb: no disturbance given (e.g. push@20+1:20)")
    return out


class Disturber:
    """Applies the disturbances to a ``SimWorld``: the true pose in each physics sub-step, the
    field once at a field disturbance's start, the image in the camera."""

    def __init__(self, world, disturbances: list[Disturbance]) -> None:
        self.world, self.disturbances = world, disturbances
        self.t0: float | None = None  # the world's time at the run's start
        self._applied: set[int] = set()

    def engage(self, on: bool) -> None:
        if on and self.t0 is None:
            self.t0 = self.world.clock.now()

    def now(self) -> float | None:
        return None if self.t0 is None else self.world.clock.now() - self.t0

    def after_substep(self, before: Pose2D, h: float) -> None:
        """Move the true pose as the active pose disturbances say, after the robot's own step of
        h seconds from ``before``; change the field once a field disturbance begins."""
        t, robot = self.now(), self.world.robot
        if t is None:
            return
        for i, d in enumerate(self.disturbances):
            if d.kind in FIELD_KINDS:
                if t >= d.start and i not in self._applied:
                    self._applied.add(i)
                    self._change_field(d)
                continue
            if not d.active(t):
                continue
            p = robot.pose
            if d.kind == "push":
                robot.pose = p.compose(0.0, d.magnitude / 100 / d.duration * h)
            elif d.kind == "yaw":
                robot.pose = Pose2D(p.x, p.y, wrap_angle(p.yaw + math.radians(d.magnitude) / d.duration * h))
            elif d.kind == "slip":
                k, turned = d.magnitude, wrap_angle(p.yaw - before.yaw)
                robot.pose = Pose2D(before.x + k * (p.x - before.x), before.y + k * (p.y - before.y), wrap_angle(before.yaw + k * turned))

    def _change_field(self, d: Disturbance) -> None:
        f, p = self.world.field, self.world.robot.pose
        sign = 1.0 if math.cos(p.yaw) >= 0 else -1.0
        x0 = p.x + sign * AHEAD_M
        a, b = sorted((x0, x0 + sign * d.magnitude if d.kind != "kink" else x0 + sign * 1.2))
        if d.kind == "weeds":
            f.weed_patches.append((a, b, PATCH_DENSITY))
            return
        i = int(f.nearest_row(p.x, p.y))
        on = (f.plant_x[i] >= a) & (f.plant_x[i] <= b)
        if d.kind == "gap":
            f.present[i, on] = False
        else:  # kink: a smooth bump across the row, its peak MAGNITUDE cm off the line
            u = (f.plant_x[i, on] - a) / max(b - a, 1e-6)
            f.plant_dy[i, on] += d.magnitude / 100 * np.sin(np.pi * u) ** 2
            f.sown_off = max(f.sown_off, abs(d.magnitude) / 100)

    def occlusion(self) -> float:
        """The share of the image covered now (0: none)."""
        t = self.now()
        return max((d.magnitude / 100 for d in self.disturbances if d.kind == "occlude" and d.active(t)), default=0.0)


def occlude(frame: CameraFrame, share: float) -> CameraFrame:
    """Mud on the lens: a soft brown blob over ``share`` of the image, from its lower left corner;
    no depth behind it."""
    rgb = frame.rgb.copy()
    h, w = rgb.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r = math.sqrt(share * w * h * 4 / math.pi)  # a quarter disc of this radius covers the share
    d = np.hypot(xx / (w / h), yy - (h - 1)) / (r / math.sqrt(w / h))
    cover = d < 1.0
    rgb[cover] = (np.array([78, 62, 48], np.float32) * (0.85 + 0.15 * d[cover, None])).astype(np.uint8)
    depth = None if frame.depth is None else np.where(cover, np.nan, frame.depth).astype(np.float32)
    return replace(frame, rgb=rgb, depth=depth)


class DisturbedCamera(CameraWrapper):
    def __init__(self, inner, disturber: Disturber) -> None:
        super().__init__(inner)
        self.disturber = disturber

    def capture(self) -> CameraFrame:
        frame = self.inner.capture()
        share = self.disturber.occlusion()
        return occlude(frame, share) if share > 0 else frame


def with_disturbances(robot, world, disturbances: list[Disturbance]):
    """The simulated robot in ``world`` with ``disturbances`` applied to it and its field."""
    disturber = Disturber(world, disturbances)
    world.disturber = disturber
    robot.camera = DisturbedCamera(robot.camera, disturber)
    robot.link = EngageNotifyingLink(robot.link, disturber.engage)  # the disturbances are timed from the run's start
    return robot
