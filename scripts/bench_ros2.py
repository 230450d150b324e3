#!/usr/bin/env python
"""The ROS 2 bridge, measured: a field corner driven over DDS in real time (``rownav sim robot
--ros2`` and ``rownav serve --robot ros2`` as separate processes on loopback) beside the
in-process trial of the same corner, the end-to-end latency from camera stamp to published
command, and the replay speed on a recorded bag.

    python scripts/bench_ros2.py [--field paper-sugar-beet] [--corner S1] [--bag-seconds 60] [--json docs/bench/ros2.json]
    python scripts/bench_ros2.py --stock kilted,jazzy [--stock-seconds 30] [--json docs/bench/ros2.json]
    python scripts/bench_ros2.py --load [--stock kilted] [--json docs/bench/ros2.json]

With ``--stock``: camera stamp to command at a stock rclpy robot (Kilted, Jazzy; TwistStamped
says which frame each command answers), idle and with one core kept busy, p50 and p95; target
<= 50 ms median idle (issue 33). ``--load``: only the runs with one core busy; target <= 50 ms
median (issue 36).

Targets (issue 18): over DDS on the paper field's S1, 100 % coverage, 0 damage, cross-track
within 1 cm of the in-process run; median latency <= 50 ms; replay >= 3x real time.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from harness.ros2 import SimRobotProcess  # noqa: E402
from harness.serve import Server, wait_for  # noqa: E402
from navigator.evaluate.report import emit_report, new_report  # noqa: E402


def over_dds(field: str, seed: int, corner: str, camera: str, tmp: Path, domain: int, timeout: float) -> dict:
    summary = tmp / "sim.json"
    robot = SimRobotProcess(
        domain, field, tmp, extra=["--seed", str(seed), "--corner", corner, "--camera", camera, "--summary", str(summary)]
    )
    srv = Server(
        tmp / "runs", field=field, extra=["--robot", "ros2", "--robot-config", "sim-ros2", "--domain-id", str(domain), "--seed", str(seed)]
    )
    try:
        wait_for(lambda: all(s["ok"] for s in srv.state()["sensors"] or [{"ok": False}]), timeout=60)
        t0 = time.monotonic()
        assert srv.post("/api/start").json()["accepted"]
        wait_for(lambda: srv.state()["mode"] in ("done", "fault"), timeout=timeout, interval=1.0)
        wall = time.monotonic() - t0
        state = srv.state()
        print(f"over DDS: ended {state['mode']} ({state['cause']}) after {wall:.0f} s", flush=True)
        wait_for(lambda: srv.state()["last_run"] is not None, timeout=120)
        run = srv.state()["last_run"]
    finally:
        srv.close()
        robot.close()
    sim = json.loads(summary.read_text()) if summary.exists() else {}
    keys = (
        "coverage_pct",
        "rows_traversed",
        "rows_total",
        "xte_median_cm",
        "heading_median_deg",
        "switches",
        "latency_median_ms",
        "latency_p95_ms",
    )
    return {
        "outcome": state["mode"],
        "cause": state["cause"],
        "wall_s": round(wall, 1),
        "damage": sim.get("damaged"),
        **{k: run.get(k) for k in keys},
    }


def in_process(field: str, seed: int, corner: str, camera: tuple[int, int]) -> dict:
    from navigator.evaluate.trial import evaluate_corner
    from navigator.offline.trial import TrialOptions, run_corner
    from navigator.robot.sim.field import generate_field, load_field_config

    opts = TrialOptions(field=field, seed=seed, camera=camera)
    rec = run_corner(opts, corner)
    ev = evaluate_corner(rec, generate_field(load_field_config(field), seed))
    sw = [o for o in ev.switch_outcomes if o["kind"] == "switch"]
    return {
        "outcome": rec.outcome,
        "coverage_pct": round(ev.coverage["coverage_pct"], 1),
        "rows_traversed": ev.coverage["rows_traversed"],
        "rows_total": ev.coverage["rows_total"],
        "xte_median_cm": round(100 * float(np.median(ev.xte)), 2),
        "heading_median_deg": round(math.degrees(float(np.median(ev.heading))), 2),
        "switches": len(sw),
        "switch_success_pct": round(100 * sum(o["ok"] for o in sw) / len(sw), 1) if sw else None,
        "damage": rec.crop_damage,
        "robot_time_s": round(rec.log["t"][-1], 1) if rec.log["t"] else None,
    }


def replay_speed(field: str, seconds: float, tmp: Path) -> dict:
    bag = tmp / "bag"
    subprocess.run(
        [sys.executable, "-m", "navigator.cli", "sim", "record-bag", "--field", field, "--seconds", str(seconds), "--out", str(bag)],
        check=True,
    )
    out = tmp / "replay"
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "navigator.cli", "replay", str(bag), "--out", str(out), "--robot-config", "sim-ros2", "--data", ""],
        check=True,
    )
    wall = time.perf_counter() - t0
    s = json.loads((out / "summary.json").read_text())
    bag_mb = sum(p.stat().st_size for p in bag.iterdir()) / 1e6
    return {
        "bag_seconds": seconds,
        "bag_mb": round(bag_mb, 1),
        "frames": s["frames"],
        "replay_fps": s["fps"],
        "real_time_factor": round(s["fps"] / 10.0, 2),
        "command_wall_s": round(wall, 1),
    }


def stock_latency(distros: list[str], seconds: float, tmp: Path, loads: tuple[bool, ...] = (False, True)) -> dict:
    """Camera stamp to command at a stock rclpy robot (TwistStamped), each distro idle and with
    one core kept busy by another process, each run in a network namespace of its own."""
    from harness.stock_ros2 import netns_prefix, ros_python

    prefix = netns_prefix()
    out: dict = {}
    for distro in distros:
        if prefix is None or not ros_python(distro).exists():
            out[distro] = {"skipped": "no network namespace or no ROS 2 wheels (scripts/setup.sh dev)"}
            continue
        for load in loads:
            res = tmp / f"latency-{distro}-{load}.json"
            cmd = [*prefix, sys.executable, "-m", "harness.stock_ros2", "latency", "--ros", distro, "--seconds", str(seconds)]
            cmd += ["--out", str(res)]
            subprocess.run(cmd + (["--load"] if load else []), cwd=Path(__file__).resolve().parent.parent, timeout=seconds + 300)
            key = f"{distro}_{'one_core_busy' if load else 'idle'}"
            out[key] = json.loads(res.read_text()) if res.exists() else {"error": "no result"}
            print(key, out[key], flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--field", default="paper-sugar-beet")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--corner", default="S1")
    ap.add_argument("--camera", default="320x240", help="camera size of both runs (the trial's default)")
    ap.add_argument("--bag-seconds", type=float, default=60.0)
    ap.add_argument("--timeout", type=float, default=2400.0, help="wall seconds allowed for the DDS run")
    ap.add_argument("--skip-loop", action="store_true", help="only the replay speed")
    ap.add_argument("--only-dds", action="store_true", help="only the run over DDS, merged into --json's other figures")
    ap.add_argument("--stock", default=None, metavar="DISTROS", help="only the latency with stock rclpy robots: kilted,jazzy")
    ap.add_argument("--stock-seconds", type=float, default=30.0)
    ap.add_argument("--load", action="store_true", help="with --stock (default kilted,jazzy): only the runs with one core kept busy")
    ap.add_argument("--json", default=None)
    ap.add_argument("--work", default=None, help="keep the runs, bags and logs in this folder (default: a temporary one)")
    a = ap.parse_args()
    w, h = (int(v) for v in a.camera.split("x"))
    report = new_report(benchmark="bench_ros2", field=a.field, seed=a.seed, corner=a.corner, camera=a.camera)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(a.work or d)
        tmp.mkdir(parents=True, exist_ok=True)
        if a.stock or a.load:
            loads = (True,) if a.load else (False, True)
            got = stock_latency((a.stock or "kilted,jazzy").split(","), a.stock_seconds, tmp, loads)
            old = json.loads(Path(a.json).read_text()) if a.json and Path(a.json).exists() else {}
            keep = old.get("stock_rclpy_latency", {}) if a.load else {}  # the idle runs stay as they were
            report["stock_rclpy_latency"] = {**keep, "date": report["date"], **got}
            report.update({k: old[k] for k in ("date", "over_dds", "in_process", "replay") if k in old})
            emit_report(report, a.json)
            return 0
        if not a.skip_loop:
            report["over_dds"] = over_dds(a.field, a.seed, a.corner, a.camera, tmp, 150, a.timeout)
            print("over DDS:", report["over_dds"], flush=True)
            if a.only_dds and a.json and Path(a.json).exists():
                old = json.loads(Path(a.json).read_text())
                report.update({k: old[k] for k in ("in_process", "replay") if k in old})
                emit_report(report, a.json)
                return 0
            report["in_process"] = in_process(a.field, a.seed, a.corner, (w, h))
            print("in process:", report["in_process"], flush=True)
        report["replay"] = replay_speed(a.field, a.bag_seconds, tmp)
        print("replay:", report["replay"], flush=True)
    emit_report(report, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
