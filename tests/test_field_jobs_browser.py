"""Field jobs in real headless Chromium: the Start form (a bad value's message in the form, and
nothing starts), a job started from it, the progress readout, and "resume at row k" on the
review page of a stopped run, which opens the form with that run's job at row k."""

from __future__ import annotations

import re

import pytest

from harness.serve import Server, wait_for
from tests.helpers.browser import chromium

CHROMIUM = chromium()
playwright_api = pytest.importorskip("playwright.sync_api")


def test_the_start_form_the_progress_and_resume_at_row_k(tmp_path):
    srv = Server(tmp_path / "runs", field="tiny", token="t")
    try:
        with playwright_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
            page = browser.new_context(viewport={"width": 1400, "height": 1000}, bypass_csp=True).new_page()
            page.goto(srv.url + "/")
            page.wait_for_function("window.rownav && window.rownav.state.last && window.rownav.state.config", timeout=30000)
            page.fill("#token-input", "t")
            page.click("#token-save")
            assert page.locator("#progress").inner_text() == "no run yet"

            page.click("#btn-start")  # the form, not a start
            assert page.locator("#job-dialog").is_visible()
            assert srv.state()["mode"] == "idle"
            page.fill("#job-field", "north")
            page.fill("#job-rows", "4")
            page.fill("#job-speed", "5")
            page.click("#job-start")
            err = page.locator("#job-error")
            err.wait_for(state="visible", timeout=5000)
            assert "speed" in err.inner_text() and "limit" in err.inner_text(), err.inner_text()
            assert page.locator("#job-dialog").is_visible() and srv.state()["mode"] == "idle"  # nothing started

            page.fill("#job-start-row", "3")
            assert page.locator("#job-place-hint").is_visible() and "row 3" in page.locator("#job-place-hint").inner_text()
            page.fill("#job-start-row", "")
            page.fill("#job-speed", "0.3")
            page.click("#job-start")
            page.locator("#job-dialog").wait_for(state="hidden", timeout=10000)
            wait_for(lambda: srv.state()["mode"] == "auto", timeout=10)
            page.wait_for_function("document.getElementById('progress').textContent.startsWith('rows 0/4')", timeout=10000)
            wait_for(lambda: srv.state()["rows_done"] >= 1, timeout=90, interval=0.5)
            readout = "/^rows 1\\/4 · \\d+ m² · .* m\\/s · ~.* left$/.test(document.getElementById('progress').textContent)"
            page.wait_for_function(readout, timeout=10000)
            srv.post("/api/stop")
            runs = lambda: srv.client.get("/api/recordings").json()  # noqa: E731
            run = wait_for(lambda: (r := runs()) and r[0].get("coverage_pct") is not None and r[0], timeout=30)
            assert run["resume_at"] == 2

            page.goto(f"{srv.url}/runs/{run['id']}")
            page.wait_for_selector("body[data-ready='1']", timeout=15000)
            link = page.locator("#resume-link")
            assert link.is_visible() and link.inner_text() == "resume at row 2"
            link.click()
            page.wait_for_url(re.compile(r".*/\?resume=.*"))
            page.locator("#job-dialog").wait_for(state="visible", timeout=15000)
            assert page.input_value("#job-start-row") == "2" and page.input_value("#job-field") == "north"
            assert page.input_value("#job-first-turn") == run["first_turn"] and page.input_value("#job-rows") == "4"
            assert run["id"] in page.locator("#job-resume-note").inner_text()
            browser.close()
    finally:
        srv.close()
