"""The three legs of a row switch, each a step function per state it covers:

- ``ExitLeg``: A (find the next row's re-entry point while following the row), B (drive on to
  the row's end: the reference image drops out of view, then the camera's blind zone on
  odometry) and C (the robot's length and a clearance into the headland);
- ``TurnLeg``: D (turn 90° towards the next row), E (cross to it, d_r on odometry) and F (turn
  to face it);
- ``ReentryLeg``: G (enter the next row once it is seen, or blind a metre into the field).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from navigator.behaviour.switch.commands import turn_command
from navigator.behaviour.switch.plan import SwitchInput, SwitchOutput
from navigator.core.messages import RowSwitchState as S
from navigator.robot.protocols import VelocityCommand, wrap_angle

if TYPE_CHECKING:
    from navigator.behaviour.switch.machine import RowSwitcher


class ExitLeg:
    def __init__(self, sw: RowSwitcher) -> None:
        self.sw = sw
        self.a_frames = 0
        self.start_along: float | None = None  # where A began, along the row
        self.drop_along: float | None = None  # where the reference image left the view (or odometry said so)

    def find_reentry(self, inp: SwitchInput) -> SwitchOutput:
        sw = self.sw
        c, p = sw.config, inp.pose
        if self.start_along is None:
            self.start_along = sw.along(p)
        if sw.plan.finish:
            sw.enter(S.B_EXIT_ROW, p)
            return SwitchOutput(sw.follow_or_hold(inp, c.exit_speed), sw.state, "last row: leaving it for the headland")
        self.a_frames += 1
        event = self._reentry_point(inp.reentry) if inp.reentry is not None else None
        if sw.d_r is None and self.a_frames >= c.reentry_frames:
            event, failed = self._fallback_dr(event)
            if failed:
                return sw.fail(p, "re-entry failed: no next row in view")
        if sw.d_r is not None:
            sw.enter(S.B_EXIT_ROW, p)
        return SwitchOutput(sw.follow_or_hold(inp, c.exit_speed), sw.state, event)

    def _reentry_point(self, point: tuple[float, float]) -> str:
        """R of this frame taken as the next row's, or rejected: the event that says which."""
        sw = self.sw
        c, plan = sw.config, sw.plan
        d_r = sw.sign * sw.row_line.lateral(point)
        spacing, expected, k = plan.spacing, plan.expected_dr, plan.rows_across
        if not c.dr_range[0] <= d_r <= c.dr_range[1] * k:
            return f"re-entry point rejected: d_r {d_r:.2f} m out of range"
        if expected is not None and abs(d_r - expected) > c.dr_spacing_tolerance * spacing:
            # the next row's end lies in a gap: R was found on the row beyond it (or on weeds)
            apart = f"the rows are {spacing:.2f} m apart" + (f", the next sown row {k} rows across" if k > 1 else "")
            return f"re-entry point rejected: d_r {d_r:.2f} m, {apart}"
        sw.d_r, sw.reentry_point = d_r, point
        return f"re-entry point found: d_r {d_r:.2f} m"

    def _fallback_dr(self, event: str | None) -> tuple[str | None, bool]:
        """No R in the frames A looks at: d_r from the rows across a tramline, earlier switches or
        the spacing seen (the event saying which); True when there is none of them."""
        sw, plan = self.sw, self.sw.plan
        if plan.rows_across > 1 and plan.expected_dr is not None:
            sw.d_r = plan.expected_dr
            return f"re-entry point not found: d_r {sw.d_r:.2f} m, {plan.rows_across} row spacings across an unsown row", False
        if plan.fallback_dr is not None:
            sw.d_r = plan.fallback_dr
            return f"re-entry point not found: d_r {sw.d_r:.2f} m from earlier rows", False
        if plan.spacing is not None:
            sw.d_r = plan.spacing
            return f"re-entry point not found: d_r {sw.d_r:.2f} m, the row spacing seen in the row", False
        return event, True

    def exit_row(self, inp: SwitchInput) -> SwitchOutput:
        sw = self.sw
        c, p, end = sw.config, inp.pose, sw.row_end
        a = sw.along(p)
        event = self._watch_drop(inp, a) if self.drop_along is None else None
        # the robot's front at the end: the drop point, then the camera's blind zone (evaluated in this order, as ever)
        front_at_end = self.drop_along is not None and (
            a >= self.drop_along + sw.plan.bottom_view - c.robot_length / 2 + end.unchecked_margin
        )
        if front_at_end and end.front_past_headland(a):
            sw.enter(S.C_ENTER_HEADLAND, p)
            return SwitchOutput(sw.hold_line(p, sw.plan.row_heading, 0.0, c.exit_speed), sw.state, event or "at the end of the row")
        return SwitchOutput(sw.follow_or_hold(inp, c.exit_speed), sw.state, event)

    def _watch_drop(self, inp: SwitchInput, a: float) -> str | None:
        """B before the drop: the reference image's similarity falling (not too early), or the
        expected drop point passed on odometry; the event, once it happens."""
        sw = self.sw
        c, end = sw.config, sw.row_end
        start = self.start_along if self.start_along is not None else a
        expected = max(0.05, end.expected_drop_along - start)
        progress = (a - start) / expected
        if inp.similarity is not None and sw.plan.reference:
            sw.last_similarity = inp.similarity
            if inp.similarity < c.similarity_threshold and progress >= c.similarity_min_progress:
                self.drop_along = a
                return f"reference left the view (similarity {inp.similarity:.2f})"
        if not sw.plan.reference and a >= end.expected_drop_along:
            self.drop_along = a
            return "no reference image of the row's end: end of row by odometry"
        if a > end.expected_drop_along + c.similarity_max_extra:
            self.drop_along = a
            return "similarity did not drop: end of row by odometry"
        return None

    def enter_headland(self, inp: SwitchInput) -> SwitchOutput:
        sw = self.sw
        c, p = sw.config, inp.pose
        assert sw.leg_start is not None
        remaining = c.robot_length + c.clearance - (sw.along(p) - sw.along(sw.leg_start))
        if remaining <= 0:
            if sw.plan.finish:
                sw.enter(S.DONE, p)
                return SwitchOutput(VelocityCommand.stop(), sw.state, "field complete")
            sw.enter(S.D_TURN_1, p)
            return SwitchOutput(VelocityCommand.stop(), sw.state, "in the headland")
        v = c.exit_speed if sw.plan.finish else sw.ramp(c.exit_speed, remaining)
        return SwitchOutput(sw.hold_line(p, sw.plan.row_heading, 0.0, v), sw.state)


