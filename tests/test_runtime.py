"""The Navigator's commands and modes on a simulated clock (no wall-clock waits)."""

from __future__ import annotations

import asyncio
import json
import math

import pytest
from pydantic import ValidationError

from navigator.core.clock import SimClock
from navigator.core.events import OperatorWarning
from navigator.core.messages import (
    EStop,
    EStopReset,
    Mode,
    NavigatorState,
    Pause,
    Release,
    Resume,
    Severity,
    Start,
    Stop,
    Takeover,
    Teleop,
    parse_command,
)
from navigator.robot.link import NullLink
from navigator.robot.protocols import OdometryReading, Pose2D, VelocityCommand
from navigator.robot.robot import Robot
from navigator.runtime.navigator import Navigator, NavigatorConfig
from tests.helpers.navsynth import MOUNT, K, NoSimilarity, detection, frame


class FakeRobot:
    """An ideal unicycle with a camera that returns blank frames: the detector is scripted."""

    def __init__(self) -> None:
        self.clock = SimClock()
        self.pose = Pose2D(0.0, 0.0, 0.0)
        self.cmd = VelocityCommand.stop()
        self.sent: list[VelocityCommand] = []
        self.frames = 0
        self.fail_capture = False

    # Camera
    @property
    def intrinsics(self):
        return K

    @property
    def mount(self):
        return MOUNT

    def capture(self):
        if self.fail_capture:
            raise OSError("camera unplugged")
        self.frames += 1
        return frame(self.frames, self.clock.now())

    # Odometry
    def read(self):
        return OdometryReading(self.clock.now(), self.pose, self.cmd.linear, self.cmd.angular, self.pose.yaw)

    # Drive
    def send(self, command: VelocityCommand) -> None:
        self.cmd = command
        self.sent.append(command)

    def stop(self) -> None:
        self.send(VelocityCommand.stop())

    def advance(self, dt: float) -> None:
        p = self.pose
        yaw = p.yaw + self.cmd.angular * dt
        self.pose = Pose2D(p.x + self.cmd.linear * dt * math.cos(yaw), p.y + self.cmd.linear * dt * math.sin(yaw), yaw)
        self.clock.advance(dt)

    def as_robot(self) -> Robot:
        return Robot(self, self, self, self.clock, max_linear=1.0, max_angular=1.5, link=FakeLink(self))


class FakeLink(NullLink):
    """The fake robot's world: it moves as commanded, and its pose is the truth."""

    simulated = True

    def __init__(self, bot: FakeRobot) -> None:
        self.bot = bot

    def advance(self, dt: float) -> None:
        self.bot.advance(dt)

    def ground_truth(self) -> Pose2D:
        return self.bot.pose


def make_nav(detector=None, **cfg):
    bot = FakeRobot()
    nav = Navigator(
        bot.as_robot(),
        NavigatorConfig(**cfg),
        detector=detector or (lambda rgb: detection(turn="left")),
        similarity_factory=NoSimilarity,
    )
    return nav, bot


def steps(nav, bot, n):
    s = None
    for _ in range(n):
        s = nav.step()
        bot.advance(nav.config.period)
    return s


def test_starts_idle_and_start_drives_the_row():
    nav, bot = make_nav()
    s = steps(nav, bot, 2)
    assert s.mode is Mode.IDLE and s.cmd.v == 0
    r = nav.submit(Start())
    assert r.accepted and r.mode is Mode.AUTO
    s = steps(nav, bot, 10)
    assert s.mode is Mode.AUTO and s.behaviour == "row_following" and s.cmd.v > 0
    assert bot.pose.x > 0.1


def test_pause_stops_and_resume_continues_in_place():
    nav, bot = make_nav()
    nav.submit(Start())
    steps(nav, bot, 10)
    automation = nav.automation
    nav.submit(Pause())
    s = steps(nav, bot, 5)
    assert s.mode is Mode.PAUSED and s.cmd.v == 0 and s.cmd.w == 0
    x = bot.pose.x
    steps(nav, bot, 5)
    assert bot.pose.x == pytest.approx(x)
    assert nav.submit(Resume()).accepted
    s = steps(nav, bot, 5)
    assert s.mode is Mode.AUTO and s.cmd.v > 0 and nav.automation is automation


