#!/usr/bin/env python
"""Simulator benchmark: rendering speed on one core, determinism, and the perception
pipeline on rendered frames against the simulator's ground truth.

    python scripts/bench_sim.py [--frames 200] [--detect-frames 200] [--json OUT]
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from navigator.evaluate.report import emit_report, new_report  # noqa: E402
from navigator.perception.imageio import read_image  # noqa: E402
from navigator.robot.protocols import Pose2D, VelocityCommand  # noqa: E402
from navigator.robot.sim.field import load_field_config  # noqa: E402
from navigator.robot.sim.world import SimDrive, SimWorld, start_pose  # noqa: E402


def render_speed(preset: str, frames: int) -> float:
    world = SimWorld.create(load_field_config(preset), seed=0)
    world.robot.pose = start_pose(world.field, 0, x=0.0)
    world.render()  # warm up
    t = []
    for i in range(frames):
        world.robot.pose = Pose2D(0.5 + 0.01 * i, world.robot.pose.y, 0.02 * math.sin(i / 10))
        t0 = time.perf_counter()
        world.render()
        t.append(time.perf_counter() - t0)
    return 1.0 / float(np.median(t))


def determinism(preset: str) -> bool:
    a = SimWorld.create(load_field_config(preset), seed=4)
    b = SimWorld.create(load_field_config(preset), seed=4)
    for w in (a, b):
        SimDrive(w).send(VelocityCommand(0.3, 0.1))
        w.step(2.0)
    fa, fb = a.render(), b.render()
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip((fa.rgb, fa.depth, fa.skeleton), (fb.rgb, fb.depth, fb.skeleton)))


def expected_turn(row: int, rows: int, forward: bool) -> str:
    """World y grows with the row index and +y is the robot's left when heading +x: in row 0
    heading +x the field lies to the left, so the robot must turn left."""
    if row == 0:
        return "left" if forward else "right"
    if row == rows - 1:
        return "right" if forward else "left"
    return "none"


def detect_accuracy(preset: str, frames: int, seed: int, detector) -> dict:
    """Drive along edge and middle rows in both directions at 0.3 m/s, 5 frames per second."""
    world = SimWorld.create(load_field_config(preset), seed=seed)
    cfg = world.field.config
    n = ok = 0
    errs, lat = [], []
    turns = {"edge": [0, 0], "middle": [0, 0]}  # [right, total] / [false turns, total]
    runs = [(0, True), (0, False), (cfg.rows // 2, True), (cfg.rows // 2, False), (cfg.rows - 1, True), (cfg.rows - 1, False)]
    per_run = max(1, frames // len(runs))
    for row, forward in runs:
        x0 = 0.0 if forward else cfg.row_length
        world.robot.pose = start_pose(world.field, row, x=x0, heading=0.0 if forward else math.pi)
        world.robot.linear = 0.3
        SimDrive(world).send(VelocityCommand(0.3, 0.0))
        want = expected_turn(row, cfg.rows, forward)
        for _ in range(per_run):
            r = world.render()
            top, bottom, eor = world.ground_truth_row()
            world.step(0.2)
            if top is None:
                continue
            t0 = time.perf_counter()
            d = detector(r.rgb)
            lat.append((time.perf_counter() - t0) * 1000)
            n += 1
            if eor is None or eor < 0.4 * r.rgb.shape[0]:  # judged in the row, not at its end
                key = "middle" if want == "none" else "edge"
                turns[key][1] += 1
                turns[key][0] += (d.turn.turn != "none") if want == "none" else (d.turn.turn == want)
            H, W = r.rgb.shape[:2]
            if not d.line.found:
                errs.append(math.inf)
                continue
            ga = math.degrees(math.atan2(bottom - top, H))
            da = abs(d.line.angle_deg - ga)
            db = abs(d.line.bottom_x - bottom) * 512 / W
            errs.append(da)
            ok += da <= 5 and db <= 25
    return {
        "frames": n,
        "within_5deg_25px": ok / max(1, n),
        "median_angle_err_deg": float(np.median(errs)) if errs else math.nan,
        "detect_median_ms_640x480": float(np.median(lat)) if lat else math.nan,
        "edge_turn_correct": f"{turns['edge'][0]}/{turns['edge'][1]}",
        "middle_false_turns": f"{turns['middle'][0]}/{turns['middle'][1]}",
    }


def render_run_accuracy(preset: str, frames: int, seed: int, detector, fps: float = 3.0) -> dict:
    """The frames of `rownav sim render` (first row, straight at 0.3 m/s), here at 3 fps so that
    60 frames cover a 6 m row to its end."""
    import tempfile

    from navigator.cli.sim import render_run

    with tempfile.TemporaryDirectory() as d:
        render_run(preset, seed, frames, Path(d), fps=fps)
        det = {}
        for row in csv.DictReader(open(Path(d) / "gt.csv")):
            det[row["frame"]] = detector(read_image(Path(d) / f"rgb_{row['frame']}.png"))
        return score_frames(Path(d) / "gt.csv", det)


def score_frames(gt_csv: Path, det: dict, width: int = 640, height: int = 480) -> dict:
    """Within 5 deg / 25 px (at 512 px width) over all frames with a visible row, and over those
    whose row reaches the TSM's anchor bands (no end of row in the lower 40 %: below that the
    robot is already switching rows, and TSM by design reports no row)."""
    res = {"all": [0, 0], "in_row": [0, 0]}
    errs = []
    for row in csv.DictReader(open(gt_csv)):
        if not row["top_x"]:
            continue
        d = det[row["frame"]]
        top, bottom = float(row["top_x"]), float(row["bottom_x"])
        ok = False
        if d.line.found:
            da = abs(d.line.angle_deg - math.degrees(math.atan2(bottom - top, height)))
            errs.append(da)
            ok = da <= 5 and abs(d.line.bottom_x - bottom) * 512 / width <= 25
        keys = ["all"] + (["in_row"] if not row["eor_y"] or float(row["eor_y"]) < 0.6 * height else [])
        for k in keys:
            res[k][0] += ok
            res[k][1] += 1
    return {
        "frames": res["all"][1],
        "within_5deg_25px": res["all"][0] / max(1, res["all"][1]),
        "frames_in_row": res["in_row"][1],
        "within_5deg_25px_in_row": res["in_row"][0] / max(1, res["in_row"][1]),
        "median_angle_err_deg": float(np.median(errs)) if errs else math.nan,
    }


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--detect-frames", type=int, default=200)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    report = new_report()
    # rendering on one core
    cv2.setNumThreads(1)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    report["render_fps_one_core"] = {p: round(render_speed(p, args.frames), 1) for p in ("paper-sugar-beet", "weedy", "curved")}
    report["deterministic"] = all(determinism(p) for p in ("paper-sugar-beet", "gappy"))
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))
    cv2.setNumThreads(0)
    if args.detect_frames:
        from navigator.perception.pipeline import Detector

        det = Detector()
        report["sim_render_frames"] = {p: render_run_accuracy(p, 60, 1, det) for p in ("paper-sugar-beet", "weedy", "gappy", "curved")}
        report["detect_on_sim"] = {
            p: detect_accuracy(p, args.detect_frames, s, det)
            for p, s in (("paper-sugar-beet", 1), ("weedy", 2), ("gappy", 3), ("curved", 4))
        }
        all_frames = sum(v["frames"] for v in report["detect_on_sim"].values())
        report["detect_on_sim_overall"] = sum(v["within_5deg_25px"] * v["frames"] for v in report["detect_on_sim"].values()) / max(
            1, all_frames
        )
    return emit_report(report, args.json)


if __name__ == "__main__":
    sys.exit(main())
