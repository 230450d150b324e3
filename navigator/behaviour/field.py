"""The field-scale automation: row following and row switching alternate until the last row.

Per step it takes the fused pose and, when it asked for one, the camera frame with its
detection; it returns the velocity command and what it wants next. ``FieldNavigator`` only
arbitrates between small collaborators, each with one job:

- ``RowLineEstimate`` (``row_line``): where the row being followed lies on the ground, and
  which rows in view may be taken for it;
- ``EorVote`` (``eor_vote``): an end of row is believed only when it persists over several
  frames at one place on the ground and agrees with the known row length (else: a gap);
- ``TurnVote`` and ``RowsBeside`` (``votes``): O_F's turning direction over the first row,
  the last row, and the rows beside the rows followed (the spacing);
- ``GapWatch`` (``gaps``): how far to drive on along the row line with no row in view;
- ``SwitchSupervisor`` (``switch_supervisor``): plans and feeds each row switch (the A..G
  machine of ``row_switching``) and learns from it.

What needs the image is asked of the frame's ``Detection`` and handed on as numbers. A
user-given direction and row count override O_F's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

import numpy as np

from navigator.behaviour.eor_vote import EorVote
from navigator.behaviour.gaps import GapWatch
from navigator.behaviour.row_line import RowLineEstimate, RowPrior, offset_from_line
from navigator.behaviour.row_switching import RowSwitchConfig, RowSwitcher, RowSwitchState, SwitchInput, SwitchPlan, hold_line_command
from navigator.behaviour.switch_supervisor import SwitchSupervisor
from navigator.behaviour.views import GroundView, RowView, on_expected_line, tsm_or_tracked
from navigator.behaviour.votes import RowsBeside, TurnVote, last_row_evidence, opposite
from navigator.control.row_following import RowFollower, RowFollowingConfig
from navigator.events import Event, Failure, FieldComplete, OperatorWarning, RowDone
from navigator.geometry import CameraIntrinsics, CameraMount, Line2D
from navigator.messages import Behaviour
from navigator.perception.orientation import OrientationConfig
from navigator.perception.pipeline import Detection
from navigator.robot.protocols import CameraFrame, Pose2D, VelocityCommand

__all__ = ["FieldNavigationConfig", "FieldNavigator", "FieldOutput", "FieldStatus", "Outcome", "RowPrior", "RowView", "opposite"]


class Similarity(Protocol):
    def set_reference(self, rgb: np.ndarray, eor_y: float | None = None) -> int: ...

    def score(self, rgb: np.ndarray): ...  # -> object with .score


@dataclass(frozen=True)
class FieldNavigationConfig:
    follow: RowFollowingConfig = field(default_factory=RowFollowingConfig)
    switch: RowSwitchConfig = field(default_factory=RowSwitchConfig)
    initial_turn: str = "auto"  # "auto" (O_F), "left" or "right"
    rows: int | None = None  # rows to cover; None: stop at the row O_F marks as the last
    eor_trigger: float = 2.8  # m from the robot centre to the EOR at which the switch starts
    eor_window: int = 8  # frames in the EOR vote
    eor_confirm: int = 5  # of which this many must agree
    eor_tolerance: float = 0.3  # m: agreeing EOR estimates lie this close to their median
    gap_margin: float = 0.15  # an EOR short of the known row length by more than this share is doubted
    doubt_speed: float = 0.15
    doubt_travel: float = 1.0  # m a doubted EOR must hold over before it is believed
    vote_min_frames: int = 5
    vote_share: float = 0.25  # last row: share of its frames that must see the field edge on the turn side (middle rows: none do)
    beyond_last_share: float = 0.2  # last row: a row beside it on the edge side with this share of the other side's is reported
    first_vote_share: float = 0.02  # first row: share of its frames that must name the turn (and the other side 4x fewer)
    reentry_gate: float = 0.4  # G: a row further than this share of d_r from the next row's line is not the next row
    gap_travel: float = 3.0  # m driven along the row line with no row in view (a gap) before the row counts as lost (first row)
    beyond_min: float = 0.01  # first row: an EOR with at least this share of row pixels beyond it...
    beyond_ratio: float = 0.3  # ...and this much of the density below it is a gap, not the row's end
    neighbour_range: tuple[float, float] = (0.3, 1.6)  # m: a parallel row this far beside the line in a gap is a neighbour
    row_gate: float = 0.12  # m: only a row this close to the row line being followed is that row (not a neighbour)
    row_heading_gate_deg: float = 12.0  # a row line turned further than this from the row's direction is not the row
    row_prior_heading_gate_deg: float = 5.0  # the same while the row's direction is the last row's (a new row)
    start_gate: float = 0.15  # m: at the start the first row lies this close to the robot's centre line
    start_heading_gate_deg: float = 10.0  # and is turned at most this much from the robot's heading
    row_prior_frames: int = 10  # frames of a new row after which its own line replaces the one the switch aimed at
    row_estimate_frames: int = 30  # frames in the running estimate of the row's direction
    orientation: OrientationConfig = field(default_factory=OrientationConfig)  # O_F around a row TSM did not choose


class Outcome(str, Enum):
    DONE = "done"
    FAILED = "failed"


@dataclass
class FieldStatus:
    """What the automation reports each step (the navigator folds it into its state)."""

    behaviour: Behaviour = Behaviour.ROW_FOLLOWING
    fsm_state: str | None = None
    row_index: int = 0
    rows_done: int = 0
    direction: str | None = None  # the next turn
    direction_source: str | None = None  # "O_F" or "user"
    eor_distance: float | None = None
    eor_doubted: bool = False
    d_r: float | None = None
    reentry_px: tuple[float, float] | None = None
    similarity: float | None = None
    follow_status: str | None = None
    votes: dict[str, int] = field(default_factory=dict)
    row_length: float | None = None
    view: RowView | None = None  # this step's trusted row (None: no frame or no row)
    lateral_m: float | None = None  # camera-based cross-track estimate: robot left of the row positive
    heading_error_deg: float | None = None


@dataclass(frozen=True)
class FieldOutput:
    cmd: VelocityCommand
    needs_frame: bool
    events: list[Event]
    rows_done: int = 0  # rows covered so far in this run
    outcome: Outcome | None = None  # None while running
    failure: str | None = None  # why it failed

    @property
    def warning(self) -> str | None:
        """This step's latest warning for the operator."""
        warnings = [e.text for e in self.events if isinstance(e, OperatorWarning)]
        return warnings[-1] if warnings else None


