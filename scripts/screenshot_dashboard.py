#!/usr/bin/env python
"""A screenshot of the dashboard during a run, for the README (headless Chromium).

python scripts/screenshot_dashboard.py [--after 26] [--out docs/img/dashboard.png] [--size 1380x980]
python scripts/screenshot_dashboard.py --size 390x844 --out docs/img/dashboard-phone.png     # a phone
python scripts/screenshot_dashboard.py --size 820x1180 --out docs/img/dashboard-tablet.png   # a tablet
python scripts/screenshot_dashboard.py --review --field tramlines --after 120 --out docs/img/run-review.png
    # a run's review page: the run is taken over and released once, stopped after --after seconds
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from harness.serve import Server, wait_for  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--after", type=float, default=26.0, help="seconds into the run")
    ap.add_argument("--field", default="paper-sugar-beet")
    ap.add_argument("--out", default="docs/img/dashboard.png")
    ap.add_argument("--size", default="1380x980", help="viewport WxH (a phone: 390x844; a tablet: 820x1180)")
    ap.add_argument("--full-page", action="store_true", help="the whole page, not only what the screen shows")
    ap.add_argument("--review", action="store_true", help="the run's review page (/runs/{id}) after it is stopped")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        srv = Server(Path(tmp) / "runs", field=args.field, viser=True)
        try:
            with sync_playwright() as p:
                b = p.chromium.launch(executable_path=shutil.which("chromium"), args=["--no-sandbox", "--disable-gpu"])
                w, h = (int(v) for v in args.size.split("x"))
                small = w < 1000
                view = {"width": w, "height": h}
                page = b.new_page(viewport=view, device_scale_factor=2 if small else 1, has_touch=small, is_mobile=small, bypass_csp=True)
                page.goto(srv.url + "/")
                page.fill("#token-input", srv.token)
                page.click("#token-save")
                page.wait_for_function("document.getElementById('camera').naturalWidth > 0")
                page.click("#btn-start")
                if args.review:
                    review(srv, page, args.after)
                    page.screenshot(path=args.out, full_page=True)
                    b.close()
                    return 0
                time.sleep(args.after)
                Path(args.out).parent.mkdir(parents=True, exist_ok=True)
                page.evaluate("window.scrollTo(0, 0)")  # clicking Start scrolled it into view
                page.screenshot(path=args.out, full_page=args.full_page or not small)
                b.close()
        finally:
            srv.close()
    print(args.out)
    return 0


def review(srv: Server, page, after: float) -> None:
    """Drive the run as an operator would (a takeover and release half-way), stop it after
    ``after`` seconds, and open its review page once the run's figures are in."""
    if srv.state().get("mode") != "auto":
        srv.post("/api/start", operator="screenshot")  # the page's Start may still be on its way
    wait_for(lambda: srv.state().get("mode") == "auto" and srv.state().get("recording") is not None, timeout=60)
    run_id = srv.state()["recording"]
    time.sleep(after / 2)
    lease = srv.post("/api/takeover", operator="screenshot").json()["lease"]
    time.sleep(1.5)
    srv.post("/api/release", headers={**srv.auth("screenshot"), "X-Lease": lease})
    time.sleep(after / 2)
    srv.post("/api/stop", operator="screenshot")
    wait_for(lambda: (srv.state().get("last_run") or {}).get("id") == run_id and "coverage_pct" in srv.state()["last_run"], timeout=60)
    page.goto(f"{srv.url}/runs/{run_id}")
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=30000)
    time.sleep(1.0)


if __name__ == "__main__":
    sys.exit(main())
