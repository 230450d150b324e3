#!/usr/bin/env python
"""The two TSM profiles side by side: this project's scan (``rownav``) and the published one
(``paper``), on the TSM authors' masks (agreement with their script's output) and on the
CRDLD test split (the labelled central row, from the labels and from the network's masks, also
per field condition as grouped in ``scripts/crdld_conditions.toml``), the whole pipeline per crop
on the authors' frames, and the turning direction on the real field-edge frames.

    python scripts/bench_tsm_profiles.py [--json docs/bench/tsm_profiles.json]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from navigator.core.paths import shared_dataset  # noqa: E402
from navigator.evaluate.labels import central_labelled_row  # noqa: E402
from navigator.evaluate.report import emit_report, new_report  # noqa: E402
from navigator.perception.frame_groups import load_frame_groups  # noqa: E402
from navigator.perception.imageio import list_images, read_image  # noqa: E402
from navigator.perception.pipeline import PerceptionConfig, analyse_mask  # noqa: E402
from navigator.perception.segment import RowSegmenter  # noqa: E402
from navigator.perception.triangle_scan import TsmConfig, triangle_scan  # noqa: E402

PROFILES = ("rownav", "paper")
CONDITIONS = Path(__file__).resolve().parent / "crdld_conditions.toml"


def agree(top, bottom, ref_top, ref_bottom, H=512) -> bool:
    da = abs(math.degrees(math.atan2(bottom - top, H)) - math.degrees(math.atan2(ref_bottom - ref_top, H)))
    return da <= 5 and abs(bottom - ref_bottom) <= 25


def disagreement_figure(path: Path, rgb: np.ndarray, d, ref: tuple[float, float], name: str) -> None:
    """The frame at 512 px with our mask (red), our central row (magenta) and the authors' (green)."""
    im = cv2.resize(rgb, (512, 512))[:, :, ::-1].copy()
    m = cv2.resize((d.mask > 0.5).astype(np.uint8), (512, 512)) > 0
    im[m] = (0.55 * im[m] + (0, 0, 115)).astype(np.uint8)
    s = 512 / rgb.shape[1]
    cv2.line(im, (int(ref[0]), 0), (int(ref[1]), 511), (0, 255, 0), 3)
    if d.line.found:
        cv2.line(im, (int(d.line.top_x * s), 0), (int(d.line.bottom_x * s), 511), (255, 0, 255), 3)
    for text, colour, y in ((name, (255, 255, 255), 30), ("authors' TSM", (0, 255, 0), 60), ("rownav", (255, 0, 255), 90)):
        cv2.putText(im, text, (10, y), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 0), 4, cv2.LINE_AA)
        cv2.putText(im, text, (10, y), cv2.FONT_HERSHEY_SIMPLEX, 0.8, colour, 2, cv2.LINE_AA)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.resize(im, (384, 384), interpolation=cv2.INTER_AREA), [cv2.IMWRITE_JPEG_QUALITY, 85])


def load_test_split(test: Path, seg):
    """The test split's labels (at 512 px), the network's maps of its frames, their central rows
    and names."""
    labels, nets, gts, names = [], [], [], []
    for p in list_images(test / "image"):
        lab = cv2.imread(str(test / "label" / p.name), cv2.IMREAD_GRAYSCALE)
        gt = central_labelled_row(lab)
        if gt is None:
            continue
        s = 512 / lab.shape[1]
        labels.append(cv2.resize(lab, (512, 512), interpolation=cv2.INTER_NEAREST))
        rgb = read_image(p)
        nets.append((seg(rgb).prob, rgb.shape[1], rgb.shape[0], rgb))
        gts.append((gt.top_x * s, gt.bottom_x * s, gt.angle_deg))
        names.append(p.name)
    return labels, nets, gts, names


def crdld_accuracy(kind: str, masks, gts, names, cfg, conditions) -> dict:
    """The central row within 5° and 25 px on CRDLD masks (labels or the network's), with the
    median angle error, and per condition for the network."""
    res, within, errs = {}, [], []
    for (m, W, H, rgb), (_top, gt_bottom, gt_angle) in zip(masks, gts):
        d = analyse_mask(m, W, H, PerceptionConfig(tsm=cfg), rgb)
        sx = 512 / W
        if d.line.found:
            bx = (d.line.bottom_x + 0.5) * sx - 0.5
            da = abs(d.line.angle_deg - gt_angle)
            within.append(da <= 5 and abs(bx - gt_bottom) <= 25)
            errs.append(da)
        else:
            within.append(False)
            errs.append(float("inf"))
    res[f"{kind}_within_5deg_25px"] = float(np.mean(within))
    res[f"{kind}_median_angle_err_deg"] = float(np.median(errs))
    if kind == "crdld_network":
        by = {}
        grouped = set().union(*conditions.values())
        for cond, frames in list(conditions.items()) + [("other", None)]:
            sel = [w for w, n in zip(within, names) if (n in frames if frames is not None else n not in grouped)]
            missed = [n for w, n in zip(within, names) if not w and (n in frames if frames is not None else n not in grouped)]
            by[cond] = {"frames": len(sel), "within": int(sum(sel)), "within_pct": 100.0 * float(np.mean(sel)), "missed": missed}
        res["crdld_network_by_condition"] = by
    return res


