"""Discovery is not a fault: a robot on the wire whose camera or odometry is not heard yet (a
navigator just respawned, a ROS node still starting) keeps a Start waiting, undriven, for up to
its grace; the Start goes ahead once they are heard, and is refused, naming them, past it."""

from __future__ import annotations

import asyncio
from pathlib import Path

from navigator.core.messages import EStop, Mode, Start, Stop
from navigator.robot.link import Link
from server.channel import command_msg, read_result
from server.navproc import NavigatorLink, NavProcConfig, make_session
from server.runs import RunStore


class Waiting:
    """The simulator's link, but with sensors that discovery has not found yet (``missing``)."""

    def __init__(self, inner: Link, grace: float) -> None:
        self.inner, self.missing, self.start_grace_s = inner, ["camera /camera/color/image_raw: no publisher found"], grace
        self.simulated, self.frame_paced = inner.simulated, inner.frame_paced

    def awaiting(self) -> list[str]:
        return list(self.missing)

    def __getattr__(self, name):  # the rest of the Link as the simulator's
        return getattr(self.inner, name)


class Pipe:
    """The supervisor's end of the channel, in memory."""

    def __init__(self) -> None:
        self.inbox: list[dict] = []
        self.sent: list[dict] = []

    def poll(self) -> bool:
        return bool(self.inbox)

    def recv(self) -> dict:
        return self.inbox.pop(0)

    def send(self, msg: dict) -> None:
        self.sent.append(msg)

    def results(self) -> list:
        return [read_result(m) for m in self.sent if m.get("kind") == "result"]


def _link(tmp_path: Path, grace: float = 5.0):
    cfg = NavProcConfig(field="tiny", data=str(tmp_path), record=False, camera=(160, 120))
    session = make_session(cfg)
    robot = session.navigator.robot
    robot.link = Waiting(robot.link, grace)
    pipe = Pipe()
    link = NavigatorLink(pipe, session, cfg, RunStore(tmp_path), None, asyncio.Event())
    t = [100.0]
    link.clock = lambda: t[0]
    return link, pipe, robot.link, t


def _step(link: NavigatorLink) -> None:
    link.take_commands()
    state = link.nav.step()
    link.nav.robot.link.advance(link.nav.config.period)
    link.publish(state)


def test_a_start_waits_for_the_sensors_then_goes_ahead(tmp_path):
    link, pipe, robot_link, t = _link(tmp_path)
    pipe.inbox.append(command_msg(1, Start(source="anna")))
    for _ in range(5):
        _step(link)
        t[0] += 0.1
    assert pipe.results() == [] and link.nav.mode is Mode.IDLE  # waiting: not driven, not refused
    assert link.nav.state.cmd.v == 0.0 and "start waits for the robot's sensors" in link.nav.last_event
    robot_link.missing = []  # the camera's first frame came
    _step(link)
    (result,) = pipe.results()
    assert result.accepted and link.nav.mode is Mode.AUTO and link.run is not None


def test_a_start_past_the_grace_is_refused_with_the_topics_named(tmp_path):
    link, pipe, _robot_link, t = _link(tmp_path, grace=2.0)
    pipe.inbox.append(command_msg(1, Start(source="anna")))
    _step(link)
    t[0] += 2.5
    _step(link)
    (result,) = pipe.results()
    assert not result.accepted and link.nav.mode is Mode.IDLE and link.run is None
    assert result.message == "not started: after 2 s, camera /camera/color/image_raw: no publisher found"


def test_a_stop_or_an_estop_while_a_start_waits_refuses_it(tmp_path):
    for cmd in (Stop(source="anna"), EStop(source="anna")):
        link, pipe, _robot_link, _t = _link(tmp_path)
        pipe.inbox.append(command_msg(1, Start(source="anna")))
        _step(link)
        pipe.inbox.append(command_msg(2, cmd))
        _step(link)
        first, second = pipe.results()
        assert not first.accepted and f"{cmd.type} by anna while it waited" in first.message
        assert link.nav.mode is (Mode.ESTOP if isinstance(cmd, EStop) else Mode.IDLE)


def test_a_robot_with_nothing_to_discover_starts_at_once(tmp_path):
    link, pipe, robot_link, _t = _link(tmp_path)
    robot_link.missing = []
    pipe.inbox.append(command_msg(1, Start(source="anna")))
    _step(link)
    (result,) = pipe.results()
    assert result.accepted and link.nav.mode is Mode.AUTO
