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
from dataclasses import dataclass, field
from enum import Enum

from navigator.core.geometry import Line2D
from navigator.robot.body import HEXMAN
from navigator.robot.protocols import Pose2D, VelocityCommand, wrap_angle


def hold_line_command(
    pose: Pose2D, heading: float, lateral_error: float, v: float, heading_gain: float = 1.5, lateral_gain: float = 1.5
) -> VelocityCommand:
    """Drive along a line in direction ``heading``; ``lateral_error`` is the signed distance of
    the robot left of the line (seen facing ``heading``). Steers against both errors."""
    correction = max(-0.35, min(0.35, lateral_gain * lateral_error))
    err = wrap_angle(heading - correction - pose.yaw)
    return VelocityCommand(v, max(-0.5, min(0.5, heading_gain * err)))


def turn_command(pose: Pose2D, target: float, c: RowSwitchConfig) -> tuple[VelocityCommand, bool]:
    """Turn on the spot towards heading ``target``; True once within the tolerance."""
    err = wrap_angle(target - pose.yaw)
    if abs(err) < math.radians(c.turn_tolerance_deg):
        return VelocityCommand.stop(), True
    w = max(-c.turn_rate, min(c.turn_rate, c.turn_gain * err))
    if abs(w) < c.turn_min_rate:
        w = math.copysign(c.turn_min_rate, err)
    return VelocityCommand(0.0, w), False


class RowSwitchState(str, Enum):
    A_EOR_DETECTED = "A"
    B_EXIT_ROW = "B"
    C_ENTER_HEADLAND = "C"
    D_TURN_1 = "D"
    E_CROSS = "E"
    F_TURN_2 = "F"
    G_REENTER = "G"
    DONE = "done"
    FAILED = "failed"


ACTIVE_STATES = [s for s in RowSwitchState if s not in (RowSwitchState.DONE, RowSwitchState.FAILED)]


@dataclass(frozen=True)
class RowSwitchConfig:
    robot_length: float = HEXMAN.length  # L_R (the navigator sets its robot's)
    clearance: float = 0.5  # m beyond L_R in C: turning on the spot then keeps the wheels off the last plants
    exit_speed: float = 0.2  # A -> B -> C
    cross_speed: float = 0.2  # D -> E
    reentry_speed: float = 0.2  # F -> G
    similarity_threshold: float = 0.15  # B: the score below which the reference ground has left the view
    similarity_min_progress: float = 0.9  # a drop before this share of the expected distance is not believed
    similarity_max_extra: float = 0.3  # m past the expected drop point without a drop: odometry takes over
    turn_rate: float = 0.6  # rad/s at most in D and F
    turn_gain: float = 2.0  # rad/s per rad of heading error
    turn_min_rate: float = 0.05  # rad/s: keeps the last degree moving
    turn_tolerance_deg: float = 0.4
    stop_decel: float = 0.4  # m/s² the straight legs that end in a stop slow down with
    heading_gain: float = 1.5  # straight legs: rad/s per rad of heading error
    lateral_gain: float = 1.5  # straight legs along the row frame: rad of heading per m of lateral error
    reentry_frames: int = 6  # A: frames to look for R before using the fallback d_r
    dr_range: tuple[float, float] = (0.25, 1.6)  # plausible d_r, m
    dr_spacing_tolerance: float = 0.3  # a d_r this share off the row spacing seen in the rows is not the next row
    # m: a row end seen this much short of where the earlier rows ended on its headland is its last
    # plants unseen, not a shorter row (one missing last seed, 0.16-0.2 m, is believed)
    headland_tolerance: float = 0.2
    row_frames: int = 3  # G: frames in a row with the row found
    inside: float = 0.3  # G: m inside the row (past the EOR line) to count as entered
    reentry_search: float = 3.0  # G: m driven without finding the row before giving up
    blind_entry: float = 1.0  # G: m inside the field without a row in view after which row following takes over
    timeouts: dict[str, float] = field(default_factory=lambda: {"A": 6.0, "B": 30.0, "C": 15.0, "D": 15.0, "E": 25.0, "F": 15.0, "G": 30.0})


