#!/usr/bin/env python
"""Replay without odometry on real frames (issue 33): clips made from CRDLD frames (a window
driving up the rows of one frame and swaying across them; harness/crdld_video.py), replayed
through the navigator with the shipped network. Per clip and overall: row_found_pct (perception
found a row) and row_accepted_pct (the navigator steered on it). The frames are taken evenly by
number, in two groups by their labels alone: the camera on a row, as a robot following it sees it
(target: both figures high and near each other), and off one (the dataset's augmented crops and
rotations: a row far to the side or slanted, which the navigator must not take for its own).

    python scripts/bench_replay.py [--split test] [--clips 40] [--frames 30] [--start 0] [--json docs/bench/replay.json]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> int:
    from harness.crdld_video import base_frames, write_clip
    from navigator.core.paths import shared_dataset
    from navigator.evaluate.report import emit_report, new_report
    from navigator.offline.replay import replay
    from navigator.perception.pipeline import Detector
    from navigator.robot.replay.recordings import open_recording

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="test", choices=["train", "test"])
    ap.add_argument("--clips", type=int, default=40)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--start", type=int, default=0, help="which frame of each step (another set of frames)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    root = shared_dataset()
    if root is None:
        print("error: needs the shared CRDLD dataset at ../shared/data/crdld-rgbd (or $ROWNAV_DATA)", file=sys.stderr)
        return 2
    detector = Detector(threads=2)
    report = new_report(benchmark="replay_real_clips", split=a.split, start=a.start, frames_per_clip=a.frames)
    with tempfile.TemporaryDirectory() as tmp:
        for group, on_row in (("on_a_row", True), ("off_a_row", False)):
            clips = []
            for base in base_frames(root, a.split, count=a.clips, on_row=on_row, start=a.start):
                clip = write_clip(base, Path(tmp) / base.stem, frames=a.frames)
                rec = open_recording(clip, None, None, None, 10.0)
                s = replay(rec, Path(tmp) / f"out-{base.stem}", detector=detector, record=False).summary
                clips.append(
                    {"frame": f"{a.split}/{base.name}", "row_found_pct": s["row_found_pct"], "row_accepted_pct": s["row_accepted_pct"]}
                )
                print(group, clips[-1], flush=True)
            found = [c["row_found_pct"] for c in clips]
            accepted = [c["row_accepted_pct"] for c in clips]
            report[group] = {
                "clips": len(clips),
                "row_found_pct": round(statistics.mean(found), 1) if clips else None,
                "row_accepted_pct": round(statistics.mean(accepted), 1) if clips else None,
                "clips_accepted_below_found_by_10": sum(1 for f, x in zip(found, accepted) if x < f - 10),
                "per_clip": clips,
            }
    print({g: {k: v for k, v in report[g].items() if k != "per_clip"} for g in ("on_a_row", "off_a_row")})
    emit_report(report, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
