#!/usr/bin/env python
"""Accuracy and speed of the perception stack on real CRDLD frames the model never saw.

    python scripts/bench_perception.py [--split test] [--weights PATH] [--json OUT] [--no-tramlines]
                                       [--compare OLD.onnx]

Accuracy: the detected central row against the labelled one (navigator.evaluate.labels),
at 512 px width: within 5 deg and 25 px at the bottom edge (also reported: both ends
within 25 px). Turning direction: the label's own O_F is the reference. Speed: end-to-end
per 512x512 frame (segmentation + scans, decoded image in memory), and TSM alone on
512x512 label masks. Tramlines: each frame again with a bare strip of one or two spacings let in
beside its central row and the rows beyond kept (``paste_tramline``, seeded by the frame's
index); O_F must say ``none`` on every one (a field edge there is a false one). ``--compare``:
the speed of ``--weights`` and of OLD side by side in this run, at 1 and at 2 threads, taking
turns in blocks of ``BLOCK`` frames, so that load on the machine weighs on both alike while each
runs warm, one frame after another, as ``rownav detect`` runs it (taking turns frame by frame,
each model finds the other's weights in the caches: also reported, as ``frame_by_frame``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from navigator.core.paths import shared_dataset  # noqa: E402
from navigator.evaluate.labels import central_labelled_row  # noqa: E402
from navigator.evaluate.report import emit_report, new_report  # noqa: E402
from navigator.perception.imageio import list_images, read_image  # noqa: E402
from navigator.perception.orientation import turning_direction  # noqa: E402
from navigator.perception.pipeline import Detector  # noqa: E402
from navigator.perception.triangle_scan import triangle_scan  # noqa: E402


def tramline_turn(det: Detector, rgb: np.ndarray, label: np.ndarray, seed: int) -> str | None:
    """O_F on the frame with a tramline let in beside its central row (None: no labelled
    neighbour to build one from)."""
    from training.paste import paste_tramline

    big = cv2.resize(label, (rgb.shape[1], rgb.shape[0]), interpolation=cv2.INTER_NEAREST)
    img, lab = paste_tramline(rgb, big, np.random.default_rng(seed))
    if img is rgb:
        return None
    return det(img).turn.turn


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--split", default="test")
    ap.add_argument("--data", default=None)
    ap.add_argument("--weights", default=None)
    ap.add_argument("--json", default=None)
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--no-tramlines", action="store_true", help="skip the tramline frames built from the split")
    ap.add_argument("--compare", default=None, help="another ONNX model: both timed side by side at 1 and 2 threads")
    args = ap.parse_args()
    root = Path(args.data) if args.data else shared_dataset()
    if root is None:
        print("shared dataset not found", file=sys.stderr)
        return 2
    folder = root / args.split
    det = Detector(weights=args.weights)
    images = list_images(folder / "image")[: args.limit]
    rows = []
    lat = []
    for p in images:
        rgb = cv2.resize(read_image(p), (512, 512)) if read_image(p).shape[:2] != (512, 512) else read_image(p)
        label = cv2.imread(str(folder / "label" / p.name), cv2.IMREAD_GRAYSCALE)
        gt = central_labelled_row(label)
        t0 = time.perf_counter()
        d = det(rgb)
        lat.append((time.perf_counter() - t0) * 1000)
        ref_turn = turning_direction(label, triangle_scan(label)).turn
        s = 512 / label.shape[1]
        if gt is None:
            continue
        gt_top, gt_bottom = gt.top_x * s, gt.bottom_x * s
        if d.line.found:
            da = abs(d.line.angle_deg - gt.angle_deg)
            db = abs(d.line.bottom_x - gt_bottom)
            dt = abs(d.line.top_x - gt_top)
        else:
            da = db = dt = float("inf")
        row = {"image": p.name, "da": da, "db": db, "dt": dt, "turn": d.turn.turn, "ref_turn": ref_turn}
        if not args.no_tramlines:
            row["tramline_turn"] = tramline_turn(det, rgb, label, int(p.stem) if p.stem.isdigit() else len(rows))
        rows.append(row)
    da = np.array([r["da"] for r in rows])
    db = np.array([r["db"] for r in rows])
    dt = np.array([r["dt"] for r in rows])
    within = (da <= 5) & (db <= 25)
    within_both = within & (dt <= 25)
    edge = [r for r in rows if r["ref_turn"] != "none"]
    middle = [r for r in rows if r["ref_turn"] == "none"]
    # TSM alone on 512x512 label masks
    masks = [cv2.resize(cv2.imread(str(folder / "label" / p.name), cv2.IMREAD_GRAYSCALE), (512, 512)) for p in images[:50]]
    tsm_t = []
    for _ in range(5):
        for m in masks:
            t0 = time.perf_counter()
            triangle_scan(m)
            tsm_t.append((time.perf_counter() - t0) * 1000)
    report = new_report(split=args.split)
    report |= {
        "frames": len(rows),
        "within_5deg_25px": float(within.mean()),
        "within_5deg_25px_both_ends": float(within_both.mean()),
        "median_angle_err_deg": float(np.median(da)),
        "median_bottom_err_px": float(np.median(db)),
        # the labels' own O_F as reference: frames whose labels show rows on one side only
        "label_edge_frames": [r["image"] for r in edge],
        "label_edge_frames_matching": sum(r["turn"] == r["ref_turn"] for r in edge),
        "middle_frames": len(middle),
        "middle_false_turns": sum(r["turn"] != "none" for r in middle),
        "detect_median_ms": float(np.median(lat)),
        "detect_p95_ms": float(np.percentile(lat, 95)),
        "tsm_median_ms_512": float(np.median(tsm_t)),
        "failures": [r["image"] for r in rows if not (r["da"] <= 5 and r["db"] <= 25)],
    }
    if not args.no_tramlines:
        built = [r for r in rows if r["tramline_turn"] is not None]
        report |= {
            "tramline_frames": len(built),
            "tramline_false_edges": sum(r["tramline_turn"] != "none" for r in built),
            "tramline_false_edge_frames": [r["image"] for r in built if r["tramline_turn"] != "none"],
        }
    if args.compare:
        report["compare"] = compare_speed(args.weights, args.compare, images[:60])
    return emit_report(report, args.json)


BLOCK = 20  # frames a model runs in a row in --compare


def compare_speed(weights: str | None, old: str, images: list[Path]) -> dict:
    """Median ms per 512x512 frame end to end of each model, in turns of ``BLOCK`` frames, and
    taking turns frame by frame."""
    frames = [cv2.resize(read_image(p), (512, 512)) for p in images]
    out = {}
    for threads in (1, 2):
        dets = {"new": Detector(weights=weights, threads=threads), "old": Detector(weights=old, threads=threads)}
        for key, block in (("", BLOCK), ("frame_by_frame_", 1)):
            lat: dict[str, list[float]] = {"new": [], "old": []}
            for _ in range(2):
                for start in range(0, len(frames), block):
                    for name, d in dets.items():
                        for rgb in frames[start : start + block]:
                            t0 = time.perf_counter()
                            d(rgb)
                            lat[name].append((time.perf_counter() - t0) * 1000)
            new_ms, old_ms = float(np.median(lat["new"])), float(np.median(lat["old"]))
            out[f"{key}threads_{threads}"] = {"new_ms": round(new_ms, 2), "old_ms": round(old_ms, 2), "speedup": round(old_ms / new_ms, 2)}
    return out


if __name__ == "__main__":
    sys.exit(main())