class TurnLeg:
    def __init__(self, sw: RowSwitcher) -> None:
        self.sw = sw

    def turn_1(self, inp: SwitchInput) -> SwitchOutput:
        sw = self.sw
        target = wrap_angle(sw.plan.row_heading + sw.sign * math.pi / 2)
        cmd, done = turn_command(inp.pose, target, sw.config)
        if done:
            sw.enter(S.E_CROSS, inp.pose)
            shift = sw.sign * sw.lateral(inp.pose)
            return SwitchOutput(cmd, sw.state, f"turned 90° {sw.plan.side}; shift {shift * 100:+.0f} cm")
        return SwitchOutput(cmd, sw.state)

    def cross(self, inp: SwitchInput) -> SwitchOutput:
        sw = self.sw
        c, p = sw.config, inp.pose
        assert sw.d_r is not None and sw.leg_start is not None
        across = sw.sign * sw.lateral(p)
        target = sw.d_r * sw.plan.cross_scale
        if across >= target:
            sw.enter(S.F_TURN_2, p)
            return SwitchOutput(VelocityCommand.stop(), sw.state, f"crossed to the next row ({across:.2f} m)")
        if p.distance_to(sw.leg_start) > sw.d_r + 1.0:
            return sw.fail(p, "row switch E: drove 1 m past d_r without reaching the next row")
        heading = wrap_angle(sw.plan.row_heading + sw.sign * math.pi / 2)
        return SwitchOutput(sw.hold_heading(p, heading, sw.ramp(c.cross_speed, target - across)), sw.state)

    def turn_2(self, inp: SwitchInput) -> SwitchOutput:
        sw = self.sw
        target = wrap_angle(sw.plan.row_heading + math.pi)
        cmd, done = turn_command(inp.pose, target, sw.config)
        if done:
            sw.enter(S.G_REENTER, inp.pose)
            sw.reentry_leg.start_along = sw.along(inp.pose)
            return SwitchOutput(cmd, sw.state, "facing the next row")
        return SwitchOutput(cmd, sw.state)


class ReentryLeg:
    def __init__(self, sw: RowSwitcher) -> None:
        self.sw = sw
        self.rows_seen = 0  # frames in a row with the row found
        self.start_along: float | None = None  # where G began, along the row

    def reenter(self, inp: SwitchInput) -> SwitchOutput:
        sw = self.sw
        c, p = sw.config, inp.pose
        assert sw.d_r is not None
        self.rows_seen = self.rows_seen + 1 if inp.row_found else 0
        a = sw.along(p)
        eor = sw.row_end.along
        if self.rows_seen >= c.row_frames and a <= eor - c.inside:
            sw.enter(S.DONE, p)
            return SwitchOutput(VelocityCommand(c.reentry_speed, inp.steer or 0.0), sw.state, "entered the next row")
        start = self.start_along if self.start_along is not None else a
        if self.rows_seen == 0 and a <= eor - c.blind_entry:
            # a metre into the field and still no row: a gap at its start, as far as we know;
            # row following goes on along the line the switch aimed at
            sw.enter(S.DONE, p)
            return SwitchOutput(
                VelocityCommand(c.reentry_speed * 0.75, 0.0), sw.state, "entered the next row on odometry: no row in view yet (a gap?)"
            )
        if start - a > c.reentry_search and self.rows_seen == 0:
            return sw.fail(p, "re-entry failed: no row in view")
        if inp.steer is not None and inp.row_found:
            return SwitchOutput(VelocityCommand(c.reentry_speed, inp.steer), sw.state)
        heading = wrap_angle(sw.plan.row_heading + math.pi)
        return SwitchOutput(sw.hold_line(p, heading, sw.sign * sw.d_r, c.reentry_speed * 0.75), sw.state)
