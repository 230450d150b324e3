"""The run's alerts: the deviation monitor's changes, numbered, with where the robot was; what
the operator did about them (acknowledged, taken over, resumed); and every alert with its
resolution for the run's record. What an alert does is the navigator's: a warning slows the
robot in its row, a takeover request stops it and holds the run."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from navigator.behaviour.deviation import RANK, AlertChange, Candidate, DeviationConfig, DeviationMonitor, DeviationSignals
from navigator.behaviour.plant_map import GroundMotion, PlantMap, vegetation_blobs
from navigator.core.messages import CHOICES, AlertKind, AlertMsg, Choice, PoseMsg, Severity


@dataclass(frozen=True)
class Where:
    """The robot when an alert is raised."""

    t: float
    pose: PoseMsg
    row: int  # 1-based
    fsm_state: str | None
    frame: int | None


@dataclass
class AlertRecord:
    """An alert and what became of it, for the run's record (``run.json``'s ``alerts``)."""

    alert: AlertMsg
    resolution: str | None = None  # cleared, acknowledged, taken_over, resumed, run_ended
    resolved_t: float | None = None
    history: list[dict] = field(default_factory=list)  # escalations and acknowledgements, with their times

    def as_json(self) -> dict:
        return {**self.alert.model_dump(mode="json"), "resolution": self.resolution, "resolved_t": self.resolved_t, "history": self.history}


class AlertBoard:
    def __init__(self, config: DeviationConfig | None = None) -> None:
        self.config = config or DeviationConfig()
        self.monitor = DeviationMonitor(self.config)
        self.active: dict[AlertKind, AlertRecord] = {}
        self.records: list[AlertRecord] = []
        self._next = 1

    def reset(self) -> None:
        """A new run: no alert, nothing held against it."""
        self.monitor.clear()
        self.active.clear()
        self.records = []
        self._next = 1

    def step(self, signals: DeviationSignals, where: Where, extra: list[Candidate] | None = None) -> list[AlertChange]:
        changes = self.monitor.update(signals, extra)
        for ch in changes:
            rec = self.active.get(ch.kind)
            if ch.severity is None:
                if rec is not None:
                    self._resolve(rec, "cleared", where.t)
                continue
            if rec is not None:  # escalated
                rec.alert = rec.alert.model_copy(update={"severity": ch.severity, "cause": ch.cause, "acknowledged": False})
                rec.history.append({"t": round(where.t, 2), "severity": ch.severity.value, "cause": ch.cause})
                continue
            msg = AlertMsg(id=self._next, kind=ch.kind, severity=ch.severity, cause=ch.cause, t=where.t, pose=where.pose,
                           row=where.row, fsm_state=where.fsm_state, frame=where.frame, choices=list(CHOICES.get(ch.kind, ())))  # fmt: skip
            self._next += 1
            rec = AlertRecord(msg)
            self.active[ch.kind] = rec
            self.records.append(rec)
        return changes

    def _resolve(self, rec: AlertRecord, how: str, t: float | None) -> None:
        rec.resolution, rec.resolved_t = how, None if t is None else round(t, 2)
        self.active.pop(rec.alert.kind, None)

    def acknowledge(self, alert_id: int, t: float) -> bool:
        """The operator has seen a warning or a notice: it stops calling. A takeover request is not
        acknowledged away: it stays until the operator takes over or resumes."""
        for rec in self.active.values():
            if rec.alert.id == alert_id and rec.alert.severity is not Severity.TAKEOVER_REQUEST:
                rec.alert = rec.alert.model_copy(update={"acknowledged": True})
                rec.history.append({"t": round(t, 2), "acknowledged": True})
                return True
        return False

    def asking(self, alert_id: int, choice: Choice) -> AlertRecord | None:
        """The active alert ``alert_id`` if it offers ``choice``."""
        for rec in self.active.values():
            if rec.alert.id == alert_id and choice in rec.alert.choices:
                return rec
        return None

    def chosen(self, rec: AlertRecord, choice: Choice, t: float) -> None:
        """The operator answered the alert: resolved by their choice (the cause is gone with it)."""
        rec.history.append({"t": round(t, 2), "choice": choice.value})
        self._resolve(rec, f"chose_{choice.value}", t)
        self.monitor.clear(rec.alert.kind)

    def acted_on(self, how: str, t: float) -> None:
        """The operator took over, or resumed the held run: its takeover requests are resolved (the
        monitor forgets them: a cause still there raises a fresh one)."""
        for rec in [r for r in self.active.values() if r.alert.severity is Severity.TAKEOVER_REQUEST]:
            self._resolve(rec, how, t)
            self.monitor.clear(rec.alert.kind)

    def end(self, t: float | None) -> None:
        for rec in list(self.active.values()):
            self._resolve(rec, "run_ended", t)
        self.monitor.clear()

    @property
    def listed(self) -> list[AlertMsg]:
        """The active alerts, most severe first, then the newest."""
        return sorted((r.alert for r in self.active.values()), key=lambda a: (-RANK[a.severity], -a.t))

    def worst(self) -> AlertMsg | None:
        alerts = self.listed
        return alerts[0] if alerts else None

    def takeover_request(self) -> AlertMsg | None:
        a = self.worst()
        return a if a is not None and a.severity is Severity.TAKEOVER_REQUEST else None

    def warning(self) -> bool:
        return any(r.alert.severity is Severity.WARNING for r in self.active.values())


class TurnRates:
    """Odometry's and the IMU's turning rates over the last half second (one IMU reading's noise
    over one step would pass for slip)."""

    WINDOW_S = 0.5

    def __init__(self) -> None:
        self.samples: list[tuple[float, float, float | None]] = []  # (t, odometry yaw, imu yaw)

    def add(self, t: float, odom_yaw: float, imu_yaw: float | None) -> tuple[float, float | None]:
        self.samples.append((t, odom_yaw, imu_yaw))
        while len(self.samples) > 2 and t - self.samples[1][0] >= self.WINDOW_S:
            self.samples.pop(0)
        t0, o0, i0 = self.samples[0]
        span = t - t0
        if span < self.WINDOW_S * 0.8:
            return 0.0, None

        def rate(a: float, b: float) -> float:
            return math.atan2(math.sin(b - a), math.cos(b - a)) / span

        return rate(o0, odom_yaw), (rate(i0, imu_yaw) if i0 is not None and imu_yaw is not None else None)


@dataclass(frozen=True)
class Effect:
    hold: str | None = None  # a takeover request: the run holds with this cause
    slow: bool = False  # a warning while following a row: the robot slows


class DeviationWatch:
    """Between the field automation and the drive: builds the monitor's signals from the
    automation's report and the robot's motion, keeps the alerts, and says what they do (unless
    ``act`` is off: alerts raised and recorded, the robot left alone, as a benchmark measures)."""

    def __init__(self, config: DeviationConfig | None = None, act: bool = True) -> None:
        self.board = AlertBoard(config)
        self.act = act
        self.rates = TurnRates()
        self.plants = PlantMap(self.board.config.plants)
        self.motion = GroundMotion(self.board.config.plants)

    def reset(self) -> None:
        self.board.reset()
        self.rates = TurnRates()
        self.plants.reset()
        self.motion.reset()

    def forget_ground(self) -> None:
        """The operator drove the robot: what was placed in the odometry frame before may not be
        where odometry now puts it (a sideslip it never counted moved the robot off its row)."""
        self.plants.reset()
        self.motion.reset()

    def _plants(self, now: float, automation, sight, pose, signals: DeviationSignals) -> DeviationSignals:
        """The plants in view: how fast they pass the camera (whenever a frame comes), and, while
        the robot follows its row past its first metres (where the row line is known), the crop
        plants off the row line the wheels may meet, forgotten when it leaves the row. Without
        odometry (a replayed video) neither: the pose that would place them stands still."""
        st, c = automation.status, self.board.config
        if not signals.motion_known:
            return signals
        blobs = None
        if sight.frame is not None:
            blobs = vegetation_blobs(sight.frame.rgb, automation.ground.k, automation.ground.mount, c.plants)
            self.motion.observe(now, blobs, pose)
        if not signals.in_row or signals.along is None or signals.along < c.settle_m:
            self.plants.reset()
            return replace(signals, ground_motion=self.motion.speeds(now), ground_sideways=self.motion.sideways(now))
        if blobs is not None:
            known = st.lateral_m is not None and st.heading_error_deg is not None
            self.plants.observe(blobs, pose, (st.lateral_m, math.radians(st.heading_error_deg)) if known else None)
        m = self.motion
        return replace(signals, plants_ahead=self.plants.ahead(pose), ground_motion=m.speeds(now), ground_sideways=m.sideways(now))

    def step(self, now: float, automation, sight, pose, reading, commanded_v: float, events: list) -> Effect:
        from navigator.core.events import JobNotice, OperatorWarning, ReentryDoubt

        st = automation.status
        odom_w, imu_w = self.rates.add(now, reading.pose.yaw, reading.imu_yaw)
        signals = replace(
            automation.deviation_signals(now, sight.det),
            commanded_v=commanded_v,
            odom_v=reading.linear,
            odom_w=odom_w,
            imu_w=imu_w,
            motion_known=reading.motion_known,
        )
        signals = self._plants(now, automation, sight, pose, signals)
        extra = []
        if st.help_needed is not None:
            extra.append(Candidate(AlertKind.ROW_LOST, Severity.TAKEOVER_REQUEST, st.help_needed, instant=True))
        if st.question is not None:
            extra.append(Candidate(AlertKind.FIELD_END, Severity.TAKEOVER_REQUEST, st.question, instant=True))
        for e in events:
            if isinstance(e, OperatorWarning):
                extra.append(Candidate(AlertKind.ROW_END, Severity(e.severity), e.message or e.text, instant=True))
            elif isinstance(e, ReentryDoubt):
                extra.append(Candidate(AlertKind.REENTRY, Severity.NOTICE, e.text, instant=True))
            elif isinstance(e, JobNotice):
                extra.append(Candidate(AlertKind.FIRST_TURN, Severity.NOTICE, e.text, instant=True))
        frame = sight.frame.index if sight.frame is not None else None
        where = Where(now, PoseMsg(x=pose.x, y=pose.y, yaw=pose.yaw), st.row_index + 1, st.fsm_state, frame)
        self.board.step(signals, where, extra)
        if not self.act:
            return Effect()
        request = self.board.takeover_request()
        if request is not None:
            return Effect(hold=f"takeover requested: {request.cause}")
        return Effect(slow=self.board.warning() and signals.in_row)
