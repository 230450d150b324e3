#!/usr/bin/env python
"""Supervisor benchmark: state latency from the navigator to a viewer, and the navigator's
frame rate with and without the dashboard and ten viewers open.

    python scripts/bench_serve.py [--seconds 20] [--viewers 10] [--json docs/bench/serve.json]

Latency is the wall time from the navigator process sending a state to a viewer receiving
it (same machine clock): measured for a WebSocket client and inside headless Chromium's
dashboard. A viewer is a WebSocket state subscriber plus an MJPEG camera stream.
Targets: latency <= 200 ms; frame rate drops by < 10 % with the dashboard and 10 viewers.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import httpx  # noqa: E402
import websockets  # noqa: E402

from harness.serve import Server, wait_for  # noqa: E402
from navigator.evaluate.report import emit_report, new_report  # noqa: E402


def fps_over(srv: Server, seconds: float) -> float:
    samples = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        samples.append(srv.state()["fps"])
        time.sleep(0.5)
    return statistics.median(samples[2:] or samples)


async def ws_latency(url: str, n: int) -> list[float]:
    out = []
    async with websockets.connect(url) as ws:
        while len(out) < n:
            s = json.loads(await ws.recv())
            if s.get("sent"):
                out.append(time.time() - s["sent"])
    return out


async def viewers(base: str, k: int, seconds: float) -> dict:
    stop = time.monotonic() + seconds
    counts = {"states": 0, "frames": 0}

    async def state_viewer() -> None:
        async with websockets.connect(base.replace("http", "ws") + "/ws/state") as ws:
            while time.monotonic() < stop:
                await ws.recv()
                counts["states"] += 1

    async def camera_viewer(slow: bool) -> None:
        async with httpx.AsyncClient(timeout=10) as c, c.stream("GET", base + "/stream/camera.mjpg") as r:
            async for chunk in r.aiter_bytes():
                counts["frames"] += chunk.count(b"--rownavframe")
                if slow:
                    await asyncio.sleep(0.5)  # a viewer on a poor link: it must get dropped frames, not a queue
                if time.monotonic() > stop:
                    return

    tasks = [state_viewer() for _ in range(k)] + [camera_viewer(slow=(i == 0)) for i in range(k)]
    await asyncio.gather(*tasks, return_exceptions=True)
    return counts


def browser_latency(url: str, seconds: float) -> list[float] | None:
    chromium = shutil.which("chromium")
    if chromium is None:
        return None
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
        page = b.new_page()
        page.add_init_script(
            "window.__lat = []; const W = window.WebSocket; window.WebSocket = function(u) { const ws = new W(u);"
            " ws.addEventListener('message', (m) => { const s = JSON.parse(m.data);"
            " if (s.sent) window.__lat.push(Date.now()/1000 - s.sent); });"
            " return ws; };"
        )
        page.goto(url)
        time.sleep(seconds)
        lat = page.evaluate("window.__lat")
        b.close()
    return lat


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--viewers", type=int, default=10)
    ap.add_argument("--field", default="paper-sugar-beet")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        srv = Server(Path(tmp) / "runs", field=args.field, viser=True)
        try:
            assert srv.post("/api/start").status_code == 200
            wait_for(lambda: srv.state()["mode"] == "auto")
            time.sleep(3)
            base_fps = fps_over(srv, args.seconds)
            lat = asyncio.run(ws_latency(srv.url.replace("http", "ws") + "/ws/state", 200))
            # the dashboard in a browser plus k viewers
            import threading

            browser_lat: dict = {}
            th = threading.Thread(target=lambda: browser_lat.setdefault("v", browser_latency(srv.url + "/", args.seconds + 4)))
            th.start()
            time.sleep(2)
            counts: dict = {}
            vt = threading.Thread(target=lambda: counts.update(asyncio.run(viewers(srv.url, args.viewers, args.seconds + 2))))
            vt.start()
            time.sleep(1)
            load_fps = fps_over(srv, args.seconds)
            vt.join()
            th.join()
            final = srv.state()
        finally:
            srv.close()
    bl = browser_lat.get("v") or []
    report = new_report(
        benchmark="serve",
        field=args.field,
        navigator_fps_alone=round(base_fps, 2),
        navigator_fps_with_dashboard_and_viewers=round(load_fps, 2),
        fps_drop_pct=round(100 * (1 - load_fps / base_fps), 1) if base_fps else None,
        viewers=args.viewers,
        viewer_states_received=counts.get("states"),
        viewer_frames_received=counts.get("frames"),
        ws_latency_ms_median=round(1000 * statistics.median(lat), 1),
        ws_latency_ms_p95=round(1000 * sorted(lat)[int(0.95 * len(lat)) - 1], 1),
        browser_latency_ms_median=round(1000 * statistics.median(bl), 1) if bl else None,
        browser_latency_ms_p95=round(1000 * sorted(bl)[int(0.95 * len(bl)) - 1], 1) if bl else None,
        browser_states=len(bl),
        final_mode=final["mode"],
        targets={
            "latency <= 200 ms": bool(bl) and statistics.median(bl) <= 0.2 and statistics.median(lat) <= 0.2,
            "fps drop < 10 %": base_fps > 0 and load_fps >= 0.9 * base_fps,
        },  # fmt: skip
    )
    return emit_report(report, args.json)


if __name__ == "__main__":
    sys.exit(main())
