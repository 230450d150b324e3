"""The supervisor on a real uvicorn server: API, auth, teleop rules, e-stop, recordings,
streams, and a navigator process that dies or hangs."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import time

import httpx
import pytest

from harness.serve import Server, wait_for


@pytest.fixture(scope="module")
def srv(tmp_path_factory):
    s = Server(tmp_path_factory.mktemp("serve") / "runs")
    yield s
    s.close()


def mode(srv) -> str:
    return srv.state()["mode"]


def test_health_and_state_keys(srv):
    assert srv.client.get("/api/health").json()["status"] == "ok"
    s = srv.state()
    for key in ("mode", "fsm_state", "row_index", "direction", "pose", "cmd", "perception", "navigator_pid", "fps", "recording", "event"):
        assert key in s, key
    assert set(s["pose"]) == {"x", "y", "yaw"} and set(s["cmd"]) == {"v", "w"}
    for key in ("A", "P_r", "dtheta_deg", "dl_px", "eor_y", "similarity"):
        assert key in s["perception"], key
    for alias in ("dtheta", "dL", "EOR"):  # one name per value: the aliases were dropped
        assert alias not in s["perception"], alias
    assert s["mode"] == "idle" and s["navigator_pid"] > 0


def test_control_needs_the_token(srv):
    assert srv.post("/api/start", headers={}).status_code == 401
    assert srv.post("/api/start", headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert srv.post("/api/estop", headers={"Authorization": "Basic abc"}).status_code == 401
    assert srv.post("/api/teleop", json={"v": 0, "w": 0}, headers={}).status_code == 401
    assert mode(srv) == "idle"
    # read-only endpoints need none
    assert srv.client.get("/api/recordings").status_code == 200


def test_teleop_values_are_checked(srv):
    assert srv.post("/api/teleop", json={"v": 5.0, "w": 0.0}).status_code == 422
    assert srv.post("/api/teleop", json={"v": 0.0, "w": -9.0}).status_code == 422
    assert srv.post("/api/teleop", json={"v": 0.1}).status_code == 422
    bad = srv.client.post("/api/teleop", content='{"v": NaN, "w": 0}', headers={**srv.auth(), "Content-Type": "application/json"})
    assert bad.status_code == 422
    assert srv.post("/api/teleop", json={"v": "fast", "w": 0}).status_code == 422
    # valid but not in manual mode: refused by the navigator
    r = srv.post("/api/teleop", json={"v": 0.1, "w": 0.0})
    assert r.status_code == 409 and "not in manual mode" in r.json()["message"]


def test_start_moves_the_robot_and_pause_resume(srv):
    x0 = srv.state()["pose_true"]["x"]
    r = srv.post("/api/start")
    assert r.status_code == 200 and r.json()["accepted"], r.text
    wait_for(lambda: srv.state()["pose_true"]["x"] > x0 + 0.1, timeout=10)
    run_id = srv.state()["recording"]  # the run's id, never a path on the server
    assert "/" not in run_id and srv.client.get(f"/api/recordings/{run_id}").status_code in (200, 404)
    # the driven track: the robot's true positions, along the first row (+x), 2 cm or more apart
    pts = wait_for(lambda: (p := srv.client.get("/api/track").json()["points"]) and len(p) >= 3 and p)
    assert pts[-1][0] > pts[0][0] and all(abs(b[0] - a[0]) + abs(b[1] - a[1]) > 0.02 for a, b in zip(pts, pts[1:]))
    assert srv.post("/api/pause").status_code == 200
    wait_for(lambda: mode(srv) == "paused" and srv.state()["cmd"]["v"] == 0)
    assert srv.post("/api/pause").status_code == 409  # not in auto any more
    assert srv.post("/api/resume").json()["mode"] == "auto"


def test_takeover_teleop_deadman_and_one_operator(srv):
    r = srv.post("/api/takeover", operator="alice")
    assert r.status_code == 200
    lease = r.json()["lease"]
    alice = {**srv.auth("alice"), "X-Lease": lease}
    other = srv.post("/api/takeover", operator="bob")
    assert other.status_code == 409 and "held by alice" in other.json()["message"]
    assert srv.post("/api/teleop", json={"v": 0.1, "w": 0.0}, operator="bob").status_code == 409
    # the name is not the key: bob calling himself alice gets nothing without the lease
    assert srv.post("/api/teleop", json={"v": 0.1, "w": 0.0}, operator="alice").status_code == 409
    assert srv.post("/api/release", operator="alice").status_code == 409
    assert srv.post("/api/teleop", json={"v": 0.2, "w": 0.1}, headers=alice).status_code == 200
    s = wait_for(lambda: (st := srv.state())["cmd"]["v"] == 0.2 and st, timeout=2)
    assert s["mode"] == "manual" and s["manual_by"] == "alice"
    # hold-to-drive: no teleop for 0.3 s -> zero velocity
    t0 = time.monotonic()
    wait_for(lambda: srv.state()["cmd"]["v"] == 0.0, timeout=2, interval=0.02)
    assert time.monotonic() - t0 < 1.0
    r = srv.post("/api/release", headers=alice)
    assert r.status_code == 200 and r.json()["mode"] == "auto"
    assert srv.post("/api/teleop", json={"v": 0.1, "w": 0.0}, headers=alice).status_code == 409  # the lease ended


def test_estop_latches_until_reset(srv):
    # whatever else is in the request: a query parameter does not reach the command's type
    r = srv.post("/api/estop?_cls=Start")
    assert r.status_code == 200 and r.json()["mode"] == "estop"
    wait_for(lambda: mode(srv) == "estop" and srv.state()["cmd"]["v"] == 0)
    r = srv.post("/api/start")
    assert r.status_code == 409 and "e-stop" in r.json()["message"]
    assert srv.post("/api/takeover").status_code == 409
    t0 = time.monotonic()
    while time.monotonic() - t0 < 0.5:  # stays latched, state after state
        assert mode(srv) == "estop"
    assert srv.post("/api/estop/reset").status_code == 200
    wait_for(lambda: mode(srv) == "idle", timeout=2)


def test_recordings_are_listed_downloaded_and_readable(srv, tmp_path):
    # the outcome is written at the run's end, its figures after on a thread: wait for both
    runs = wait_for(lambda: [r for r in srv.client.get("/api/recordings").json() if "coverage_pct" in r], timeout=20)
    r = runs[0]
    for key in ("id", "start", "field", "duration_s", "outcome", "coverage_pct", "rrd_bytes"):
        assert key in r, key
    assert r["field"] == "tiny" and r["outcome"] == "estop" and r["rrd_bytes"] > 0
    d = srv.client.get(f"/api/recordings/{r['id']}")
    assert d.status_code == 200 and len(d.content) == r["rrd_bytes"]
    path = tmp_path / "run.rrd"
    path.write_bytes(d.content)
    from rerun.chunk import RrdReader

    schema = str(RrdReader(path).store().schema())
    assert "Entity path: /camera/image\n" in schema and "Entity path: /fsm\n" in schema


@pytest.mark.parametrize("bad", ["..", "%2e%2e", "..%2F..%2Fetc%2Fpasswd", "%2Fetc%2Fpasswd", "nope", ".hidden", "a%00b"])
def test_no_path_outside_the_data_folder(srv, bad):
    r = srv.client.get(f"/api/recordings/{bad}")
    assert r.status_code == 404
    assert b"root:" not in r.content


def test_a_stopped_run_is_recorded_as_stopped_with_who(srv):
    before = {r["id"] for r in srv.client.get("/api/recordings").json()}
    assert srv.post("/api/start").status_code == 200
    wait_for(lambda: mode(srv) == "auto", timeout=30)

    def under_way(longer_than: float = -1.0):
        runs = srv.client.get("/api/recordings").json()
        return [r for r in runs if r["id"] not in before and r["outcome"] == "running" and r["duration_s"] > longer_than]

    first = wait_for(under_way, timeout=10)[0]
    wait_for(lambda: under_way(first["duration_s"] + 1.0), timeout=15)  # a run under way shows its duration growing
    assert srv.post("/api/stop").status_code == 200

    def finished():
        return [r for r in srv.client.get("/api/recordings").json() if r["id"] not in before and r["outcome"] != "running"]

    r = wait_for(finished, timeout=10)[0]
    assert r["outcome"] == "stopped" and r["cause"].startswith("stopped by ")


def test_state_websocket_pushes_at_ten_hertz(srv):
    import websockets

    async def count() -> tuple[int, float, dict]:
        async with websockets.connect(srv.url.replace("http", "ws") + "/ws/state") as ws:
            t0 = time.monotonic()
            n, last = 0, None
            while time.monotonic() - t0 < 2.0:
                last = json.loads(await ws.recv())
                n += 1
            return n, time.monotonic() - t0, last

    n, dt, last = asyncio.run(count())
    assert n / dt >= 10.0
    assert last["mode"] in ("idle", "auto") and "perception" in last


def test_camera_stream_sends_jpeg_frames(srv):
    with srv.client.stream("GET", "/stream/camera.mjpg") as r:
        assert r.headers["content-type"].startswith("multipart/x-mixed-replace")
        buf = b""
        for chunk in r.iter_bytes():
            buf += chunk
            if buf.count(b"--rownavframe") >= 3:
                break
    assert buf.startswith(b"--rownavframe") and b"\xff\xd8" in buf  # JPEG start of image


def test_a_pulled_camera_frame_comes_at_the_quality_and_width_asked_and_newer_than_the_last(srv):
    import cv2
    import numpy as np

    wait_for(lambda: srv.client.get("/stream/camera.jpg").status_code == 200, timeout=20)
    whole = srv.client.get("/stream/camera.jpg")
    r = srv.client.get("/stream/camera.jpg", params={"q": 30, "w": 160, "after": -1})
    assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
    img = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_COLOR)
    assert img.shape[1] == 160 and len(r.content) < len(whole.content)
    seq = int(r.headers["X-Frame-Seq"])
    nxt = srv.client.get("/stream/camera.jpg", params={"after": seq, "viewer": "t1"})
    assert int(nxt.headers["X-Frame-Seq"]) > seq  # waited for a newer frame

    async def two_pulls() -> list[int]:  # one page's two pulls in flight get two frames, not one twice
        async with httpx.AsyncClient(base_url=srv.url, timeout=10) as c:
            got = await asyncio.gather(*(c.get("/stream/camera.jpg", params={"after": seq, "viewer": "t2"}) for _ in range(2)))
        return [int(g.headers["X-Frame-Seq"]) for g in got]

    a, b = asyncio.run(two_pulls())
    assert a != b
    for bad in ({"q": 5}, {"w": "wide"}, {"viewer": "no spaces"}):
        r = srv.client.get("/stream/camera.jpg", params=bad)
        assert r.status_code == 422 and "Traceback" not in r.text


def test_the_state_socket_sends_what_changed_after_a_whole_state(srv):
    import websockets

    async def take() -> list[dict]:
        async with websockets.connect(srv.url.replace("http", "ws") + "/ws/state?ack=1&delta=1") as ws:
            out = []
            for _ in range(4):
                msg = json.loads(await ws.recv())
                out.append(msg)
                seq = msg["seq"] if "seq" in msg else msg["delta"]["seq"]
                await ws.send(json.dumps({"ack": seq}))
            return out

    first, *later = asyncio.run(take())
    assert "delta" not in first and "mode" in first and "perception" in first
    for msg in later:
        assert set(msg) == {"delta", "gone"} and {"seq", "server_time"} <= set(msg["delta"])
        assert len(msg["delta"]) < len(first)  # what did not change is not sent again
    merged = dict(first)
    for msg in later:
        merged.update(msg["delta"])
    assert set(merged) == set(first)


def test_killed_navigator_is_a_fault_within_a_second_and_start_begins_afresh(srv):
    assert srv.post("/api/start").status_code == 200
    wait_for(lambda: srv.state()["cmd"]["v"] > 0, timeout=10)
    pid = srv.state()["navigator_pid"]
    t0 = time.monotonic()
    os.kill(pid, signal.SIGKILL)
    s = wait_for(lambda: (st := srv.state())["mode"] == "fault" and st, timeout=3, interval=0.02)
    assert time.monotonic() - t0 <= 1.0
    assert s["cmd"] == {"v": 0.0, "w": 0.0} and "exited" in s["cause"] and s["navigator_pid"] is None
    assert not s["lamps"]["heartbeat"]
    r = srv.post("/api/start")
    assert r.status_code == 200 and r.json()["accepted"], r.text
    s = wait_for(lambda: (st := srv.state())["mode"] == "auto" and st, timeout=30)
    assert s["navigator_pid"] not in (None, pid)
    srv.post("/api/stop")


def test_a_hung_navigator_is_killed(tmp_path):
    from server.navproc import NavProcConfig
    from server.supervisor import Supervisor
    from tests.helpers.hang_target import hang_main

    async def scenario() -> tuple[str, float, bool]:
        sup = Supervisor(NavProcConfig(field="tiny", data=str(tmp_path)), target=hang_main, heartbeat_timeout=1.0)
        await sup.start()
        t_hello = None
        t0 = time.monotonic()
        while time.monotonic() - t0 < 30:
            if sup.snap.hello is not None and t_hello is None:
                t_hello = time.monotonic()
            if sup.snap.fault:
                break
            await asyncio.sleep(0.02)
        took = time.monotonic() - (t_hello or t0)
        alive = sup.proc is not None and sup.proc.is_alive()
        cause = sup.snap.fault or ""
        await sup.stop()
        return cause, took, alive

    cause, took, alive = asyncio.run(scenario())
    assert "not answering" in cause and "killed" in cause
    assert took < 1.6 and not alive


START_IMPORTS = """
import asyncio, sys
from pathlib import Path
from navigator.core.messages import Start
from server.navproc import NavProcConfig, NavigatorLink, make_session, warm_up
from server.runs import RunStore

