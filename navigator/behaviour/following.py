"""Following one row: the row in each frame (TSM's, tracked, or searched on the row line), the
row line's estimate, O_F's votes, the rows beside it, the end-of-row vote and the gaps. It
reports a command, or that the row ends (a switch begins), or that the row is lost."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from navigator.behaviour.eor_vote import EorVote
from navigator.behaviour.gaps import GapWatch
from navigator.behaviour.row_line import RowLineEstimate, RowPrior, offset_from_line
from navigator.behaviour.row_shape import BendStreak, RowShapeMemory
from navigator.behaviour.switch.commands import hold_line_command
from navigator.behaviour.views import GroundView, RowView, on_expected_line, tsm_or_tracked
from navigator.behaviour.votes import RowsBeside, TurnVote
from navigator.control.row_following import RowFollower
from navigator.core.events import Event
from navigator.core.geometry import Line2D, wrap_angle
from navigator.perception.bend import is_bent, tangent_from_memory, tangent_with_memory
from navigator.perception.pipeline import Detection
from navigator.perception.triangle_scan import RowLine
from navigator.robot.protocols import CameraFrame, Pose2D, VelocityCommand


@dataclass(frozen=True)
class RowEnd:
    """The row ends ``along`` metres from the row's start: a switch begins."""

    along: float
    heading: float  # the row's direction
    line: Line2D | None  # the row line
    view: RowView | None  # this frame's row (None: the end by odometry)


@dataclass(frozen=True)
class FollowStep:
    cmd: VelocityCommand
    events: list[Event] = field(default_factory=list)
    end: RowEnd | None = None
    failure: str | None = None
    lost: str | None = None  # the row is lost (no row for longer than a gap): the operator is asked, the run holds


