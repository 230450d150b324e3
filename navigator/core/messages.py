"""The navigator's typed messages: commands in, one state out per step.

Defined once for every side that talks to the navigator (a test, the trial, the supervisor
over its channel, an operator's keyboard): all are pydantic models that round-trip through
JSON. Commands carry a ``type`` tag, so ``parse_command`` reads any of them from a dict.
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, field_validator

from navigator.core.job import FieldJob


class Mode(str, Enum):
    IDLE = "idle"
    AUTO = "auto"
    PAUSED = "paused"
    MANUAL = "manual"
    ESTOP = "estop"
    FAULT = "fault"
    DONE = "done"


class Behaviour(str, Enum):
    """What the navigator is doing within its mode."""

    IDLE = "idle"
    ROW_FOLLOWING = "row_following"
    ROW_SWITCHING = "row_switching"
    MANUAL = "manual"
    DONE = "done"
    FAILED = "failed"


class RowSwitchState(str, Enum):
    """The row switch's states, each named after the position the robot drives to (the
    paper's A..G), and its two ends. The letters live here and nowhere else."""

    A_EOR_DETECTED = "A"
    B_EXIT_ROW = "B"
    C_ENTER_HEADLAND = "C"
    D_TURN_1 = "D"
    E_CROSS = "E"
    F_TURN_2 = "F"
    G_REENTER = "G"
    DONE = "done"
    FAILED = "failed"


SWITCH_POSITIONS = tuple(s for s in RowSwitchState if s not in (RowSwitchState.DONE, RowSwitchState.FAILED))  # A..G, in order


class Sensor(str, Enum):
    """A robot's input that the navigator checks before it steers on it."""

    CAMERA = "camera"
    DEPTH = "depth"
    ODOMETRY = "odometry"


class Severity(str, Enum):
    """How much an operator's notice asks of them: recorded only, look and listen, or take over."""

    NOTICE = "notice"
    WARNING = "warning"
    TAKEOVER_REQUEST = "takeover_request"


class AlertKind(str, Enum):
    """What a deviation alert is about (``navigator.behaviour.deviation``)."""

    OFF_ROW = "off_row"  # the robot well off its row, or turned from it
    STEERING = "steering"  # the steering at its limit for a while
    LINE_JUMP = "line_jump"  # the followed line jumped by a share of the row spacing (a neighbour?)
    WEAK_ROW = "weak_row"  # the row barely in the mask
    WHEEL_ON_ROW = "wheel_on_row"  # a wheel's track will cross the row seen ahead
    STUCK = "stuck"  # driven, yet the wheels do not turn
    SLIP = "slip"  # odometry and the IMU, or odometry and the camera, disagree
    ROW_LOST = "row_lost"  # no row for longer than a gap: the operator is asked
    ROW_END = "row_end"  # the row's end, or the rows beside the last one, need a look
    REENTRY = "reentry"  # the next row not where the switch expected it
    FIELD_END = "field_end"  # the job's row count and O_F disagree at a headland (or O_F's edge beside rows): the operator chooses
    FIRST_TURN = "first_turn"  # the job's first turn is not the one O_F saw


class Choice(str, Enum):
    """An operator's answer to a headland's question (``AlertKind.FIELD_END``)."""

    CONTINUE = "continue"  # the field goes on: switch to the next row
    END = "end"  # the field ends here: leave the row and finish


CHOICES: dict[AlertKind, tuple[Choice, ...]] = {AlertKind.FIELD_END: (Choice.CONTINUE, Choice.END)}  # the alerts that ask