cfg = NavProcConfig(field="tiny", data=sys.argv[1])
session = make_session(cfg)
warm_up(session.navigator)
link = NavigatorLink(None, session, cfg, RunStore(Path(cfg.data)), None, asyncio.Event())
before = set(sys.modules)
link.run = link.new_run()
assert session.navigator.submit(Start()).accepted
print(sorted(set(sys.modules) - before))
"""


def test_a_run_start_imports_nothing_after_the_warm_up(tmp_path):
    """Importing rerun inside a start stalled the state stream for most of a second: on a
    loaded machine past the 1 s heartbeat, and the navigator was killed at its start."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", START_IMPORTS, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[]", out.stdout


def test_a_navigator_that_crashes_at_start_is_reported(tmp_path):
    from server.navproc import NavProcConfig
    from server.supervisor import Supervisor
    from tests.helpers.hang_target import crash_main

    async def scenario() -> str:
        sup = Supervisor(NavProcConfig(field="tiny", data=str(tmp_path)), target=crash_main)
        await sup.start()
        t0 = time.monotonic()
        while not sup.snap.fault and time.monotonic() - t0 < 20:
            await asyncio.sleep(0.02)
        await sup.stop()
        return sup.snap.fault or ""

    assert "exit code 3" in asyncio.run(scenario())


