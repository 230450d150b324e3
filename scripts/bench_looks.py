#!/usr/bin/env python
"""Perception on simulated frames in both looks (stylised and the photo-textured real one).

    python scripts/bench_looks.py [--frames 10] [--weights PATH] [--json OUT] [--only F ...]

For each field (the trial benchmark's seven plus ``tramlines``), the robot stands on every sown
row, facing each way, at ``--frames`` places along it; the same poses are rendered in both
looks. Reported per look:

- within: the central row within 5 deg and 25 px (bottom point, at 512 px width) of the ground
  truth, over frames whose row is in view and does not end in the lower 40 % of the image;
- edge rows: each outermost row's O_F vote (the navigator's ``TurnVote`` with its default
  shares) names the field edge on the right side and only there;
- middle rows: rows whose vote names an edge on either side (false edges), among them the rows
  beside a tramline.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from navigator.behaviour.field import FieldNavigationConfig  # noqa: E402
from navigator.behaviour.votes import TurnVote  # noqa: E402
from navigator.evaluate.report import emit_report, new_report  # noqa: E402
from navigator.perception.pipeline import Detector  # noqa: E402
from navigator.robot.protocols import Pose2D  # noqa: E402
from navigator.robot.sim.field import generate_field, load_field_config  # noqa: E402
from navigator.robot.sim.render import LOOKS, FieldRenderer  # noqa: E402
from scripts.bench_trial import FIELDS  # noqa: E402  the trial benchmark's fields, tramlines among them


def poses(f, frames: int):
    """(row, heading sign, pose) for every sown row, both ways, ``frames`` places along it."""
    L = f.config.row_length
    for i in f.sown_rows:
        for sign in (1.0, -1.0):
            for x in np.linspace(0.4, max(0.5, L - 2.0), frames):
                px = x if sign > 0 else L - x
                yaw = 0.0 if sign > 0 else math.pi
                yield i, sign, Pose2D(float(px), float(f.row_y(i, px)), yaw)


def edge_side(f, i: int, sign: float) -> str | None:
    """Where the field ends beside row i facing that way (None: a middle row)."""
    first, last = f.sown_rows[0], f.sown_rows[-1]
    if i == first:  # rows grow towards +y, which is the left facing +x
        return "right" if sign > 0 else "left"
    if i == last:
        return "left" if sign > 0 else "right"
    return None


def bench_field(name: str, path: str, det: Detector, frames: int, seed: int) -> dict:
    cfg = load_field_config(path)
    f = generate_field(cfg, seed)
    nav = FieldNavigationConfig()
    beside_tram = {i for i in f.sown_rows if (i > 0 and not f.sown[i - 1]) or (i + 1 < f.rows and not f.sown[i + 1])}
    out = {}
    for look in LOOKS:
        r = FieldRenderer(f, look=look)
        ok = n = 0
        votes: dict[tuple[int, float], TurnVote] = {}
        for k, (i, sign, pose) in enumerate(poses(f, frames)):
            fr = r.render(pose, k)
            d = det(fr.rgb)
            vote = votes.setdefault((i, sign), TurnVote(nav.vote_min_frames, nav.first_vote_share, nav.vote_share))
            vote.add(d.turn.turn)
            top, bottom, eor = r.ground_truth(pose)
            h, w = fr.rgb.shape[:2]
            if top is None or (eor is not None and eor > 0.6 * h):
                continue
            n += 1
            s = 512 / w
            if d.line.found:
                da = abs(math.degrees(math.atan2(d.line.bottom_x - d.line.top_x, h)) - math.degrees(math.atan2(bottom - top, h)))
                ok += da <= 5 and abs(d.line.bottom_x - bottom) * s <= 25
        edges = {key: edge_side(f, *key) for key in votes}
        edge_ok = [key for key, side in edges.items() if side and votes[key].edge_on(side) and not votes[key].edge_on(opp(side))]
        edge_all = [key for key, side in edges.items() if side]
        false = [key for key, side in edges.items() if not side and (votes[key].edge_on("left") or votes[key].edge_on("right"))]
        out[look] = {
            "frames": n,
            "within_pct": round(100 * ok / n, 1) if n else None,
            "edge_rows_correct": f"{len(edge_ok)}/{len(edge_all)}",
            "middle_rows": sum(1 for s in edges.values() if not s),
            "middle_rows_false_edge": [f"row {i + 1} {'+x' if sg > 0 else '-x'}" for i, sg in false],
            "rows_beside_tramlines_false_edge": sum(1 for i, _ in false if i in beside_tram),
        }
    return out


def opp(side: str) -> str:
    return "left" if side == "right" else "right"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=10, help="places along each row, each way")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--weights", default=None)
    ap.add_argument("--json", default=None)
    ap.add_argument("--only", nargs="*", default=None)
    args = ap.parse_args()
    det = Detector(weights=args.weights)
    report = new_report(benchmark="looks", frames_per_row_way=args.frames, seed=args.seed)
    report["results"] = {}
    for name in args.only or list(FIELDS):
        t0 = time.perf_counter()
        report["results"][name] = bench_field(name, FIELDS[name], det, args.frames, args.seed)
        print(f"{name}: {report['results'][name]} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    return emit_report(report, args.json)


if __name__ == "__main__":
    sys.exit(main())
