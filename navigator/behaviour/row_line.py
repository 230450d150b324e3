"""The row line being followed: where the row lies on the ground (odometry frame), estimated
from the row seen in recent frames, and which rows in view may be taken for it."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from navigator.core.geometry import Line2D, RowPose, wrap_angle


@dataclass(frozen=True)
class RowPrior:
    """Where a row is expected before it has been seen: the line the switch aimed at (parallel to
    the last row, d_r across), or for the first row the robot's own centre line. Until the row's
    own samples replace it, only a row within ``gate_m`` across and ``gate_deg`` in direction of
    it is taken as this row."""

    heading: float  # rad, odometry frame
    point: tuple[float, float]  # a point on the line, odometry frame
    gate_m: float
    gate_deg: float

    @property
    def line(self) -> Line2D:
        return Line2D(self.heading, self.point)


@dataclass(frozen=True)
class RowOffset:
    """How far a row in view lies from a line on the ground."""

    across: float | None  # m, signed (None: the row's image line does not reach the ground)
    turned: float  # rad


def offset_from_line(pose, line: Line2D, seen: RowPose | None) -> RowOffset:
    """Where the row seen from ``pose`` (its ``RowPose`` relative to the robot) lies against
    ``line``: signed metres across it, and radians turned from its direction."""
    if seen is None:
        return RowOffset(None, 0.0)
    h = line.heading
    return RowOffset(line.lateral(pose) - seen.lateral_offset * math.cos(pose.yaw - h), wrap_angle(pose.yaw - seen.heading_error - h))


class RowLineEstimate:
    """The running estimate of the row's line from the row poses of recent frames; early in a
    row, the prior (the line a switch aimed at, or the robot's line at the start).

    The line's direction is the median of the recent samples' headings and its position the
    median of their positions across it: a TSM line drifting towards a neighbouring row moves
    one sample at a time and cannot drag the median along quickly."""

    def __init__(self, frames: int, prior_frames: int, gate_m: float, gate_deg: float) -> None:
        self.frames = frames
        self.prior_frames = prior_frames
        self.gate_m = gate_m
        self.gate_deg = gate_deg
        self.samples: deque[tuple[float, float, float]] = deque(maxlen=frames)
        self.prior: RowPrior | None = None
        self.forget_after: int | None = None  # frames without the row after which the line is forgotten
        self.misses = 0  # frames in a row whose row was not taken

    def restart(self, prior: RowPrior | None) -> None:
        """A new row: no samples, only the prior."""
        self.samples = deque(maxlen=self.frames)
        self.prior = prior
        self.misses = 0

    def remember(self, frames: int, prior_frames: int, forget_after: int | None = None) -> None:
        """How many frames the estimate keeps and how long the prior holds: fewer while nothing
        measures the robot's motion, as each sample is the row seen from a pose that stood still
        while the robot did not. Then (``forget_after``) a line not seen for that many frames is
        forgotten: where the robot went meanwhile is unknown, so the next row in view starts it."""
        self.forget_after = forget_after
        if (frames, prior_frames) != (self.frames, self.prior_frames):
            self.frames, self.prior_frames = frames, prior_frames
            self.samples = deque(self.samples, maxlen=frames)

    @property
    def stale(self) -> bool:
        return self.forget_after is not None and self.misses >= self.forget_after

    def missed(self) -> None:
        """A frame whose row was not taken (none in view, or none on the line)."""
        self.misses += 1

    def restart_at(self, prior: RowPrior) -> None:
        """The robot was moved by hand: its line where it stands replaces the samples."""
        self.samples.clear()
        self.prior = prior
        self.misses = 0

    @property
    def on_prior(self) -> bool:
        return self.prior is not None and len(self.samples) < self.prior_frames

    def line(self) -> Line2D | None:
        """The row's line (direction of travel), or None before any sample or prior."""
        if self.on_prior:
            assert self.prior is not None
            return self.prior.line
        if not self.samples:
            return None
        s = np.array(self.samples)
        ref = s[-1, 0]
        headings = ref + np.array([wrap_angle(h - ref) for h in s[:, 0]])
        h = wrap_angle(float(np.median(headings)))
        nx, ny = -math.sin(h), math.cos(h)
        across = float(np.median(s[:, 1] * nx + s[:, 2] * ny))
        last_across = float(s[-1, 1] * nx + s[-1, 2] * ny)
        shift = across - last_across
        return Line2D(h, (float(s[-1, 1] + shift * nx), float(s[-1, 2] + shift * ny)))

    def gate(self) -> tuple[float, float]:
        """How far (m) from the row line, and how far turned from it (rad), a row may lie and
        still be this row. While the line is the prior, its place is a guess (d_r and the turns
        carry errors) but its direction is good (rows are parallel): the gate is as wide as the
        prior's across and narrow in angle. Once the row's own samples carry the line, it is
        narrow across and follows the row's bends in angle. A stale line (see ``remember``) takes
        any row."""
        if self.stale:
            return math.inf, math.pi
        if self.on_prior:
            assert self.prior is not None
            return max(self.gate_m, self.prior.gate_m), math.radians(self.prior.gate_deg)
        return self.gate_m, math.radians(self.gate_deg)

    def observe(self, pose, seen: RowPose) -> None:
        """A frame's row, seen from ``pose``: one sample of the line's direction and a point on it."""
        if self.stale:
            self.samples.clear()
            self.prior = None
        self.misses = 0
        heading = wrap_angle(pose.yaw - seen.heading_error)
        nx, ny = -math.sin(heading), math.cos(heading)
        self.samples.append((heading, pose.x - seen.lateral_offset * nx, pose.y - seen.lateral_offset * ny))