@dataclass(frozen=True)
class SwitchPlan:
    """What the field behaviour knows when the EOR is confirmed (state A)."""

    side: str  # "left" or "right": the turn towards the next row
    row_heading: float  # odometry-frame direction of travel along the current row, rad
    origin: tuple[float, float]  # a point on the current row's centre line, odometry frame
    eor_along: float  # along-row coordinate (from origin) of the row's end
    bottom_view: float  # m from the robot centre to the ground at the image's bottom edge
    finish: bool = False  # last row: exit into the headland and stop
    fallback_dr: float | None = None  # d_r when no re-entry point is found (e.g. previous rows')
    reference: bool = True  # a reference image of the row's end was saved (B watches the similarity drop)
    spacing: float | None = None  # row spacing seen from inside the rows: a d_r far from it is the row beyond a gap
    cross_scale: float = 1.0  # E drives d_r * this on odometry: the wheels' slip on the headland, learnt from earlier switches
    rows_across: int = 1  # the next sown row lies this many spacings across (more beyond a tramline's unsown rows)
    headland_end: float | None = None  # along-row coordinate where the nearest earlier row on this headland ended (None: none yet)

    @property
    def expected_dr(self) -> float | None:
        """The distance to the next row the rows beside this one suggest (None: spacing unknown)."""
        return None if self.spacing is None else self.rows_across * self.spacing

    @property
    def row_line(self) -> Line2D:
        """The current row's centre line, in the direction of travel (odometry frame)."""
        return Line2D(self.row_heading, self.origin)


@dataclass(frozen=True)
class SwitchInput:
    dt: float  # seconds of automation time since the last step
    pose: Pose2D  # odometry position with the fused heading
    row_found: bool = False  # this step's frame shows the row ahead (TSM)
    steer: float | None = None  # ω the row follower proposes, when it tracks a row
    reentry: tuple[float, float] | None = None  # R of this frame in the odometry frame (state A)
    similarity: float | None = None  # this frame's score against the reference (state B)


@dataclass(frozen=True)
class SwitchOutput:
    cmd: VelocityCommand
    state: RowSwitchState
    event: str | None = None
    failure: str | None = None
    warning: str | None = None  # for the operator to look at, in words (the camera missed the row's last plants)