def authors_results(ref: dict, authors: Path, seg, cfg, figures: str | None, first: bool) -> dict:
    """TSM on the authors' masks, and the whole pipeline on their RGB frames per crop, against their output."""
    res, bad, ok = {}, [], 0
    for name, (t, b) in ref.items():
        ln = triangle_scan(cv2.imread(str(authors / "mask" / name), cv2.IMREAD_GRAYSCALE), cfg)
        if ln.found and agree(ln.top_x, ln.bottom_x, t, b):
            ok += 1
        else:
            bad.append(name)
    res["authors_masks_agree"] = ok
    res["authors_masks_total"] = len(ref)
    res["authors_masks_disagree"] = bad
    per_crop: dict[str, list[bool]] = {}
    for name, (t, b) in ref.items():
        rgb = read_image(authors / "rgb" / name)
        d = analyse_mask(seg(rgb).prob, rgb.shape[1], rgb.shape[0], PerceptionConfig(tsm=cfg), rgb)
        s512 = 512 / rgb.shape[1]
        ok = d.line.found and agree(d.line.top_x * s512, d.line.bottom_x * s512, t, b)
        per_crop.setdefault(name.rsplit("_", 1)[0], []).append(bool(ok))
        if not ok and figures and first:
            disagreement_figure(Path(figures) / f"authors_{Path(name).stem}.jpg", rgb, d, (t, b), name)
    res["pipeline_per_crop_agree"] = {k: f"{sum(v)}/{len(v)}" for k, v in sorted(per_crop.items())}
    return res


def turn_results(edge: Path, seg, cfg, nets, labels) -> dict:
    """The turning direction on the real field-edge frames, and false turns in the middle of the field."""
    res = {}
    if edge.exists():
        truth = {r["image"]: r["turn"] for r in csv.DictReader(open(edge / "turn.csv"))}
        got = {}
        for name in truth:
            rgb = read_image(edge / "image" / name)
            got[name] = analyse_mask(seg(rgb).prob, rgb.shape[1], rgb.shape[0], PerceptionConfig(tsm=cfg), rgb).turn.turn
        res["edge_frames_right_turn"] = f"{sum(got[n] == truth[n] for n in truth)}/{len(truth)}"
        res["edge_frames_turns"] = got
    false_turns = 0
    for (m, W, H, rgb), lab in zip(nets, labels):
        ref_turn = analyse_mask(lab, cfg=PerceptionConfig(tsm=cfg)).turn.turn
        d = analyse_mask(m, W, H, PerceptionConfig(tsm=cfg), rgb)
        false_turns += ref_turn == "none" and d.turn.turn != "none"
    res["crdld_middle_false_turns"] = false_turns
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None)
    ap.add_argument("--figures", default=None, help="folder for overlays of the authors' frames where the pipeline disagrees")
    ap.add_argument("--weights", default=None, help="rownet.onnx to measure (default: the shipped model)")
    args = ap.parse_args()
    root = shared_dataset()
    if root is None:
        print("needs ../shared/data", file=sys.stderr)
        return 2
    authors = root.parent / "tsm-authors"
    ref = {r["image"]: (float(r["top_x"]), float(r["bottom_x"])) for r in csv.DictReader(open(authors / "authors_tsm_central_row.csv"))}
    report = new_report(benchmark="tsm_profiles")
    seg = RowSegmenter(args.weights)
    labels, nets, gts, names = load_test_split(root / "test", seg)
    conditions = load_frame_groups(CONDITIONS)
    for prof in PROFILES:
        cfg = TsmConfig.profile(prof)
        res = authors_results(ref, authors, seg, cfg, args.figures, prof == PROFILES[0])
        for kind, masks in (("crdld_labels", [(m, 512, 512, None) for m in labels]), ("crdld_network", nets)):
            res.update(crdld_accuracy(kind, masks, gts, names, cfg, conditions))
        res.update(turn_results(root.parent / "field-edge-examples", seg, cfg, nets, labels))
        report[prof] = res
    report["frames_crdld"] = len(gts)
    return emit_report(report, args.json)


if __name__ == "__main__":
    sys.exit(main())