def test_takeover_pauses_teleop_drives_and_the_deadman_stops_it():
    nav, bot = make_nav()
    nav.submit(Start())
    steps(nav, bot, 5)
    assert nav.submit(Takeover(source="alice")).accepted
    s = steps(nav, bot, 1)
    assert s.mode is Mode.MANUAL and s.manual_by == "alice" and s.cmd.v == 0
    nav.submit(Teleop(v=0.2, w=0.5, source="alice"))
    s = steps(nav, bot, 1)
    assert (s.cmd.v, s.cmd.w) == (0.2, 0.5)
    # no teleop for 0.3 s of robot time: zero velocity (0.1 s steps)
    s = steps(nav, bot, 3)
    assert s.cmd.v == 0.2  # 0.3 s is still within the deadline
    s = steps(nav, bot, 1)
    assert s.cmd.v == 0 and s.cmd.w == 0


def test_teleop_is_clamped_to_the_robot_limits():
    nav, bot = make_nav()
    nav.submit(Takeover())
    nav.submit(Teleop(v=5.0, w=-9.0))
    s = steps(nav, bot, 1)
    assert (s.cmd.v, s.cmd.w) == (1.0, -1.5)


def test_teleop_outside_manual_and_from_another_operator_is_refused():
    nav, bot = make_nav()
    r = nav.submit(Teleop(v=0.1, w=0.0))
    assert not r.accepted and "not in manual mode" in r.message
    nav.submit(Takeover(source="alice"))
    r = nav.submit(Takeover(source="bob"))
    assert not r.accepted and "held by alice" in r.message
    assert not nav.submit(Teleop(v=0.1, w=0.0, source="bob")).accepted


def test_release_resumes_the_automation_from_where_it_paused():
    nav, bot = make_nav()
    nav.submit(Start())
    steps(nav, bot, 10)
    automation = nav.automation
    resumed = []
    original = automation.on_resume
    automation.on_resume = lambda pose=None, moved=False: (resumed.append(moved), original(pose, moved))[1]
    nav.submit(Takeover())
    nav.submit(Teleop(v=0.0, w=0.3))  # the operator turns the robot a little
    steps(nav, bot, 3)
    r = nav.submit(Release())
    assert r.accepted and r.mode is Mode.AUTO
    s = steps(nav, bot, 3)
    assert nav.automation is automation and s.behaviour == "row_following" and s.cmd.v > 0
    assert resumed == [True]  # row following picked the row up afresh, once, knowing the robot was driven by hand


def test_release_without_an_automation_goes_idle():
    nav, bot = make_nav()
    nav.submit(Takeover())
    assert nav.submit(Release()).mode is Mode.IDLE


def test_estop_latches_until_reset():
    nav, bot = make_nav()
    nav.submit(Start())
    steps(nav, bot, 5)
    r = nav.submit(EStop(source="panel"))
    assert r.accepted and bot.sent[-1] == VelocityCommand.stop()  # at once, not at the next step
    for cmd in (Start(), Resume(), Takeover(), Release(), Teleop(v=0.1, w=0.0)):
        r = nav.submit(cmd)
        assert not r.accepted and "e-stop" in r.message
    s = steps(nav, bot, 3)
    assert s.mode is Mode.ESTOP and s.cmd.v == 0 and s.cause == "emergency stop by panel"
    assert nav.submit(EStopReset()).accepted
    assert nav.mode is Mode.IDLE
    assert nav.submit(Start()).accepted


def test_stop_ends_the_automation_with_a_cause():
    nav, bot = make_nav()
    nav.submit(Start())
    steps(nav, bot, 3)
    nav.submit(Stop(source="bob"))
    s = steps(nav, bot, 1)
    assert s.mode is Mode.IDLE and s.cause == "stopped by bob" and nav.automation is None and s.cmd.v == 0


