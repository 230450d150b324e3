"""Row following by image-based visual servoing (paper, "Crop Row Following").

The TSM line gives two image errors: the angle Δθ of the row against the image vertical
(``RowLine.angle_rad``, positive when the row's bottom point lies right of its top) and the
displacement ΔL_x2 of the bottom point from the image midline (``offset_px``, positive
right). Both are positive when the row lies to the robot's right, so

    E = w1·Δθ + w2·ΔL_x2 / W,         ω = -PID(E)

turns the robot right (ω < 0, counter-clockwise positive) towards a row on its right, and a
centred straight row gives E = 0 and ω = 0. ΔL is taken as a fraction of the image width so
that the gains do not depend on the camera's resolution. Linearised, Δθ grows with the
robot's lateral offset and ΔL with offset and heading error, so the loop is a damped
second-order system for positive weights.

Frames without a row, or with a line that jumps further from the tracked one than any real
motion between frames could (TSM picking a neighbouring row), are not steered on: the last
command is held briefly, then the robot slows with ω = 0, then it stops and the follower
reports the row as lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from navigator.control.pid import Pid, PidGains
from navigator.perception.triangle_scan import RowLine
from navigator.robot.protocols import VelocityCommand


@dataclass(frozen=True)
class RowFollowingConfig:
    speed: float = 0.3  # m/s, as the paper
    w_angle: float = 1.0  # w1, per radian of Δθ
    w_offset: float = 1.0  # w2, per image width of ΔL_x2
    pid: PidGains = field(default_factory=lambda: PidGains(kp=2.2, ki=0.15, kd=0.0, limit=0.8, integral_limit=0.2))
    filter: float = 0.35  # complementary filter strength: weight of the previous estimate, 0 = raw
    max_jump_angle_deg: float = 8.0  # a line this much steeper or flatter than the tracked one is a TSM mistake
    max_jump_offset: float = 0.1  # |ΔL| / W change against the tracked line above which the same holds
    acquire_max_angle_deg: float = 40.0  # a first line (after a reset) must be this plausible
    acquire_max_offset: float = 0.4  # |ΔL| / W
    hold_s: float = 1.0  # row lost: hold the last command this long
    slow_s: float = 2.0  # then drive straight at slow_speed this long
    slow_speed: float = 0.1
    # beyond hold_s + slow_s the robot stops and the row is reported lost


@dataclass(frozen=True)
class FollowOutput:
    cmd: VelocityCommand
    status: str  # "tracking", "holding", "slowing", "lost"
    error: float | None  # E (filtered) when tracking


class RowFollower:
    def __init__(self, config: RowFollowingConfig = RowFollowingConfig()) -> None:
        self.config = config
        self.pid = Pid(config.pid)
        self.reset()

    def reset(self) -> None:
        """Forget the row (after a takeover or a manoeuvre): the next line starts afresh."""
        self.pid.reset()
        self._filtered: tuple[float, float] | None = None
        self._bias: tuple[float, float] | None = None  # a bend's correction of the errors (see update)
        self._since_line = 0.0  # a fresh start holds (still), slows, then reports, like a lost row
        self._last = VelocityCommand.stop()
        self.rejected = 0
        self.last_line: RowLine | None = None

    def reacquire(self) -> None:
        """Judge the next line as a first one (by the acquisition limits), not against the tracked
        line: where that line went is unknown (no odometry, and the row not taken for a while)."""
        self._filtered = None
        self._bias = None
        self.last_line = None

    @staticmethod
    def image_error(line: RowLine, cfg: RowFollowingConfig) -> tuple[float, float]:
        """(Δθ in rad, ΔL as a fraction of the image width)."""
        return line.angle_rad, line.offset_px / max(1, line.width)

    @property
    def tracking(self) -> bool:
        """A row was tracked recently enough to search for it near where it was."""
        return self._filtered is not None and self.last_line is not None and self._since_line <= self.config.hold_s + self.config.slow_s

    def plausible(self, line: RowLine) -> bool:
        """Could this line be the row the robot is on (or, when acquiring, one ahead of it)?
        While tracking, a line whose error jumps further from the filtered one than any
        real motion between two frames could is a TSM mistake (a neighbouring row), not a row."""
        c = self.config
        if not (line.found and math.isfinite(line.angle_rad) and math.isfinite(line.offset_px)):
            return False
        dth, dl = self.image_error(line, c)
        if self._filtered is None or self._since_line > c.hold_s + c.slow_s:
            return abs(dth) < math.radians(c.acquire_max_angle_deg) and abs(dl) < c.acquire_max_offset
        return abs(dth - self._filtered[0]) <= math.radians(c.max_jump_angle_deg) and abs(dl - self._filtered[1]) <= c.max_jump_offset

    def _bend_bias(self, line: RowLine, steer: RowLine | None, fresh: bool) -> tuple[float, float] | None:
        """The filtered difference between the line steered on and the row's line: none on a
        straight row; on a bend, where the row's tangent at the robot lies against TSM's chord.
        When the row straightens the difference fades out rather than stopping at once."""
        a = self.config.filter
        if steer is None:
            if self._bias is None or fresh:
                return None
            faded = (a * self._bias[0], a * self._bias[1])
            return faded if max(abs(faded[0]), abs(faded[1])) > 1e-4 else None
        (sth, sl), (dth, dl) = self.image_error(steer, self.config), self.image_error(line, self.config)
        if self._bias is None or fresh:
            return sth - dth, sl - dl
        return a * self._bias[0] + (1 - a) * (sth - dth), a * self._bias[1] + (1 - a) * (sl - dl)

    def update(self, line: RowLine | None, dt: float, speed: float | None = None, steer: RowLine | None = None) -> FollowOutput:
        """One frame: ``line`` is the row (TSM's chord, judged and tracked); ``steer``, where given,
        the line to steer on instead (the row's tangent at the robot on a bend)."""
        c = self.config
        v = c.speed if speed is None else speed
        if line is not None and self.plausible(line):
            dth, dl = self.image_error(line, c)
            fresh = self._filtered is None or self._since_line > c.hold_s + c.slow_s
            if fresh:
                self._filtered = (dth, dl)
            else:
                a = c.filter
                self._filtered = (a * self._filtered[0] + (1 - a) * dth, a * self._filtered[1] + (1 - a) * dl)
            self._bias = self._bend_bias(line, steer, fresh)
            if self._bias is None:
                e = c.w_angle * self._filtered[0] + c.w_offset * self._filtered[1]
            else:
                e = c.w_angle * (self._filtered[0] + self._bias[0]) + c.w_offset * (self._filtered[1] + self._bias[1])
            w = -self.pid.update(e, dt)
            self._since_line = 0.0
            self.last_line = line
            self._last = VelocityCommand(v, w)
            return FollowOutput(self._last, "tracking", e)
        if line is not None and line.found:
            self.rejected += 1
        self._since_line += dt
        if self._since_line <= c.hold_s:
            return FollowOutput(VelocityCommand(min(v, self._last.linear), self._last.angular), "holding", None)
        if self._since_line <= c.hold_s + c.slow_s:
            self.pid.reset()
            return FollowOutput(VelocityCommand(min(v, c.slow_speed), 0.0), "slowing", None)
        return FollowOutput(VelocityCommand.stop(), "lost", None)
