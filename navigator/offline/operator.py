"""A simulated operator (``rownav trial --operator auto``), so that trials measure the whole loop:
asked to take over (a takeover request), it takes over, drives the robot back onto its row with
the simulator's true pose (the operator's eyes), and releases; the automation goes on from where
it left the robot. Asked at a headland whether the field goes on (the job's row count and O_F
disagree), it answers from the field it sees: continue where a sown row lies beyond on the turn's
side, else end. It also says which plants were damaged with no warning before them."""

from __future__ import annotations

import math

from navigator.core.messages import AlertMsg, Choice, Choose, Mode, NavigatorState, Release, Severity, Takeover, Teleop
from navigator.robot.protocols import wrap_angle

NAME = "operator (simulated)"
SPEED = 0.15  # m/s while driving back
ON_ROW_M, ON_ROW_DEG = 0.02, 2.0  # back on the row: within this across and turned
SETTLE_STEPS = 5
MAX_MANUAL_S = 15.0


class SimOperator:
    def __init__(self, nav, world) -> None:
        self.nav, self.world = nav, world
        self.takeovers = 0
        self._row: int | None = None
        self._dir = 1.0
        self._since: float | None = None
        self._settled = 0
        self.manual: list[tuple[float, float | None]] = []  # (from, to): the stretches it drove by hand
        self.answers: dict[str, int] = {}  # headland questions answered, by choice

    @property
    def interventions(self) -> int:
        return self.takeovers + sum(self.answers.values())

    def __call__(self, s: NavigatorState) -> None:
        asking = next((a for a in s.alerts if a.choices), None)
        if s.mode is Mode.PAUSED and asking is not None:
            self._answer(s, asking)
        elif s.mode is Mode.PAUSED and any(a.severity is Severity.TAKEOVER_REQUEST for a in s.alerts):
            self._take_over(s)
        elif s.mode is Mode.MANUAL and s.manual_by == NAME:
            self._drive(s)

    def _answer(self, s: NavigatorState, alert: AlertMsg) -> None:
        """Whether the field goes on past this row: a sown row beyond it on the turn's side."""
        p, f = self.world.robot.pose, self.world.field
        i = int(f.nearest_row(p.x, p.y))
        forward = math.cos(p.yaw) >= 0  # heading +x: left is +y, rows of higher index
        step = 1 if (s.direction == "left") == forward else -1
        beyond = [j for j in f.sown_rows if (j - i) * step > 0]
        choice = Choice.CONTINUE if beyond else Choice.END
        if self.nav.submit(Choose(alert=alert.id, choice=choice, source=NAME)).accepted:
            self.answers[choice.value] = self.answers.get(choice.value, 0) + 1

    def _take_over(self, s: NavigatorState) -> None:
        if not self.nav.submit(Takeover(source=NAME)).accepted:
            return
        self.takeovers += 1
        self.manual.append((s.t, None))
        p, f = self.world.robot.pose, self.world.field
        self._row = int(f.nearest_row(p.x, p.y))
        self._dir = 1.0 if math.cos(p.yaw) >= 0 else -1.0
        self._since, self._settled = s.t, 0

    def _release(self, t: float) -> None:
        if self.nav.submit(Release(source=NAME)).accepted and self.manual and self.manual[-1][1] is None:
            self.manual[-1] = (self.manual[-1][0], t)

    def _drive(self, s: NavigatorState) -> None:
        p, f = self.world.robot.pose, self.world.field
        inside = 0.0 <= p.x <= f.config.row_length
        if self._row is None or not inside or s.t - (self._since or s.t) > MAX_MANUAL_S:
            self._release(s.t)  # on the headland or for too long: hand back where it is
            return
        base = 0.0 if self._dir > 0 else math.pi
        lateral = self._dir * (p.y - float(f.row_y(self._row, p.x)))  # left of the row in the direction of travel
        turned = wrap_angle(p.yaw - base)
        if abs(lateral) < ON_ROW_M and abs(math.degrees(turned)) < ON_ROW_DEG:
            self._settled += 1
            if self._settled >= SETTLE_STEPS:
                self._release(s.t)
                return
        else:
            self._settled = 0
        want = base + math.atan2(-2.5 * lateral, 1.0)  # towards the row line
        w = max(-0.5, min(0.5, 2.0 * wrap_angle(want - p.yaw)))
        self.nav.submit(Teleop(v=SPEED, w=w, source=NAME))


def damage_unalerted(damage_times: dict, records: list, window_s: float = 2.0, manual: list | None = None) -> int:
    """Plants damaged with no warning or takeover request active at any time in the ``window_s``
    seconds before (``records``: the run's ``AlertRecord``s; times on the robot's clock). The
    stretches an operator drove by hand (``manual``), after the takeover request that called
    them, count as alerted."""

    def by_hand(td: float) -> bool:
        return any(a <= td <= (b if b is not None else float("inf")) for a, b in manual or [])

    def warned(td: float) -> bool:
        if by_hand(td):
            return True
        for r in records:
            raised = r.alert.t if r.alert.severity is not Severity.NOTICE else None
            for h in r.history:
                if h.get("severity") in (Severity.WARNING.value, Severity.TAKEOVER_REQUEST.value):
                    raised = h["t"] if raised is None else min(raised, h["t"])
            if raised is None or raised > td:
                continue
            if r.resolved_t is None or r.resolved_t >= td - window_s:
                return True
        return False

    return sum(1 for td in damage_times.values() if not warned(td))
