"""The deviation monitor: the robot calls its operator before it leaves its row. It uses only
what a real robot knows, never the simulator's truth:

- the errors the controller is fed (the row seen against the robot) and whether its steering
  is at its limit;
- the followed line jumping by a share of the row spacing (a flip to a neighbour);
- the row's support in the mask;
- the wheels' tracks, predicted from the row seen ahead, crossing it, or reaching a crop plant
  seen off the row line (``navigator.behaviour.plant_map``: a stretch sown off its line);
- commanded against odometry motion (stuck), and odometry's turning against the IMU's (slip);
- a row lost, and the row-end and switch checks, raised elsewhere as alerts of their kind.

Each signal is a candidate alert (kind, severity, cause in words); one held for ``raise_after_s``
raises its alert, and an alert whose cause has been gone for ``clear_after_s`` clears. Pure:
``DeviationMonitor.update`` takes one step's ``DeviationSignals`` and returns what changed.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from navigator.behaviour.plant_map import PlantMapConfig
from navigator.core.messages import AlertKind, Severity

RANK = {Severity.NOTICE: 0, Severity.WARNING: 1, Severity.TAKEOVER_REQUEST: 2}


@dataclass(frozen=True)
class DeviationConfig:
    """The monitor's thresholds: one source of truth, served to the dashboard (``/api/config``)."""

    lateral_warn_m: float = 0.08  # the robot this far off its row: a warning
    lateral_takeover_m: float = 0.14  # this far: a takeover request (a wheel at the plants)
    return_s: float = 1.0  # off by less, but back within lateral_warn_m this soon on the robot's heading: no warning
    heading_warn_deg: float = 12.0
    heading_takeover_deg: float = 25.0
    steering_limit_s: float = 0.8  # the steering at its limit this long: a warning
    jump_share: float = 0.4  # the followed line moving this share of the row spacing between frames
    support_min: float = 0.35  # the share of the line's length the mask carries the row on: below it, weak
    wheel_inner_m: float = 0.17  # the wheels' inner edges from the robot's centre line (track 0.42, wheels 0.08)
    wheel_outer_m: float = 0.25  # and their outer edges
    plant_margin_m: float = 0.04  # a plant's half width beside a wheel
    wheel_warn_s: float = 2.0  # a wheel predicted to cross the row within this: a warning
    wheel_takeover_s: float = 0.8  # within this: a takeover request
    same_row_share: float = 0.5  # a row seen nearer the followed one than this share of the spacing is the followed row
    rows_parallel_deg: float = 5.0  # a row seen turned more from the followed one: TSM's chord across a curve, not a row
    wheel_front_m: float = 0.17  # the front wheels ahead of the robot's centre (wheelbase 0.34)
    plant_warn_s: float = 3.0  # a crop plant off the row line in a wheel's track, reached within this: a warning
    plants: PlantMapConfig = field(default_factory=PlantMapConfig)  # which plants off the row line are crop plants
    drift_min_rate: float = 0.12  # m/s: the straddled row moving across faster than the camera's noise makes it seem to
    sideways_min_rate: float = 0.06  # m/s: the plants in view sliding across this fast (a sideslip odometry does not count)
    unseen_track_s: float = 3.0  # s the straddled row is carried on by that slide while no row is in view
    drift_t: float = 3.0  # ...and by this many standard errors of the fitted rate (a steady drift, not the jitter)
    stuck_speed: float = 0.02  # m/s the wheels measure below while driven...
    stuck_command: float = 0.1  # ...at least this
    stuck_warn_s: float = 1.5
    stuck_takeover_s: float = 3.0
    slip_rate: float = 0.15  # rad/s between odometry's and the IMU's turning
    ground_slip_share: float = 0.7  # the row's plants passing the camera slower than this share of odometry's speed: slip
    ground_slip_min_v: float = 0.1  # m/s odometry counts, at least, for that check
    settle_m: float = 0.4  # a new row's first metres: the robot is still entering it (no off-row alerts)
    raise_after_s: float = 0.3  # a cause held this long raises its alert
    wheel_raise_after_s: float = 0.15  # a wheel about to reach a row: sooner
    clear_after_s: float = 1.0  # gone this long, it clears


