#!/usr/bin/env python
"""Load benchmark: 50 viewers on `rownav serve` during a run (45 fast, 5 slow), each a WebSocket
state subscriber with an MJPEG camera stream. Targets (issue 20): the navigator's frame rate
drops by < 10 %, fast clients get >= 9 states/s, the state a slow client (one message a
second, acking each as the dashboard does) reads is <= 2 s old, and the server's RSS is back within 10 %
after the clients leave.

    python scripts/bench_load.py [--seconds 30] [--fast 45] [--slow 5] [--json docs/bench/load.json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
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


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def fps_over(srv: Server, seconds: float) -> float:
    samples, t0 = [], time.monotonic()
    while time.monotonic() - t0 < seconds:
        samples.append(srv.state()["fps"])
        time.sleep(0.5)
    return statistics.median(samples[2:] or samples)


async def load(base: str, fast: int, slow: int, raw_slow: int, seconds: float) -> dict:
    ws_url = base.replace("http", "ws") + "/ws/state"
    stop = time.monotonic() + seconds
    rates, ages, raw_ages, frames = [], [], [], [0]

    async def fast_client() -> None:
        n, t0 = 0, time.monotonic()
        async with websockets.connect(ws_url + "?ack=1") as ws:
            while time.monotonic() < stop:
                m = json.loads(await ws.recv())
                n += 1
                await ws.send(json.dumps({"ack": m["seq"]}))  # as the dashboard does after drawing
        rates.append(n / (time.monotonic() - t0))

    async def slow_client(acks: bool) -> None:
        """One message a second; ``acks`` as the dashboard does, or a raw reader paced by pongs."""
        async with websockets.connect(ws_url + ("?ack=1" if acks else ""), max_queue=1) as ws:
            while time.monotonic() < stop:
                m = json.loads(await ws.recv())
                age = time.time() - m["server_time"] + (m.get("latency_s") or 0)
                (ages if acks else raw_ages).append(age)
                await asyncio.sleep(1.0)
                if acks:
                    await ws.send(json.dumps({"ack": m["seq"]}))

    async def camera(slow_reader: bool) -> None:
        async with httpx.AsyncClient(timeout=10) as c, c.stream("GET", base + "/stream/camera.mjpg") as r:
            async for chunk in r.aiter_bytes():
                frames[0] += chunk.count(b"--rownavframe")
                if slow_reader:
                    await asyncio.sleep(0.5)
                if time.monotonic() > stop:
                    return

    tasks = [fast_client() for _ in range(fast)] + [slow_client(acks=True) for _ in range(slow)]
    tasks += [slow_client(acks=False) for _ in range(raw_slow)]
    tasks += [camera(slow_reader=i >= fast) for i in range(fast + slow)]
    results = await asyncio.gather(*tasks, return_exceptions=True)
    errors = [repr(r) for r in results if isinstance(r, Exception)]
    return {
        "fast_rates": rates,
        "slow_ages": ages[len(ages) // 4 :],
        "raw_ages": raw_ages[len(raw_ages) // 4 :],
        "frames": frames[0],
        "errors": errors,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--fast", type=int, default=45)
    ap.add_argument("--slow", type=int, default=5)
    ap.add_argument("--raw-slow", type=int, default=2, help="slow readers that do not ack (paced by pongs), beside the 50")
    ap.add_argument("--field", default="paper-sugar-beet")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        srv = Server(Path(tmp) / "runs", field=a.field)
        try:
            server_pid = srv.proc.pid
            assert srv.post("/api/start").status_code == 200
            wait_for(lambda: srv.state()["mode"] == "auto")
            time.sleep(3)
            rss_before = rss_mb(server_pid)
            base_fps = fps_over(srv, 10)
            out: dict = {}
            import threading

            th = threading.Thread(target=lambda: out.update(asyncio.run(load(srv.url, a.fast, a.slow, a.raw_slow, a.seconds))))
            th.start()
            time.sleep(3)
            load_fps = fps_over(srv, a.seconds - 6)
            rss_peak = rss_mb(server_pid)
            th.join()
            time.sleep(5)
            rss_after = rss_mb(server_pid)
        finally:
            srv.close()
    rates, ages, raw = out.get("fast_rates", []), out.get("slow_ages", []), out.get("raw_ages", [])
    report = new_report(
        benchmark="load",
        viewers=a.fast + a.slow,
        fast=a.fast,
        slow=a.slow,
        seconds=a.seconds,
        navigator_fps_alone=round(base_fps, 2),
        navigator_fps_loaded=round(load_fps, 2),
        fps_drop_pct=round(100 * (1 - load_fps / base_fps), 1) if base_fps else None,
        fast_rate_min_hz=round(min(rates), 2) if rates else None,
        fast_rate_median_hz=round(statistics.median(rates), 2) if rates else None,
        slow_age_max_s=round(max(ages), 2) if ages else None,
        slow_age_median_s=round(statistics.median(ages), 2) if ages else None,
        raw_slow=a.raw_slow,
        raw_slow_age_max_s=round(max(raw), 2) if raw else None,
        raw_slow_age_median_s=round(statistics.median(raw), 2) if raw else None,
        camera_frames_received=out.get("frames"),
        client_errors=out.get("errors"),
        server_rss_mb={"before": round(rss_before, 1), "loaded": round(rss_peak, 1), "after": round(rss_after, 1)},
        server_rss_back_within_pct=round(100 * (rss_after / rss_before - 1), 1),
    )
    return emit_report(report, a.json)


if __name__ == "__main__":
    sys.exit(main())
