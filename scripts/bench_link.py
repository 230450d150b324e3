#!/usr/bin/env python
"""What one dashboard viewer costs, and what it gets over a field link: camera and state bytes
per second, state messages per second and their size, camera frames per second, and how long a
command takes, in headless Chromium (CDP counts the bytes on the wire), for the page as it was
(``?link=full``: the MJPEG stream and the whole state each time) and as it is (frames pulled at
what the link drains, the state as what changed), on loopback and throttled.

    python scripts/bench_link.py [--seconds 15] [--json docs/bench/link.json]

Throttled: 1 Mbit/s each way and a 150 ms round trip (the issue's field link). Target there:
state drawn at >= 5 Hz, camera >= 4 fps, a command answered within 400 ms.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from harness.serve import Server, wait_for  # noqa: E402
from navigator.evaluate.report import emit_report, new_report  # noqa: E402
from tests.helpers.browser import FIELD_LINK, POST_TIMER, open_dashboard, wait_for_state  # noqa: E402


class Wire:
    """Bytes received per kind (camera, state, other), from CDP's network events."""

    def __init__(self, cdp) -> None:
        self.kind: dict[str, str] = {}
        self.bytes = {"camera": 0, "state": 0, "other": 0}
        self.state_msgs = 0
        cdp.on("Network.requestWillBeSent", self._sent)
        cdp.on("Network.dataReceived", self._data)
        cdp.on("Network.webSocketFrameReceived", self._ws)

    def _sent(self, e) -> None:
        url = e["request"]["url"]
        self.kind[e["requestId"]] = "camera" if "/stream/camera" in url else "other"

    def _data(self, e) -> None:
        self.bytes[self.kind.get(e["requestId"], "other")] += int(e.get("encodedDataLength") or e.get("dataLength") or 0)

    def _ws(self, e) -> None:
        self.bytes["state"] += len(e["response"]["payloadData"])
        self.state_msgs += 1

    def snapshot(self) -> dict:
        return {**self.bytes, "state_msgs": self.state_msgs}


def measure(p, srv: Server, url: str, throttled: bool, seconds: float) -> dict:
    browser, page, cdp = open_dashboard(p, POST_TIMER, FIELD_LINK if throttled else None)
    wire = Wire(cdp)
    page.goto(url)
    wait_for_state(page)
    page.fill("#token-input", "t")
    page.click("#token-save")
    page.wait_for_timeout(4000)  # (not time.sleep: CDP's events are taken only while Playwright waits)
    a, f0 = wire.snapshot(), page.evaluate("window.rownav.link.frames")
    n0 = page.evaluate("window.rownav.link.states")
    page.wait_for_timeout(1000 * seconds)
    b, f1 = wire.snapshot(), page.evaluate("window.rownav.link.frames")
    source_fps = srv.state()["fps"]  # the navigator's own frame rate meanwhile
    n1 = page.evaluate("window.rownav.link.states")
    # the frames shown: pulled ones are counted by the page (an MJPEG stream's parts are not)
    frames = (f1 - f0) / seconds
    rtts = []
    for _ in range(3):  # the e-stop button, as the operator presses it; reset (and started) again from here
        n = page.evaluate("window.__posts.length")
        page.click("#btn-estop")
        wait_for(lambda n=n: page.evaluate(f"window.__posts.length > {n}"), timeout=10)
        rtts.append(page.evaluate(f"window.__posts[{n}].ms"))
        srv.post("/api/estop/reset")
        wait_for(lambda: srv.post("/api/start").status_code == 200, timeout=10)
        page.wait_for_timeout(500)
    link = page.evaluate("window.rownav.link")
    browser.close()
    d = {k: (b[k] - a[k]) / seconds for k in ("camera", "state", "other")}
    msgs = (b["state_msgs"] - a["state_msgs"]) / seconds
    return {
        "camera_Bps": round(d["camera"]),
        "state_Bps": round(d["state"]),
        "state_msgs_per_s": round(msgs, 2),
        "state_msg_bytes": round(d["state"] / msgs) if msgs else None,
        "states_drawn_per_s": round((n1 - n0) / seconds, 2),
        "camera_fps_shown": round(frames, 2) if f1 > f0 else None,
        "camera_frame_bytes": round(d["camera"] / frames) if f1 > f0 else None,
        "command_ms_median": round(statistics.median(rtts), 1),
        "navigator_fps": source_fps,
        "level": None if url.endswith("?link=full") else link.get("level"),
    }


def source_frame_bytes(srv: Server) -> float:
    sizes = []
    for _ in range(10):
        sizes.append(len(srv.client.get("/stream/camera.jpg").content))
        time.sleep(0.1)
    return statistics.mean(sizes)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--field", default="paper-sugar-beet")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        srv = Server(Path(tmp) / "runs", field=a.field, token="t")
        try:
            wait_for(lambda: srv.state()["navigator_alive"], timeout=60)
            assert srv.post("/api/start").status_code == 200
            with sync_playwright() as p:
                for name, query in (("before", "?link=full"), ("after", "")):
                    for throttled in (False, True):
                        key = f"{name}_{'1mbit_150ms' if throttled else 'loopback'}"
                        rows[key] = measure(p, srv, srv.url + "/" + query, throttled, a.seconds)
                        if rows[key]["camera_fps_shown"] is None:  # the MJPEG stream: its parts, from the frames' size as sent
                            rows[key]["camera_fps_estimated"] = round(rows[key]["camera_Bps"] / source_frame_bytes(srv), 2)
                        print(key, rows[key], flush=True)
        finally:
            srv.close()
    report = new_report(benchmark="link", throttle=FIELD_LINK, seconds=a.seconds, field=a.field, rows=rows)
    emit_report(report, a.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
