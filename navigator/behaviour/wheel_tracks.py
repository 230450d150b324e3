"""The wheels' tracks against the rows and crop plants seen ahead: when a wheel will reach one.
Part of the deviation monitor (``navigator.behaviour.deviation``); pure but for what it carries
from step to step (the straddled row's drift, the followed row's heading)."""

from __future__ import annotations

import math
from collections import deque

from navigator.behaviour.deviation_types import Candidate, DeviationConfig, DeviationSignals
from navigator.core.messages import AlertKind, Severity


class WheelTracks:
    """The wheels' check of the deviation monitor: ``rows`` (a row seen ahead, or the straddled
    one drifting across) and ``plants`` (a crop plant off its row line) propose alerts."""

    def __init__(self, config: DeviationConfig) -> None:
        self.config = config
        self._drift: deque[tuple[float, float]] = deque()  # (t, y) of the straddled row
        self._straddled: tuple[float, float, float] | None = None  # (t seen, t, y): the straddled row, carried on while unseen
        self._heading: tuple[float, float] | None = None  # (t, deg) of the followed row when last seen

    def forget_heading(self) -> None:
        """The robot is not settled in a row: the followed row's heading is not carried on."""
        self._heading = None

    def rows(self, s: DeviationSignals) -> list[Candidate]:
        """A wheel's track predicted to cross a row seen ahead: in the robot's frame a row runs
        y(x) = -lateral - x tan(heading), and the wheels' band (their edges, widened by a plant's
        half width) lies between ``wheel_inner_m`` and ``wheel_outer_m`` either side. The row is
        reached where y(x) enters the band (x / speed away), or, for the row the robot straddles,
        where its drift across (a slope's sideslip) takes it: the plants in view sliding across, or
        where none are matched from frame to frame, the row's own drift. Rows rule each other out:
        one turned from the followed row by more than ``rows_parallel_deg`` is TSM's line slanted
        across a curve or a row's start (rows run side by side), not a row the wheels meet
        (``_parallel``), and one nearer the followed row than half the spacing is the followed row,
        seen worse (TSM's chord); where the follower did not take the row this frame, the row line it
        follows stands for it while the plants in view do not slide across."""
        c = self.config
        rows = self._parallel(s)
        if not rows:  # none in view, or only lines slanted across the followed row
            self._drift.clear()
            return self._wheels_unseen(s)
        lo, hi = c.wheel_inner_m - c.plant_margin_m, c.wheel_outer_m + c.plant_margin_m
        if s.lateral_m is not None and s.row_spacing:  # rows lie a spacing apart: one nearer the followed row is that row, seen worse
            followed = s.rows_seen[0]
            rows = [r for r in rows if r is followed or abs(r[0] - followed[0]) >= c.same_row_share * s.row_spacing] or [followed]
        elif s.row_line is not None and s.row_spacing and s.ground_sideways is not None and abs(s.ground_sideways) < c.sideways_min_rate:
            # the follower did not take the row this frame (beyond its gate): a line nearer the row line it follows than half the
            # spacing is that row seen worse (TSM's chord on a curve), unless the plants slide across (a sideslip odometry missed)
            rows = [s.row_line] + [r for r in rows if abs(r[0] - s.row_line[0]) >= c.same_row_share * s.row_spacing]
        near = min(rows, key=lambda r: abs(r[0]))
        self._straddled = (s.t, s.t, -near[0])
        if self._drift and abs(-near[0] - self._drift[-1][1]) > c.drift_step_m:
            self._drift.clear()  # another line (TSM on a neighbour, or its line of the row moved): its drift starts afresh
        self._drift.append((s.t, -near[0]))
        while self._drift and s.t - self._drift[0][0] > 0.6:
            self._drift.popleft()
        best: tuple[float, float, float] | None = None  # (eta s, y where it enters the band, y now)
        for lateral, heading in rows:
            y0, slope = -lateral, -math.tan(math.radians(heading))
            x = band_entry(y0, slope, lo, hi)
            if x is not None and s.speed > 0.02 and (best is None or x / s.speed < best[0]):
                best = (x / s.speed, y0 + slope * x, y0)
        rate, least = self._drift_rate(), c.drift_min_rate
        if s.ground_sideways is not None:  # the plants in view sliding across: the same drift, measured directly
            rate, least = s.ground_sideways, c.sideways_min_rate
        if rate is not None and abs(rate) >= least:
            t = band_entry(-near[0], rate, lo, hi)
            if t is not None and (best is None or t < best[0]):
                best = (t, -near[0] + rate * t, -near[0])
        return self._wheel_candidate(best, "")

    def _parallel(self, s: DeviationSignals) -> list[tuple[float, float]]:
        """The rows seen that run side by side with the followed row: within ``rows_parallel_deg``
        of its heading. That heading is the followed row's where it is seen; in a gap of it, its
        last heading carried on by the robot's own turning (the IMU's where one is fitted, else
        odometry's), or the heading of the rows seen beside it that run with it (a row entered with
        only its neighbours in view); where none has been seen in the row yet, the row line the
        robot follows (the line a switch aimed at, parallel to the last row: odometry's)."""
        if self._heading is not None:
            w = s.imu_w if s.imu_w is not None else s.odom_w
            self._heading = (s.t, self._heading[1] + math.degrees(w) * (s.t - self._heading[0]))
        if s.heading_deg is not None:
            self._heading = (s.t, s.heading_deg)
        ref = self._heading[1] if self._heading is not None else s.row_line[1] if s.row_line is not None else None
        rows = [r for r in s.rows_seen if ref is None or abs(r[1] - ref) <= self.config.rows_parallel_deg]
        if s.heading_deg is None and rows:
            self._heading = (s.t, sum(r[1] for r in rows) / len(rows))
        return rows

    def _wheels_unseen(self, s: DeviationSignals) -> list[Candidate]:
        """No row in view (the view past the row's end while leaving it, a gap): the row the robot
        straddled is carried on across the robot by the plants in view sliding across (a slope's
        sideslip odometry does not count), for ``unseen_track_s`` at most; without them it is
        forgotten. Slides slower than the camera's noise (``sideways_min_rate``) move it not."""
        c, last = self.config, self._straddled
        if last is None or s.ground_sideways is None or s.t - last[0] > c.unseen_track_s:
            self._straddled = None
            return []
        rate = s.ground_sideways if abs(s.ground_sideways) >= c.sideways_min_rate else 0.0
        y = last[2] + rate * (s.t - last[1])
        self._straddled = (last[0], s.t, y)
        lo, hi = c.wheel_inner_m - c.plant_margin_m, c.wheel_outer_m + c.plant_margin_m
        t = band_entry(y, rate, lo, hi)
        return self._wheel_candidate(None if t is None else (t, y + rate * t, y), " (not in view: the plants slide across)")

    def _wheel_candidate(self, best: tuple[float, float, float] | None, how: str) -> list[Candidate]:
        """(eta s, y where the row enters the wheels' band, y now) as a warning or a takeover request."""
        c = self.config
        if best is None or best[0] > c.wheel_warn_s:
            return []
        eta, y, now = best
        wheel, where = ("left" if y > 0 else "right"), f"a row {100 * abs(now):.0f} cm {'left' if now > 0 else 'right'} of the centre line"
        sev = Severity.TAKEOVER_REQUEST if eta <= c.wheel_takeover_s else Severity.WARNING
        cause = f"the {wheel} wheels will reach {where} in {eta:.1f} s" if eta >= 0.05 else f"the {wheel} wheels are on {where}"
        return [Candidate(AlertKind.WHEEL_ON_ROW, sev, cause + how)]  # fmt: skip

    def plants(self, s: DeviationSignals) -> list[Candidate]:
        """A crop plant seen off the row line that a wheel will reach on the robot's heading: the
        nearest one in the wheels' band (edges widened by a plant's half width)."""
        c = self.config
        lo, hi = c.wheel_inner_m - c.plant_margin_m, c.wheel_outer_m + c.plant_margin_m
        reach = c.wheel_front_m + c.plant_warn_s * max(s.speed, 0.02)
        for x, y in s.plants_ahead:  # nearest first
            if -c.wheel_front_m <= x <= reach and lo <= abs(y) <= hi:
                eta = max(0.0, x - c.wheel_front_m) / max(s.speed, 0.02)
                sev = Severity.TAKEOVER_REQUEST if eta <= c.wheel_takeover_s else Severity.WARNING
                wheel, off = "left" if y > 0 else "right", f"{100 * abs(y):.0f} cm {'left' if y > 0 else 'right'} of the centre line"
                cause = f"the {wheel} wheels will reach a crop plant off its row ({off}) in {eta:.1f} s"
                return [Candidate(AlertKind.WHEEL_ON_ROW, sev, cause)]
        return []

    def _drift_rate(self) -> float | None:
        """m/s the straddled row moves across the robot (least squares over the last 0.6 s), or
        None where the samples do not show a steady drift: the camera's jitter on a row (a real
        field's image: a few cm frame to frame) fits a slope too, but one its scatter explains."""
        d = self._drift
        if len(d) < 4 or d[-1][0] - d[0][0] < 0.25:
            return None
        n = len(d)
        mt, my = sum(p[0] for p in d) / n, sum(p[1] for p in d) / n
        var = sum((p[0] - mt) ** 2 for p in d)
        if var <= 1e-9:
            return None
        rate = sum((p[0] - mt) * (p[1] - my) for p in d) / var
        residual = sum((p[1] - my - rate * (p[0] - mt)) ** 2 for p in d) / (n - 2)
        if abs(rate) < self.config.drift_t * math.sqrt(residual / var):
            return None
        return rate


def band_entry(y0: float, slope: float, lo: float, hi: float) -> float | None:
    """The least x >= 0 at which y0 + slope * x lies in the band lo <= |y| <= hi, or None."""
    if lo <= abs(y0) <= hi:
        return 0.0
    if abs(slope) < 1e-9:
        return None
    xs = [(edge - y0) / slope for edge in (lo, -lo, hi, -hi)]
    hits = [x for x in xs if x >= 0 and lo - 1e-9 <= abs(y0 + slope * x) <= hi + 1e-9]
    return min(hits) if hits else None
