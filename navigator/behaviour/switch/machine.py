"""Row switching: the paper's seven-state manoeuvre as a plain state machine.

Each state is named after the position the robot is driving to (the paper's A...G) and is
active while the robot works towards it:

    A_EOR_DETECTED    EOR confirmed: find the re-entry point R of the next row (mask + depth,
                      done by the caller, given here as a point in the odometry frame) and
                      with it d_r; keep following the row meanwhile            -> B
    B_EXIT_ROW        drive on until the SIFT similarity to the reference image (the ground
                      below the EOR line at A) drops, then the camera's blind zone on
                      odometry: the robot's front is at the EOR (never earlier than
                      where the earlier row on this headland ended, less a tolerance;
                      that tolerance past it on the first row to end there)   -> C
    C_ENTER_HEADLAND  drive the robot's length on odometry                     -> D (-> DONE on the last row)
    D_TURN_1          turn 90° towards the next row                            -> E
    E_CROSS           drive until the robot is d_r across from the row it left: the sideways
                      shift of the turns and of C is in the odometry and counts -> F
    F_TURN_2          turn 90° to face the next row (fused IMU heading)        -> G
    G_REENTER         row following enters the row; done once the row has been seen on
                      several frames and the robot is inside the row            -> DONE

Headings are fused (odometry + IMU); the current row's direction and a point on its centre
line, estimated from the TSM line during row following, define a row frame in which every
target is set: the heading correction at A (the paper's proposed fix) is to steer every
later state against that row frame, not against the robot's heading at A. Every state has a
timeout and a named failure; a failure ends in FAILED with its cause, never a loop.
"""

from __future__ import annotations

import math

from navigator.behaviour.switch.commands import hold_line_command
from navigator.behaviour.switch.legs import ExitLeg, ReentryLeg, TurnLeg
from navigator.behaviour.switch.plan import RowSwitchConfig, SwitchInput, SwitchNeeds, SwitchOutput, SwitchPlan
from navigator.behaviour.switch.row_end import RowEnd
from navigator.core.geometry import Line2D
from navigator.core.messages import RowSwitchState
from navigator.robot.protocols import Pose2D, VelocityCommand, wrap_angle

S = RowSwitchState
SHORT_END_STATES = (S.A_EOR_DETECTED, S.B_EXIT_ROW)  # the row's end still ahead: a short end is told now


