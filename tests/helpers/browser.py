"""The browser the dashboard tests drive."""

from __future__ import annotations

import os


def chromium() -> str:
    """Debian's chromium for the browser tests: its path, or the test module skipped with the
    reason (CI must have it: .ci/run installs it)."""
    import shutil

    import pytest

    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        if os.environ.get("CI"):
            raise RuntimeError("CI needs Debian's chromium for the browser tests (.ci/run installs it)")
        pytest.skip("needs Debian's chromium (apt-get install chromium) for the browser tests", allow_module_level=True)
    return path


# a field link, as CDP's Network.emulateNetworkConditions takes it: 1 Mbit/s each way, 150 ms latency
FIELD_LINK = {"offline": False, "latency": 150, "downloadThroughput": 1_000_000 / 8, "uploadThroughput": 1_000_000 / 8}

# an init script timing the page's POSTs (the commands) from call to answer: window.__posts
POST_TIMER = """
window.__posts = [];
const plain = window.fetch.bind(window);
window.fetch = async (url, opts) => {
  const t0 = performance.now();
  const r = await plain(url, opts);
  if (opts && opts.method === "POST") window.__posts.push({ url: String(url), ms: performance.now() - t0, status: r.status });
  return r;
};
"""


def open_dashboard(p, init_script: str | None = None, throttle: dict | None = None):
    """Headless Chromium for the dashboard (Playwright's ``p``): the CSP bypassed for Playwright's
    own scripts, ``init_script`` run first in every page and, with ``throttle``, the network
    emulated (CDP); returns (browser, page, cdp), the page not yet loaded."""
    browser = p.chromium.launch(executable_path=chromium(), args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000}, bypass_csp=True)
    if init_script:
        ctx.add_init_script(init_script)
    page = ctx.new_page()
    cdp = ctx.new_cdp_session(page)
    cdp.send("Network.enable")
    if throttle:
        cdp.send("Network.emulateNetworkConditions", throttle)
    return browser, page, cdp


def wait_for_state(page, wait_ms: int = 60000) -> None:
    page.wait_for_function("window.rownav && window.rownav.state.last && window.rownav.state.last.cmd", timeout=wait_ms)
