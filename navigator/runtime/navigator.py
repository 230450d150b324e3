"""The Navigator: one step per camera frame, typed commands in, one typed state out.

capture -> detect -> behaviour -> velocity command -> drive, then the state is published.
The same code runs in lock-step with a simulated clock (trials and tests, as fast as the CPU
allows: ``step`` then ``robot.link.advance``) and paced in real time (``run``). Who sends the
commands (a test, the trial, the supervisor) and which robot is behind the protocols are
not its business.

Modes (RoSys's automator): ``start`` begins a fresh field automation (``auto``); ``pause``
and ``takeover`` freeze it in its state (takeover hands the robot to ``teleop``, with a
dead-man timeout on the robot's clock); ``resume``/``release`` continue it from there;
``stop`` and ``estop`` end it with a stated cause (the e-stop latched until
``estop_reset``); the automation ends itself in ``done`` or ``fault``.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from navigator.behaviour.deviation import DeviationConfig
from navigator.behaviour.field import FieldNavigationConfig, FieldNavigator, Outcome
from navigator.core.events import Event, OperatorWarning
from navigator.core.messages import (
    Acknowledge,
    Choose,
    Command,
    CommandResult,
    EStop,
    Mode,
    NavigatorState,
    OperatorNotice,
    Place,
    Resume,
    Severity,
    Start,
    Takeover,
    TimingsMsg,
)
from navigator.robot.protocols import CameraFrame, VelocityCommand
from navigator.robot.robot import Robot
from navigator.runtime.alerts import DeviationWatch
from navigator.runtime.estimation import HeadingFilterConfig, PoseEstimator
from navigator.runtime.jobs import automation_config, job_problem
from navigator.runtime.modes import ModeMachine
from navigator.runtime.progress import ProgressMeter
from navigator.runtime.reporting import navigator_state
from navigator.runtime.sensor_guard import SensorWatch, Sight, look, slowed


@dataclass(frozen=True)
class NavigatorConfig:
    period: float = 0.1  # s per step: the camera rate of the automation
    navigation: FieldNavigationConfig = field(default_factory=FieldNavigationConfig)
    heading: HeadingFilterConfig = field(default_factory=HeadingFilterConfig)
    teleop_timeout: float = 0.3  # s of robot time without a teleop command -> zero velocity
    deviation: DeviationConfig = field(default_factory=DeviationConfig)  # the deviation monitor's thresholds
    alerts_act: bool = True  # False: alerts are raised and recorded, but neither slow nor hold the robot (a benchmark)
    always_capture: bool = False  # capture and detect every step (live views), not only when a behaviour needs it
    events_kept: int = 200


class Navigator:
    def __init__(
        self,
        robot: Robot,
        config: NavigatorConfig = NavigatorConfig(),
        detector: Callable | None = None,
        recorder=None,
        similarity_factory: Callable | None = None,
    ) -> None:
        self.robot = robot
        self.config = config
        self._detector = detector
        self.recorder = recorder
        self._similarity_factory = similarity_factory
        self.modes = ModeMachine(robot.max_linear, robot.max_angular)
        self.automation: FieldNavigator | None = None
        self.estimator = PoseEstimator(config.heading)
        self.events: deque[tuple[float, Event]] = deque(maxlen=config.events_kept)
        self.warning: str | None = None
        self.notice: OperatorNotice | None = None
        self.rows_done = 0
        self.state: NavigatorState | None = None
        self._subscribers: list[Callable[[NavigatorState], None]] = []
        self._needs_frame = True
        self._last_step_t: float | None = None
        self.last_frame: CameraFrame | None = None
        self.last_detection = None
        self.sensor_watch = SensorWatch()
        self.watch = DeviationWatch(config.deviation, config.alerts_act)
        self.progress = ProgressMeter()
        self.job = None  # the running automation's job (navigator.core.job.FieldJob), as started
        self._last_cmd = VelocityCommand.stop()
        self.note("navigator ready")

    # -- plumbing -----------------------------------------------------------------------------
    @property
    def detector(self) -> Callable:
        if self._detector is None:
            from navigator.perception.pipeline import Detector

            self._detector = Detector(threads=1)
        return self._detector

    def subscribe(self, fn: Callable[[NavigatorState], None]) -> None:
        self._subscribers.append(fn)

    def note(self, event: Event | str) -> None:
        """Log an event of the run (text: for people only)."""
        event = Event(event) if isinstance(event, str) else event
        self.events.append((self.robot.clock.now(), event))
        if isinstance(event, OperatorWarning):  # kept on screen, where the next event would replace it
            self.warning = event.text
            self.notice = OperatorNotice(severity=Severity(event.severity), message=event.message or event.text, t=self.robot.clock.now())

    @property
    def last_event(self) -> str:
        return self.events[-1][1].text if self.events else ""

    # -- modes ---------------------------------------------------------------------------------
    @property
    def mode(self) -> Mode:
        return self.modes.mode

    @property
    def cause(self) -> str | None:
        return self.modes.cause

    @property
    def manual_by(self) -> str | None:
        return self.modes.manual_by

    def submit(self, cmd: Command) -> CommandResult:
        """Apply a command now (mode changes are immediate; the drive follows at the next step,
        except an e-stop, which stops the drive at once)."""
        now = self.robot.clock.now()
        if isinstance(cmd, (Acknowledge, Choose)):
            return self._answer(cmd, now)
        if isinstance(cmd, Place):
            why = "stop the run first" if self.mode in (Mode.AUTO, Mode.PAUSED, Mode.MANUAL) else self.robot.link.place(cmd.row)
            message = f"the robot is at the start of row {cmd.row}" if why is None else f"not placed: {why}"
            self.note(message)
            return CommandResult(accepted=why is None, mode=self.mode, message=message)
        if isinstance(cmd, Start) and self.automation is None:
            problem = job_problem(cmd.job, self.robot.max_linear, self.config.navigation)
            if problem is not None:
                return CommandResult(accepted=False, mode=self.mode, message=f"not started: {problem}")
        t = self.modes.apply(cmd, self.automation is not None, now)
        if t.accepted and isinstance(cmd, (Takeover, Resume)):
            self.watch.board.acted_on("taken_over" if isinstance(cmd, Takeover) else "resumed", now)
        if t.end:
            self.watch.board.end(now)
            self.automation = None
            self.robot.drive.stop()
        if t.begin:
            self._begin_automation(cmd.job if isinstance(cmd, Start) else None)
        if t.accepted and self.mode is Mode.AUTO:
            self.sensor_watch.reset()  # started or resumed: a problem counts afresh
        if t.accepted:
            self.note(t.message)
        return CommandResult(accepted=t.accepted, mode=self.mode, message=t.message)

    def _answer(self, cmd: Acknowledge | Choose, now: float) -> CommandResult:
        """An alert answered: a warning acknowledged, or a headland's question (continue or end the
        field) answered, after which the run held for it goes on."""
        board = self.watch.board
        if isinstance(cmd, Acknowledge):
            ok = board.acknowledge(cmd.alert, now)
            message = f"alert {cmd.alert} acknowledged" if ok else f"no alert {cmd.alert} to acknowledge (a takeover request is acted on)"
            return CommandResult(accepted=ok, mode=self.mode, message=message)
        asked = board.asking(cmd.alert, cmd.choice)
        if asked is None or self.automation is None or not self.automation.answer(cmd.choice):
            return CommandResult(accepted=False, mode=self.mode, message=f"alert {cmd.alert} asks for no choice {cmd.choice.value!r} now")
        board.chosen(asked, cmd.choice, now)
        message = f"alert {cmd.alert}: {cmd.choice.value} (by {cmd.source})"
        self.note(message)
        if self.mode is Mode.PAUSED:
            self.submit(Resume(source=cmd.source))
        return CommandResult(accepted=True, mode=self.mode, message=message)

    def _begin_automation(self, job=None) -> None:
        self.warning, self.notice = None, None
        cam = self.robot.camera
        sim = self._similarity_factory() if self._similarity_factory else None
        fcfg = automation_config(self.config.navigation, job, self.robot.length)
        self.automation = FieldNavigator(cam.intrinsics, cam.mount, fcfg, similarity=sim)
        self.job = job
        known = job.learned if job is not None and job.learned is not None else None
        self.progress.begin(self.robot.clock.now(), fcfg.start_row, known and known.row_length, known and known.row_spacing)
        self.estimator.reset()
        self.watch.reset()
        self.rows_done = 0
        self._needs_frame = True
        self._last_step_t = None

    # -- the step ------------------------------------------------------------------------------
    def step(self) -> NavigatorState:
        r, cfg = self.robot, self.config
        now = r.clock.now()
        dt = cfg.period if self._last_step_t is None else max(1e-6, now - self._last_step_t)
        self._last_step_t = now
        self._check_health()
        if (cause := r.link.estop_request()) is not None and self.mode is not Mode.ESTOP:
            self.submit(EStop(source=cause))  # the robot's own safety (a node, a button): latched until the operator resets
        reading = r.odometry.read()
        pose = self.estimator.update(reading)
        auto = self.mode is Mode.AUTO and self.automation is not None
        want_frame = (auto and self._needs_frame) or cfg.always_capture
        sight = look(r.camera, lambda: self.detector, self.sensor_watch, self.note) if want_frame else Sight()
        cmd, t_beh = VelocityCommand.stop(), 0.0
        if auto:
            self.progress.moved(reading.pose)
            cmd, t_beh = self._automate(dt, now, pose, reading, sight)
        elif self.mode is Mode.MANUAL:
            cmd = self.modes.teleop_command(now, cfg.teleop_timeout)
        r.link.engage(self.mode in (Mode.AUTO, Mode.PAUSED, Mode.MANUAL))
        r.drive.send(cmd)
        self._last_cmd = cmd
        if not auto:
            self.sensor_watch.update(now, sight.problem if want_frame else None)
        self.last_frame, self.last_detection = sight.frame, sight.det
        timings = TimingsMsg(capture_ms=sight.capture_ms, perception_ms=sight.perception_ms, behaviour_ms=t_beh)
        state = navigator_state(self, now, sight, pose, reading.pose, cmd, timings)
        self.state = state
        if self.recorder is not None:
            self.recorder.log(state, sight.frame, sight.det)
        r.link.publish(state)
        for fn in self._subscribers:
            fn(state)
        return state

    def _check_health(self) -> None:
        """A robot that cannot be driven (a silent sensor on the wire) ends what runs, with the cause."""
        if self.mode not in (Mode.AUTO, Mode.PAUSED, Mode.MANUAL):
            return
        cause = self.robot.link.health()
        if cause is not None:
            t = self.modes.fault(cause)
            if t.end:
                self.automation = None
                self.robot.drive.stop()
                self.note(t.message)

    def _automate(self, dt: float, now: float, pose, reading, sight: Sight) -> tuple[VelocityCommand, float]:
        """The field automation's step and what the sensors allow of its command: slowed while a
        sensor is bad, paused once that lasts; its end (done, failed) ends the run."""
        assert self.automation is not None
        if self.modes.resume_pending:
            if self.modes.moved_by_hand:
                self.watch.forget_ground()
            for e in self.automation.on_resume(pose, moved=self.modes.moved_by_hand):
                self.note(e)
            self.modes.resume_pending = False
        if not reading.motion_known:
            self.automation.motion_known(False)
        t0 = time.perf_counter()
        out = self.automation.step(dt, pose, sight.frame, sight.det)
        t_beh = (time.perf_counter() - t0) * 1000
        for e in out.events:
            self.note(e)
        self.rows_done = out.rows_done
        cmd = out.cmd
        self._needs_frame = out.needs_frame
        effect = self.watch.step(now, self.automation, sight, pose, reading, self._last_cmd.linear, out.events)
        if effect.hold is not None:
            self.modes.pause_for(effect.hold)
            self.note(effect.hold)
            return VelocityCommand.stop(), t_beh
        if effect.slow:
            cmd = slowed(cmd)
        w = self.sensor_watch
        problem = sight.problem or w.odometry_problem(now, reading, self._last_cmd)
        was = w.problem
        if w.update(now, problem):
            self.modes.pause_for(f"{w.problem} for {w.pause_after:g} s: paused; resume when it is back")
            self.note(f"paused: {w.problem}")
            cmd = VelocityCommand.stop()
        elif problem is not None:
            if problem != was:
                self.note(f"{problem}: slowing down, not steering on it")
            cmd = slowed(cmd)
        if out.outcome is not None:
            self.watch.board.end(now)
            if out.outcome is Outcome.DONE:
                self.modes.automation_done("field complete")
            else:
                self.modes.automation_failed(out.failure)
            cmd = VelocityCommand.stop()
        return cmd, t_beh

    # -- loops ---------------------------------------------------------------------------------
    def run_lockstep(self, max_time: float, until: Callable[[NavigatorState], bool] | None = None) -> NavigatorState:
        """Step and advance the simulated world until ``until`` holds or max_time of robot time."""
        if not self.robot.link.simulated:
            raise RuntimeError("lock-step needs a simulated robot (one whose world advances with the steps)")
        t_end = self.robot.clock.now() + max_time
        state = self.step()
        while self.robot.clock.now() < t_end and not (until and until(state)):
            self.robot.link.advance(self.config.period)
            state = self.step()
        return state

    async def run(self, realtime: bool = True, stop: asyncio.Event | None = None, max_steps: int | None = None,
                  before_step: Callable | None = None, after_step: Callable[[NavigatorState], None] | None = None) -> None:  # fmt: skip
        """The asyncio loop, one step per period (``navigator.runtime.pacing``)."""
        from navigator.runtime.pacing import run_paced

        await run_paced(self, realtime, stop, max_steps, before_step, after_step)