@dataclass(frozen=True)
class DeviationSignals:
    """One step of what the robot knows (None: not known this step)."""

    t: float
    in_row: bool  # following a row (not switching, not by hand)
    along: float | None = None  # m driven into the row (odometry)
    lateral_m: float | None = None  # the robot left of the row it follows (camera)
    heading_deg: float | None = None  # turned left of it
    rows_seen: tuple[tuple[float, float], ...] = ()  # (robot left of it m, turned left of it deg) of each row seen: TSM's and the followed
    plants_ahead: tuple[tuple[float, float], ...] = ()  # crop plants seen off the row line (forward, left m; robot frame)
    steering_saturated: bool = False
    row_spacing: float | None = None
    support: float | None = None  # the row's support in the mask (0-1)
    eor_along: float | None = None  # where the row's end is seen, along the row (odometry frame)
    speed: float = 0.3  # m/s forward, commanded
    commanded_v: float = 0.0
    odom_v: float = 0.0
    odom_w: float = 0.0
    imu_w: float | None = None
    ground_sideways: float | None = None  # m/s the plants in view move to the robot's left (it slides right)
    ground_motion: tuple[float, float] | None = None  # (m/s the row's plants pass the camera, m/s odometry counted) over the last second
    motion_known: bool = True  # False: no odometry (a replayed video): no stuck or slip verdict


@dataclass(frozen=True)
class Candidate:
    kind: AlertKind
    severity: Severity
    cause: str
    instant: bool = False  # an event of one step (a jump, a row lost, a check's warning): raised at once


@dataclass
class _Held:
    since: float
    severity: Severity
    cause: str
    last_seen: float


@dataclass(frozen=True)
class AlertChange:
    kind: AlertKind
    severity: Severity | None  # None: cleared
    cause: str


def side(lateral: float) -> str:
    return "left" if lateral > 0 else "right"


