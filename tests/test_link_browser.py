"""The dashboard over a field link, in real headless Chromium with the network throttled to
1 Mbit/s and a 150 ms round trip (CDP network emulation): the state drawn at 5 Hz or more, the
camera at 4 frames a second or more, a command answered within 400 ms, and the e-stop still
answered that fast while camera streams saturate the link."""

from __future__ import annotations

import time

import pytest

from harness.serve import Server, wait_for
from tests.helpers.browser import FIELD_LINK, POST_TIMER, chromium, open_dashboard, wait_for_state

CHROMIUM = chromium()
playwright_api = pytest.importorskip("playwright.sync_api")


def _dashboard(tmp_path, throttle: bool):
    srv = Server(tmp_path / "runs", field="paper-sugar-beet", token="t")
    try:  # the server goes with the test, even when the page fails to come up
        with playwright_api.sync_playwright() as p:
            browser, page, _ = open_dashboard(p, POST_TIMER, FIELD_LINK if throttle else None)
            page.goto(srv.url + "/")
            wait_for_state(page)
            page.fill("#token-input", "t")
            page.click("#token-save")
            yield srv, page
            browser.close()
    finally:
        srv.close()


@pytest.fixture()
def throttled(tmp_path):
    yield from _dashboard(tmp_path, throttle=True)


@pytest.fixture()
def loopback(tmp_path):
    yield from _dashboard(tmp_path, throttle=False)


def _rates(page, seconds: float) -> tuple[float, float]:
    """States drawn and camera frames shown per second over ``seconds``."""
    a = page.evaluate("({s: window.rownav.link.states, f: window.rownav.link.frames})")
    time.sleep(seconds)
    b = page.evaluate("({s: window.rownav.link.states, f: window.rownav.link.frames})")
    return (b["s"] - a["s"]) / seconds, (b["f"] - a["f"]) / seconds


def _post_ms(page, button: str, path: str) -> float:
    n = page.evaluate("window.__posts.length")
    page.click(button)
    wait_for(lambda: page.evaluate(f"window.__posts.slice({n}).some(p => p.url.endsWith('{path}'))"), timeout=10)
    return page.evaluate(f"window.__posts.slice({n}).find(p => p.url.endsWith('{path}')).ms")


def test_state_camera_and_commands_over_a_slow_link(throttled):
    srv, page = throttled
    assert srv.post("/api/start").status_code == 200
    wait_for(lambda: srv.state()["mode"] == "auto", timeout=20)
    time.sleep(4.0)  # the camera settles on what the link drains
    states_hz, fps = _rates(page, 8.0)
    link = page.evaluate("window.rownav.link")
    source_fps = srv.state()["fps"]  # the navigator's own frame rate (10 Hz; less on a loaded machine)
    assert states_hz >= 5.0, (states_hz, link)
    assert fps >= min(4.0, 0.6 * source_fps), (fps, source_fps, link)
    assert 0 < link["kBps"] < 0.8 * FIELD_LINK["downloadThroughput"] / 1000, link  # room left for the state and the commands
    ms = _post_ms(page, "#btn-takeover", "/api/takeover")
    assert ms <= 400.0, ms
    wait_for(lambda: srv.state()["mode"] == "manual", timeout=5)

    # the camera saturating the link: the page's frames held at their largest, two more streams
    page.evaluate("""() => { window.rownav.link.pin = 0;
        for (let i = 0; i < 2; i++) { const im = document.createElement('img'); im.src = '/stream/camera.mjpg?flood=' + i;
                                      im.style.width = '10px'; document.body.appendChild(im); } }""")
    time.sleep(3.0)
    ms = _post_ms(page, "#btn-estop", "/api/estop")
    assert ms <= 400.0, ms
    wait_for(lambda: srv.state()["mode"] == "estop", timeout=5)
    wait_for(lambda: page.evaluate("window.rownav.state.last.mode") == "estop", timeout=5)  # and the page shows it


def _frame_bytes(page, seconds: float) -> float:
    """The mean size of the camera frames the page took over ``seconds``."""
    a = page.evaluate("({b: window.rownav.link.bytes, f: window.rownav.link.frames})")
    page.wait_for_timeout(1000 * seconds)
    b = page.evaluate("({b: window.rownav.link.bytes, f: window.rownav.link.frames})")
    return (b["b"] - a["b"]) / max(1, b["f"] - a["f"])


def test_low_data_sends_smaller_frames_fewer_times_a_second(loopback):
    """On a fast link the camera comes whole; "low data" takes it down all the same."""
    srv, page = loopback
    assert srv.post("/api/start").status_code == 200
    wait_for(lambda: srv.state()["mode"] == "auto", timeout=20)
    page.wait_for_timeout(3000)
    normal = _frame_bytes(page, 4.0)
    page.check("#low-data")
    page.wait_for_timeout(2000)
    low = _frame_bytes(page, 3.0)
    _, fps = _rates(page, 5.0)
    link = page.evaluate("window.rownav.link")
    assert link["low"] and link["level"] >= 4, link
    assert fps <= 4.5, (fps, link)  # at most 4 frames a second
    assert low < 0.6 * normal, (low, normal, link)
    assert "fps" in page.locator("#link-stats").inner_text()
    # a hidden tab (the phone in a pocket) takes no camera frames; the state still comes
    page.evaluate("() => { Object.defineProperty(document, 'hidden', {value: true, configurable: true}); }")
    page.wait_for_timeout(1500)
    frames = page.evaluate("window.rownav.link.frames")
    page.wait_for_timeout(2000)
    assert page.evaluate("window.rownav.link.frames") - frames <= 1
    page.evaluate("() => { Object.defineProperty(document, 'hidden', {value: false, configurable: true}); }")
    page.reload()  # the choice is kept on this device
    page.wait_for_function("window.rownav && window.rownav.link", timeout=60000)
    assert page.locator("#low-data").is_checked()
