"""The operator is reached and acts, in real headless Chromium: a disturbed run (a slope's
sideslip) raises an alert that is on screen within 1 s of the navigator raising it, sounds (the
AudioContext runs, enabled by the operator's first click) and changes the tab's title; the
operator takes over with the keyboard, and in the second test with a (mocked) gamepad, drives
the robot back onto its row by sight, releases, and the automation goes on and finishes the row."""

from __future__ import annotations

import math
import time

import pytest

from harness.serve import Server, wait_for
from tests.helpers.browser import chromium

CHROMIUM = chromium()
playwright_api = pytest.importorskip("playwright.sync_api")

PAD = """
window.__pad = { id: "Mock pad (STANDARD GAMEPAD)", buttons: Array.from({length: 17}, () => ({pressed: false, value: 0})),
                 axes: [0, 0, 0, 0], connected: true, mapping: "standard", index: 0, timestamp: 0 };
navigator.getGamepads = () => [window.__pad];
"""


@pytest.fixture()
def run(tmp_path):
    srv = Server(tmp_path / "runs", field="paper-sugar-beet", token="t", extra=["--rows", "2", "--disturb", "push@5+1:22"])
    try:  # the server goes with the test, even when the page fails to come up
        with playwright_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
            ctx = browser.new_context(viewport={"width": 1400, "height": 1000}, bypass_csp=True)
            ctx.add_init_script(PAD)
            page = ctx.new_page()
            page.goto(srv.url + "/")
            page.wait_for_function("window.rownav && window.rownav.state.last && window.rownav.state.last.cmd", timeout=20000)
            page.fill("#token-input", "t")
            page.click("#token-save")  # the operator's first click: it enables the sound
            yield srv, page
            browser.close()
    finally:
        srv.close()


def _alerted(srv, page) -> dict:
    """Start, and wait for the sideslip's alert on the page; the delay from the navigator's state."""
    assert srv.post("/api/start").status_code == 200
    page.wait_for_function("window.rownav.shownLog.length > 0", timeout=60000)
    first = page.evaluate("window.rownav.shownLog[0]")
    return {
        **first,
        "delay_s": first["shown_at"] - first["sent"],
        "title": page.title(),
        "audio": page.evaluate("window.rownav.sound.ctx && window.rownav.sound.ctx.state"),
        "beeps": page.evaluate("window.rownav.sound.beeps"),
        "banner": page.locator("#alert").inner_text(),
    }


def _back_on_the_row(srv, steer, timeout: float = 40.0) -> None:
    """Drive by sight (the simulator's true pose) until the robot is back on its row: ``steer(side)``
    presses what turns it ("left", "right" or "straight")."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        s = srv.state()
        p = s["pose_true"]
        y = p["y"] - round(p["y"] / 0.6) * 0.6  # the paper field's rows are 0.6 m apart, row 0 at y = 0
        want = math.atan2(-2.0 * y, 1.0)
        err = want - p["yaw"]
        if abs(y) < 0.03 and abs(p["yaw"]) < math.radians(3):
            return
        steer("left" if err > 0.05 else "right" if err < -0.05 else "straight")
        time.sleep(0.1)
    raise AssertionError("not back on the row")


def _finishes_the_row(srv, timeout: float = 180.0) -> None:
    """The automation goes on after the release and finishes the row (the state says why not)."""
    t0, s = time.monotonic(), {}
    while time.monotonic() - t0 < timeout:
        s = srv.state()
        if s["rows_done"] >= 1:
            return
        time.sleep(0.5)
    keys = ("mode", "stage", "cause", "alerts", "pose_true", "sim_time", "help_needed")
    raise AssertionError(f"the row was not finished: { {k: s.get(k) for k in keys} }")


def test_an_alert_reaches_the_operator_who_takes_over_with_the_keyboard(run):
    srv, page = run
    a = _alerted(srv, page)
    assert a["delay_s"] < 1.0, a  # on screen within 1 s of the navigator's state that raised it
    assert a["audio"] == "running" and a["beeps"] >= 1  # the sound plays
    assert ("take over" in a["title"] or "warning" in a["title"]) and a["title"] != "rownav"  # the tab's title says so
    assert "Take over" in a["banner"]
    wait_for(lambda: srv.state()["mode"] in ("paused", "auto"), timeout=10)
    held = {"key": None}

    def steer(side: str) -> None:
        key = {"left": "ArrowLeft", "right": "ArrowRight"}.get(side)
        if held["key"] != key:
            if held["key"]:
                page.keyboard.up(held["key"])
            if key:
                page.keyboard.down(key)
            held["key"] = key

    page.keyboard.down("ArrowUp")  # taking over with the keyboard: the first key takes the lease
    wait_for(lambda: srv.state()["mode"] == "manual", timeout=10)
    assert srv.state()["alerts"] == [] or all(x["severity"] != "takeover_request" for x in srv.state()["alerts"])
    _back_on_the_row(srv, steer)
    if held["key"]:
        page.keyboard.up(held["key"])
    page.keyboard.up("ArrowUp")
    page.click("#btn-release")
    wait_for(lambda: srv.state()["mode"] == "auto", timeout=10)
    _finishes_the_row(srv)


def test_the_operator_takes_over_with_a_gamepad(run):
    srv, page = run
    _alerted(srv, page)
    assert page.locator("#gamepad").is_visible() and "Mock pad" in page.locator("#gamepad").inner_text()

    def buttons(**pressed) -> None:
        js = ";".join(f"window.__pad.buttons[{i}].pressed = {str(v).lower()}" for i, v in pressed.items())
        page.evaluate(f"() => {{ {js} }}")

    def stick(x: float, y: float) -> None:
        page.evaluate(f"() => {{ window.__pad.axes[0] = {x}; window.__pad.axes[1] = {y}; }}")

    buttons(**{"0": True})  # A: take over
    wait_for(lambda: srv.state()["mode"] == "manual", timeout=10)
    buttons(**{"0": False})
    buttons(**{"4": True})  # LB held: the dead-man; the stick drives

    def steer(side: str) -> None:
        stick({"left": -0.6, "right": 0.6}.get(side, 0.0), -0.8)

    _back_on_the_row(srv, steer)
    buttons(**{"4": False})  # letting go of the dead-man stops the robot
    wait_for(lambda: abs(srv.state()["cmd"]["v"]) < 1e-6, timeout=5)
    buttons(**{"0": True})  # A again: release
    wait_for(lambda: srv.state()["mode"] == "auto", timeout=10)
    buttons(**{"0": False})
    _finishes_the_row(srv)
    buttons(**{"1": True})  # B: the e-stop
    wait_for(lambda: srv.state()["mode"] == "estop", timeout=5)
