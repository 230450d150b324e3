"""What an attack run on the supervisor found (issue 20), each a test that failed before the
fix: shutdown with a viewer open, operator leases, stored XSS and the CSP, a crashed run's
outcome and recording, bad run entries, server paths, strict teleop types and the body
limit, UTF-8 operator names and oversized headers, the token and the host warning."""

from __future__ import annotations

import json
import os
import signal
import socket
import stat
import subprocess
import sys
import threading
import time

import httpx
import pytest

from harness.serve import ROOT, Server, free_port, wait_for
from server.deps import operator_name
from server.runs import RunStore


@pytest.fixture(scope="module")
def srv(tmp_path_factory):
    data = tmp_path_factory.mktemp("security") / "runs"
    data.mkdir(parents=True)
    # bad entries left in the data folder: valid JSON that is not an object, bytes that are not UTF-8
    (data / "bad-list").mkdir()
    (data / "bad-list" / "run.json").write_text("[1, 2, 3]")
    (data / "bad-bytes").mkdir()
    (data / "bad-bytes" / "run.json").write_bytes(b'{"outcome": "running", "field": "\xff\xfe"}')
    s = Server(data)  # it starts: one bad entry never stops the server
    yield s
    s.close()


def test_bad_run_entries_are_skipped_not_fatal(srv):
    r = srv.client.get("/api/recordings")
    assert r.status_code == 200
    assert {x["id"] for x in r.json()}.isdisjoint({"bad-list", "bad-bytes"})


def test_no_server_paths_only_run_ids_and_api_urls(srv):
    assert srv.post("/api/start").json()["accepted"]
    run_id = wait_for(lambda: srv.state()["recording"], timeout=10)
    assert "/" not in run_id
    assert srv.post("/api/stop").json()["accepted"]
    last = wait_for(lambda: srv.state()["last_run"], timeout=10)
    assert last["rrd"] == f"/api/recordings/{run_id}"
    listed = {x["id"]: x for x in srv.client.get("/api/recordings").json()}
    assert listed[run_id]["rrd"] == f"/api/recordings/{run_id}"
    text = json.dumps([srv.state(), listed])
    assert str(srv.client.base_url) not in text and "/tmp/" not in text and str(ROOT) not in text


def test_teleop_types_are_strict_and_bodies_are_bounded(srv):
    r = srv.post("/api/takeover")
    assert r.status_code == 200
    lease = {**srv.auth(), "X-Lease": r.json()["lease"]}
    for body in ({"v": True, "w": 0.0}, {"v": "0.2", "w": 0.0}, {"v": 0.1, "w": False}, {"v": None, "w": 0}):
        assert srv.post("/api/teleop", json=body, headers=lease).status_code == 422, body
    assert srv.post("/api/teleop", json={"v": 0, "w": 0}, headers=lease).status_code == 200  # an integer is a number
    big = srv.client.post(
        "/api/teleop",
        content=b'{"v": 0.1, "w": 0.0, "pad": "' + b"x" * 70000 + b'"}',
        headers={**lease, "Content-Type": "application/json"},
    )
    assert big.status_code == 413
    assert srv.post("/api/release", headers=lease).status_code == 200


def test_only_the_lease_holder_releases_and_the_estop_needs_none(srv):
    r = srv.post("/api/takeover", operator="alice")
    lease = r.json()["lease"]
    assert len(lease) >= 20
    # a second operator, even under alice's name, neither releases nor drives
    for name in ("bob", "alice"):
        assert srv.post("/api/release", operator=name).status_code == 409
        assert srv.post("/api/teleop", json={"v": 0.1, "w": 0.0}, operator=name).status_code == 409
    assert srv.post("/api/takeover", operator="bob").status_code == 409
    assert wait_for(lambda: srv.state()["mode"] == "manual")
    assert srv.post("/api/estop", operator="bob").json()["mode"] == "estop"  # e-stop: open to every authorised caller
    assert srv.post("/api/teleop", json={"v": 0.1, "w": 0.0}, headers={**srv.auth("alice"), "X-Lease": lease}).status_code == 409
    assert srv.post("/api/estop/reset").status_code == 200
    wait_for(lambda: srv.state()["mode"] == "idle")


