"""The deviation monitor: the robot calls its operator before it leaves its row. It uses only
what a real robot knows, never the simulator's truth:

- the errors the controller is fed (the row seen against the robot) and whether its steering
  is at its limit;
- the followed line jumping by a share of the row spacing (a flip to a neighbour);
- the row's support in the mask;
- the wheels' tracks, predicted from the row seen ahead, crossing it, or reaching a crop plant
  seen off the row line (``navigator.behaviour.plant_map``: a stretch sown off its line);
- commanded against odometry motion (stuck), odometry's turning against the IMU's, and the
  plants in view passing slower than odometry counts or sliding across (slip, sideslip);
- a row lost, and the row-end and switch checks, raised elsewhere as alerts of their kind.

Each signal is a candidate alert (kind, severity, cause in words); one held for ``raise_after_s``
raises its alert, and an alert whose cause has been gone for ``clear_after_s`` clears. Pure:
``DeviationMonitor.update`` takes one step's ``DeviationSignals`` and returns what changed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from navigator.behaviour.deviation_types import (  # noqa: F401 (the monitor's vocabulary, imported from here too)
    RANK,
    AlertChange,
    Candidate,
    DeviationConfig,
    DeviationSignals,
    side,
)
from navigator.behaviour.wheel_tracks import WheelTracks, band_entry  # noqa: F401
from navigator.core.messages import AlertKind, Severity


@dataclass
class _Held:
    since: float
    severity: Severity
    cause: str
    last_seen: float


class DeviationMonitor:
    def __init__(self, config: DeviationConfig | None = None) -> None:
        self.config = config = config or DeviationConfig()
        self.active: dict[AlertKind, _Held] = {}
        self._pending: dict[AlertKind, float] = {}  # kind -> since when its cause has held
        self._last_lateral: tuple[float, float] | None = None  # (t, lateral) of the last frame with the row
        self._sat_since: float | None = None
        self._stuck_since: float | None = None
        self._slip_since: float | None = None
        self._entered = False  # the robot has been on its row's line since it entered the row
        self.wheels = WheelTracks(config)

    # -- the signals ----------------------------------------------------------------------------------
    def candidates(self, s: DeviationSignals) -> list[Candidate]:
        out: list[Candidate] = []
        if self._settled(s):
            out += self._off_row(s) + self._steering(s) + self._jump(s) + self._weak(s) + self.wheels.rows(s) + self.wheels.plants(s)
        else:
            self._last_lateral, self._sat_since = None, None
            self.wheels.forget_heading()
        out += self._stuck(s) + self._slip(s) + self._sideslip(s)
        return out

    def _settled(self, s: DeviationSignals) -> bool:
        """Whether the robot has entered the row it follows: past its first ``settle_m``, and once
        on its line (within ``entered_lateral_m`` and ``entered_heading_deg``) or ``settle_max_m``
        into it. Until then the steering is still bringing it onto the row, and at a curved row's
        start TSM's chord puts the row beside the robot: on a bending row the robot has entered
        once it is on the line of the row's tangent, which is known once the row's remembered
        stretch reaches the robot, or ``settle_bend_max_m`` into it."""
        c = self.config
        if not s.in_row or s.along is None or s.along < c.settle_m:
            self._entered = False
            return False
        if s.lateral_m is not None and s.heading_deg is not None and not s.chord_on_bend:
            on_line = abs(s.lateral_m) < c.entered_lateral_m and abs(s.heading_deg) < c.entered_heading_deg
            self._entered = self._entered or on_line
        return self._entered or s.along >= (c.settle_bend_max_m if s.chord_on_bend else c.settle_max_m)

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

    def _sideslip(self, s: DeviationSignals) -> list[Candidate]:
        """The plants in view sliding across: the robot slides sideways (a slope, wet soil), which
        its wheels do not count. Watched past a row's first ``settle_m``, before the robot has
        entered the row too: a row begun in a gap is not settled, yet a slope pushes the robot into
        its plants just the same."""
        c, rate = self.config, s.ground_sideways
        if not s.motion_known or not s.in_row or s.along is None or s.along < c.settle_m or rate is None:
            return []
        if abs(rate) < c.sideslip_warn_rate:
            return []
        cause = f"the robot slides {side(-rate)} at {100 * abs(rate):.0f} cm/s (the plants in view move across; the wheels do not count it)"
        return [Candidate(AlertKind.SLIP, Severity.WARNING, cause)]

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


@dataclass
class AlertCounts:
    """Alerts of a run by kind and severity (what ``rownav trial`` reports)."""

    counts: dict[str, dict[str, int]] = field(default_factory=dict)

    def add(self, kind: AlertKind, severity: Severity) -> None:
        by = self.counts.setdefault(kind.value, {})
        by[severity.value] = by.get(severity.value, 0) + 1