class RowSwitcher:
    """One row switch (or the last row's exit). ``needs`` says what the next step's input
    should carry; the caller computes it from the camera frame."""

    def __init__(self, plan: SwitchPlan, config: RowSwitchConfig | None = None) -> None:
        if plan.side not in ("left", "right"):
            raise ValueError("side must be 'left' or 'right'")
        self.plan = plan
        config = self.config = config or RowSwitchConfig()
        self.sign = 1.0 if plan.side == "left" else -1.0
        self.state = S.A_EOR_DETECTED
        self.state_time = 0.0
        self.d_r: float | None = None
        self.reentry_point: tuple[float, float] | None = None
        self.last_similarity: float | None = None
        self.failure: str | None = None
        self.transitions: list[tuple[RowSwitchState, Pose2D]] = []
        self.leg_start: Pose2D | None = None
        self.row_line = plan.row_line
        self.row_end = RowEnd(plan, config)
        self.exit_leg, self.turn_leg, self.reentry_leg = ExitLeg(self), TurnLeg(self), ReentryLeg(self)
        self._short_end_noted = False
        self._handlers = {
            S.A_EOR_DETECTED: self.exit_leg.find_reentry,
            S.B_EXIT_ROW: self.exit_leg.exit_row,
            S.C_ENTER_HEADLAND: self.exit_leg.enter_headland,
            S.D_TURN_1: self.turn_leg.turn_1,
            S.E_CROSS: self.turn_leg.cross,
            S.F_TURN_2: self.turn_leg.turn_2,
            S.G_REENTER: self.reentry_leg.reenter,
        }

    # -- row frame -------------------------------------------------------------------------
    def along(self, p: Pose2D) -> float:
        return self.row_line.along(p)

    def lateral(self, p: Pose2D) -> float:
        """Signed distance left of the current row's centre line."""
        return self.row_line.lateral(p)

    @property
    def target_line(self) -> Line2D | None:
        """The next row's line, in its direction of travel: the current row's reversed, d_r across."""
        if self.d_r is None:
            return None
        return self.row_line.shifted(self.sign * self.d_r).reversed()

    @property
    def eor_along(self) -> float:
        """Where the row ends, as the switch drives it (``RowEnd``)."""
        return self.row_end.along

    @property
    def exit_along(self) -> float:
        return self.row_end.exit_along

    @property
    def unchecked_margin(self) -> float:
        return self.row_end.unchecked_margin

    def refine_eor(self, eor_along: float) -> None:
        """A closer look at the row's end while it is still in view (A, B before the drop):
        the EOR line's ground distance is more precise the nearer it is."""
        if self.state in SHORT_END_STATES and self.exit_leg.drop_along is None:
            self.row_end.refined = float(eor_along)

    @property
    def needs(self) -> SwitchNeeds:
        s = self.state
        if s is S.A_EOR_DETECTED:
            return SwitchNeeds(frame=True, steer=True, reentry=True, row_end=True)
        if s is S.B_EXIT_ROW:
            looking = self.exit_leg.drop_along is None and self.plan.reference
            return SwitchNeeds(frame=looking, steer=True, similarity=looking, row_end=True)
        if s is S.G_REENTER:
            return SwitchNeeds(frame=True, steer=True, next_row=True)
        return SwitchNeeds()

    @property
    def active(self) -> bool:
        return self.state not in (S.DONE, S.FAILED)

    @property
    def failed(self) -> bool:
        return self.state is S.FAILED

    # -- control helpers -------------------------------------------------------------------
    def hold_line(self, pose: Pose2D, heading: float, lateral_target: float, v: float) -> VelocityCommand:
        """Drive along a line of the row frame (direction ``heading``, lateral position
        ``lateral_target``), steering against heading and lateral error."""
        c = self.config
        forward = math.cos(wrap_angle(heading - self.plan.row_heading))  # +1 along the row, -1 against it
        lat_err = (self.lateral(pose) - lateral_target) * forward
        return hold_line_command(pose, heading, lat_err, v, c.heading_gain, c.lateral_gain)

    def ramp(self, v: float, remaining: float) -> float:
        """Speed that comes to rest at the end of a leg (so the turn after it starts still)."""
        return min(v, max(0.03, math.sqrt(2 * self.config.stop_decel * max(0.0, remaining))))

    def hold_heading(self, pose: Pose2D, heading: float, v: float) -> VelocityCommand:
        err = wrap_angle(heading - pose.yaw)
        return VelocityCommand(v, max(-0.5, min(0.5, self.config.heading_gain * err)))

    def follow_or_hold(self, inp: SwitchInput, v: float) -> VelocityCommand:
        """Follow the row in view where the follower tracks it, else its remembered stretch (a
        bending row), else hold the row's line."""
        if inp.steer is not None and inp.row_found:
            return VelocityCommand(v, inp.steer)
        if inp.remembered is not None:
            return VelocityCommand(v, inp.remembered)
        return self.hold_line(inp.pose, self.plan.row_heading, 0.0, v)

    def enter(self, state: RowSwitchState, pose: Pose2D) -> None:
        """Go to ``state`` now, at ``pose`` (the start of its leg)."""
        self.transitions.append((self.state, pose))
        self.state = state
        self.state_time = 0.0
        self.leg_start = pose

    def resume_at(self, state: RowSwitchState, pose: Pose2D) -> None:
        """Go on from ``state`` with the robot at ``pose`` (where an operator left it): each leg's
        odometry is set so that it ends where it would have. On the row just left (B, C, D) the
        operator put the robot on the row: the row's line goes through it (the odometry may not
        have seen what moved the robot off it, a slope's sideslip)."""
        self.enter(state, pose)
        if state in (S.B_EXIT_ROW, S.C_ENTER_HEADLAND, S.D_TURN_1):
            self.row_line = self.row_line.shifted(self.lateral(pose))
        a = self.along(pose)
        if state is S.B_EXIT_ROW:  # the row's end by odometry from here
            self.exit_leg.drop_along = min(a, self.row_end.expected_drop_along)
        elif state is S.C_ENTER_HEADLAND:  # the rest of C's length
            c = self.config
            self.leg_start = Pose2D(*self.row_line.at(self.exit_along - c.robot_length - c.clearance), pose.yaw)
        elif state is S.G_REENTER:
            self.reentry_leg.start_along, self.reentry_leg.rows_seen = a, 0

    def fail(self, pose: Pose2D, cause: str) -> SwitchOutput:
        self.failure = cause
        self.transitions.append((self.state, pose))
        self.state = S.FAILED
        return SwitchOutput(VelocityCommand.stop(), self.state, cause, cause)

    # -- the machine -------------------------------------------------------------------------
    def step(self, inp: SwitchInput) -> SwitchOutput:
        if not self.active:
            return SwitchOutput(VelocityCommand.stop(), self.state, None, self.failure)
        c, p = self.config, inp.pose
        self.state_time += inp.dt
        limit = c.timeouts.get(self.state.value)
        if limit is not None and self.state_time > limit:
            return self.fail(p, f"row switch {self.state.value}: timed out after {limit:.0f} s")
        if self.row_end.seen_short and not self._short_end_noted and self.state in SHORT_END_STATES:
            self._short_end_noted = True
            out = self._handlers[self.state](inp)
            short = self.plan.headland_end - self.row_end.seen  # type: ignore[operator]
            note = f"row end seen {short:.2f} m short of where the rows ended on this headland (last plants unseen?)"
            severity = "warning" if short >= c.short_end_warn_m else "notice"
            return SwitchOutput(out.cmd, out.state, out.event, out.failure, f"{note}: on to {c.headland_tolerance:.2f} m of it", severity)
        return self._handlers[self.state](inp)


