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
- ``SwitchSupervisor`` (``switch.supervisor``): plans each row switch, gathers what its state
  needs from each frame, feeds the state machine (``switch.machine``) and learns from it.

What needs the image is asked of the frame's ``Detection`` and handed on as numbers. A
user-given direction and row count override O_F's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Protocol

import numpy as np

from navigator.behaviour.deviation import DeviationSignals
from navigator.behaviour.field_end import FieldEnds, HeadlandQuestion
from navigator.behaviour.following import RowEnd, RowFollowing
from navigator.behaviour.row_line import RowPrior
from navigator.behaviour.switch.machine import RowSwitcher, fit_state, planned_path
from navigator.behaviour.switch.plan import RowSwitchConfig, SwitchPlan
from navigator.behaviour.switch.supervisor import Senses, SwitchSupervisor
from navigator.behaviour.views import GroundView, RowView
from navigator.behaviour.votes import RowsBeside, opposite
from navigator.control.row_following import RowFollower, RowFollowingConfig
from navigator.core.events import Event, Failure, FieldComplete, OperatorWarning, RowDone
from navigator.core.geometry import CameraIntrinsics, CameraMount, Line2D
from navigator.core.messages import Behaviour, Choice
from navigator.perception.bend import BendConfig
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
    start_row: int = 1  # the row (1-based) the robot starts at: rows are counted from it
    strip_min_frames: int = 3  # no count: O_F's edge with rows beyond a bare strip on this many frames is a question
    eor_trigger: float = 2.8  # m from the robot centre to the EOR at which the switch starts
    eor_window: int = 8  # frames in the EOR vote
    eor_confirm: int = 5  # of which this many must agree
    eor_tolerance: float = 0.3  # m: agreeing EOR estimates lie this close to their median
    gap_margin: float = 0.15  # an EOR short of the known row length by more than this share is doubted
    doubt_speed: float = 0.15
    doubt_travel: float = 1.0  # m a doubted EOR must hold over before it is believed
    vote_min_frames: int = 5
    vote_share: float = 0.25  # last row: share of its frames that must see the field edge on the turn side (middle rows: none do)
    beyond_last_share: float = 0.1  # last row: a row beside it on the edge side with this share of the other side's is reported
    gappy_row_share: float = 0.2  # ...and with this share it is a row with gaps: the field goes on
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
    unknown_motion_frames: int = 3  # the same while nothing measures the robot's motion (a replayed video): the row as seen now
    orientation: OrientationConfig = field(default_factory=OrientationConfig)  # O_F around a row TSM did not choose
    bend: BendConfig = field(default_factory=BendConfig)  # a row bending in view is steered on its tangent at the robot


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
    along: float | None = None  # m driven into the row being followed (odometry)
    row_line_m: float | None = None  # the robot left of the row line it follows (odometry, the row seen or not)
    row_line_heading_deg: float | None = None  # and turned left of it
    eor_along: float | None = None  # where this frame saw the row's end, along the row
    steer_saturated: bool = False  # the row follower's steering at its limit
    row_curvature: float | None = None  # 1/m, the row bending in view (positive: left); None: straight or unseen
    help_needed: str | None = None  # the automation holds and asks the operator (a row lost)
    question: str | None = None  # the automation holds at a row's end for the operator's answer (continue or end)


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


