#!/usr/bin/env python
"""The soak (issue 20): `rownav serve` driving a large field in real time for 30 minutes with
10 viewers connected (WebSocket state and MJPEG camera each), the navigator killed twice and
started again. It passes when nothing crashes, the supervisor's and each navigator's RSS is
flat within 5 % after warm-up, every run is recorded with the right outcome, and every .rrd
verifies.

    python scripts/soak.py [--minutes 30] [--kills 2] [--viewers 10] [--json docs/bench/soak.json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import httpx  # noqa: E402
import websockets  # noqa: E402

from harness.serve import Server, wait_for  # noqa: E402
from navigator.evaluate.report import emit_report, new_report  # noqa: E402

WARMUP_S = 120.0


def rss_mb(pid: int | None) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except (OSError, TypeError):
        return None
    return None


def viewers(base: str, k: int, stop: threading.Event, counts: dict) -> None:
    async def state() -> None:
        while not stop.is_set():
            try:
                async with websockets.connect(base.replace("http", "ws") + "/ws/state?ack=1") as ws:
                    while not stop.is_set():
                        msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                        counts["states"] += 1
                        await ws.send(json.dumps({"ack": msg.get("seq")}))  # as the dashboard does
            except Exception:  # noqa: BLE001  the server restarting its navigator: reconnect
                counts["reconnects"] += 1
                await asyncio.sleep(1)

    async def camera() -> None:
        while not stop.is_set():
            try:
                async with httpx.AsyncClient(timeout=10) as c, c.stream("GET", base + "/stream/camera.mjpg") as r:
                    async for chunk in r.aiter_bytes():
                        counts["frames"] += chunk.count(b"--rownavframe")
                        if stop.is_set():
                            return
            except Exception:  # noqa: BLE001
                counts["reconnects"] += 1
                await asyncio.sleep(1)

    async def all_of_them() -> None:
        await asyncio.gather(*[state() for _ in range(k)], *[camera() for _ in range(k)])

    asyncio.run(all_of_them())


def flat(series: list[tuple[float, float]], t_from: float) -> dict | None:
    """RSS after warm-up: its first and last minute's medians, and the change between them."""
    s = [(t, v) for t, v in series if t >= t_from and v is not None]
    if len(s) < 12:
        return None
    first = statistics.median(v for t, v in s if t <= s[0][0] + 60)
    last = statistics.median(v for t, v in s if t >= s[-1][0] - 60)
    return {"after_warmup_mb": round(first, 1), "end_mb": round(last, 1), "change_pct": round(100 * (last / first - 1), 2)}


def outcomes_right(runs: list[dict], kills: int) -> bool:
    """Each killed run a fault that names the navigator's exit; the last one stopped (or done);
    any between them done (a field finished early and driven again)."""
    ordered = sorted(runs, key=lambda r: r["id"])
    faults = [r for r in ordered if r.get("outcome") == "fault"]
    killed_named = all("navigator" in (r.get("cause") or "") for r in faults)
    others = [r for r in ordered if r.get("outcome") != "fault"]
    return (
        len(faults) == kills
        and killed_named
        and bool(ordered)
        and ordered[-1].get("outcome") in ("stopped", "done")
        and all(r.get("outcome") in ("stopped", "done") for r in others)
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--kills", type=int, default=2)
    ap.add_argument("--viewers", type=int, default=10)
    ap.add_argument("--field", default="paper-sugar-beet")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    total = a.minutes * 60
    kill_at = [total * (i + 1) / (a.kills + 1) for i in range(a.kills)]
    with tempfile.TemporaryDirectory() as tmp:
        srv = Server(Path(tmp) / "runs", field=a.field)
        stop = threading.Event()
        counts = {"states": 0, "frames": 0, "reconnects": 0}
        vt = threading.Thread(target=viewers, args=(srv.url, a.viewers, stop, counts), daemon=True)
        sup_rss: list[tuple[float, float]] = []
        nav_rss: list[list[tuple[float, float]]] = [[]]
        crashes: list[str] = []
        try:
            vt.start()
            t0 = time.monotonic()
            assert srv.post("/api/start").json()["accepted"]
            incarnation_t0 = [0.0]
            next_kill = 0
            while time.monotonic() - t0 < total:
                t = time.monotonic() - t0
                st = srv.state()
                sup_rss.append((t, rss_mb(srv.proc.pid)))
                nav_rss[-1].append((t, rss_mb(st.get("navigator_pid"))))
                if srv.proc.poll() is not None:
                    crashes.append(f"supervisor exited with {srv.proc.returncode} at {t:.0f} s")
                    break
                if st["mode"] in ("done", "idle") and t < total - 60:
                    srv.post("/api/start")  # a field done early: drive it again
                if next_kill < len(kill_at) and t >= kill_at[next_kill]:
                    os.kill(st["navigator_pid"], signal.SIGKILL)
                    wait_for(lambda: srv.state()["mode"] == "fault", timeout=10)
                    assert srv.post("/api/start").json()["accepted"], "start after the kill"
                    nav_rss.append([])
                    incarnation_t0.append(time.monotonic() - t0)
                    next_kill += 1
                time.sleep(10)
            srv.post("/api/stop")

            def last_run_closed():  # its figures computed and its recording given its footer
                listed = srv.client.get("/api/recordings").json()
                return listed if listed and "recording_final" in listed[0] else None

            runs = wait_for(last_run_closed, timeout=120)
        finally:
            stop.set()
            srv.close()
        rerun = os.path.join(os.path.dirname(sys.executable), "rerun")
        verified = {}
        for r in runs:
            rrd = Path(tmp) / "runs" / r["id"] / "run.rrd"
            ok = rrd.is_file() and subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True).returncode == 0
            verified[r["id"]] = ok
    report = new_report(
        benchmark="soak",
        field=a.field,
        minutes=a.minutes,
        viewers=a.viewers,
        kills=a.kills,
        crashes=crashes,
        viewer_states=counts["states"],
        viewer_frames=counts["frames"],
        viewer_reconnects=counts["reconnects"],
        supervisor_rss=flat(sup_rss, WARMUP_S),
        navigator_rss=[flat(s, (s[0][0] if s else 0) + WARMUP_S) for s in nav_rss],
        runs=[{k: r.get(k) for k in ("id", "outcome", "cause", "rows_done", "coverage_pct", "rrd_bytes")} for r in runs],
        rrd_verified=verified,
        outcomes_right=outcomes_right(runs, a.kills),
    )
    emit_report(report, a.json)
    sup, navs = report["supervisor_rss"], [n for n in report["navigator_rss"] if n is not None]
    flat_ok = sup is not None and abs(sup["change_pct"]) <= 5 and all(abs(n["change_pct"]) <= 5 for n in navs)
    bad = crashes or not all(verified.values()) or not report["outcomes_right"] or not flat_ok
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
