"""The dashboard in real headless Chromium (Debian's package, driven by Playwright): the page
loads, the camera streams, Start moves the robot, the FSM badge changes, the takeover pad
drives while held and stops on release, the e-stop latches."""

from __future__ import annotations

import time

import pytest

from harness.serve import Server, wait_for
from tests.helpers.browser import chromium

CHROMIUM = chromium()

playwright_api = pytest.importorskip("playwright.sync_api")


@pytest.fixture(scope="module")
def srv(tmp_path_factory):
    s = Server(tmp_path_factory.mktemp("browser") / "runs", token="browser-token", viser=True, rerun=True)
    yield s
    s.close()


@pytest.fixture(scope="module")
def page(srv):
    with playwright_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
        # the page's CSP forbids eval, which Playwright's wait_for_function uses: bypassed here only
        # (the CSP header is checked in test_server_security; markup is kept out by textContent)
        ctx = browser.new_context(viewport={"width": 1400, "height": 1000}, bypass_csp=True)
        pg = ctx.new_page()
        pg.goto(srv.url + "/")
        yield pg
        browser.close()


def text(page, sel: str) -> str:
    return page.locator(sel).inner_text().strip()


def test_page_loads_with_camera_and_map(page, srv):
    page.wait_for_function("document.getElementById('mode-badge').textContent === 'idle'", timeout=15000)
    # the MJPEG camera shows frames
    # (the stream may reconnect between two reads, which resets naturalWidth to 0: wait for the size itself)
    page.wait_for_function("document.getElementById('camera').naturalWidth === 480", timeout=15000)
    assert page.locator("#btn-estop").is_visible()
    import navigator

    page.wait_for_function("document.getElementById('version').textContent.length > 0", timeout=15000)
    assert page.locator("#version").text_content() == navigator.__version__
    # a warning for the operator shows in its own banner (the state carries it; none yet)
    assert page.locator("#warning").is_hidden()
    page.wait_for_function("window.rownav && window.rownav.state.last && window.rownav.state.last.cmd", timeout=15000)
    shown = page.evaluate(
        "(() => { rownav.update({...rownav.state.last, warning: 'warning: a row 0.61 m to the right was in view',"
        " notice: {severity: 'warning', message: 'a row 0.61 m to the right was in view', t: 3.0}});"
        " const w = document.getElementById('warning'); return [w.hidden, w.textContent, w.dataset.severity]; })()"
    )
    assert shown == [False, "⚠ a row 0.61 m to the right was in view", "warning"]
    # the field map drew the rows
    page.wait_for_function("document.getElementById('map').getContext('2d').getImageData(0,0,560,360).data.some(v => v > 0)")
    assert srv.token not in page.content()


def test_a_robot_on_the_wire_shows_a_lamp_per_topic(page, srv):
    """The simulated robot has no topics: no sensor lamps. A state with ``sensors`` (a ROS 2
    robot) gets one lamp each, coloured by its status (waiting for discovery, ok, silent), with its
    rate and age in the title; the topic name is text, never markup."""
    page.wait_for_function("window.rownav && window.rownav.state.last && window.rownav.state.last.cmd", timeout=15000)
    assert page.locator("#sensor-lamps").is_hidden()
    assert text(page, "#robot-kind").lower() == "sim" and page.locator("#cmd-latency-wrap").is_hidden()
    lamps = page.evaluate(
        """(() => { rownav.update({...rownav.state.last, robot: 'ros2', latency_ms: 41.6, sensors: [
             {name: 'color', topic: '/camera/color/image_raw', rate_hz: 10.02, age_s: 0.04, ok: true, status: 'ok', publishers: 1},
             {name: 'odom', topic: '/odom<img src=x>', rate_hz: 0, age_s: null, ok: false, status: 'waiting', publishers: 0},
             {name: 'imu', topic: '/imu/data', rate_hz: 0, age_s: 2.5, ok: false, status: 'silent', publishers: 1}]});
           const box = document.getElementById('sensor-lamps');
           return [box.hidden, [...box.children].map(e => [e.textContent, e.dataset.status, getComputedStyle(e).backgroundColor, e.title]),
                   document.getElementById('robot-kind').textContent, document.getElementById('cmd-latency').textContent,
                   box.querySelectorAll('img').length]; })()"""
    )
    assert lamps[0] is False
    (rgb, odom, imu) = lamps[1]
    assert rgb[:2] == ["rgb", "ok"] and rgb[3] == "/camera/color/image_raw: 10.0 Hz, last 40 ms ago"
    assert odom[:2] == ["odom", "waiting"] and odom[3] == "/odom<img src=x>: 0.0 Hz, waiting: no publisher found"
    assert imu[:2] == ["imu", "silent"] and imu[3] == "/imu/data: 0.0 Hz, last 2500 ms ago (silent)"
    assert len({rgb[2], odom[2], imu[2]}) == 3  # waiting, ok and silent in three colours
    assert lamps[2:] == ["ros2", "42", 0]