@dataclass(frozen=True)
class PendingEnd:
    """A row's end held for the operator's answer, with what its switch will begin from."""

    question: HeadlandQuestion
    end: RowEnd
    frame: CameraFrame | None
    det: Detection | None
    choice: Choice | None = None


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
        if config.start_row > 1 and config.initial_turn == "auto":
            raise ValueError("a start inside the field (start_row > 1) needs the first turn: O_F finds it only at the field's edge")
        c = self.config = config
        self.ground = GroundView(intrinsics, mount)
        if similarity is None:
            from navigator.perception.similarity import SiftSimilarity

            similarity = SiftSimilarity()
        self.similarity = similarity
        self.follower = RowFollower(c.follow)
        self.status = FieldStatus()
        self.beside = RowsBeside()
        self.following = RowFollowing(c, self.ground, self.follower, self.beside, self.status)
        senses = Senses(self.ground, self.follower, self.similarity, c.switch.exit_speed, *self.following.steer_lines())
        self.switching = SwitchSupervisor(c.switch, c.reentry_gate, c.row_prior_heading_gate_deg, senses)
        self.outcome: Outcome | None = None
        self.failure: str | None = None
        self.ends = FieldEnds(c)
        self.pending: PendingEnd | None = None  # a row's end waiting for the operator's answer
        self.status.row_index = self.ends.first_index
        if self.ends.first_side:
            self.status.direction, self.status.direction_source = self.side_for_row(self.status.row_index), "user"
        self.row_start: tuple[float, float] | None = None
        self.row_length: float | None = None
        self.headland_used: float | None = None  # m the turns went beyond the rows' ends (odometry)
        self.pose_means_motion = True  # False: the pose stands still while the robot moves (a video)
        self.bottom_view = self.ground.bottom_view()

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
        return planned_path(sw, pose) if sw is not None else []

    @property
    def first_side(self) -> str | None:
        return self.ends.first_side

    def side_for_row(self, row_index: int) -> str | None:
        return self.ends.side_for_row(row_index)

    # -- per-row bookkeeping ---------------------------------------------------------------
    def start_row(self, prior: RowPrior | None, start: tuple[float, float] | None = None) -> None:
        """A new row begins (at ``start``, where the last one ended), expected on ``prior``."""
        self.following.start_row(prior)
        self.follower.reset()
        if start is not None:
            self.row_start = start

    def on_resume(self, pose: Pose2D | None = None, moved: bool = False) -> list[Event]:
        """After a pause or a takeover: row following picks the row up afresh (the row line is
        where the robot stands, as at a start) and the EOR vote starts over. A manoeuvre goes on
        from its state after a plain resume; after the operator drove the robot (``moved``), from
        the state that fits where they left it, or, where none does, the run asks them to put the
        robot in a row (``help_needed``). A row's end held for the operator's answer keeps its row
        line unless the robot was driven: the switch that follows the answer leaves along it (from
        where the robot stands, just after entering a short row, the line may be turned or aside)."""
        events: list[Event] = []
        self.status.help_needed = None
        sw = self.switcher
        if moved and sw is not None and pose is not None:
            fit = fit_state(sw, pose)
            if fit is None:
                self.status.help_needed = "the robot is neither in a row nor on the headland manoeuvre's path: put it in a row"
            else:
                events.append(Event(f"row switch goes on from {fit.value}: where the operator left the robot"))
                sw.resume_at(fit, pose)
        keep_line = self.pending is not None and not moved
        self.following.on_resume(pose, in_row=not self.switching.active and not keep_line)
        if not keep_line:
            self.follower.reset()
        return events

    def motion_known(self, known: bool) -> None:
        """Whether odometry measures the robot's motion. Without it (a video replayed: the pose
        stands still) the row line is the row as the last few frames saw it, not an estimate in
        an odometry frame the robot did not keep still in."""
        c = self.config
        self.pose_means_motion = known
        if known:
            self.following.row_line.remember(c.row_estimate_frames, c.row_prior_frames)
        else:
            frames = c.unknown_motion_frames
            self.following.row_line.remember(frames, min(c.row_prior_frames, frames), forget_after=frames)

    def deviation_signals(self, t: float, det: Detection | None) -> DeviationSignals:
        return deviation_signals(self, t, det)

    def _along(self, p: Pose2D, heading: float) -> float:
        if self.row_start is None:
            return 0.0
        return Line2D(heading, self.row_start).along(p)

    # -- the step ----------------------------------------------------------------------------
    def step(self, dt: float, pose: Pose2D, frame: CameraFrame | None, det: Detection | None) -> FieldOutput:
        if self.outcome is not None:
            return self._output(VelocityCommand.stop(), False, [])
        if self.pending is not None:
            return self._step_pending(pose)
        if self.switching.active:
            return self._step_switching(dt, pose, frame, det, [])
        return self._step_following(dt, pose, frame, det)

    def _output(self, cmd: VelocityCommand, needs_frame: bool, events: list[Event]) -> FieldOutput:
        return FieldOutput(cmd, needs_frame, events, self.status.rows_done, self.outcome, self.failure)

    def _step_following(self, dt: float, pose: Pose2D, frame: CameraFrame | None, det: Detection | None) -> FieldOutput:
        c, st = self.config, self.status
        st.behaviour, st.fsm_state = Behaviour.ROW_FOLLOWING, None
        if self.row_start is None:
            self.row_start = (pose.x, pose.y)
            if st.row_index == self.ends.first_index and self.following.row_line.prior is None and self.pose_means_motion:
                # the robot is set down at the start of the first row, roughly along it: until the
                # row is seen, a row far to the side of the robot or across its heading is a neighbour
                # (a pose that stands still, a replayed video's, says nothing of where the row is)
                self.following.row_line.prior = RowPrior(pose.yaw, (pose.x, pose.y), c.start_gate, c.start_heading_gate_deg)
        step = self.following.step(dt, pose, frame, det, self.row_start, self.row_length)
        if step.failure is not None:
            return self._fail(step.failure, step.events)
        st.help_needed = step.lost
        if step.lost is not None:  # the run holds and asks its operator; it goes on after a takeover or a resume
            return self._output(VelocityCommand.stop(), True, step.events)
        if step.end is not None:
            return self._row_end(pose, frame, det, step.end, step.events)
        return self._output(step.cmd, True, step.events)

    def _row_end(self, pose, frame, det, end: RowEnd, events: list[Event]) -> FieldOutput:
        """The row's end is in reach: the first turn (O_F's, or the job's checked against O_F),
        then the last row or the switch, or a question for the operator (the robot holds)."""
        st = self.status
        if self.ends.first_side is None or st.row_index == 0:
            told, failure = self.ends.first_turn(st.row_index, self.following.turn_vote)
            events.extend(told)
            if failure is not None:
                return self._fail(failure, events)
            st.direction_source = "O_F" if self.ends.first_turn_by == "o_f" else "user"
        side = self.side_for_row(st.row_index)
        assert side is not None
        call = self.ends.call(st.row_index, side, self.following.turn_vote, self.beside)
        events.extend(call.events)
        if call.question is not None:
            self.pending = PendingEnd(call.question, end, frame, det)
            st.question = call.question.cause
            return self._output(VelocityCommand.stop(), False, events)
        return self._start_switch(pose, frame, det, end, side, call.finish, call.rows_across, events)

    def answer(self, choice: Choice) -> bool:
        """The operator's answer to the row end's question; False when none is asked."""
        if self.pending is None or self.pending.choice is not None:
            return False
        self.pending = replace(self.pending, choice=Choice(choice))
        return True

    def _step_pending(self, pose: Pose2D) -> FieldOutput:
        """Held at a row's end for the operator's answer; once given, the switch (or the exit) begins."""
        p = self.pending
        assert p is not None
        if p.choice is None:
            return self._output(VelocityCommand.stop(), False, [])
        self.pending, self.status.question = None, None
        call = self.ends.answer(p.question, p.choice, self.status.row_index, self.beside)
        return self._start_switch(pose, p.frame, p.det, p.end, p.question.side, call.finish, call.rows_across, list(call.events))

    def _start_switch(self, pose, frame, det, end: RowEnd, side: str, finish: bool, rows_across: int, events: list[Event]):
        st = self.status
        if self.row_length is None:
            self.row_length = st.row_length = end.along
        plan = switch_plan(self, pose, frame, end, side, finish, rows_across)
        self.switching.begin(plan)
        dist = end.along - self._along(pose, end.heading)
        apart = f" (rows {plan.spacing:.2f} m apart)" if plan.spacing is not None and not finish else ""
        events.append(Event(f"EOR at {dist:.1f} m: {'last row' if finish else 'switching ' + side}{apart}"))
        st.direction = side
        return self._step_switching(0.0, pose, frame, det, events, end.view)

    def _step_switching(self, dt, pose, frame, det, events: list[Event], view: RowView | None = None) -> FieldOutput:
        sw, st = self.switcher, self.status
        assert sw is not None
        st.behaviour = Behaviour.ROW_SWITCHING
        step = self.switching.step_frame(dt, pose, frame, det, view, self.row_start)
        events.extend(step.events)
        st.view, st.lateral_m, st.heading_error_deg, st.eor_distance = step.view, None, None, step.eor_distance
        st.reentry_px = step.reentry_px or st.reentry_px
        if step.similarity is not None:
            st.similarity = step.similarity
        result = step.result
        out = result.output
        st.fsm_state = sw.state.value if sw.active else None
        st.d_r = sw.d_r
        self.headland_used = max(self.headland_used or 0.0, sw.row_line.along(pose) - sw.plan.eor_along)
        if out.event:
            events.append(Event(out.event))
        if out.warning:
            events.append(OperatorWarning.of(out.warning, out.warning_severity))
        if result.entered_g:
            self.follower.reset()
        if result.ended is None:
            return self._output(out.cmd, sw.needs.frame, events)
        if sw.failed:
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