class _Cmd(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    source: str = "operator"  # who sent it (shown in events; the navigator does not care)


class Start(_Cmd):
    type: Literal["start"] = "start"
    job: FieldJob | None = None  # what the operator tells of the field (None: the configuration's defaults)


class Stop(_Cmd):
    type: Literal["stop"] = "stop"


class Pause(_Cmd):
    type: Literal["pause"] = "pause"


class Resume(_Cmd):
    type: Literal["resume"] = "resume"


class Takeover(_Cmd):
    type: Literal["takeover"] = "takeover"


class Release(_Cmd):
    type: Literal["release"] = "release"


class Motion(BaseModel):
    """A velocity an operator asks for (finite numbers; the robot's limits are its own)."""

    v: float  # m/s, forward positive
    w: float  # rad/s, counter-clockwise (left) positive

    @field_validator("v", "w")
    @classmethod
    def _finite(cls, x: float) -> float:
        if not math.isfinite(x):
            raise ValueError("must be a finite number")
        return x


class Teleop(_Cmd, Motion):
    type: Literal["teleop"] = "teleop"


class EStop(_Cmd):
    type: Literal["estop"] = "estop"


class EStopReset(_Cmd):
    type: Literal["estop_reset"] = "estop_reset"


class Acknowledge(_Cmd):
    """The operator has seen a warning: it stops calling (it stays listed until its cause clears)."""

    type: Literal["ack"] = "ack"
    alert: int


class Choose(_Cmd):
    """The operator's answer to an alert that asks (continue the field, or end it): a run held for
    it goes on."""

    type: Literal["choose"] = "choose"
    alert: int
    choice: Choice


class Place(_Cmd):
    """Set the robot down at the start of a row of the field run (a simulator's hand; a real robot
    is driven there by takeover). Between runs only."""

    type: Literal["place"] = "place"
    row: int = Field(ge=1, le=10000)


Command = Annotated[
    Start | Stop | Pause | Resume | Takeover | Release | Teleop | EStop | EStopReset | Acknowledge | Choose | Place,
    Field(discriminator="type"),
]
_command_adapter: TypeAdapter = TypeAdapter(Command)


def parse_command(data: dict | str | bytes) -> Command:
    """A command from a dict or JSON text (raises pydantic.ValidationError when invalid)."""
    if isinstance(data, (str, bytes)):
        return _command_adapter.validate_json(data)
    return _command_adapter.validate_python(data)


class CommandResult(BaseModel):
    model_config = ConfigDict(frozen=True)
    accepted: bool
    mode: Mode
    message: str


class _State(BaseModel):
    model_config = ConfigDict(frozen=True)


class PoseMsg(_State):
    x: float
    y: float
    yaw: float = Field(description="rad")


class CmdMsg(_State):
    v: float
    w: float


class PerceptionMsg(_State):
    """This step's perception, in the camera image's pixels (None where not seen or not run)."""

    row_found: bool = False
    row_source: str | None = Field(None, description="'tsm', or 'tracked' when TSM jumped and the row was found near the last line")
    A: tuple[float, float] | None = Field(None, description="anchor (top point) of the central row")
    P_r: tuple[float, float] | None = Field(None, description="bottom point of the central row")
    top_x: float | None = Field(None, description="the row line at the image's top row")
    dtheta_deg: float | None = Field(None, description="Δθ")
    dl_px: float | None = Field(None, description="ΔL_x2")
    eor_y: float | None = Field(None, description="EOR line")
    lateral_m: float | None = Field(None, description="the robot's cross-track offset from the row seen by the camera (left positive)")
    heading_error_deg: float | None = Field(None, description="and its heading error against the row (turned left positive)")
    eor_distance_m: float | None = None
    eor_doubted: bool = False
    reentry: tuple[float, float] | None = Field(None, description="R")
    d_r: float | None = None
    row_spacing_m: float | None = Field(None, description="the spacing of the rows beside the ones followed (checks d_r)")
    similarity: float | None = None
    o_f: float | None = None
    turn: str | None = Field(None, description="this frame's O_F decision")
    image_size: tuple[int, int] | None = Field(None, description="(width, height)")


class TimingsMsg(_State):
    capture_ms: float = 0.0
    perception_ms: float = 0.0
    behaviour_ms: float = 0.0


class SensorMsg(_State):
    """One input of a robot on the wire: how often it arrives and how old its latest sample is."""

    name: str = Field(description="color, depth, camera_info, odom, imu, ...")
    topic: str
    rate_hz: float
    age_s: float | None = Field(description="None: nothing received yet")
    ok: bool = Field(description="within its timeout (or not needed)")
    status: Literal["waiting", "ok", "silent"] = Field(
        "ok", description="waiting: never heard (no publisher found, or none of its samples yet); ok; silent: heard, then quiet"
    )
    publishers: int | None = Field(None, description="writers found on the topic (discovery)")


class OperatorNotice(_State):
    """The run's latest word to the operator: how severe, and what, in words."""

    severity: Severity
    message: str
    t: float = Field(description="robot time it was raised")


class AlertMsg(_State):
    """An alert to the operator: what, how severe, why in words, and where the robot was."""

    id: int = Field(description="the alert's number in this run")
    kind: AlertKind
    severity: Severity
    cause: str = Field(description="why, in words")
    t: float = Field(description="robot time it was raised")
    pose: PoseMsg = Field(description="the estimated pose then")
    row: int = Field(description="1-based row then")
    fsm_state: str | None = Field(None, description="the switch state then (A..G), if switching")
    frame: int | None = Field(None, description="the camera frame it was raised on")
    acknowledged: bool = False
    choices: list[Choice] = Field(default_factory=list, description="what the operator may answer (POST /api/alerts/{id}/choose)")


class ProgressMsg(_State):
    """How far the field is: rows done of the job's rows, the area, the time, the time left."""

    rows_done: int = Field(description="rows of the field done (those before the start row included)")
    rows_total: int | None = Field(None, description="the field's rows (the job's count; None: O_F decides the last row)")
    start_row: int = Field(1, description="the row this run began at (1-based)")
    area_ha: float | None = Field(None, description="hectares covered: rows done x row length x row spacing (None: not known yet)")
    elapsed_s: float = Field(description="seconds of robot time since this run's start")
    speed_mps: float = Field(description="this run's mean speed: the distance driven over the time elapsed")
    time_left_s: float | None = Field(None, description="the rows left at this run's time per row so far (None: no row done or no count)")
    row_length_m: float | None = Field(None, description="the row length, measured (or saved with the field)")
    row_spacing_m: float | None = Field(None, description="the row spacing, measured (or saved with the field)")
    headland_m: float | None = Field(None, description="how far beyond the rows' ends the turns went (measured)")
    first_turn: Literal["left", "right"] | None = Field(None, description="the turn at the end of row 1, once known")
    last_row_by: Literal["count", "o_f", "operator"] | None = Field(None, description="who decided the last row, once decided")
    first_turn_by: Literal["job", "o_f"] | None = Field(None, description="who decided the first turn, once decided")


class NavigatorState(_State):
    """One step of the navigator, everything an operator's screen shows."""

    t: float = Field(description="seconds on the robot's clock")
    frame: int | None = Field(description="camera frame index of this step (None: no frame this step)")
    mode: Mode = Field(description="idle, auto, paused, manual, estop, fault or done")
    behaviour: Behaviour = Field(description="what the navigator does within its mode")
    fsm_state: str | None = Field(description="A...G while switching rows")
    row_index: int = Field(description="0-based row being covered")
    rows_done: int = Field(description="rows covered so far in this run")
    direction: str | None = Field(description="the next turn: left or right")
    direction_source: str | None = Field(description="'O_F' or 'user'")
    pose: PoseMsg = Field(description="estimate: odometry position, fused heading (odometry frame)")
    pose_odom: PoseMsg = Field(description="wheel odometry alone")
    pose_true: PoseMsg | None = Field(None, description="ground truth, when simulated")
    cmd: CmdMsg = Field(description="the velocity command of this step (m/s, rad/s)")
    perception: PerceptionMsg = Field(description="this step's perception, in the camera image's pixels")
    timings: TimingsMsg = Field(description="what capture, perception and behaviour took, ms")
    event: str = Field(description="the last human-readable event")
    warning: str | None = Field(None, description="the run's latest warning for the operator (events that begin 'warning:')")
    cause: str | None = Field(None, description="why the run ended (fault, stop, e-stop, done)")
    manual_by: str | None = Field(None, description="who holds manual control")
    planned_path: list[tuple[float, float]] | None = Field(
        None, description="the row switch still ahead, in the frame of pose_true (else pose)"
    )
    robot: str = Field("sim", description="the robot's kind: sim, ros2, replay")
    sensors: list[SensorMsg] | None = Field(None, description="a robot on the wire: each topic's rate and age")
    latency_ms: float | None = Field(None, description="camera stamp to published command, this step (a robot on the wire)")
    sensor_fault: str | None = Field(
        None, description="a sensor not steered on now ('camera: black frames'); lasting 0.5 s, it pauses the run"
    )
    fault_sensor: Sensor | None = Field(None, description="which sensor that is")
    notice: OperatorNotice | None = Field(None, description="the warning above, typed: its severity and message")
    alerts: list[AlertMsg] = Field(default_factory=list, description="the alerts active now, most severe first")
    progress: ProgressMsg | None = Field(None, description="the field's progress (None: no run yet)")