def test_what_the_server_echoes_is_text_never_markup(page, srv):
    """Stored XSS (issue 20): an operator name with markup, echoed in the last run's cause, is
    shown as text; no element is made of it and no script runs."""
    evil = '<img src=x onerror="window.__xss=1">'
    assert srv.post("/api/start", operator=evil).json()["accepted"]
    wait_for(lambda: srv.state()["mode"] == "auto", timeout=10)
    assert srv.post("/api/stop", operator=evil).json()["accepted"]
    page.wait_for_function("document.getElementById('figures').textContent.includes('onerror')", timeout=15000)
    assert page.evaluate("document.querySelectorAll('#figures img, #recordings img').length") == 0
    assert page.evaluate("window.__xss === undefined")
    assert evil in page.locator("#figures").inner_text()


def test_viser_and_rerun_views_are_linked_and_served(page, srv):
    import socket
    from urllib.parse import urlparse

    import httpx

    cfg = srv.client.get("/api/config").json()
    assert httpx.get(cfg["viser_url"]).status_code == 200
    assert httpx.get(cfg["rerun_url"].split("?")[0]).status_code == 200  # rerun's web viewer, from the rerun-sdk package
    grpc = urlparse(cfg["rerun_url"].split("url=")[1].replace("rerun+http", "http"))
    with socket.create_connection((grpc.hostname, grpc.port), timeout=2):
        pass  # the live rerun stream of the navigator process accepts viewers
    assert page.get_attribute("#viser-link", "href") == cfg["viser_url"]
    assert page.get_attribute("#rerun-link", "href") == cfg["rerun_url"]


def test_start_moves_the_robot_and_the_fsm_badge_changes(page, srv):
    page.fill("#token-input", srv.token)
    page.click("#token-save")
    assert page.locator("#token-ok").is_visible()
    x0 = srv.state()["pose_true"]["x"]
    page.click("#btn-start")  # opens the job's form; its defaults are the server's
    page.click("#job-start")
    page.locator("#job-dialog").wait_for(state="hidden", timeout=10000)
    page.wait_for_function("document.getElementById('mode-badge').textContent === 'auto'", timeout=10000)
    wait_for(lambda: srv.state()["pose_true"]["x"] > x0 + 0.15, timeout=15)
    page.wait_for_function("document.getElementById('fsm-badge').textContent.startsWith('switch')", timeout=30000)
    assert text(page, "#fsm-badge").lower().startswith("switch ")  # shown upper-case by the CSS


def test_takeover_pad_drives_while_held_and_stops_on_release(page, srv):
    box = page.locator("#pad").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(cx, cy - box["height"] * 0.35)  # forward
    page.mouse.down()
    s = wait_for(lambda: (st := srv.state())["mode"] == "manual" and st["cmd"]["v"] > 0.1 and st, timeout=5)
    assert s["manual_by"].startswith("op-")
    time.sleep(0.6)  # held: keeps driving past the 0.3 s dead-man time
    assert srv.state()["cmd"]["v"] > 0.1
    page.mouse.up()
    t0 = time.monotonic()
    wait_for(lambda: srv.state()["cmd"]["v"] == 0.0, timeout=2, interval=0.02)
    assert time.monotonic() - t0 < 0.6
    page.click("#btn-release")
    page.wait_for_function("document.getElementById('mode-badge').textContent === 'auto'", timeout=5000)


def test_estop_latches_in_the_page(page, srv, tmp_path):
    page.click("#btn-estop")
    page.wait_for_function("document.getElementById('mode-badge').textContent === 'estop'", timeout=5000)
    assert page.locator("#estop-banner").is_visible()
    assert page.locator("#btn-start").is_disabled()
    # even a direct request cannot restart it
    status = page.evaluate(
        "async (t) => (await fetch('/api/start', {method: 'POST', headers: {Authorization: 'Bearer ' + t}})).status", srv.token
    )
    assert status == 409
    assert srv.state()["mode"] == "estop" and srv.state()["cmd"]["v"] == 0
    page.screenshot(path=str(tmp_path / "dashboard-estop.png"))
    page.click("#btn-estop-reset")
    page.wait_for_function("document.getElementById('mode-badge').textContent === 'idle'", timeout=5000)
    assert not page.locator("#estop-banner").is_visible()
    # the run ended: its figures and recording appear
    page.wait_for_function("document.querySelector('#recordings tbody').children.length > 0", timeout=15000)
