"""The deviation monitor's vocabulary: its thresholds (one source of truth, served to the
dashboard), one step of what the robot knows, and the alerts it proposes and changes."""

from __future__ import annotations

from dataclasses import dataclass, field

from navigator.behaviour.plant_map import PlantMapConfig
from navigator.core.messages import AlertKind, Severity

RANK = {Severity.NOTICE: 0, Severity.WARNING: 1, Severity.TAKEOVER_REQUEST: 2}


@dataclass(frozen=True)
class DeviationConfig:
    """The monitor's thresholds: one source of truth, served to the dashboard (``/api/config``)."""

    lateral_warn_m: float = 0.08  # the robot this far off its row: a warning
    lateral_takeover_m: float = 0.14  # this far: a takeover request (a wheel at the plants)
    return_s: float = 1.0  # off by less, but back within lateral_warn_m this soon on the robot's heading: no warning
    heading_warn_deg: float = 12.0
    heading_takeover_deg: float = 25.0
    steering_limit_s: float = 0.8  # the steering at its limit this long: a warning
    jump_share: float = 0.4  # the followed line moving this share of the row spacing between frames
    support_min: float = 0.35  # the share of the line's length the mask carries the row on: below it, weak
    wheel_inner_m: float = 0.17  # the wheels' inner edges from the robot's centre line (track 0.42, wheels 0.08)
    wheel_outer_m: float = 0.25  # and their outer edges
    plant_margin_m: float = 0.04  # a plant's half width beside a wheel
    wheel_warn_s: float = 2.0  # a wheel predicted to cross the row within this: a warning
    wheel_takeover_s: float = 0.8  # within this: a takeover request
    same_row_share: float = 0.5  # a row seen nearer the followed one than this share of the spacing is the followed row
    rows_parallel_deg: float = 5.0  # a row seen turned more from the followed one: TSM's chord across a curve, not a row
    wheel_front_m: float = 0.17  # the front wheels ahead of the robot's centre (wheelbase 0.34)
    plant_warn_s: float = 3.0  # a crop plant off the row line in a wheel's track, reached within this: a warning
    plants: PlantMapConfig = field(default_factory=PlantMapConfig)  # which plants off the row line are crop plants
    drift_min_rate: float = 0.12  # m/s: the straddled row moving across faster than the camera's noise makes it seem to
    sideways_min_rate: float = 0.06  # m/s: the plants in view sliding across this fast (a sideslip odometry does not count)
    sideslip_warn_rate: float = 0.08  # m/s: the plants in view sliding across this fast in a row, even before it is entered: a warning
    unseen_track_s: float = 3.0  # s the straddled row is carried on by that slide while no row is in view
    drift_step_m: float = 0.05  # the straddled row moving more between frames is another line (a 30 cm push in 1 s moves it 3 cm a frame)
    drift_t: float = 3.0  # ...and by this many standard errors of the fitted rate (a steady drift, not the jitter)
    stuck_speed: float = 0.02  # m/s the wheels measure below while driven...
    stuck_command: float = 0.1  # ...at least this
    stuck_warn_s: float = 1.5
    stuck_takeover_s: float = 3.0
    slip_rate: float = 0.15  # rad/s between odometry's and the IMU's turning
    ground_slip_share: float = 0.7  # the row's plants passing the camera slower than this share of odometry's speed: slip
    ground_slip_min_v: float = 0.1  # m/s odometry counts, at least, for that check
    settle_m: float = 0.4  # a new row's first metres: the robot is still entering it (no off-row alerts)...
    entered_lateral_m: float = 0.04  # ...and until it has been on the row's line (this near it...
    entered_heading_deg: float = 5.0  # ...and turned less than this from it)...
    settle_max_m: float = 1.5  # ...or this far into the row
    settle_bend_max_m: float = 3.0  # ...but on a bending row, until its tangent is known (the chord is off the row), or this far
    raise_after_s: float = 0.3  # a cause held this long raises its alert
    wheel_raise_after_s: float = 0.15  # a wheel about to reach a row: sooner
    clear_after_s: float = 1.0  # gone this long, it clears


@dataclass(frozen=True)
class DeviationSignals:
    """One step of what the robot knows (None: not known this step)."""

    t: float
    in_row: bool  # following a row (not switching, not by hand)
    along: float | None = None  # m driven into the row (odometry)
    lateral_m: float | None = None  # the robot left of the row it follows (camera)
    heading_deg: float | None = None  # turned left of it
    row_line: tuple[float, float] | None = None  # (left of it m, turned left deg): the row line followed (odometry; known unseen)
    rows_seen: tuple[tuple[float, float], ...] = ()  # (robot left of it m, turned left of it deg) of each row seen: TSM's and the followed
    plants_ahead: tuple[tuple[float, float], ...] = ()  # crop plants seen off the row line (forward, left m; robot frame)
    steering_saturated: bool = False
    row_spacing: float | None = None
    chord_on_bend: bool = False  # the row bends, and its place is TSM's chord this step (its tangent not yet known): off by the bend
    support: float | None = None  # the row's support in the mask (0-1)
    eor_along: float | None = None  # where the row's end is seen, along the row (odometry frame)
    speed: float = 0.3  # m/s forward, commanded
    commanded_v: float = 0.0
    odom_v: float = 0.0
    odom_w: float = 0.0
    imu_w: float | None = None
    ground_sideways: float | None = None  # m/s the plants in view move to the robot's left (it slides right)
    ground_motion: tuple[float, float] | None = None  # (m/s the row's plants pass the camera, m/s odometry counted) over the last second
    motion_known: bool = True  # False: no odometry (a replayed video): no stuck or slip verdict


@dataclass(frozen=True)
class Candidate:
    kind: AlertKind
    severity: Severity
    cause: str
    instant: bool = False  # an event of one step (a jump, a row lost, a check's warning): raised at once


@dataclass(frozen=True)
class AlertChange:
    kind: AlertKind
    severity: Severity | None  # None: cleared
    cause: str


def side(lateral: float) -> str:
    return "left" if lateral > 0 else "right"