def switch_plan(nav: FieldNavigator, pose: Pose2D, frame, end: RowEnd, side: str, finish: bool, rows_across: int) -> SwitchPlan:
    """The row switch from this row's end (the frame at the end is the similarity's reference)."""
    view, line, heading = end.view, end.line, end.heading
    # along-row coordinates of the switch are measured from the row-line point nearest the start line
    through = Line2D(heading, line.point if line else (pose.x, pose.y))
    origin = through.at(through.along(nav.row_start or (pose.x, pose.y)))
    spacing = nav.row_spacing
    reference = frame is not None and view is not None and view.eor_y is not None
    if reference:
        nav.similarity.set_reference(frame.rgb, view.eor_y * frame.rgb.shape[0] / view.height)
    return SwitchPlan(
        side=side,
        row_heading=heading,
        origin=origin,
        eor_along=end.along,
        bottom_view=nav.bottom_view,
        finish=finish,
        fallback_dr=nav.switching.fallback_dr(spacing),
        spacing=spacing,
        reference=reference,
        cross_scale=nav.switching.cross_scale(),
        rows_across=rows_across,
    )


def in_row(nav: FieldNavigator) -> bool:
    """The robot is in a row: following it, or leaving it while its end is still ahead."""
    st, sw = nav.status, nav.switcher
    if st.help_needed is not None:
        return False
    return st.behaviour is Behaviour.ROW_FOLLOWING or (sw is not None and sw.needs.row_end)


