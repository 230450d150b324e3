"""The field-scale automation: row following and row switching alternate until the last row.

Per step it takes the fused pose and, when it asked for one, the camera frame with its
detection; it returns the velocity command and what it wants next. Everything that needs
the image (EOR distance, the row frame, R in the odometry frame, similarity) is computed here
from the detection and handed to the plain state machines as numbers.

- The end of a row is confirmed only when the EOR persists over several frames at one place
  on the ground (odometry plus the EOR line's ground distance), and, once the first row's
  length is known, when it agrees with it: an EOR well short of the known length is doubted
  (a gap): the robot slows down and must see it hold over a further stretch of travel.
- The initial turning direction is voted over the first row's frames (O_F per frame); the
  last row is the one whose frames show the field edge on the side of the next turn. A
  user-given direction and row count override both.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from navigator.behaviour.row_switching import (
    RowSwitchConfig,
    RowSwitcher,
    RowSwitchState,
    SwitchInput,
    SwitchPlan,
    hold_line_command,
)
from navigator.control.row_following import RowFollower, RowFollowingConfig
from navigator.geometry import CameraIntrinsics, CameraMount, image_line_from_row_pose, row_pose_from_image_line
from navigator.perception.end_of_row import end_of_row, rows_beyond
from navigator.perception.orientation import OrientationConfig, turning_direction
from navigator.perception.pipeline import Detection
from navigator.perception.reentry import reentry_point
from navigator.perception.spacing import lateral_histogram, neighbour_masses, spacing_from_histogram
from navigator.perception.tracking import scan_near
from navigator.perception.triangle_scan import RowLine
from navigator.robot.protocols import CameraFrame, Pose2D, VelocityCommand, wrap_angle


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


@dataclass(frozen=True)
class RowView:
    """The central row of one frame as the behaviour trusts it."""

    line: RowLine  # image pixels
    mask_line: RowLine | None  # the same in the mask's pixels
    eor_y: float | None  # EOR line, image pixels
    source: str  # "tsm" (this frame's TSM), "tracked" (searched near the last line) or "expected" (near the row line)
    width: int
    height: int


@dataclass(frozen=True)
class RowPrior:
    """Where a row is expected before it has been seen: the line the switch aimed at (parallel to
    the last row, d_r across), or for the first row the robot's own centre line. Until the row's
    own samples replace it, only a row within ``gate_m`` across and ``gate_deg`` in direction of
    it is taken as this row."""

    heading: float  # rad, odometry frame
    point: tuple[float, float]  # a point on the line, odometry frame
    gate_m: float
    gate_deg: float


def opposite(side: str) -> str:
    return {"left": "right", "right": "left"}[side]


@dataclass
class FieldStatus:
    """What the automation reports each step (the navigator folds it into its state)."""

    behaviour: str = "row_following"  # row_following, row_switching, done, failed
    fsm_state: str | None = None
    row_index: int = 0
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
    events: list[str]
    outcome: str | None = None  # None while running, "done" or "failed: <cause>"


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
        self.k = intrinsics
        self.mount = mount
        self.config = config
        if similarity is None:
            from navigator.perception.similarity import SiftSimilarity

            similarity = SiftSimilarity()
        self.similarity = similarity
        self.follower = RowFollower(config.follow)
        self.status = FieldStatus()
        self.switcher: RowSwitcher | None = None
        self.switches: list[RowSwitcher] = []
        self.outcome: str | None = None
        self.first_side: str | None = None if config.initial_turn == "auto" else config.initial_turn
        if self.first_side:
            self.status.direction, self.status.direction_source = self.first_side, "user"
        self.row_start: tuple[float, float] | None = None
        self.cross_scales: list[float] = []  # true/odometry crossing ratio of each switch, from the row seen in G
        self._g_shortfall: list[float] = []
        self.row_length: float | None = None
        self._spacing_hist: np.ndarray | None = None  # summed over the rows followed: the rows beside them
        bottom = mount.ground_point(intrinsics, (intrinsics.width - 1) / 2, intrinsics.height - 1)
        self.bottom_view = bottom[0] if bottom else 1.0
        self._new_row(None)

    # -- per-row bookkeeping ---------------------------------------------------------------
    def _new_row(self, prior: RowPrior | None) -> None:
        self._row_samples: deque[tuple[float, float, float]] = deque(maxlen=self.config.row_estimate_frames)
        self._eor: deque[float | None] = deque(maxlen=self.config.eor_window)
        self._doubt_since: float | None = None
        self._turn_votes = {"left": 0, "right": 0, "none": 0}
        self._frames_with_row = 0
        self._row_hist: np.ndarray | None = None  # this row's lateral histogram: the rows beside it
        self._gap_since: float | None = None
        self._neighbour_along: float | None = None  # where, in a gap, a row beside this one was last in view
        self._neighbour_seen = False
        self._gate_reported = False
        self._row_prior = prior
        self.follower.reset()

    def on_resume(self, pose: Pose2D | None = None) -> None:
        """After a takeover the robot may have moved: row following picks the row up afresh
        (the row line is where the operator left the robot, as at a start) and the EOR vote
        starts over; a manoeuvre continues from its state."""
        if pose is not None and self.switcher is None:
            c = self.config
            self._row_samples.clear()
            self._row_prior = RowPrior(pose.yaw, (pose.x, pose.y), c.start_gate, c.start_heading_gate_deg)
        self.follower.reset()
        self._eor.clear()
        self._doubt_since = None
        self._gap_since = self._neighbour_along = None

    def side_for_row(self, row_index: int) -> str | None:
        if self.first_side is None:
            return None
        return self.first_side if row_index % 2 == 0 else opposite(self.first_side)

    # -- geometry from the image ------------------------------------------------------------
    def _row_frame(self) -> tuple[float, tuple[float, float]] | None:
        """(row heading, a point on the row line) from the recent row-pose samples; early in a
        row, the line the switch aimed at (parallel to the last row, d_r across)."""
        if len(self._row_samples) < self.config.row_prior_frames and self._row_prior is not None:
            return self._row_prior.heading, self._row_prior.point
        if not self._row_samples:
            return None
        s = np.array(self._row_samples)
        ref = s[-1, 0]
        headings = ref + np.array([wrap_angle(h - ref) for h in s[:, 0]])
        h = wrap_angle(float(np.median(headings)))
        # the line's position: the median of the samples across it (a TSM line drifting towards a
        # neighbouring row moves one sample at a time and cannot drag the median along quickly)
        nx, ny = -math.sin(h), math.cos(h)
        across = float(np.median(s[:, 1] * nx + s[:, 2] * ny))
        last_across = float(s[-1, 1] * nx + s[-1, 2] * ny)
        shift = across - last_across
        return h, (float(s[-1, 1] + shift * nx), float(s[-1, 2] + shift * ny))

    def _row_gate(self) -> tuple[float, float]:
        """How far (m) from the row line, and how far turned from it (rad), a row may lie and
        still be this row. While the line is still the one the switch aimed at, its place is a
        guess (d_r and the turns carry errors) but its direction is good (rows are parallel): the
        gate is as wide as the re-entry gate across and narrow in angle. Once the row's own
        samples carry the line, it is narrow across and follows the row's bends in angle."""
        c = self.config
        if self._row_prior is not None and len(self._row_samples) < c.row_prior_frames:
            return max(c.row_gate, self._row_prior.gate_m), math.radians(self._row_prior.gate_deg)
        return c.row_gate, math.radians(c.row_heading_gate_deg)

    def _along(self, p: Pose2D, heading: float) -> float:
        if self.row_start is None:
            return 0.0
        return (p.x - self.row_start[0]) * math.cos(heading) + (p.y - self.row_start[1]) * math.sin(heading)

    def _row_view(self, det: Detection | None) -> RowView | None:
        """This frame's row if it is plausibly the row being followed: TSM's line, or when
        TSM jumped to a neighbour, the best line near the tracked one (with its own EOR)."""
        if det is None:
            return None
        f = self.follower
        if f.plausible(det.line):
            return RowView(det.line, det.mask_line, det.eor_y, "tsm", det.width, det.height)
        if not f.tracking or det.mask is None or f.last_line is None:
            return None
        mh, mw = det.mask.shape[:2]
        sx, sy = mw / det.width, mh / det.height
        prior = f.last_line.scaled(sx, sy, mw, mh)
        ml = scan_near(det.mask, prior.top_x, prior.bottom_x)
        if not ml.found:
            return None
        line = ml.scaled(1 / sx, 1 / sy, det.width, det.height)
        if not f.plausible(line):
            return None
        eor = end_of_row(det.mask, ml)
        eor_y = eor.scaled(1 / sy).y if eor.found else None
        return RowView(line, ml, eor_y, "tracked", det.width, det.height)

    def _scan_expected(self, pose: Pose2D, det: Detection | None, frame_row) -> RowView | None:
        """The row searched in the mask near where the row line being followed should appear:
        for frames where TSM found nothing or chose a neighbour (a sparse row beside a dense
        one, a row's start in a gap), the row on the line is taken if the mask shows it."""
        if det is None or det.mask is None or frame_row is None:
            return None
        h, pt = frame_row
        lat = (pose.x - pt[0]) * -math.sin(h) + (pose.y - pt[1]) * math.cos(h)
        mh, mw = det.mask.shape[:2]
        expected = image_line_from_row_pose(self.k.scaled(mw, mh), self.mount, wrap_angle(pose.yaw - h), lat)
        if expected is None:
            return None
        ml = scan_near(det.mask, *expected)
        if not ml.found:
            return None
        line = ml.scaled(det.width / mw, det.height / mh, det.width, det.height)
        if not self.follower.plausible(line):
            return None
        eor = end_of_row(det.mask, ml)
        eor_y = eor.scaled(det.height / mh).y if eor.found else None
        return RowView(line, ml, eor_y, "expected", det.width, det.height)

    def _gate(self, pose: Pose2D, view: RowView | None, frame_row, events: list[str]) -> RowView | None:
        """The view if it lies on the row line being followed (across and in direction), else None."""
        if view is None or frame_row is None:
            return view
        off, turned = self._offset_from_line(pose, view, frame_row)
        gate_m, gate_rad = self._row_gate()
        if off is not None and (abs(off) > gate_m or abs(turned) > gate_rad):
            c = self.config
            if abs(turned) <= gate_rad and c.neighbour_range[0] <= abs(off) <= c.neighbour_range[1]:
                self._neighbour_seen = True  # a row parallel to this one, beside it: still inside the field
            # entering a row or across a gap only the row on the line may be picked up, not a
            # neighbour, nor a line slanted across the rows (TSM pivoting on a gap's edge)
            if self._gap_since is None and not self._gate_reported:
                events.append(
                    f"the row in view is {off:+.2f} m, {math.degrees(turned):+.0f} deg off the row line: not taken (a neighbour?)"
                )
                self._gate_reported = True
            return None
        return view

    def _add_spacing_sample(self, det: Detection | None, view: RowView) -> None:
        if det is None or det.mask is None or view.mask_line is None or view.source != "tsm":
            return
        mh, mw = det.mask.shape[:2]
        hist = lateral_histogram(det.mask, self.k.scaled(mw, mh), self.mount, view.mask_line)
        if hist is not None:
            self._spacing_hist = hist if self._spacing_hist is None else self._spacing_hist + hist
            self._row_hist = hist if self._row_hist is None else self._row_hist + hist

    @property
    def row_spacing(self) -> float | None:
        """The row spacing seen beside the rows followed so far (m), or None."""
        return None if self._spacing_hist is None else spacing_from_histogram(self._spacing_hist)

    def _rows_resume(self, det: Detection | None, view: RowView) -> bool:
        """Do rows go on beyond this frame's EOR line (a gap across several rows, not a headland)?"""
        if det is None or det.mask is None or view.eor_y is None:
            return False
        mh = det.mask.shape[0]
        above, below = rows_beyond(det.mask, (view.eor_y + 0.5) * mh / det.height - 0.5)
        c = self.config
        return above > c.beyond_min and above > c.beyond_ratio * below

    def _turn_around(self, det: Detection | None, frame: CameraFrame | None, view: RowView) -> str | None:
        """O_F's vote around the row being followed: the detection's own where TSM found this row,
        else computed afresh around the line found near it (O_F around a neighbour says nothing)."""
        if det is None:
            return None
        if view.source == "tsm":
            return det.turn.turn
        if det.mask is None or view.mask_line is None:
            return None
        return turning_direction(det.mask, view.mask_line, self.config.orientation, frame.rgb if frame is not None else None).turn

    def _observe_row(self, pose: Pose2D, view: RowView) -> None:
        ln = view.line
        rp = row_pose_from_image_line(self.k.scaled(view.width, view.height), self.mount, ln.top_x, ln.bottom_x)
        if rp is None:
            return
        self.status.lateral_m, self.status.heading_error_deg = rp.lateral_offset, math.degrees(rp.heading_error)
        heading = wrap_angle(pose.yaw - rp.heading_error)
        nx, ny = -math.sin(heading), math.cos(heading)
        self._row_samples.append((heading, pose.x - rp.lateral_offset * nx, pose.y - rp.lateral_offset * ny))

    def _eor_distance(self, view: RowView) -> float | None:
        if view.eor_y is None:
            return None
        k = self.k.scaled(view.width, view.height)
        g = self.mount.ground_point(k, view.line.x_at(view.eor_y), view.eor_y)
        return None if g is None else g[0]

    # -- the step ----------------------------------------------------------------------------
    def step(self, dt: float, pose: Pose2D, frame: CameraFrame | None, det: Detection | None) -> FieldOutput:
        if self.outcome is not None:
            return FieldOutput(VelocityCommand.stop(), False, [], self.outcome)
        if self.switcher is not None:
            return self._step_switching(dt, pose, frame, det)
        return self._step_following(dt, pose, frame, det)

    def _step_following(self, dt: float, pose: Pose2D, frame: CameraFrame | None, det: Detection | None) -> FieldOutput:
        c, st = self.config, self.status
        st.behaviour, st.fsm_state = "row_following", None
        events: list[str] = []
        if self.row_start is None:
            self.row_start = (pose.x, pose.y)
            if st.row_index == 0 and self._row_prior is None:
                # the robot is set down at the start of the first row, roughly along it: until the
                # row is seen, a row far to the side of the robot or across its heading is a neighbour
                self._row_prior = RowPrior(pose.yaw, (pose.x, pose.y), c.start_gate, c.start_heading_gate_deg)
        prior_frame = self._row_frame()
        self._neighbour_seen = False
        view = self._gate(pose, self._row_view(det), prior_frame, events)
        if view is None:
            view = self._gate(pose, self._scan_expected(pose, det, prior_frame), prior_frame, events)
        st.view = view
        st.lateral_m = st.heading_error_deg = None
        line = view.line if view is not None else None
        if view is not None:
            self._observe_row(pose, view)
            self._add_spacing_sample(det, view)
            turn = self._turn_around(det, frame, view)
            if turn is not None:
                self._frames_with_row += 1
                self._turn_votes[turn] = self._turn_votes.get(turn, 0) + 1
        st.votes = dict(self._turn_votes)
        frame_row = self._row_frame()
        heading = frame_row[0] if frame_row else pose.yaw
        along = self._along(pose, heading)
        # end of row: a vote over recent frames of where on the ground the row ends
        speed = None
        dist = self._eor_distance(view) if view is not None else None
        if dist is not None and self.row_length is None and self._rows_resume(det, view):
            dist = None  # the first row's length is not known to doubt it: the rows beyond say it is a gap
        if det is not None:
            self._eor.append(None if dist is None else along + dist)
        st.eor_distance = dist
        ends = [e for e in self._eor if e is not None]
        confirmed_end: float | None = None
        if len(ends) >= c.eor_confirm:
            med = float(np.median(ends))
            agree = [e for e in ends if abs(e - med) <= c.eor_tolerance]
            if len(agree) >= c.eor_confirm:
                confirmed_end = float(np.median(agree))
        st.eor_doubted = False
        if confirmed_end is not None and self.row_length is not None and confirmed_end < self.row_length * (1 - c.gap_margin):
            st.eor_doubted = True
            if self._doubt_since is None:
                self._doubt_since = along
                events.append(f"EOR {confirmed_end - along:.1f} m ahead doubted: rows are {self.row_length:.1f} m (a gap?)")
            speed = c.doubt_speed
            if along - self._doubt_since < c.doubt_travel:
                confirmed_end = None
        elif confirmed_end is None and self._doubt_since is not None:
            self._doubt_since = None
            events.append("the doubted EOR was a gap: row goes on")
        out = self.follower.update(line, dt, speed)
        st.follow_status = out.status
        if confirmed_end is not None and confirmed_end - along <= c.eor_trigger:
            return self._start_switch(pose, frame, det, view, confirmed_end, heading, frame_row, events)
        if out.status == "tracking":
            if self._gap_since is not None:
                events.append(f"row found again after {along - self._gap_since:.1f} m")
            self._gap_since = self._neighbour_along = None
            return FieldOutput(out.cmd, True, events)
        if prior_frame is not None and out.status == "holding":
            # a frame or two without the row: steer along the row line, not on a stale command
            h, pt = prior_frame
            lat = (pose.x - pt[0]) * -math.sin(h) + (pose.y - pt[1]) * math.cos(h)
            cmd = hold_line_command(pose, h, lat, out.cmd.linear, c.switch.heading_gain, c.switch.lateral_gain)
            return FieldOutput(cmd, True, events)
        if prior_frame is not None and out.status in ("slowing", "lost"):
            # no row in view: a gap, as far as we know; drive on along the row line, slowly, looking
            if self._gap_since is None:
                self._gap_since = along
                events.append(f"no row in view {along:.1f} m into row {st.row_index + 1}: driving on along it (a gap?)")
            if self._neighbour_seen:
                self._neighbour_along = along
            # the rows beside this one go on: a gap in this row, however long, not the field's end
            since = self._gap_since if self._neighbour_along is None else max(self._gap_since, self._neighbour_along)
            reach = c.gap_travel if self.row_length is None else max(c.gap_travel, self.row_length + 1.0 - since)
            if self.row_length is not None and along >= self.row_length - 0.5 * c.eor_trigger:
                # the row should end about here and no end is in view: the end of the row by odometry
                events.append(f"no row in view near the known row end ({self.row_length:.1f} m): end of row by odometry")
                return self._start_switch(pose, frame, det, None, self.row_length, prior_frame[0], prior_frame, events)
            if along - since <= reach:
                h, pt = prior_frame
                lat = (pose.x - pt[0]) * -math.sin(h) + (pose.y - pt[1]) * math.cos(h)
                cmd = hold_line_command(pose, h, lat, c.doubt_speed, c.switch.heading_gain, c.switch.lateral_gain)
                return FieldOutput(cmd, True, events)
            return self._fail(
                f"row lost: no row in view for {along - self._gap_since:.1f} m, {along:.1f} m into row {st.row_index + 1}", events
            )
        if out.status == "lost":
            return self._fail(f"row lost at {along:.1f} m into row {self.status.row_index + 1}", events)
        return FieldOutput(out.cmd, True, events)

    def _offset_from_line(self, pose: Pose2D, view: RowView, frame_row) -> tuple[float | None, float]:
        """How far (m) the row in view lies from the row line being followed, and how far (rad)
        its direction is turned from the line's."""
        rp = row_pose_from_image_line(self.k.scaled(view.width, view.height), self.mount, view.line.top_x, view.line.bottom_x)
        if rp is None:
            return None, 0.0
        h, pt = frame_row
        lat = (pose.x - pt[0]) * -math.sin(h) + (pose.y - pt[1]) * math.cos(h)
        return lat - rp.lateral_offset * math.cos(pose.yaw - h), wrap_angle(pose.yaw - rp.heading_error - h)

    def _decide_direction(self) -> str | None:
        """The first row starts at a field edge (the paper's assumption): the side O_F names on
        enough frames, with the other side named on at most a quarter as many, wins. Shadows and
        weeds make O_F fall short of the threshold on many edge frames, so "none" frames do not
        vote against it; in the middle of the field O_F names a side on almost no frame."""
        v, c = self._turn_votes, self.config
        n = max(1, self._frames_with_row)
        for side in ("left", "right"):
            if v.get(side, 0) >= max(c.vote_min_frames, c.first_vote_share * n) and v.get(opposite(side), 0) <= v.get(side, 0) / 4:
                return side
        return None

    def _is_last_row(self, side: str) -> bool:
        c, idx = self.config, self.status.row_index
        if c.rows is not None:
            return idx >= c.rows - 1
        if idx == 0:
            return False
        # the edge is on the side the robot would turn to: O_F says turn the other way
        n = max(1, self._frames_with_row)
        edge_votes = self._turn_votes.get(opposite(side), 0)
        return edge_votes >= max(c.vote_min_frames, c.vote_share * n)

    def _last_row_evidence(self, side: str) -> list[str]:
        """Why O_F made this row the last, for the operator, and a warning when a row was seen
        beside it on the edge side over part of it: a field's outermost row with most of its
        plants missing looks like the field's edge to O_F (a real verge's boundary, which the
        network marks as a row, can look like such a row too, so this only informs)."""
        n, edge = max(1, self._frames_with_row), self._turn_votes.get(opposite(side), 0)
        out = [f"row {self.status.row_index + 1} is the last: O_F saw the field edge on the {side} on {edge}/{n} frames"]
        spacing = self.row_spacing
        if self._row_hist is not None and spacing is not None:
            left, right = neighbour_masses(self._row_hist, spacing)
            edge_side, other = (left, right) if side == "left" else (right, left)
            if other > 0 and edge_side >= self.config.beyond_last_share * other:
                out.append(
                    f"warning: a row {spacing:.2f} m to the {side} was in view over part of this row ({edge_side / other:.0%} as much as "
                    f"the row on the {opposite(side)}): if it is a row with gaps, give the number of rows to cover it (--rows)"
                )
        return out

    def _start_switch(self, pose, frame, det, view, end_along, heading, frame_row, events) -> FieldOutput:
        st, c = self.status, self.config
        if self.first_side is None:
            self.first_side = self._decide_direction()
            if self.first_side is None:
                v = self._turn_votes
                return self._fail(
                    f"turn direction unknown: O_F saw no field edge in the first row (left {v.get('left', 0)}, "
                    f"right {v.get('right', 0)}, none {v.get('none', 0)} frames); give the direction",
                    events,
                )
            st.direction_source = "O_F"
            events.append(f"initial turn {self.first_side} (O_F, {self._turn_votes[self.first_side]}/{self._frames_with_row} frames)")
        side = self.side_for_row(st.row_index)
        assert side is not None
        finish = self._is_last_row(side)
        if finish and c.rows is None:
            events.extend(self._last_row_evidence(side))
        if self.row_length is None:
            self.row_length = end_along
            st.row_length = end_along
        origin = frame_row[1] if frame_row else (pose.x, pose.y)
        # along-row coordinates of the switch are measured from the row-line point nearest the start line
        start = self.row_start or (pose.x, pose.y)
        u = (math.cos(heading), math.sin(heading))
        lat_start = (start[0] - origin[0]) * u[0] + (start[1] - origin[1]) * u[1]
        origin = (origin[0] + lat_start * u[0], origin[1] + lat_start * u[1])
        spacing = self.row_spacing
        prior = [s.d_r for s in self.switches if s.d_r is not None and s.state is RowSwitchState.DONE]
        if spacing is not None:
            # an earlier switch that took the row beyond a gap (before the spacing was known) must not teach the rest
            prior = [d for d in prior if abs(d - spacing) <= c.switch.dr_spacing_tolerance * spacing]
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
            fallback_dr=float(np.median(prior)) if prior else None,
            spacing=spacing,
            reference=reference,
            cross_scale=float(np.clip(np.median(self.cross_scales), 0.8, 1.3)) if self.cross_scales else 1.0,
        )
        self.switcher = RowSwitcher(plan, c.switch)
        self._switch_eor: list[float] = []
        self._g_gate_reported = False
        dist = end_along - self._along(pose, heading)
        apart = f" (rows {spacing:.2f} m apart)" if spacing is not None and not finish else ""
        events.append(f"EOR at {dist:.1f} m: {'last row' if finish else 'switching ' + side}{apart}")
        st.direction = side
        return self._step_switching(0.0, pose, frame, det, events, view)

    def _reentry_odom(self, pose: Pose2D, frame: CameraFrame | None, det: Detection | None, view: RowView | None, side: str):
        st = self.status
        if frame is None or det is None or det.mask is None or view is None or view.mask_line is None or view.eor_y is None:
            return None
        mh, mw = det.mask.shape[:2]
        eor_mask = (view.eor_y + 0.5) * mh / det.height - 0.5
        r = reentry_point(det.mask, view.mask_line, eor_mask, side, frame.depth, frame.intrinsics)
        if not r.found or r.point_3d is None:
            return None
        st.reentry_px = ((r.x + 0.5) * det.width / mw - 0.5, (r.y + 0.5) * det.height / mh - 0.5)
        fx, fy, _ = self.mount.to_robot(r.point_3d)
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        return (pose.x + c * fx - s * fy, pose.y + s * fx + c * fy)

    @staticmethod
    def _target_line(sw: RowSwitcher) -> tuple[float, tuple[float, float]]:
        """The next row's line, as a row frame: the last row's direction reversed, d_r across."""
        assert sw.d_r is not None
        h, (ox, oy), d = sw.plan.row_heading, sw.plan.origin, sw.sign * sw.d_r
        return wrap_angle(h + math.pi), (ox - d * math.sin(h), oy + d * math.cos(h))

    def _step_switching(self, dt, pose, frame, det, events: list[str] | None = None, view: RowView | None = None) -> FieldOutput:
        sw, st = self.switcher, self.status
        assert sw is not None
        events = events or []
        st.behaviour = "row_switching"
        if view is None:
            view = self._row_view(det)
        if view is not None and sw.state is RowSwitchState.G_REENTER and sw.d_r is not None:
            # only the next row may pull the robot in: not a neighbour seen across a gap in it, nor
            # a line slanted across the rows (TSM joining a neighbour to the row's first plants)
            off, turned = self._offset_from_line(pose, view, self._target_line(sw))
            gate_rad = math.radians(self.config.row_prior_heading_gate_deg)
            if off is not None and (abs(off) > self.config.reentry_gate * sw.d_r or abs(turned) > gate_rad):
                if not self._g_gate_reported:
                    deg = math.degrees(turned)
                    events.append(f"re-entry: the row in view is {off:+.2f} m, {deg:+.0f} deg off the next row: driving on towards it")
                    self._g_gate_reported = True
                view = None
        st.view = view
        st.lateral_m = st.heading_error_deg = st.eor_distance = None
        row_found = view is not None
        steer = None
        if sw.state in (RowSwitchState.A_EOR_DETECTED, RowSwitchState.B_EXIT_ROW, RowSwitchState.G_REENTER) and det is not None:
            if dt > 0:
                fo = self.follower.update(view.line if view else None, dt, self.config.switch.exit_speed)
                steer = fo.cmd.angular if fo.status == "tracking" else None
        reentry = self._reentry_odom(pose, frame, det, view, sw.plan.side) if "reentry" in sw.needs else None
        sim = None
        if "similarity" in sw.needs and frame is not None and sw.state is RowSwitchState.B_EXIT_ROW:
            sim = float(self.similarity.score(frame.rgb).score)
            st.similarity = sim
        if sw.state in (RowSwitchState.A_EOR_DETECTED, RowSwitchState.B_EXIT_ROW) and view is not None:
            d = self._eor_distance(view)
            st.eor_distance = d
            if d is not None and self.row_start is not None:
                self._switch_eor.append(self._along(pose, sw.plan.row_heading) + d)
                if len(self._switch_eor) >= 3:
                    sw.refine_eor(float(np.median(self._switch_eor[-5:])))
        if sw.state is RowSwitchState.G_REENTER and view is not None and len(self._g_shortfall) < 5:
            # where the next row is, seen from the headland: how far short of it (or past it) E ended
            rp = row_pose_from_image_line(self.k.scaled(view.width, view.height), self.mount, view.line.top_x, view.line.bottom_x)
            if rp is not None:
                self._g_shortfall.append(sw.sign * rp.lateral_offset)
        before = sw.state
        out = sw.step(SwitchInput(dt, pose, row_found, steer, reentry, sim))
        st.fsm_state = sw.state.value if sw.active else None
        st.d_r = sw.d_r
        if out.event:
            events.append(out.event)
        if sw.state is RowSwitchState.G_REENTER and before is not RowSwitchState.G_REENTER:
            self.follower.reset()
        if sw.state is RowSwitchState.FAILED:
            self.switches.append(sw)
            self.switcher = None
            return self._fail(sw.failure or "row switch failed", events)
        if sw.state is RowSwitchState.DONE:
            self.switches.append(sw)
            self.switcher = None
            if self._g_shortfall and sw.d_r is not None and not sw.plan.finish:
                target = sw.d_r * sw.plan.cross_scale
                achieved = target - float(np.median(self._g_shortfall))
                if achieved > 0.1:
                    self.cross_scales.append(target / achieved)  # odometry metres per true metre crossed
            self._g_shortfall = []
            if sw.plan.finish:
                self.outcome = "done"
                st.behaviour, st.fsm_state = "done", None
                return FieldOutput(VelocityCommand.stop(), False, events + [f"row {st.row_index + 1} done"], "done")
            events.append(f"row {st.row_index + 1} done")
            st.row_index += 1
            # the next row starts on the line where the last one ended, parallel to it, d_r across
            h = sw.plan.row_heading
            e = sw.plan.eor_along
            self.row_start = (sw.plan.origin[0] + e * math.cos(h), sw.plan.origin[1] + e * math.sin(h))
            prior = None
            if sw.d_r is not None:
                nx, ny = -math.sin(h), math.cos(h)
                d = sw.sign * sw.d_r
                point = (self.row_start[0] + d * nx, self.row_start[1] + d * ny)
                gate = self.config.reentry_gate * sw.d_r
                prior = RowPrior(wrap_angle(h + math.pi), point, gate, self.config.row_prior_heading_gate_deg)
            self._new_row(prior)
            st.direction = self.side_for_row(st.row_index)
            st.behaviour, st.eor_distance, st.similarity, st.reentry_px = "row_following", None, None, None
            return FieldOutput(out.cmd, True, events)
        return FieldOutput(out.cmd, bool(sw.needs & {"frame"}), events)

    def _fail(self, cause: str, events: list[str]) -> FieldOutput:
        self.outcome = f"failed: {cause}"
        self.status.behaviour = "failed"
        return FieldOutput(VelocityCommand.stop(), False, events + [cause], self.outcome)
