"""The closed loop over DDS, in real time, as a robot would be driven: ``rownav sim robot
--ros2`` and ``rownav serve --robot ros2`` as separate processes on loopback, and the safety
that must hold whatever the navigator child does. A test subscriber watches /cmd_vel."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import threading
import time

import pytest

from harness.ros2 import CommandLog, SimRobotProcess, own_domain
from harness.serve import Server, wait_for

ROS2 = ["--robot", "ros2", "--robot-config", "sim-ros2"]


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    domain = own_domain()
    data = tmp_path_factory.mktemp("ros2-loop") / "runs"
    robot = SimRobotProcess(domain, "tiny", data.parent)
    srv = Server(data, extra=[*ROS2, "--domain-id", str(domain)])
    log = CommandLog(domain)
    yield srv, log, robot
    srv.close()
    robot.close()
    _ALIVE.append(log)


_ALIVE: list = []  # DDS entities stay until the process ends: none is freed under a listener


def test_a_row_is_followed_a_switch_done_and_the_next_row_entered_over_dds(loop):
    srv, log, _ = loop
    wait_for(lambda: all(s["ok"] for s in srv.state()["sensors"] or [{"ok": False}]), timeout=30)
    assert srv.post("/api/start").json()["accepted"]
    wait_for(lambda: srv.state()["mode"] == "auto", timeout=10)
    seen = set()

    def entered_next_row():
        s = srv.state()
        seen.add((s["behaviour"], s["fsm_state"]))
        assert s["mode"] == "auto", s["event"]
        return s["rows_done"] >= 1 and s["row_index"] >= 1 and s["behaviour"] == "row_following"

    wait_for(entered_next_row, timeout=150, interval=0.2)
    assert ("row_switching", "A") in seen or ("row_switching", "B") in seen
    s = srv.state()
    assert s["robot"] == "ros2" and s["pose_true"] is not None
    assert {x["name"] for x in s["sensors"]} >= {"color", "depth", "camera_info", "odom", "imu"}
    assert all(x["rate_hz"] > 5 for x in s["sensors"] if x["name"] in ("color", "odom"))
    assert s["latency_ms"] is not None and 0 < s["latency_ms"] < 500
    moving = [v for _, v, _ in log.since(time.monotonic() - 5)]
    assert moving and max(moving) > 0.1  # the robot is driven across DDS

    import websockets

    async def one_state():
        async with websockets.connect(srv.url.replace("http", "ws") + "/ws/state") as ws:
            return json.loads(await asyncio.wait_for(ws.recv(), 5))

    ws_state = asyncio.run(one_state())
    assert ws_state["robot"] == "ros2" and ws_state["sensors"] and ws_state["mode"] == "auto"


def test_killing_the_navigator_child_stops_the_robot_within_half_a_second(loop):
    srv, log, _ = loop
    s = srv.state()
    if s["mode"] != "auto":
        assert srv.post("/api/start").json()["accepted"]
        wait_for(lambda: srv.state()["mode"] == "auto", timeout=20)
    wait_for(lambda: any(v > 0.05 for _, v, _ in log.since(time.monotonic() - 0.5)), timeout=20)
    pid = srv.state()["navigator_pid"]
    t_kill = time.monotonic()
    os.kill(pid, signal.SIGKILL)
    time.sleep(1.5)
    after = log.since(t_kill)
    zeros = [t for t, v, w in after if v == 0 and w == 0]
    assert zeros, "no zero velocity after the navigator died"
    assert zeros[0] - t_kill <= 0.5
    assert all(v == 0 and w == 0 for t, v, w in after if t > zeros[0] + 0.05)  # and nothing else after it
    st = srv.state()
    assert st["mode"] == "fault" and "exited" in st["cause"]


def _moving(srv, log) -> None:
    if srv.state()["mode"] != "auto":
        assert srv.post("/api/start").json()["accepted"], srv.state()["event"]
        wait_for(lambda: srv.state()["mode"] == "auto", timeout=60)
    wait_for(lambda: any(v > 0.05 for _, v, _ in log.since(time.monotonic() - 0.5)), timeout=30)


def _zero_within(log, t0: float, limit: float) -> None:
    time.sleep(limit + 0.3)
    zeros = [t for t, v, w in log.since(t0) if v == 0 and w == 0]
    assert zeros and zeros[0] - t0 <= limit


def test_estop_and_shutdown_send_zero_velocity_from_the_supervisor(loop):
    srv, log, _ = loop
    _moving(srv, log)  # a fresh navigator child after the kill above
    t0 = time.monotonic()
    assert srv.post("/api/estop").json()["accepted"]
    _zero_within(log, t0, 0.5)
    assert srv.post("/api/estop/reset").json()["accepted"]
    _moving(srv, log)
    t1 = time.monotonic()
    srv.close()  # SIGTERM to the supervisor
    _zero_within(log, t1, 3.0)
    assert all(v == 0 and w == 0 for t, v, w in log.since(time.monotonic() - 0.2))


def test_a_silent_camera_stops_the_robot_and_names_the_topic(tmp_path):
    """The simulated robot in this process, so that its camera can be silenced."""
    from navigator.robot.ros2.profile import load_profile
    from navigator.robot.ros2.sim_node import SimRobotNode
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld, corner_start

    domain = own_domain() + 1
    world = SimWorld.create(load_field_config("tiny"), seed=0, intrinsics=default_intrinsics(320, 240))
    world.robot.pose = corner_start(world.field, "S1")
    node = SimRobotNode(world, load_profile("sim-ros2"), domain)
    stop = threading.Event()
    th = threading.Thread(target=node.run, args=(stop,), daemon=True)
    th.start()
    srv = Server(tmp_path / "runs", extra=[*ROS2, "--domain-id", str(domain)])
    log = CommandLog(domain)
    try:
        wait_for(lambda: all(s["ok"] for s in srv.state()["sensors"] or [{"ok": False}]), timeout=30)
        assert srv.post("/api/start").json()["accepted"]
        wait_for(lambda: any(v > 0.05 for _, v, _ in log.since(time.monotonic() - 0.5)), timeout=30)
        t_off = time.monotonic()
        node.camera_on.clear()
        wait_for(lambda: srv.state()["mode"] == "fault", timeout=5)
        # the run says why it ended (written at the fault itself, before anything else can happen)
        cause = "camera /camera/color/image_raw silent for 0.5 s"
        wait_for(lambda: any(r.get("cause") == cause for r in srv.client.get("/api/recordings").json()), timeout=10)
        time.sleep(0.5)
        zeros = [t for t, v, w in log.since(t_off) if v == 0 and w == 0]
        assert zeros and zeros[0] - t_off <= 0.5 + 0.5  # within 0.5 s of the 0.5 s timeout
        assert all(v == 0 and w == 0 for t, v, w in log.since(zeros[0] + 0.05))
        assert node.world.robot.linear < 0.05 or node.world.robot.command.linear == 0
        node.camera_on.set()  # the camera is back: the operator starts again
        wait_for(lambda: next(s for s in srv.state()["sensors"] if s["name"] == "color")["ok"], timeout=10)
        assert srv.post("/api/start").json()["accepted"]
        wait_for(lambda: srv.state()["mode"] == "auto", timeout=10)
    finally:
        srv.close()
        stop.set()
        th.join(timeout=5)
        _ALIVE.append((node, log))