def test_operator_names_in_utf8_and_blank():
    assert operator_name("Jörg".encode().decode("latin-1"), "10.0.0.2") == "Jörg"  # raw UTF-8 bytes (curl)
    assert operator_name("J%C3%B6rg", None) == "Jörg"  # percent-encoded (the dashboard: browsers send Latin-1 only)
    assert operator_name("  ", "127.0.0.1") == "anonymous (127.0.0.1)"
    assert operator_name("ro\x1bbot", None) == "robot"


def test_utf8_operator_reaches_the_events_and_oversized_headers_get_a_4xx(srv):
    r = srv.client.post("/api/estop", headers={"Authorization": f"Bearer {srv.token}", "X-Operator": "Jörg".encode()})
    assert r.status_code == 200 and "Jörg" in r.json()["message"]
    assert srv.post("/api/estop/reset").status_code == 200
    with socket.create_connection(("127.0.0.1", srv.port), timeout=5) as s:
        s.sendall(b"GET /api/health HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * 200_000 + b"\r\n\r\n")
        reply = s.recv(200)
    assert reply.startswith(b"HTTP/1.1 4"), reply[:60]


def test_every_response_carries_a_csp_without_inline_script(srv):
    for path in ("/", "/api/state", "/web/app.js"):
        csp = srv.client.get(path).headers["content-security-policy"]
        assert "script-src 'self'" in csp and "unsafe-inline" not in csp and "frame-ancestors 'none'" in csp
    index = srv.client.get("/").text
    assert "<script>" not in index and " on" not in index.split("<body>")[1].split(">")[0]


def test_a_crashed_run_ends_at_once_with_its_cause_and_a_recording_that_verifies(srv):
    assert srv.post("/api/start").json()["accepted"]
    run_id = wait_for(lambda: srv.state()["recording"], timeout=10)
    time.sleep(2.0)  # a recording with some data in it
    os.kill(srv.state()["navigator_pid"], signal.SIGKILL)
    meta = wait_for(
        lambda: (m := {x["id"]: x for x in srv.client.get("/api/recordings").json()}[run_id])["outcome"] != "running" and m, timeout=20
    )
    assert meta["outcome"] == "fault" and "exited" in meta["cause"] and meta["recording_repaired"] is True
    rrd = RunStore(srv.data).recording(run_id)
    rerun = os.path.join(os.path.dirname(sys.executable), "rerun")
    assert subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True).returncode == 0
    assert rrd.stat().st_size > 10_000  # its data kept
    assert srv.state()["last_run"]["id"] == run_id


def test_shutdown_with_a_viewer_open_stops_the_robot_first_within_3_s(tmp_path):
    s = Server(tmp_path / "runs")
    try:
        assert s.post("/api/start").json()["accepted"]
        wait_for(lambda: s.state()["cmd"]["v"] > 0.05, timeout=20)
        run_id = s.state()["recording"]
        stop = threading.Event()

        def viewer():  # an MJPEG client that reads slowly and never leaves by itself
            with httpx.stream("GET", f"{s.url}/stream/camera.mjpg", timeout=30) as r:
                for _ in r.iter_bytes(1024):
                    time.sleep(0.2)
                    if stop.is_set():
                        return

        th = threading.Thread(target=viewer, daemon=True)
        th.start()
        time.sleep(1.0)
        t0 = time.monotonic()
        os.killpg(s.proc.pid, signal.SIGTERM)
        s.proc.wait(timeout=10)
        took = time.monotonic() - t0
        stop.set()
        assert took <= 3.0, f"shutdown took {took:.1f} s"
        meta = json.loads((s.data / run_id / "run.json").read_text())
        assert meta["outcome"] == "interrupted"  # the navigator ended its run before the process went
    finally:
        s.close()


