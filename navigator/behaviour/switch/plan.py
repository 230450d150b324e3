"""What a row switch is told and what it answers: its configuration, the plan made when the
row's end is confirmed, each step's input and output, and what it needs from the next frame."""

from __future__ import annotations

from dataclasses import dataclass, field

from navigator.core.geometry import Line2D
from navigator.core.messages import RowSwitchState
from navigator.robot.body import HEXMAN
from navigator.robot.protocols import Pose2D, VelocityCommand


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
    short_end_warn_m: float = 0.5  # a row end seen this much short of it: a warning (less: a notice; the robot drives on to it)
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
    remembered: float | None = None  # ω along a bending row's remembered stretch where no row is tracked in view (A, B)


@dataclass(frozen=True)
class SwitchOutput:
    cmd: VelocityCommand
    state: RowSwitchState
    event: str | None = None
    failure: str | None = None
    warning: str | None = None  # for the operator to look at, in words (the camera missed the row's last plants)
    warning_severity: str = "warning"  # navigator.core.messages.Severity: "notice" where the robot saw to it itself


@dataclass(frozen=True)
class SwitchNeeds:
    """What the switch wants from the next step's frame, as its current state says."""

    frame: bool = False  # a camera frame
    steer: bool = False  # the row follower's steering on the row in view (leaving the row, entering the next)
    reentry: bool = False  # the next row's re-entry point R, from the mask and the depth
    similarity: bool = False  # the frame's similarity to the reference image of the row's end
    row_end: bool = False  # a closer look at the row's end, while it is in view
    next_row: bool = False  # the row in view, checked against the next row's line (and how far E fell short of it)
