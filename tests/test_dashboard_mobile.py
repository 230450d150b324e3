"""The dashboard where operators hold it, a phone or a tablet in the field, in headless
Chromium: nothing wider than the screen, the E-STOP and the takeover pad on screen without
scrolling, a stale camera said so, and no console errors (there was a 404)."""

from __future__ import annotations

import pytest

from harness.serve import Server
from tests.helpers.browser import chromium

CHROMIUM = chromium()

playwright_api = pytest.importorskip("playwright.sync_api")

SIZES = {"phone": (390, 844), "tablet": (820, 1180)}


@pytest.fixture(scope="module")
def srv(tmp_path_factory):
    s = Server(tmp_path_factory.mktemp("mobile") / "runs", token="mobile-token")
    yield s
    s.close()


@pytest.fixture(scope="module")
def browser():
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
        yield b
        b.close()


@pytest.fixture(params=list(SIZES))
def page(request, browser, srv):
    w, h = SIZES[request.param]
    ctx = browser.new_context(viewport={"width": w, "height": h}, is_mobile=True, has_touch=True, bypass_csp=True)
    pg = ctx.new_page()
    pg.errors, pg.failed = [], []
    pg.on("console", lambda m: pg.errors.append(m.text) if m.type == "error" else None)
    pg.on("response", lambda r: pg.failed.append(f"{r.status} {r.url}") if r.status >= 400 else None)
    pg.goto(srv.url + "/")
    pg.wait_for_function("window.rownav && window.rownav.state.last && window.rownav.state.last.cmd", timeout=20000)
    pg.wait_for_function("document.getElementById('camera').naturalWidth > 0", timeout=20000)
    pg.size_name = request.param
    yield pg
    ctx.close()


def on_screen(pg, sel: str) -> bool:
    return pg.evaluate(
        f"""(() => {{ const r = document.querySelector({sel!r}).getBoundingClientRect();
            return r.width > 0 && r.left >= 0 && r.top >= 0 && r.right <= innerWidth && r.bottom <= innerHeight; }})()"""
    )


def test_nothing_overflows_sideways_and_the_estop_and_pad_are_on_screen(page):
    wide = page.evaluate("document.documentElement.scrollWidth - innerWidth")
    assert wide <= 0, f"{page.size_name}: the page is {wide} px wider than the screen"
    assert page.evaluate("window.scrollY") == 0
    assert on_screen(page, "#btn-estop"), page.size_name
    assert on_screen(page, "#pad"), page.size_name
    page.evaluate("window.scrollTo(0, document.body.scrollHeight)")  # and still there after scrolling down
    assert on_screen(page, "#btn-estop") and on_screen(page, "#pad")
    assert not page.errors and not page.failed, (page.errors, page.failed)


def test_a_stale_camera_is_said_so(page):
    """The MJPEG stream keeps its last frame and caption: the panel says when it is not live
    (the states keep coming, so each check reads the panel right after drawing it)."""
    assert page.locator("#camera-stale").is_hidden()
    show = "(a) => { rownav.cameraStale(a[0], a[1]); const e = document.getElementById('camera-stale'); return [e.hidden, e.textContent]; }"
    live = {"mode": "auto", "cause": None, "lamps": {"camera": True}}
    assert page.evaluate(show, [live, 0.1]) == [True, ""]
    fault = {"mode": "fault", "cause": "camera silent for 0.5 s (/camera/color)", "lamps": {"camera": False}}
    assert page.evaluate(show, [fault, 0.1]) == [False, "camera stale · fault: camera silent for 0.5 s (/camera/color)"]
    no_frames = {"mode": "auto", "cause": None, "lamps": {"camera": False}, "sensor_fault": None}
    assert page.evaluate(show, [no_frames, 0.1]) == [False, "camera stale · no camera frames"]
    assert page.evaluate(show, [live, 2.5]) == [False, "camera stale · no state for 2.5 s"]
