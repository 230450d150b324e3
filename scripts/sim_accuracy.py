#!/usr/bin/env python
"""Compare ``rownav detect`` output on ``rownav sim render`` frames with the ground truth.

    python scripts/sim_accuracy.py RUN_DIR DETECT.csv

A frame counts as right when the angle is within 5 deg and the bottom point within 25 px
(scaled to 512 px width) of the ground-truth central row; frames whose ground truth has no
visible row are left out.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path


def compare(run: Path, detections: Path, width: int = 640, height: int = 480) -> dict:
    gt = {int(r["frame"]): r for r in csv.DictReader(open(run / "gt.csv"))}
    scale = 512 / width
    n = ok = 0
    angle_errs = []
    for r in csv.DictReader(open(detections)):
        i = int(Path(r["image"]).stem.split("_")[-1])
        g = gt.get(i)
        if g is None or not g["top_x"]:
            continue
        n += 1
        if not r["top_x"]:
            angle_errs.append(math.inf)
            continue
        ga = math.degrees(math.atan2(float(g["bottom_x"]) - float(g["top_x"]), height))
        da = abs(float(r["angle_deg"]) - ga)
        db = abs(float(r["bottom_x"]) - float(g["bottom_x"])) * scale
        angle_errs.append(da)
        ok += da <= 5 and db <= 25
    angle_errs.sort()
    med = angle_errs[len(angle_errs) // 2] if angle_errs else math.nan
    return {"frames": n, "within_5deg_25px": ok / n if n else math.nan, "median_angle_err_deg": med}


if __name__ == "__main__":
    res = compare(Path(sys.argv[1]), Path(sys.argv[2]))
    print(
        f"simulated frames: {res['frames']}, within 5 deg / 25 px: {100 * res['within_5deg_25px']:.1f} %, "
        f"median angle error {res['median_angle_err_deg']:.2f} deg"
    )