class RowFollowing:
    """The in-row phase of the field automation (its config is the ``FieldNavigationConfig``)."""

    def __init__(self, config, ground: GroundView, follower: RowFollower, beside: RowsBeside, status) -> None:
        c = self.config = config
        self.ground, self.follower, self.beside, self.status = ground, follower, beside, status
        self.row_line = RowLineEstimate(c.row_estimate_frames, c.row_prior_frames, c.row_gate, c.row_heading_gate_deg)
        self.eor = EorVote(c.eor_window, c.eor_confirm, c.eor_tolerance, c.gap_margin, c.doubt_travel)
        self.gap = GapWatch(c.gap_travel)
        self.shape = RowShapeMemory(c.bend)
        self.rows_bend = False  # a row of this field was seen bending: its tangent is steered on from then on
        self._bend_streak = BendStreak()
        self.turn_vote = self._new_turn_vote()
        self._gate_reported = False  # this row's "not taken" told once
        self.seen_in_row = False  # a row was taken in this row (the odometry's row end needs one)

    def _new_turn_vote(self) -> TurnVote:
        c = self.config
        return TurnVote(c.vote_min_frames, c.first_vote_share, c.vote_share)

    def start_row(self, prior: RowPrior | None) -> None:
        self.row_line.restart(prior)
        self.eor.reset()
        self.turn_vote = self._new_turn_vote()
        self.beside.new_row()
        self.gap.reset()
        self.gap.new_frame()
        self.shape.reset()
        self._gate_reported = False
        self.seen_in_row = False

    def on_resume(self, pose: Pose2D | None, in_row: bool) -> None:
        """After a takeover: the row line is where the operator left the robot (in a row), and
        the gap starts over. The EOR vote is kept where the robot still faces along its row:
        odometry counted the driving by hand, so the row's end seen before stays where it was on
        the ground (left within a couple of metres of it, the camera, which sees from 1.2 m on,
        would not see it again)."""
        line = self.row_line.line()
        along_row = pose is not None and line is not None and abs(wrap_angle(pose.yaw - line.heading)) < math.radians(25.0)
        if pose is not None and in_row:
            self.row_line.restart_at(self._resume_prior(pose, line if along_row else None))
        if not along_row:
            self.eor.reset()
        self.gap.reset()
        self.shape.reset()

    def _resume_prior(self, pose: Pose2D, line: Line2D | None) -> RowPrior:
        """The row line where the operator left the robot. Its direction is the robot's heading
        (a heading kick odometry never counted: the operator aligned the robot by sight) or the
        row line's before (odometry counted the operator's turns: a robot left turned on its
        row): a row within the start's gate of either is taken, so the prior lies between them."""
        c = self.config
        turned = wrap_angle(line.heading - pose.yaw) if line is not None else 0.0
        heading = wrap_angle(pose.yaw + turned / 2.0)
        return RowPrior(heading, (pose.x, pose.y), c.start_gate, c.start_heading_gate_deg + abs(math.degrees(turned)) / 2.0)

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

    def bend_line(self, pose: Pose2D, det: Detection | None, view: RowView, in_row: bool = True) -> RowLine | None:
        """On a row bending in view, the line to steer on: the row's tangent at the robot, not
        TSM's chord (which lies inside the bend). The camera's cross-track estimate is then the
        tangent's too. Once a row is seen bending one way on ``latch_frames`` frames running (a
        frame's "bend" alone may be weeds or a row's end), its straighter stretches (between
        bends) and the next rows are steered on their tangents too, wherever the remembered row
        reaches the robot; where this frame gives no bend to fit, the remembered stretch alone.
        None in a field of straight rows: the chord is steered on, as the paper.
        ``in_row``: False for the row's last metres, seen from a switch: the frame neither counts
        towards that (a headland in view may look like a bend) nor is reported (the deviation
        monitor watches a row from inside it)."""
        cfg = self.config.bend
        if not cfg.enabled or det is None or det.mask is None or view.mask_line is None:
            return None
        bend = det.bend(view.mask_line, self.ground.k, self.ground.mount, cfg)
        if in_row:
            self._bend_streak.add(bend if is_bent(bend, cfg) else None)
            self.rows_bend = self.rows_bend or self._bend_streak.frames >= cfg.latch_frames
        memory = self.shape.in_robot_frame(pose)
        if bend is not None:
            self.shape.add(pose, bend)
        if not self.rows_bend:
            return None
        tangent = tangent_with_memory(bend, memory, cfg) if bend is not None else None
        curvature = bend.curvature if tangent is not None else None
        if tangent is None:  # no bend to fit in this frame (the row's end in view): the remembered stretch alone
            tangent, curvature = tangent_from_memory(memory, cfg) or (None, None)
        line = self.ground.tangent_line(view, tangent) if tangent is not None else None
        if line is None:
            return None
        if in_row:
            st = self.status
            st.row_curvature = curvature
            st.lateral_m, st.heading_error_deg = tangent.lateral_offset, math.degrees(tangent.heading_error)
        return line

    def steer_lines(self) -> tuple:
        """What a switch steers on while on the row it leaves: ``bend_line`` and ``remembered_command``."""
        return self.bend_line, self.remembered_command

    def remembered_command(self, pose: Pose2D, v: float) -> VelocityCommand | None:
        """With no row in view on a bending row (its end passing under the camera, a gap), the
        drive along the row's remembered stretch (its tangent at the robot), not along the
        straight row line: None where none is remembered, or the field's rows do not bend."""
        cfg = self.config.bend
        if not (cfg.enabled and self.rows_bend):
            return None
        found = tangent_from_memory(self.shape.in_robot_frame(pose), cfg)
        if found is None:
            return None
        tangent, sc = found[0], self.config.switch
        return hold_line_command(pose, pose.yaw - tangent.heading_error, tangent.lateral_offset, v, sc.heading_gain, sc.lateral_gain)

    def _rows_resume(self, det: Detection | None, view: RowView) -> bool:
        """Do rows go on beyond this frame's EOR line (a gap across several rows, not a headland)?"""
        if det is None or det.mask is None or view.eor_y is None:
            return False
        above, below = det.rows_beyond(view.eor_y)
        return above > self.config.beyond_min and above > self.config.beyond_ratio * below

    def _view(self, pose: Pose2D, det: Detection | None, line: Line2D | None, events: list[Event]) -> RowView | None:
        """This frame's row on the row line: TSM's (or tracked), else the one searched on the line."""
        view = self._gate(pose, tsm_or_tracked(self.follower, det), line, events)
        if view is None:
            view = self._gate(pose, on_expected_line(self.follower, self.ground, pose, det, line), line, events)
        return view

    def step(self, dt: float, pose: Pose2D, frame, det, start: tuple[float, float], row_length: float | None) -> FollowStep:
        c, st = self.config, self.status
        events: list[Event] = []
        prior_line = self.row_line.line()
        self.gap.new_frame()
        if self.row_line.stale:
            self.follower.reacquire()
        view = st.view = self._view(pose, det, prior_line, events)
        st.lateral_m = st.heading_error_deg = st.row_curvature = None
        steer = None
        if view is not None:
            self.seen_in_row = True
            self._observe(pose, frame, det, view)
            steer = self.bend_line(pose, det, view)
        else:
            self._bend_streak.add(None)
            self.row_line.missed()
        st.votes = dict(self.turn_vote.votes)
        line = self.row_line.line()
        heading = line.heading if line else pose.yaw
        st.row_line_m = line.lateral(pose) if line else None
        st.row_line_heading_deg = math.degrees(wrap_angle(pose.yaw - line.heading)) if line else None
        along = Line2D(heading, start).along(pose)
        # end of row: a vote over recent frames of where on the ground the row ends
        dist = self.ground.eor_distance(view) if view is not None else None
        if dist is not None and row_length is None and self._rows_resume(det, view):
            dist = None  # the first row's length is not known to doubt it: the rows beyond say it is a gap
        if det is not None:
            self.eor.add(None if dist is None else along + dist)
        st.eor_distance = dist
        st.along, st.eor_along = along, (along + dist if dist is not None else None)
        verdict = self.eor.verdict(along, row_length)
        events.extend(verdict.events)
        st.eor_doubted = verdict.doubted
        out = self.follower.update(view.line if view is not None else None, dt, c.doubt_speed if verdict.doubted else None, steer)
        st.follow_status = out.status
        st.steer_saturated = abs(out.cmd.angular) >= self.follower.config.pid.limit - 1e-9
        if verdict.end is not None and verdict.end - along <= c.eor_trigger:
            return FollowStep(out.cmd, events, RowEnd(verdict.end, heading, line, view))
        if out.status == "tracking":
            gap = self.gap.close(along)
            if gap is not None:
                events.append(Event(f"row found again after {gap:.1f} m"))
            return FollowStep(out.cmd, events)
        if prior_line is not None and out.status == "holding":
            # a frame or two without the row: steer along the row line, not on a stale command
            return FollowStep(self._hold(pose, prior_line, out.cmd.linear), events)
        if prior_line is not None and out.status in ("slowing", "lost"):
            return self._through_gap(pose, along, prior_line, row_length, events)
        if out.status == "lost":
            return FollowStep(VelocityCommand.stop(), events, lost=f"row lost at {along:.1f} m into row {st.row_index + 1}")
        return FollowStep(out.cmd, events)

    def _through_gap(self, pose: Pose2D, along: float, line: Line2D, row_length: float | None, events: list[Event]) -> FollowStep:
        """No row in view: a gap, as far as we know; drive on along the row line, slowly, looking."""
        c, row = self.config, self.status.row_index + 1
        gap = self.gap.update(along, row_length)
        if gap.started:
            events.append(Event(f"no row in view {along:.1f} m into row {row}: driving on along it (a gap?)"))
        if row_length is not None and along >= row_length - 0.5 * c.eor_trigger:
            if not self.seen_in_row:  # a whole row with no row in view: no gap, no field (a wrong first turn?)
                lost = f"no row in view in all of row {row} ({along:.1f} m): is the robot outside the field?"
                return FollowStep(VelocityCommand.stop(), events, lost=lost)
            # the row should end about here and no end is in view: the end of the row by odometry
            events.append(Event(f"no row in view near the known row end ({row_length:.1f} m): end of row by odometry"))
            return FollowStep(VelocityCommand.stop(), events, RowEnd(row_length, line.heading, line, None))
        if gap.within_reach:
            return FollowStep(self._hold(pose, line, c.doubt_speed), events)
        lost = f"row lost: no row in view for {gap.driven:.1f} m, {along:.1f} m into row {row}"
        return FollowStep(VelocityCommand.stop(), events, lost=lost)

    def _hold(self, pose: Pose2D, line: Line2D, v: float) -> VelocityCommand:
        remembered = self.remembered_command(pose, v)
        if remembered is not None:
            return remembered
        sc = self.config.switch
        return hold_line_command(pose, line.heading, line.lateral(pose), v, sc.heading_gain, sc.lateral_gain)