class FieldNavigator:
    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        mount: CameraMount,
        config: FieldNavigationConfig = FieldNavigationConfig(),
        similarity: Similarity | None = None,
    ) -> None:
        if config.initial_turn not in ("auto", "left", "right"):
            raise ValueError("initial_turn must be auto, left or right")
        c = self.config = config
        self.ground = GroundView(intrinsics, mount)
        if similarity is None:
            from navigator.perception.similarity import SiftSimilarity

            similarity = SiftSimilarity()
        self.similarity = similarity
        self.follower = RowFollower(c.follow)
        self.status = FieldStatus()
        self.switching = SwitchSupervisor(c.switch, c.reentry_gate, c.row_prior_heading_gate_deg)
        self.row_line = RowLineEstimate(c.row_estimate_frames, c.row_prior_frames, c.row_gate, c.row_heading_gate_deg)
        self.eor = EorVote(c.eor_window, c.eor_confirm, c.eor_tolerance, c.gap_margin, c.doubt_travel)
        self.gap = GapWatch(c.gap_travel)
        self.beside = RowsBeside()
        self.turn_vote = self._new_turn_vote()
        self.outcome: Outcome | None = None
        self.failure: str | None = None
        self.first_side: str | None = None if c.initial_turn == "auto" else c.initial_turn
        if self.first_side:
            self.status.direction, self.status.direction_source = self.first_side, "user"
        self.row_start: tuple[float, float] | None = None
        self.row_length: float | None = None
        self.bottom_view = self.ground.bottom_view()
        self._gate_reported = False  # this row's "not taken" told once

    # -- the parts, for callers that look in ---------------------------------------------------
    @property
    def switcher(self) -> RowSwitcher | None:
        return self.switching.switcher

    @property
    def switches(self) -> list[RowSwitcher]:
        return self.switching.switches

    @property
    def row_spacing(self) -> float | None:
        """The row spacing seen beside the rows followed so far (m), or None."""
        return self.beside.spacing

    def planned_path(self, pose: Pose2D) -> list[tuple[float, float]]:
        """The switch's manoeuvre still ahead (odometry frame); empty while following a row."""
        sw = self.switcher
        return sw.planned_path(pose) if sw is not None else []

    def side_for_row(self, row_index: int) -> str | None:
        if self.first_side is None:
            return None
        return self.first_side if row_index % 2 == 0 else opposite(self.first_side)

    # -- per-row bookkeeping ---------------------------------------------------------------
    def _new_turn_vote(self) -> TurnVote:
        c = self.config
        return TurnVote(c.vote_min_frames, c.first_vote_share, c.vote_share)

    def start_row(self, prior: RowPrior | None, start: tuple[float, float] | None = None) -> None:
        """A new row begins (at ``start``, where the last one ended), expected on ``prior``."""
        self.row_line.restart(prior)
        self.eor.reset()
        self.turn_vote = self._new_turn_vote()
        self.beside.new_row()
        self.gap.reset()
        self.gap.new_frame()
        self._gate_reported = False
        self.follower.reset()
        if start is not None:
            self.row_start = start

    def on_resume(self, pose: Pose2D | None = None) -> None:
        """After a takeover the robot may have moved: row following picks the row up afresh
        (the row line is where the operator left the robot, as at a start) and the EOR vote
        starts over; a manoeuvre continues from its state."""
        if pose is not None and not self.switching.active:
            c = self.config
            self.row_line.restart_at(RowPrior(pose.yaw, (pose.x, pose.y), c.start_gate, c.start_heading_gate_deg))
        self.follower.reset()
        self.eor.reset()
        self.gap.reset()

    def _along(self, p: Pose2D, heading: float) -> float:
        if self.row_start is None:
            return 0.0
        return Line2D(heading, self.row_start).along(p)

    # -- the step ----------------------------------------------------------------------------
    def step(self, dt: float, pose: Pose2D, frame: CameraFrame | None, det: Detection | None) -> FieldOutput:
        if self.outcome is not None:
            return self._output(VelocityCommand.stop(), False, [])
        if self.switching.active:
            return self._step_switching(dt, pose, frame, det, [])
        return self._step_following(dt, pose, frame, det)

    def _output(self, cmd: VelocityCommand, needs_frame: bool, events: list[Event]) -> FieldOutput:
        return FieldOutput(cmd, needs_frame, events, self.status.rows_done, self.outcome, self.failure)

    def _gate(self, pose: Pose2D, view: RowView | None, line: Line2D | None, events: list[Event]) -> RowView | None:
        """The view if it lies on the row line being followed (across and in direction), else None."""
        if view is None or line is None:
            return view
        off = offset_from_line(pose, line, self.ground.row_pose(view))
        gate_m, gate_rad = self.row_line.gate()
        if off.across is not None and (abs(off.across) > gate_m or abs(off.turned) > gate_rad):
            lo, hi = self.config.neighbour_range
            if abs(off.turned) <= gate_rad and lo <= abs(off.across) <= hi:
                self.gap.saw_neighbour()
            # entering a row or across a gap only the row on the line may be picked up, not a
            # neighbour, nor a line slanted across the rows (TSM pivoting on a gap's edge)
            if not self.gap.open and not self._gate_reported:
                deg = math.degrees(off.turned)
                events.append(Event(f"the row in view is {off.across:+.2f} m, {deg:+.0f} deg off the row line: not taken (a neighbour?)"))
                self._gate_reported = True
            return None
        return view

    def _observe(self, pose: Pose2D, frame: CameraFrame | None, det: Detection | None, view: RowView) -> None:
        """A frame with the row: the row line's sample, the rows beside it, O_F's vote around it."""
        st = self.status
        seen = self.ground.row_pose(view)
        if seen is not None:
            st.lateral_m, st.heading_error_deg = seen.lateral_offset, math.degrees(seen.heading_error)
            self.row_line.observe(pose, seen)
        if det is None:
            return
        if det.mask is not None and view.mask_line is not None and view.source == "tsm":
            hist = det.lateral_histogram(view.mask_line, self.ground.k, self.ground.mount)
            if hist is not None:
                self.beside.add(hist)
        turn = None
        if view.source == "tsm":
            turn = det.turn.turn
        elif det.mask is not None and view.mask_line is not None:  # O_F around a neighbour says nothing
            turn = det.turn_around(view.mask_line, self.config.orientation, frame.rgb if frame is not None else None).turn
        if turn is not None:
            self.turn_vote.add(turn)

    def _rows_resume(self, det: Detection | None, view: RowView) -> bool:
        """Do rows go on beyond this frame's EOR line (a gap across several rows, not a headland)?"""
        if det is None or det.mask is None or view.eor_y is None:
            return False
        above, below = det.rows_beyond(view.eor_y)
        return above > self.config.beyond_min and above > self.config.beyond_ratio * below

    def _step_following(self, dt: float, pose: Pose2D, frame: CameraFrame | None, det: Detection | None) -> FieldOutput:
        c, st = self.config, self.status
        st.behaviour, st.fsm_state = Behaviour.ROW_FOLLOWING, None
        events: list[Event] = []
        if self.row_start is None:
            self.row_start = (pose.x, pose.y)
            if st.row_index == 0 and self.row_line.prior is None:
                # the robot is set down at the start of the first row, roughly along it: until the
                # row is seen, a row far to the side of the robot or across its heading is a neighbour
                self.row_line.prior = RowPrior(pose.yaw, (pose.x, pose.y), c.start_gate, c.start_heading_gate_deg)
        prior_line = self.row_line.line()
        self.gap.new_frame()
        view = self._gate(pose, tsm_or_tracked(self.follower, det), prior_line, events)
        if view is None:
            view = self._gate(pose, on_expected_line(self.follower, self.ground, pose, det, prior_line), prior_line, events)
        st.view = view
        st.lateral_m = st.heading_error_deg = None
        if view is not None:
            self._observe(pose, frame, det, view)
        st.votes = dict(self.turn_vote.votes)
        line = self.row_line.line()
        heading = line.heading if line else pose.yaw
        along = self._along(pose, heading)
        # end of row: a vote over recent frames of where on the ground the row ends
        dist = self.ground.eor_distance(view) if view is not None else None
        if dist is not None and self.row_length is None and self._rows_resume(det, view):
            dist = None  # the first row's length is not known to doubt it: the rows beyond say it is a gap
        if det is not None:
            self.eor.add(None if dist is None else along + dist)
        st.eor_distance = dist
        verdict = self.eor.verdict(along, self.row_length)
        events.extend(verdict.events)
        st.eor_doubted = verdict.doubted
        out = self.follower.update(view.line if view is not None else None, dt, c.doubt_speed if verdict.doubted else None)
        st.follow_status = out.status
        if verdict.end is not None and verdict.end - along <= c.eor_trigger:
            return self._start_switch(pose, frame, det, view, verdict.end, heading, line, events)
        if out.status == "tracking":
            gap = self.gap.close(along)
            if gap is not None:
                events.append(Event(f"row found again after {gap:.1f} m"))
            return self._output(out.cmd, True, events)
        if prior_line is not None and out.status == "holding":
            # a frame or two without the row: steer along the row line, not on a stale command
            return self._output(self._hold(pose, prior_line, out.cmd.linear), True, events)
        if prior_line is not None and out.status in ("slowing", "lost"):
            return self._drive_through_gap(pose, frame, det, along, prior_line, events)
        if out.status == "lost":
            return self._fail(f"row lost at {along:.1f} m into row {st.row_index + 1}", events)
        return self._output(out.cmd, True, events)

    def _drive_through_gap(self, pose, frame, det, along: float, line: Line2D, events: list[Event]) -> FieldOutput:
        """No row in view: a gap, as far as we know; drive on along the row line, slowly, looking."""
        c, st = self.config, self.status
        gap = self.gap.update(along, self.row_length)
        if gap.started:
            events.append(Event(f"no row in view {along:.1f} m into row {st.row_index + 1}: driving on along it (a gap?)"))
        if self.row_length is not None and along >= self.row_length - 0.5 * c.eor_trigger:
            # the row should end about here and no end is in view: the end of the row by odometry
            events.append(Event(f"no row in view near the known row end ({self.row_length:.1f} m): end of row by odometry"))
            return self._start_switch(pose, frame, det, None, self.row_length, line.heading, line, events)
        if gap.within_reach:
            return self._output(self._hold(pose, line, c.doubt_speed), True, events)
        return self._fail(f"row lost: no row in view for {gap.driven:.1f} m, {along:.1f} m into row {st.row_index + 1}", events)

    def _hold(self, pose: Pose2D, line: Line2D, v: float) -> VelocityCommand:
        sc = self.config.switch
        return hold_line_command(pose, line.heading, line.lateral(pose), v, sc.heading_gain, sc.lateral_gain)

    def _is_last_row(self, side: str) -> bool:
        c, idx = self.config, self.status.row_index
        if c.rows is not None:
            return idx >= c.rows - 1
        # the first row starts at an edge and turns away from it; later, the edge on the turn side
        return idx > 0 and self.turn_vote.edge_on(side)

    def _start_switch(self, pose, frame, det, view: RowView | None, end_along: float, heading: float, line: Line2D | None, events):
        st, c = self.status, self.config
        if self.first_side is None:
            self.first_side = self.turn_vote.first_turn()
            v = self.turn_vote.votes
            if self.first_side is None:
                return self._fail(
                    f"turn direction unknown: O_F saw no field edge in the first row (left {v.get('left', 0)}, "
                    f"right {v.get('right', 0)}, none {v.get('none', 0)} frames); give the direction",
                    events,
                )
            st.direction_source = "O_F"
            events.append(Event(f"initial turn {self.first_side} (O_F, {v[self.first_side]}/{self.turn_vote.frames} frames)"))
        side = self.side_for_row(st.row_index)
        assert side is not None
        finish = self._is_last_row(side)
        if finish and c.rows is None:
            events.extend(last_row_evidence(st.row_index, side, self.turn_vote, self.beside, c.beyond_last_share))
        if self.row_length is None:
            self.row_length = st.row_length = end_along
        # along-row coordinates of the switch are measured from the row-line point nearest the start line
        through = Line2D(heading, line.point if line else (pose.x, pose.y))
        origin = through.at(through.along(self.row_start or (pose.x, pose.y)))
        spacing = self.row_spacing
        reference = frame is not None and view is not None and view.eor_y is not None
        if reference:
            self.similarity.set_reference(frame.rgb, view.eor_y * frame.rgb.shape[0] / view.height)
        plan = SwitchPlan(
            side=side,
            row_heading=heading,
            origin=origin,
            eor_along=end_along,
            bottom_view=self.bottom_view,
            finish=finish,
            fallback_dr=self.switching.fallback_dr(spacing),
            spacing=spacing,
            reference=reference,
            cross_scale=self.switching.cross_scale(),
        )
        self.switching.begin(plan)
        dist = end_along - self._along(pose, heading)
        apart = f" (rows {spacing:.2f} m apart)" if spacing is not None and not finish else ""
        events.append(Event(f"EOR at {dist:.1f} m: {'last row' if finish else 'switching ' + side}{apart}"))
        st.direction = side
        return self._step_switching(0.0, pose, frame, det, events, view)

    def _reentry_odom(self, pose: Pose2D, frame: CameraFrame | None, det: Detection | None, view: RowView | None, side: str):
        """R of this frame in the odometry frame (and its pixel in the status), or None."""
        if frame is None or det is None or det.mask is None or view is None or view.mask_line is None or view.eor_y is None:
            return None
        r = det.reentry(view.mask_line, view.eor_y, side, frame.depth, frame.intrinsics)
        if not r.found or r.point_3d is None:
            return None
        self.status.reentry_px = det.point_to_image(r.x, r.y)
        fx, fy, _ = self.ground.mount.to_robot(r.point_3d)
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        return (pose.x + c * fx - s * fy, pose.y + s * fx + c * fy)

    def _step_switching(self, dt, pose, frame, det, events: list[Event], view: RowView | None = None) -> FieldOutput:
        sw, st, S = self.switcher, self.status, RowSwitchState
        assert sw is not None
        st.behaviour = Behaviour.ROW_SWITCHING
        if view is None:
            view = tsm_or_tracked(self.follower, det)
        if view is not None and sw.state is S.G_REENTER:
            passes, note = self.switching.passes_reentry_gate(self.switching.reentry_offset(pose, self.ground.row_pose(view)))
            if note is not None:
                events.append(note)
            view = view if passes else None
        st.view = view
        st.lateral_m = st.heading_error_deg = st.eor_distance = None
        steer = None
        if sw.state in (S.A_EOR_DETECTED, S.B_EXIT_ROW, S.G_REENTER) and det is not None and dt > 0:
            fo = self.follower.update(view.line if view else None, dt, self.config.switch.exit_speed)
            steer = fo.cmd.angular if fo.status == "tracking" else None
        reentry = self._reentry_odom(pose, frame, det, view, sw.plan.side) if "reentry" in sw.needs else None
        sim = None
        if "similarity" in sw.needs and frame is not None and sw.state is S.B_EXIT_ROW:
            sim = st.similarity = float(self.similarity.score(frame.rgb).score)
        if sw.state in (S.A_EOR_DETECTED, S.B_EXIT_ROW) and view is not None:
            d = st.eor_distance = self.ground.eor_distance(view)
            if d is not None and self.row_start is not None:
                self.switching.look_at_end(self._along(pose, sw.plan.row_heading) + d)
        if view is not None and self.switching.wants_shortfall():
            seen = self.ground.row_pose(view)
            if seen is not None:
                self.switching.look_at_next_row(seen)
        result = self.switching.step(SwitchInput(dt, pose, view is not None, steer, reentry, sim))
        out = result.output
        st.fsm_state = sw.state.value if sw.active else None
        st.d_r = sw.d_r
        if out.event:
            events.append(Event(out.event))
        if result.entered_g:
            self.follower.reset()
        if result.ended is None:
            return self._output(out.cmd, bool(sw.needs & {"frame"}), events)
        if sw.state is S.FAILED:
            return self._fail(sw.failure or "row switch failed", events)
        return self._row_done(sw, out.cmd, events)

    def _row_done(self, sw: RowSwitcher, cmd: VelocityCommand, events: list[Event]) -> FieldOutput:
        st = self.status
        st.rows_done += 1
        done = RowDone(f"row {st.row_index + 1} done", st.row_index)
        if sw.plan.finish:
            self.outcome = Outcome.DONE
            st.behaviour, st.fsm_state = Behaviour.DONE, None
            return self._output(VelocityCommand.stop(), False, [*events, done, FieldComplete("field complete")])
        events.append(done)
        st.row_index += 1
        # the next row starts on the line where the last one ended, parallel to it, d_r across
        start = sw.row_line.at(sw.plan.eor_along)
        prior = None
        if sw.d_r is not None:
            aimed = Line2D(sw.plan.row_heading, start).shifted(sw.sign * sw.d_r).reversed()
            prior = RowPrior(aimed.heading, aimed.point, self.config.reentry_gate * sw.d_r, self.config.row_prior_heading_gate_deg)
        self.start_row(prior, start)
        st.direction = self.side_for_row(st.row_index)
        st.behaviour, st.eor_distance, st.similarity, st.reentry_px = Behaviour.ROW_FOLLOWING, None, None, None
        return self._output(cmd, True, events)

    def _fail(self, cause: str, events: list[Event]) -> FieldOutput:
        self.outcome, self.failure = Outcome.FAILED, cause
        self.status.behaviour = Behaviour.FAILED
        return self._output(VelocityCommand.stop(), False, [*events, Failure(cause)])