def following_line(nav: FieldNavigator) -> bool:
    """The robot follows a row line whose place against it odometry knows (not in a switch, nor
    where the pose stands still: a replayed video)."""
    st = nav.status
    known = st.row_line_m is not None and st.row_line_heading_deg is not None
    return st.behaviour is Behaviour.ROW_FOLLOWING and nav.pose_means_motion and known


def deviation_signals(nav: FieldNavigator, t: float, det: Detection | None) -> DeviationSignals:
    """What this step tells the deviation monitor: the row seen against the robot, the
    steering, the row's support in the mask and where its end was seen (the robot's motion is
    the navigator's to add)."""
    st = nav.status
    view = st.view
    support = None
    if det is not None and det.mask is not None and view is not None and view.mask_line is not None:
        support = det.support(view.mask_line)
    rows: list[tuple[float, float]] = []
    if st.lateral_m is not None and st.heading_error_deg is not None:
        rows.append((st.lateral_m, st.heading_error_deg))
    if det is not None and det.line.found:  # TSM's row as seen, whether or not it is taken for the followed one...
        seen = nav.ground.row_pose(RowView(det.line, det.mask_line, det.eor_y, "tsm", det.width, det.height))
        turned = math.degrees(seen.heading_error) if seen is not None else 0.0
        # ...but not a line turned across the rows (beyond the row gate): TSM's mistake (a slanted line
        # between the rows, or across a row's end), not a row the wheels will meet
        if seen is not None and abs(turned) <= nav.config.row_heading_gate_deg:
            rows.append((seen.lateral_offset, turned))
    return DeviationSignals(
        t=t,
        in_row=in_row(nav),
        along=st.along,
        lateral_m=st.lateral_m,
        heading_deg=st.heading_error_deg,
        row_line=(st.row_line_m, st.row_line_heading_deg) if following_line(nav) else None,
        rows_seen=tuple(rows),
        steering_saturated=st.steer_saturated,
        row_spacing=nav.row_spacing,
        chord_on_bend=nav.following.rows_bend and st.row_curvature is None and st.lateral_m is not None,
        support=support,
        eor_along=st.eor_along,
        speed=nav.config.follow.speed,
    )