def test_a_lost_row_holds_the_run_and_asks_the_operator():
    """No row for longer than a gap is not a failure any more: the robot stops and holds, the run
    stays alive with a takeover request, and goes on after the operator takes over and releases."""
    calls = {"n": 0}

    def det(rgb):
        calls["n"] += 1
        return detection(found=calls["n"] < 5 or calls["n"] > 420)

    nav, bot = make_nav(detector=det)
    nav.submit(Start())
    s = steps(nav, bot, 400)
    assert s.mode is Mode.PAUSED and s.cause.startswith("takeover requested: row lost") and s.cmd.v == 0
    (alert,) = s.alerts
    assert alert.kind.value == "row_lost" and alert.severity is Severity.TAKEOVER_REQUEST and alert.row == 1
    assert nav.submit(Takeover(source="anna")).accepted and steps(nav, bot, 1).alerts == []  # acted on
    (lost,) = [r for r in nav.watch.board.records if r.alert.kind.value == "row_lost"]
    assert lost.resolution == "taken_over", [(r.alert.kind.value, r.alert.cause) for r in nav.watch.board.records]
    assert nav.submit(Release(source="anna")).accepted
    s = steps(nav, bot, 30)
    assert s.mode is Mode.AUTO and s.behaviour == "row_following" and s.cmd.v > 0  # the run went on


def test_bad_frames_and_perception_errors_do_not_crash():
    def det(rgb):
        raise RuntimeError("corrupt frame")

    nav, bot = make_nav(detector=det)
    nav.submit(Start())
    s = steps(nav, bot, 3)
    assert s.mode is Mode.AUTO and "perception error" in s.event
    bot.fail_capture = True
    s = steps(nav, bot, 2)
    texts = [e.text for _, e in nav.events]
    assert "camera error: camera unplugged" in texts and s.sensor_fault == "camera: no frames" and s.mode is Mode.AUTO


def test_a_warning_stays_in_the_state_until_the_next_start():
    """Several events come in one step and the screen shows the last: a warning for the operator
    (e.g. a row seen beyond the last row) is kept in the state on its own."""
    nav, bot = make_nav()
    nav.submit(Start())
    steps(nav, bot, 3)
    assert steps(nav, bot, 1).warning is None
    nav.note(OperatorWarning.of("a row 0.61 m to the right was in view"))
    nav.note("EOR at 2.8 m: last row")
    s = steps(nav, bot, 2)
    assert s.warning == "warning: a row 0.61 m to the right was in view" and s.event != s.warning
    assert s.notice.severity is Severity.WARNING and s.notice.message == "a row 0.61 m to the right was in view"
    nav.note("warning: text that only reads like a warning")  # the type decides, not the text
    assert steps(nav, bot, 1).warning == "warning: a row 0.61 m to the right was in view"
    nav.submit(Stop())
    steps(nav, bot, 1)
    nav.submit(Start())
    s = steps(nav, bot, 1)
    assert s.warning is None and s.notice is None


def test_state_round_trips_through_json():
    nav, bot = make_nav()
    nav.submit(Start())
    s = steps(nav, bot, 3)
    text = s.model_dump_json()
    back = NavigatorState.model_validate_json(text)
    assert back == s
    d = json.loads(text)
    for key in ("mode", "fsm_state", "row_index", "direction", "pose", "cmd", "perception", "timings", "event"):
        assert key in d
    assert set(d["perception"]) >= {"A", "P_r", "dtheta_deg", "dl_px", "eor_y", "similarity", "reentry", "d_r", "row_spacing_m", "o_f"}


def test_commands_parse_from_json_and_reject_bad_values():
    assert parse_command('{"type": "teleop", "v": 0.1, "w": -0.2}') == Teleop(v=0.1, w=-0.2)
    assert parse_command({"type": "estop_reset"}) == EStopReset()
    with pytest.raises(ValidationError):
        parse_command({"type": "teleop", "v": math.nan, "w": 0})
    with pytest.raises(ValidationError):
        parse_command({"type": "fly"})


def test_the_async_loop_runs_lock_step_on_the_sim_clock():
    nav, bot = make_nav()
    nav.submit(Start())
    seen = []
    nav.subscribe(lambda s: seen.append(s.t))
    asyncio.run(nav.run(realtime=False, max_steps=25))
    assert len(seen) == 25
    assert seen[-1] == pytest.approx(24 * nav.config.period)
    assert bot.pose.x > 0.3


def test_frames_are_captured_only_when_a_behaviour_needs_one():
    nav, bot = make_nav()
    steps(nav, bot, 5)
    assert bot.frames == 0  # idle: nothing asks for the camera
    nav2, bot2 = make_nav(always_capture=True)
    steps(nav2, bot2, 5)
    assert bot2.frames == 5