class RowSwitcher:
    """One row switch (or the last row's exit). ``needs`` says what the next step's input
    should carry; the caller computes it from the camera frame."""

    def __init__(self, plan: SwitchPlan, config: RowSwitchConfig = RowSwitchConfig()) -> None:
        if plan.side not in ("left", "right"):
            raise ValueError("side must be 'left' or 'right'")
        self.plan = plan
        self.config = config
        self.sign = 1.0 if plan.side == "left" else -1.0
        self.state = RowSwitchState.A_EOR_DETECTED
        self.state_time = 0.0
        self.d_r: float | None = None
        self.reentry_point: tuple[float, float] | None = None
        self.last_similarity: float | None = None
        self.failure: str | None = None
        self.transitions: list[tuple[RowSwitchState, Pose2D]] = []
        self._a_frames = 0
        self._drop_along: float | None = None
        self._leg_start: Pose2D | None = None
        self._start_along: float | None = None
        self._rows_seen = 0
        self._g_start_along: float | None = None
        self._eor_refined: float | None = None
        self._short_end_noted = False
        self.row_line = plan.row_line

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
    def unchecked_margin(self) -> float:
        """How much further than the end seen B drives when no row has ended on this headland
        yet (the first row to end on each): its end cannot be checked against the headland line,
        so the error that check would allow is given to the headland, not to the last plants."""
        return self.config.headland_tolerance if self.plan.headland_end is None else 0.0

    @property
    def exit_along(self) -> float:
        """Where (along the row) C ends: the robot's front at the EOR (plus the margin of an
        unchecked end) or at the headland line where that lies further, then its length and the
        clearance."""
        c = self.config
        front = self.eor_along + self.unchecked_margin
        if self.plan.headland_end is not None:
            front = max(front, self.plan.headland_end)
        return front - c.robot_length / 2 + c.robot_length + c.clearance

    @property
    def eor_seen(self) -> float:
        """The row's end as the camera saw it: the confirmed EOR, or its closer looks."""
        return self.plan.eor_along if self._eor_refined is None else self._eor_refined

    @property
    def eor_floor(self) -> float | None:
        """The earliest the row may end: rows end on a common headland line, so an end seen well
        short of where the earlier row on this headland ended is the camera missing the last
        plants (small, or lost among weeds), and turning there would run over them."""
        end = self.plan.headland_end
        return None if end is None else end - self.config.headland_tolerance

    @property
    def eor_along(self) -> float:
        floor = self.eor_floor
        return self.eor_seen if floor is None else max(self.eor_seen, floor)

    @property
    def end_seen_short(self) -> bool:
        floor = self.eor_floor
        return floor is not None and self.eor_seen < floor

    def refine_eor(self, eor_along: float) -> None:
        """A closer look at the row's end while it is still in view (A, B before the drop):
        the EOR line's ground distance is more precise the nearer it is."""
        if self.state in (RowSwitchState.A_EOR_DETECTED, RowSwitchState.B_EXIT_ROW) and self._drop_along is None:
            self._eor_refined = float(eor_along)

    def front_past_headland(self, along: float) -> bool:
        """Whether the robot's front (its centre at ``along``) has reached the headland line. A row
        that really ends short of it (its first seeds missing) is left there, but the turns that
        follow are made on the next row's line, and that row may reach the headland line: so the
        turns clear the line, not only this row's end."""
        end = self.plan.headland_end
        return end is None or along + self.config.robot_length / 2 >= end

    @property
    def expected_drop_along(self) -> float:
        """Where the robot centre is when the EOR leaves the bottom of the image."""
        return self.eor_along - self.plan.bottom_view

    @property
    def needs(self) -> set[str]:
        s = self.state
        if s is RowSwitchState.A_EOR_DETECTED:
            return {"frame", "reentry"}
        if s is RowSwitchState.B_EXIT_ROW:
            return {"frame", "similarity"} if self._drop_along is None and self.plan.reference else set()
        if s is RowSwitchState.G_REENTER:
            return {"frame"}
        return set()

    @property
    def active(self) -> bool:
        return self.state not in (RowSwitchState.DONE, RowSwitchState.FAILED)

    # -- control helpers -------------------------------------------------------------------
    def _hold_line(self, pose: Pose2D, heading: float, lateral_target: float, v: float) -> VelocityCommand:
        """Drive along a line of the row frame (direction ``heading``, lateral position
        ``lateral_target``), steering against heading and lateral error."""
        c = self.config
        forward = math.cos(wrap_angle(heading - self.plan.row_heading))  # +1 along the row, -1 against it
        lat_err = (self.lateral(pose) - lateral_target) * forward
        return hold_line_command(pose, heading, lat_err, v, c.heading_gain, c.lateral_gain)

    def _ramp(self, v: float, remaining: float) -> float:
        """Speed that comes to rest at the end of a leg (so the turn after it starts still)."""
        return min(v, max(0.03, math.sqrt(2 * self.config.stop_decel * max(0.0, remaining))))

    def _hold_heading(self, pose: Pose2D, heading: float, v: float) -> VelocityCommand:
        err = wrap_angle(heading - pose.yaw)
        return VelocityCommand(v, max(-0.5, min(0.5, self.config.heading_gain * err)))

    def enter(self, state: RowSwitchState, pose: Pose2D) -> None:
        """Go to ``state`` now, at ``pose`` (the start of its leg)."""
        self.transitions.append((self.state, pose))
        self.state = state
        self.state_time = 0.0
        self._leg_start = pose

    def _fail(self, pose: Pose2D, cause: str) -> SwitchOutput:
        self.failure = cause
        self.transitions.append((self.state, pose))
        self.state = RowSwitchState.FAILED
        return SwitchOutput(VelocityCommand.stop(), self.state, cause, cause)

    # -- the machine -------------------------------------------------------------------------
    def step(self, inp: SwitchInput) -> SwitchOutput:
        if not self.active:
            return SwitchOutput(VelocityCommand.stop(), self.state, None, self.failure)
        c, p = self.config, inp.pose
        self.state_time += inp.dt
        limit = c.timeouts.get(self.state.value)
        if limit is not None and self.state_time > limit:
            return self._fail(p, f"row switch {self.state.value}: timed out after {limit:.0f} s")
        if self.end_seen_short and not self._short_end_noted and self.state in (RowSwitchState.A_EOR_DETECTED, RowSwitchState.B_EXIT_ROW):
            self._short_end_noted = True
            out = self._step_state(inp)
            short = self.plan.headland_end - self.eor_seen  # type: ignore[operator]
            note = f"row end seen {short:.2f} m short of where the rows ended on this headland (last plants unseen?)"
            return SwitchOutput(out.cmd, out.state, out.event, out.failure, f"{note}: on to {c.headland_tolerance:.2f} m of it")
        return self._step_state(inp)

    def _step_state(self, inp: SwitchInput) -> SwitchOutput:
        handlers = {
            RowSwitchState.A_EOR_DETECTED: self._find_reentry,
            RowSwitchState.B_EXIT_ROW: self._exit_row,
            RowSwitchState.C_ENTER_HEADLAND: self._enter_headland,
            RowSwitchState.D_TURN_1: self._turn_1,
            RowSwitchState.E_CROSS: self._cross,
            RowSwitchState.F_TURN_2: self._turn_2,
            RowSwitchState.G_REENTER: self._reenter,
        }
        return handlers[self.state](inp)

    def _follow_or_hold(self, inp: SwitchInput, v: float) -> VelocityCommand:
        if inp.steer is not None and inp.row_found:
            return VelocityCommand(v, inp.steer)
        return self._hold_line(inp.pose, self.plan.row_heading, 0.0, v)

    def _find_reentry(self, inp: SwitchInput) -> SwitchOutput:
        c, p = self.config, inp.pose
        if self._start_along is None:
            self._start_along = self.along(p)
        if self.plan.finish:
            self.enter(RowSwitchState.B_EXIT_ROW, p)
            return SwitchOutput(self._follow_or_hold(inp, c.exit_speed), self.state, "last row: leaving it for the headland")
        event = None
        if inp.reentry is not None:
            self._a_frames += 1
            d_r = self.sign * self.row_line.lateral(inp.reentry)
            spacing, expected, k = self.plan.spacing, self.plan.expected_dr, self.plan.rows_across
            if not c.dr_range[0] <= d_r <= c.dr_range[1] * k:
                event = f"re-entry point rejected: d_r {d_r:.2f} m out of range"
            elif expected is not None and abs(d_r - expected) > c.dr_spacing_tolerance * spacing:
                # the next row's end lies in a gap: R was found on the row beyond it (or on weeds)
                apart = f"the rows are {spacing:.2f} m apart" + (f", the next sown row {k} rows across" if k > 1 else "")
                event = f"re-entry point rejected: d_r {d_r:.2f} m, {apart}"
            else:
                self.d_r, self.reentry_point = d_r, inp.reentry
                event = f"re-entry point found: d_r {d_r:.2f} m"
        else:
            self._a_frames += 1
        if self.d_r is None and self._a_frames >= c.reentry_frames:
            if self.plan.rows_across > 1 and self.plan.expected_dr is not None:
                self.d_r = self.plan.expected_dr
                event = f"re-entry point not found: d_r {self.d_r:.2f} m, {self.plan.rows_across} row spacings across an unsown row"
            elif self.plan.fallback_dr is not None:
                self.d_r = self.plan.fallback_dr
                event = f"re-entry point not found: d_r {self.d_r:.2f} m from earlier rows"
            elif self.plan.spacing is not None:
                self.d_r = self.plan.spacing
                event = f"re-entry point not found: d_r {self.d_r:.2f} m, the row spacing seen in the row"
            else:
                return self._fail(p, "re-entry failed: no next row in view")
        if self.d_r is not None:
            self.enter(RowSwitchState.B_EXIT_ROW, p)
        return SwitchOutput(self._follow_or_hold(inp, c.exit_speed), self.state, event)

    def _exit_row(self, inp: SwitchInput) -> SwitchOutput:
        c, p = self.config, inp.pose
        a = self.along(p)
        event = None
        if self._drop_along is None:
            start = self._start_along if self._start_along is not None else a
            expected = max(0.05, self.expected_drop_along - start)
            progress = (a - start) / expected
            if inp.similarity is not None and self.plan.reference:
                self.last_similarity = inp.similarity
                if inp.similarity < c.similarity_threshold and progress >= c.similarity_min_progress:
                    self._drop_along = a
                    event = f"reference left the view (similarity {inp.similarity:.2f})"
            if self._drop_along is None and not self.plan.reference and a >= self.expected_drop_along:
                self._drop_along = a
                event = "no reference image of the row's end: end of row by odometry"
            if self._drop_along is None and a > self.expected_drop_along + c.similarity_max_extra:
                self._drop_along = a
                event = "similarity did not drop: end of row by odometry"
        front_at_end = (
            self._drop_along is not None and a >= self._drop_along + self.plan.bottom_view - c.robot_length / 2 + self.unchecked_margin
        )
        if front_at_end and self.front_past_headland(a):
            self.enter(RowSwitchState.C_ENTER_HEADLAND, p)
            return SwitchOutput(self._hold_line(p, self.plan.row_heading, 0.0, c.exit_speed), self.state, event or "at the end of the row")
        return SwitchOutput(self._follow_or_hold(inp, c.exit_speed), self.state, event)

    def _enter_headland(self, inp: SwitchInput) -> SwitchOutput:
        c, p = self.config, inp.pose
        assert self._leg_start is not None
        remaining = c.robot_length + c.clearance - (self.along(p) - self.along(self._leg_start))
        if remaining <= 0:
            if self.plan.finish:
                self.enter(RowSwitchState.DONE, p)
                return SwitchOutput(VelocityCommand.stop(), self.state, "field complete")
            self.enter(RowSwitchState.D_TURN_1, p)
            return SwitchOutput(VelocityCommand.stop(), self.state, "in the headland")
        v = c.exit_speed if self.plan.finish else self._ramp(c.exit_speed, remaining)
        return SwitchOutput(self._hold_line(p, self.plan.row_heading, 0.0, v), self.state)

    def _turn_1(self, inp: SwitchInput) -> SwitchOutput:
        target = wrap_angle(self.plan.row_heading + self.sign * math.pi / 2)
        cmd, done = turn_command(inp.pose, target, self.config)
        if done:
            self.enter(RowSwitchState.E_CROSS, inp.pose)
            shift = self.sign * self.lateral(inp.pose)
            return SwitchOutput(cmd, self.state, f"turned 90° {self.plan.side}; shift {shift * 100:+.0f} cm")
        return SwitchOutput(cmd, self.state)

    def _cross(self, inp: SwitchInput) -> SwitchOutput:
        c, p = self.config, inp.pose
        assert self.d_r is not None and self._leg_start is not None
        across = self.sign * self.lateral(p)
        target = self.d_r * self.plan.cross_scale
        if across >= target:
            self.enter(RowSwitchState.F_TURN_2, p)
            return SwitchOutput(VelocityCommand.stop(), self.state, f"crossed to the next row ({across:.2f} m)")
        if p.distance_to(self._leg_start) > self.d_r + 1.0:
            return self._fail(p, "row switch E: drove 1 m past d_r without reaching the next row")
        heading = wrap_angle(self.plan.row_heading + self.sign * math.pi / 2)
        return SwitchOutput(self._hold_heading(p, heading, self._ramp(c.cross_speed, target - across)), self.state)

    def _turn_2(self, inp: SwitchInput) -> SwitchOutput:
        target = wrap_angle(self.plan.row_heading + math.pi)
        cmd, done = turn_command(inp.pose, target, self.config)
        if done:
            self.enter(RowSwitchState.G_REENTER, inp.pose)
            self._g_start_along = self.along(inp.pose)
            return SwitchOutput(cmd, self.state, "facing the next row")
        return SwitchOutput(cmd, self.state)

    def _reenter(self, inp: SwitchInput) -> SwitchOutput:
        c, p = self.config, inp.pose
        assert self.d_r is not None
        self._rows_seen = self._rows_seen + 1 if inp.row_found else 0
        a = self.along(p)
        if self._rows_seen >= c.row_frames and a <= self.eor_along - c.inside:
            self.enter(RowSwitchState.DONE, p)
            return SwitchOutput(VelocityCommand(c.reentry_speed, inp.steer or 0.0), self.state, "entered the next row")
        start = self._g_start_along if self._g_start_along is not None else a
        if self._rows_seen == 0 and a <= self.eor_along - c.blind_entry:
            # a metre into the field and still no row: a gap at its start, as far as we know;
            # row following goes on along the line the switch aimed at
            self.enter(RowSwitchState.DONE, p)
            return SwitchOutput(
                VelocityCommand(c.reentry_speed * 0.75, 0.0), self.state, "entered the next row on odometry: no row in view yet (a gap?)"
            )
        if start - a > c.reentry_search and self._rows_seen == 0:
            return self._fail(p, "re-entry failed: no row in view")
        if inp.steer is not None and inp.row_found:
            return SwitchOutput(VelocityCommand(c.reentry_speed, inp.steer), self.state)
        heading = wrap_angle(self.plan.row_heading + math.pi)
        return SwitchOutput(self._hold_line(p, heading, self.sign * self.d_r, c.reentry_speed * 0.75), self.state)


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