def test_runs_left_running_are_marked_interrupted(tmp_path):
    from server.runs import RunStore

    store = RunStore(tmp_path)
    store.write_meta("r1", {"outcome": "running", "field": "tiny"})
    store.write_meta("r2", {"outcome": "done", "field": "tiny"})
    assert store.mark_interrupted() == 1
    out = {r["id"]: r["outcome"] for r in store.list()}
    assert out == {"r1": "interrupted", "r2": "done"}
    assert store.folder("../r1") is None and store.recording("r1") is None


def test_serve_rejects_bad_arguments(tmp_path, capsys):
    from navigator.cli import main

    assert main(["serve", "--field", "no-such-field"]) == 2
    assert "unknown field preset" in capsys.readouterr().err
    assert main(["serve", "--port", "70000"]) == 2
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["serve", "--data", str(f)]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert main(["serve", "--rows", "0"]) == 2
    assert "--rows must be at least 1" in capsys.readouterr().err


def test_serve_passes_the_row_count_and_direction_to_the_navigator(tmp_path):
    """An operator who knows the field (e.g. after a last-row warning) gives its rows and first turn."""
    from server.app import ServeSettings, create_app
    from server.navproc import NavProcConfig

    app = create_app(ServeSettings(token="t", navigator=NavProcConfig(data=str(tmp_path / "runs"), rows=10, direction="left")))
    cfg = app.state.supervisor.config
    assert cfg.rows == 10 and cfg.direction == "left"


