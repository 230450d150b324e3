"""A field run's progress: rows done of the job's rows, the area covered, the time elapsed, the
mean speed and the time left at the time per row so far (pure arithmetic on the run's clock
and the odometry; nothing here steers)."""

from __future__ import annotations

import math

from navigator.core.messages import ProgressMsg
from navigator.robot.protocols import Pose2D


class ProgressMeter:
    def __init__(self) -> None:
        self.t0: float | None = None
        self.distance = 0.0
        self._last: Pose2D | None = None
        self.start_row = 1
        self.known_length: float | None = None  # saved with the field (a first pass measured it)
        self.known_spacing: float | None = None
        self.last: ProgressMsg | None = None  # the latest report (kept once the automation has ended)

    def begin(self, t: float, start_row: int = 1, row_length: float | None = None, row_spacing: float | None = None) -> None:
        self.t0, self.distance, self._last, self.last = t, 0.0, None, None
        self.start_row, self.known_length, self.known_spacing = start_row, row_length, row_spacing

    def moved(self, pose: Pose2D) -> None:
        """The odometry's pose this step: the distance driven adds up."""
        if self._last is not None:
            self.distance += math.hypot(pose.x - self._last.x, pose.y - self._last.y)
        self._last = pose

    def report(self, t: float, rows_done: int, automation=None) -> ProgressMsg | None:
        """The progress now (None before a run's start; the last one once the automation has
        ended). ``rows_done``: this run's rows."""
        if self.t0 is None or automation is None:
            return self.last
        rows_total = automation.ends.rows
        elapsed = max(0.0, t - self.t0)
        length = getattr(automation, "row_length", None) or self.known_length
        spacing = getattr(automation, "row_spacing", None) or self.known_spacing
        done = self.start_row - 1 + rows_done
        area = done * length * spacing / 1e4 if length and spacing else None
        left = None
        if rows_total is not None and rows_done > 0:
            left = max(0, rows_total - done) * elapsed / rows_done
        ends = getattr(automation, "ends", None)
        self.last = ProgressMsg(
            rows_done=done,
            rows_total=rows_total,
            start_row=self.start_row,
            area_ha=None if area is None else round(area, 4),
            elapsed_s=round(elapsed, 1),
            speed_mps=round(self.distance / elapsed, 3) if elapsed > 0 else 0.0,
            time_left_s=None if left is None else round(left, 1),
            row_length_m=None if length is None else round(float(length), 2),
            row_spacing_m=None if spacing is None else round(float(spacing), 3),
            headland_m=None if (h := getattr(automation, "headland_used", None)) is None else round(h, 2),
            first_turn=getattr(ends, "first_side", None),
            last_row_by=getattr(ends, "last_row_by", None),
            first_turn_by=getattr(ends, "first_turn_by", None),
        )
        return self.last
