"""``rownav replay PATH --out DIR``: recorded field data (a rosbag2, a video, a folder of
images) through the navigator in shadow mode, frame by frame at full speed."""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from pathlib import Path

from navigator.cli.common import (
    Help,
    UsageError,
    add_coverage_options,
    add_kind_options,
    check_rows,
    check_threads,
    first_turn,
    kind_options,
    output_folder,
)


def cmd_replay(args: argparse.Namespace) -> int:
    from navigator.robot.kinds import KindOptionError, robot_kind
    from navigator.robot.replay.kind import profile_of

    check_rows(args.rows)
    check_threads(args.threads)
    out = output_folder(args.out, "--out")
    kind = robot_kind("replay")
    options = kind_options(kind, args) | {"path": args.path}
    try:
        kind.check(options)
    except KindOptionError as exc:
        raise UsageError(str(exc)) from exc
    profile = profile_of(options)
    from navigator.offline.replay import replay
    from navigator.robot.replay.recordings import ReplayError, open_recording

    try:
        rec = open_recording(Path(args.path), profile, args.camera_topic, args.depth_topic, args.fps)
    except ReplayError as exc:
        raise UsageError(str(exc)) from exc
    from tqdm import tqdm

    from navigator.perception.pipeline import Detector

    detector = Detector(threads=args.threads or min(2, os.cpu_count() or 1))
    with tqdm(total=rec.total, desc="replay", unit="frame", file=sys.stderr) as bar:
        turn, record = first_turn(args), not args.no_record
        result = replay(rec, out, profile, turn, args.rows, detector=detector, progress=lambda i, n: bar.update(1), record=record)
    s = result.summary
    print(
        f"rownav: {s['frames']} frames replayed at {s['fps']} fps: row found on {s['row_found_pct']} %, "
        f"steered on {s['row_accepted_pct']} %, jitter {s['jitter_deg']}°, "
        f"{s['eor_events']} EOR sightings; wrote {out / 'replay.csv'}, {out / 'summary.json'}"
        + ("" if args.no_record else f", {out / 'replay.rrd'}")
    )
    if args.data and not args.no_record:
        rid = register_replay(Path(args.data), out, s, args.path)
        print(f"rownav: listed in the dashboard's recordings ({args.data}) as {rid}")
    if result.error:
        print(f"rownav: error: {result.error} ({s['frames']} frames read before it are kept in {out})", file=sys.stderr)
        return 1
    return 0


def register_replay(data: Path, out: Path, summary: dict, source: str) -> str:
    """A replay as one entry of the recordings the dashboard lists (the ``--data`` folder of
    ``rownav serve``): its run.json and its recording, linked (or copied) as run.rrd."""
    import json

    data = output_folder(str(data), "--data")
    data.mkdir(parents=True, exist_ok=True)
    rid = "replay-" + time.strftime("%Y%m%d-%H%M%S")
    n = 1
    while (data / rid).exists():
        n += 1
        rid = f"replay-{time.strftime('%Y%m%d-%H%M%S')}-{n}"
    folder = data / rid
    folder.mkdir()
    src = out / "replay.rrd"
    try:
        os.link(src, folder / "run.rrd")
    except OSError:
        shutil.copyfile(src, folder / "run.rrd")
    meta = {
        "id": rid,
        "kind": "replay",
        "start": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "field": Path(source).name,
        "source": Path(source).name,
        "outcome": "replay",
        "cause": summary.get("error"),
        "duration_s": round(summary["frames"] / max(summary.get("fps") or 1, 1e-6), 1),
        **{k: summary[k] for k in ("frames", "row_found_pct", "row_accepted_pct", "jitter_deg", "eor_events")},
    }
    (folder / "run.json").write_text(json.dumps(meta, indent=1))
    return rid


def add_parser(sub) -> None:
    p = sub.add_parser(
        formatter_class=Help,
        name="replay",
        help="recorded field data (rosbag2, video, images) through the navigator in shadow mode",
        description="Run perception and the navigator frame by frame over a rosbag2 folder (MCAP or sqlite3), a video file "
        "or a folder of images, at full speed, driving nothing. Writes replay.csv (one row per frame), replay.rrd and summary.json.",
    )
    p.add_argument("path", help="a rosbag2 folder, a video file or a folder of images (in name order)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for replay.csv, replay.rrd and summary.json")
    from navigator.robot.kinds import robot_kind

    add_kind_options(p, robot_kind("replay"))
    add_coverage_options(p)
    p.add_argument("--threads", type=int, default=None, help="perception threads (default: 2 or the cores there are)")
    p.add_argument("--data", default="runs", help="recordings folder of the dashboard to list the replay in ('' for none)")
    p.add_argument("--no-record", action="store_true", help="no replay.rrd (faster)")
    p.set_defaults(func=cmd_replay)