def test_the_dashboard_page_is_served(srv):
    r = srv.client.get("/")
    assert r.status_code == 200 and "E-STOP" in r.text and srv.token not in r.text
    assert srv.client.get("/web/app.js").status_code == 200
    cfg = srv.client.get("/api/config").json()
    assert cfg["max_linear"] == 1.0 and "viser_url" in cfg and cfg["look"] == "stylised"
    import navigator

    assert cfg["version"] == navigator.__version__  # the one source, as `rownav --version` says it
    field = srv.client.get("/api/field").json()
    assert len(field["rows"]) == 4
    # what the dashboard draws with comes from the navigator, not from the page
    from navigator.evaluate.metrics import ROW_DONE
    from navigator.presentation.palette import STATE_COLOURS, hex_colour
    from navigator.robot.sim.kinematics import RobotConfig
    from navigator.runtime.navigator import NavigatorConfig

    assert cfg["robot"] == {"length": RobotConfig().length, "width": RobotConfig().width}
    assert cfg["teleop_timeout_s"] == NavigatorConfig().teleop_timeout
    assert cfg["colours"]["states"]["G"] == hex_colour(STATE_COLOURS["G"])
    assert cfg["row_done"]["full_share"] == ROW_DONE.full_share


def test_a_run_under_way_when_the_server_stops_is_recorded_as_interrupted(tmp_path):
    from server.runs import RunStore

    s = Server(tmp_path / "runs")
    try:
        assert s.post("/api/start").status_code == 200
        wait_for(lambda: s.state()["mode"] == "auto", timeout=30)
    finally:
        s.close()
    (run,) = RunStore(tmp_path / "runs").list()
    assert run["outcome"] == "interrupted" and "during the run" in run["cause"]