FIT_HEADING = math.radians(25.0)  # a pose turned less than this from a leg's heading is on that leg


def fit_state(sw: RowSwitcher, pose: Pose2D) -> RowSwitchState | None:
    """The state of the manoeuvre that fits ``pose`` (an operator drove the robot): on the row
    just left, facing along it, before its end (B) or past it (C) or at the turn (D); turned
    across towards the next row (E); on the next row's line facing into it (G, or done inside
    it). None: no state fits."""
    c, along = sw.config, sw.along(pose)
    across = sw.sign * sw.lateral(pose)
    rel = wrap_angle(pose.yaw - sw.plan.row_heading)
    d_r = sw.d_r if sw.d_r is not None else (sw.plan.expected_dr or sw.plan.spacing)
    if abs(rel) < FIT_HEADING and abs(across) < 0.5 * (d_r or 0.6):
        if along < sw.eor_along - c.robot_length / 2:
            return S.B_EXIT_ROW
        return S.C_ENTER_HEADLAND if along < sw.exit_along else S.D_TURN_1
    if abs(wrap_angle(rel - sw.sign * math.pi / 2)) < FIT_HEADING and d_r is not None and sw.d_r is not None:
        return S.E_CROSS if across < d_r * sw.plan.cross_scale else S.F_TURN_2
    if abs(wrap_angle(rel - math.pi)) < FIT_HEADING and d_r is not None and sw.d_r is not None and abs(across - d_r) < 0.5 * d_r:
        return S.G_REENTER
    return None


def planned_path(sw: RowSwitcher, pose: Pose2D) -> list[tuple[float, float]]:
    """The manoeuvre still ahead as a polyline from ``pose`` (odometry frame): out of the row
    to C, across to the next row's line (d_r as E will drive it on odometry) and into it.
    Before d_r is known, the crossing uses the plan's fallback or the row spacing."""
    if not sw.active:
        return []
    S, line = RowSwitchState, sw.row_line
    guess = sw.plan.expected_dr if sw.plan.rows_across > 1 else (sw.plan.fallback_dr or sw.plan.spacing)
    d_r = sw.d_r if sw.d_r is not None else guess
    here = (pose.x, pose.y)
    exit_point = line.at(sw.exit_along)
    if sw.plan.finish:
        return [here, exit_point] if sw.state in (S.A_EOR_DETECTED, S.B_EXIT_ROW, S.C_ENTER_HEADLAND) else [here]
    if d_r is None:
        return [here, exit_point]
    next_line = line.shifted(sw.sign * d_r * sw.plan.cross_scale)
    crossed = next_line.at(sw.exit_along)
    entered = next_line.at(sw.eor_along - sw.config.blind_entry)
    if sw.state in (S.A_EOR_DETECTED, S.B_EXIT_ROW, S.C_ENTER_HEADLAND):
        return [here, exit_point, crossed, entered]
    if sw.state in (S.D_TURN_1, S.E_CROSS):
        return [here, crossed, entered]
    return [here, entered]
