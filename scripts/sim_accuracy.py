#!/usr/bin/env python
"""Compare ``rownav detect`` output on ``rownav sim render`` frames with the ground truth.

    python scripts/sim_accuracy.py RUN_DIR DETECT.csv

A frame counts as right when the angle is within 5 deg and the bottom point within 25 px
(scaled to 512 px width) of the ground-truth central row. Frames without a visible row are left
out; "in the row" also leaves out frames whose row ends in the lower 40 % of the image (the
robot is then switching rows, and TSM by design reports no row there).
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path


def compare(run: Path, detections: Path, width: int = 640, height: int = 480) -> dict:
    gt = {int(r["frame"]): r for r in csv.DictReader(open(run / "gt.csv"))}
    counts = {"all": [0, 0], "in_row": [0, 0]}
    errs = []
    for r in csv.DictReader(open(detections)):
        if not r["image"].startswith("rgb_"):
            continue
        g = gt.get(int(Path(r["image"]).stem.split("_")[-1]))
        if g is None or not g["top_x"]:
            continue
        ok = False
        if r["top_x"]:
            ga = math.degrees(math.atan2(float(g["bottom_x"]) - float(g["top_x"]), height))
            da = abs(float(r["angle_deg"]) - ga)
            errs.append(da)
            ok = da <= 5 and abs(float(r["bottom_x"]) - float(g["bottom_x"])) * 512 / width <= 25
        in_row = not g["eor_y"] or float(g["eor_y"]) < 0.6 * height
        for k in ["all"] + (["in_row"] if in_row else []):
            counts[k][0] += ok
            counts[k][1] += 1
    errs.sort()
    return {
        "frames": counts["all"][1],
        "within": counts["all"][0] / max(1, counts["all"][1]),
        "frames_in_row": counts["in_row"][1],
        "within_in_row": counts["in_row"][0] / max(1, counts["in_row"][1]),
        "median_angle_err_deg": errs[len(errs) // 2] if errs else math.nan,
    }


if __name__ == "__main__":
    res = compare(Path(sys.argv[1]), Path(sys.argv[2]))
    print(
        f"simulated frames with a visible row: {res['frames']}, within 5 deg / 25 px: {100 * res['within']:.1f} %; "
        f"in the row ({res['frames_in_row']} frames): {100 * res['within_in_row']:.1f} %; "
        f"median angle error {res['median_angle_err_deg']:.2f} deg"
    )