def test_the_token_is_not_logged_and_binding_beyond_loopback_warns(tmp_path):
    from server.cli import beyond_loopback

    assert not beyond_loopback("127.0.0.1") and not beyond_loopback("::1") and not beyond_loopback("localhost")
    assert beyond_loopback("0.0.0.0") and beyond_loopback("192.168.1.20") and beyond_loopback("robot.local")
    port, data = free_port(), tmp_path / "runs"
    log = tmp_path / "serve.log"
    with open(log, "w") as fh:
        args = [sys.executable, "-m", "navigator.cli", "serve", "--field", "tiny", "--port", str(port), "--data", str(data)]
        env = {k: v for k, v in os.environ.items() if k != "ROWNAV_TOKEN"}
        p = subprocess.Popen(
            [*args, "--no-viser", "--no-rerun"], cwd=ROOT, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True, env=env
        )
        try:
            token_file = data / "token"
            wait_for(lambda: token_file.exists() and token_file.read_text().strip(), timeout=60)
            token = token_file.read_text().strip()
            assert stat.S_IMODE(token_file.stat().st_mode) == 0o600
            wait_for(lambda: httpx.get(f"http://127.0.0.1:{port}/api/health").status_code == 200, timeout=60)
            r = httpx.post(f"http://127.0.0.1:{port}/api/estop", headers={"Authorization": f"Bearer {token}"})
            assert r.status_code == 200
        finally:
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(timeout=10)
    text = log.read_text()
    assert token not in text and "token written to" in text


def test_a_slow_websocket_client_reads_fresh_states_and_a_fast_one_keeps_its_rate(srv):
    """A client reading one message a second used to read state 53 s old after 60 s: now each
    state it reads is a few seconds old at most (what its own queue holds), while a fast client
    beside it gets 10 Hz."""
    import asyncio

    import websockets

    url = srv.url.replace("http", "ws") + "/ws/state"

    async def slow(seconds: float) -> list[float]:
        ages = []
        async with websockets.connect(url, max_queue=1) as ws:  # the client's own queue: one message
            t0 = time.monotonic()
            while time.monotonic() - t0 < seconds:
                msg = json.loads(await ws.recv())
                ages.append(time.time() - msg["server_time"])
                await asyncio.sleep(1.0)
        return ages

    async def fast(seconds: float) -> int:
        n = 0
        async with websockets.connect(url) as ws:
            t0 = time.monotonic()
            while time.monotonic() - t0 < seconds:
                await ws.recv()
                n += 1
        return n

    async def slow_acking(seconds: float) -> list[float]:
        """A slow reader that acks each state when it is ready for the next, as the dashboard does."""
        ages = []
        async with websockets.connect(url + "?ack=1") as ws:  # the library's own queue of 16: only acks keep it empty
            t0 = time.monotonic()
            while time.monotonic() - t0 < seconds:
                msg = json.loads(await ws.recv())
                ages.append(time.time() - msg["server_time"])
                await asyncio.sleep(1.0)
                await ws.send(json.dumps({"ack": msg["seq"]}))
        return ages

    async def both():
        return await asyncio.gather(slow(12.0), slow_acking(12.0), fast(12.0))

    ages, acked_ages, n_fast = asyncio.run(both())
    assert len(ages) >= 10 and max(ages[3:]) <= 3.5, ages  # its own queue and one in flight; was 53 s after 60 s
    assert len(acked_ages) >= 10 and max(acked_ages[1:]) <= 0.5, acked_ages  # only the newest state, sent on its ack
    assert n_fast / 12.0 >= 9.0


def test_a_long_runs_figures_never_stall_the_navigator(tmp_path, monkeypatch):
    """A field of 20 rows took seconds to score at its end, inside the step: the supervisor took
    the silence for a hang and killed the navigator, losing the run's figures. The outcome is now
    written at once and the figures come from a thread."""
    from navigator.runtime.session import sim_session
    from server import navproc
    from server.navproc import NavigatorLink, NavProcConfig, RunRecorder

    sent = []

    class Conn:
        def send(self, msg):
            sent.append(msg)

    session = sim_session("tiny", camera=(160, 120))
    store = RunStore(tmp_path / "runs")
    cfg = NavProcConfig(field="tiny", record=False)
    link = NavigatorLink(Conn(), session, cfg, store, None, threading.Event())
    link.run = RunRecorder(store, session.field, cfg, session.navigator.robot, 0.8)
    state = session.navigator.step()

    def slow_figures(self, st):
        time.sleep(1.5)
        return {"coverage_pct": 12.5}

    monkeypatch.setattr(navproc.RunRecorder, "figures", slow_figures)
    run_id = link.run.id
    t0 = time.monotonic()
    link.end_run(state)
    assert time.monotonic() - t0 < 0.2  # the step goes on
    assert json.loads((store.folder(run_id) / "run.json").read_text())["outcome"] == "stopped"  # already written
    link.finishing[-1].join(timeout=5)
    assert json.loads(sent[-1]["run"])["coverage_pct"] == 12.5