class DeviationMonitor:
    def __init__(self, config: DeviationConfig = DeviationConfig()) -> None:
        self.config = config
        self.active: dict[AlertKind, _Held] = {}
        self._pending: dict[AlertKind, float] = {}  # kind -> since when its cause has held
        self._last_lateral: tuple[float, float] | None = None  # (t, lateral) of the last frame with the row
        self._sat_since: float | None = None
        self._stuck_since: float | None = None
        self._slip_since: float | None = None
        self._drift: deque[tuple[float, float]] = deque()  # (t, y) of the straddled row
        self._straddled: tuple[float, float, float] | None = None  # (t seen, t, y): the straddled row, carried on while unseen
        self._heading: tuple[float, float] | None = None  # (t, deg) of the followed row when last seen

    # -- the signals ----------------------------------------------------------------------------------
    def candidates(self, s: DeviationSignals) -> list[Candidate]:
        out: list[Candidate] = []
        settled = s.in_row and s.along is not None and s.along >= self.config.settle_m
        if settled:
            out += self._off_row(s) + self._steering(s) + self._jump(s) + self._weak(s) + self._wheels(s) + self._plants(s)
        else:
            self._last_lateral, self._sat_since, self._heading = None, None, None
        out += self._stuck(s) + self._slip(s)
        return out

    def _off_row(self, s: DeviationSignals) -> list[Candidate]:
        """The robot off its row, or turned from it. Off by less than a takeover's distance and
        turned back towards the row fast enough to be within ``lateral_warn_m`` of it in
        ``return_s``, it is coming back (the steering's correction; at a curved row's start, the
        chord TSM sees offsets the row at the robot): no warning."""
        c, out = self.config, []
        returning = False
        if s.lateral_m is not None and s.heading_deg is not None:
            ahead = s.lateral_m + s.speed * math.sin(math.radians(s.heading_deg)) * c.return_s
            returning = abs(ahead) < c.lateral_warn_m and abs(s.lateral_m) < c.lateral_takeover_m
        if s.lateral_m is not None and abs(s.lateral_m) >= c.lateral_warn_m and not returning:
            sev = Severity.TAKEOVER_REQUEST if abs(s.lateral_m) >= c.lateral_takeover_m else Severity.WARNING
            out.append(Candidate(AlertKind.OFF_ROW, sev, f"the robot is {100 * abs(s.lateral_m):.0f} cm {side(s.lateral_m)} of its row"))
        elif s.heading_deg is not None and abs(s.heading_deg) >= c.heading_warn_deg:
            sev = Severity.TAKEOVER_REQUEST if abs(s.heading_deg) >= c.heading_takeover_deg else Severity.WARNING
            out.append(Candidate(AlertKind.OFF_ROW, sev, f"the robot is turned {abs(s.heading_deg):.0f}° {side(s.heading_deg)} of its row"))
        return out

    def _steering(self, s: DeviationSignals) -> list[Candidate]:
        if not s.steering_saturated:
            self._sat_since = None
            return []
        self._sat_since = s.t if self._sat_since is None else self._sat_since
        held = s.t - self._sat_since
        if held >= self.config.steering_limit_s:
            return [Candidate(AlertKind.STEERING, Severity.WARNING, f"the steering has been at its limit for {held:.1f} s")]
        return []

    def _jump(self, s: DeviationSignals) -> list[Candidate]:
        out = []
        if s.lateral_m is not None:
            if self._last_lateral is not None and s.row_spacing and s.t - self._last_lateral[0] <= 0.35:
                jump = s.lateral_m - self._last_lateral[1]
                if abs(jump) >= self.config.jump_share * s.row_spacing:
                    cause = f"the followed row jumped {100 * abs(jump):.0f} cm {side(-jump)} (a neighbour taken for it?)"
                    out.append(Candidate(AlertKind.LINE_JUMP, Severity.WARNING, cause, instant=True))
            self._last_lateral = (s.t, s.lateral_m)
        return out

    def _weak(self, s: DeviationSignals) -> list[Candidate]:
        if s.support is not None and s.support < self.config.support_min:
            return [
                Candidate(AlertKind.WEAK_ROW, Severity.NOTICE, f"the row is barely seen ({100 * s.support:.0f} % of its line in the mask)")
            ]
        return []

    def _wheels(self, s: DeviationSignals) -> list[Candidate]:
        """A wheel's track predicted to cross a row seen ahead: in the robot's frame a row runs
        y(x) = -lateral - x tan(heading), and the wheels' band (their edges, widened by a plant's
        half width) lies between ``wheel_inner_m`` and ``wheel_outer_m`` either side. The row is
        reached where y(x) enters the band (x / speed away), or, for the row the robot straddles,
        where its drift across (a slope's sideslip) takes it: the plants in view sliding across, or
        where none are matched from frame to frame, the row's own drift. Rows rule each other out:
        one turned from the followed row by more than ``rows_parallel_deg`` is TSM's line slanted
        across a curve or a row's start (rows run side by side), not a row the wheels meet (in a gap of
        the followed row, from its last heading and odometry's turning since), and one nearer the followed row than
        half the spacing is the followed row, seen worse (TSM's chord)."""
        c = self.config
        if s.heading_deg is not None:
            self._heading = (s.t, s.heading_deg)
        elif self._heading is not None:  # in a gap, the robot's own turning (odometry) carries it on
            self._heading = (s.t, self._heading[1] + math.degrees(s.odom_w) * (s.t - self._heading[0]))
        heading = None if self._heading is None else self._heading[1]
        rows = [r for r in s.rows_seen if heading is None or abs(r[1] - heading) <= c.rows_parallel_deg]
        if not rows:  # none in view, or only lines slanted across the followed row
            self._drift.clear()
            return self._wheels_unseen(s)
        lo, hi = c.wheel_inner_m - c.plant_margin_m, c.wheel_outer_m + c.plant_margin_m
        if s.lateral_m is not None and s.row_spacing:  # rows lie a spacing apart: one nearer the followed row is that row, seen worse
            followed = s.rows_seen[0]
            rows = [r for r in rows if r is followed or abs(r[0] - followed[0]) >= c.same_row_share * s.row_spacing] or [followed]
        near = min(rows, key=lambda r: abs(r[0]))
        self._straddled = (s.t, s.t, -near[0])
        if self._drift and abs(-near[0] - self._drift[-1][1]) > 0.1:
            self._drift.clear()  # another row (TSM on a neighbour for a frame): its drift starts afresh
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

    def _plants(self, s: DeviationSignals) -> list[Candidate]:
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

    def _stuck(self, s: DeviationSignals) -> list[Candidate]:
        c = self.config
        if not s.motion_known or abs(s.commanded_v) < c.stuck_command or abs(s.odom_v) >= c.stuck_speed:
            self._stuck_since = None
            return []
        self._stuck_since = s.t if self._stuck_since is None else self._stuck_since
        held = s.t - self._stuck_since
        if held < c.stuck_warn_s:
            return []
        sev = Severity.TAKEOVER_REQUEST if held >= c.stuck_takeover_s else Severity.WARNING
        return [Candidate(AlertKind.STUCK, sev, f"driven at {s.commanded_v:.2f} m/s for {held:.1f} s, the wheels do not turn (stuck?)")]

    def _slip(self, s: DeviationSignals) -> list[Candidate]:
        """The wheels turning against the IMU, or counting more than the ground passing in view."""
        c, out = self.config, []
        if s.motion_known and s.imu_w is not None and abs(s.odom_w - s.imu_w) >= c.slip_rate:
            self._slip_since = s.t if self._slip_since is None else self._slip_since
            if s.t - self._slip_since >= 0.5:
                out.append(Candidate(AlertKind.SLIP, Severity.WARNING,
                                     f"the wheels turn {s.odom_w:+.2f} rad/s, the IMU {s.imu_w:+.2f} rad/s: the wheels slip"))  # fmt: skip
        else:
            self._slip_since = None
        if s.motion_known and s.ground_motion is not None and not out:
            seen, counted = s.ground_motion
            if counted >= c.ground_slip_min_v and seen < c.ground_slip_share * counted:
                cause = f"the wheels count {counted:.2f} m/s, the row passes the camera at {seen:.2f} m/s: the wheels slip"
                out.append(Candidate(AlertKind.SLIP, Severity.WARNING, cause))
        return out

    # -- raising and clearing ----------------------------------------------------------------------------
    def update(self, s: DeviationSignals, extra: list[Candidate] | None = None) -> list[AlertChange]:
        """One step: the candidates of ``s`` (and ``extra`` raised elsewhere: a row lost, a short
        row end) raise, escalate or clear the alerts; returns the changes."""
        c, now = self.config, s.t
        seen: dict[AlertKind, Candidate] = {}
        for cand in self.candidates(s) + list(extra or []):
            if cand.kind not in seen or RANK[cand.severity] > RANK[seen[cand.kind].severity]:
                seen[cand.kind] = cand
        changes: list[AlertChange] = []
        for kind, cand in seen.items():
            held = self.active.get(kind)
            if held is not None:
                held.last_seen = now
                if RANK[cand.severity] > RANK[held.severity]:
                    held.severity, held.cause = cand.severity, cand.cause
                    changes.append(AlertChange(kind, cand.severity, cand.cause))
                continue
            since = self._pending.setdefault(kind, now)
            wait = c.wheel_raise_after_s if kind is AlertKind.WHEEL_ON_ROW else c.raise_after_s
            if now - since >= wait - 1e-9 or cand.instant:
                self.active[kind] = _Held(now, cand.severity, cand.cause, now)
                self._pending.pop(kind, None)
                changes.append(AlertChange(kind, cand.severity, cand.cause))
        for kind in [k for k in self._pending if k not in seen]:
            del self._pending[kind]
        for kind, held in list(self.active.items()):
            if kind not in seen and now - held.last_seen >= c.clear_after_s - 1e-9:
                del self.active[kind]
                changes.append(AlertChange(kind, None, held.cause))
        return changes

    def clear(self, kind: AlertKind | None = None) -> None:
        """Forget an alert (the operator acted on it), or all of them (a new run)."""
        if kind is None:
            self.active.clear()
            self._pending.clear()
        else:
            self.active.pop(kind, None)
            self._pending.pop(kind, None)


def band_entry(y0: float, slope: float, lo: float, hi: float) -> float | None:
    """The least x >= 0 at which y0 + slope * x lies in the band lo <= |y| <= hi, or None."""
    if lo <= abs(y0) <= hi:
        return 0.0
    if abs(slope) < 1e-9:
        return None
    xs = [(edge - y0) / slope for edge in (lo, -lo, hi, -hi)]
    hits = [x for x in xs if x >= 0 and lo - 1e-9 <= abs(y0 + slope * x) <= hi + 1e-9]
    return min(hits) if hits else None


@dataclass
class AlertCounts:
    """Alerts of a run by kind and severity (what ``rownav trial`` reports)."""

    counts: dict[str, dict[str, int]] = field(default_factory=dict)

    def add(self, kind: AlertKind, severity: Severity) -> None:
        by = self.counts.setdefault(kind.value, {})
        by[severity.value] = by.get(severity.value, 0) + 1
