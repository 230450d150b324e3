"""The ``rownav`` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from navigator.paths import shared_dataset


class UsageError(Exception):
    """A user mistake: reported in one line, exit code 2."""


def _cmd_train(args: argparse.Namespace) -> int:
    from navigator.perception.training import TrainConfig, train

    data = [Path(d) for d in args.data] if args.data else []
    val = Path(args.val) if args.val else None
    if not data:
        root = shared_dataset()
        if root is None:
            raise UsageError("no training data: pass --data DIR (CRDLD layout) or put the dataset at ../shared/data/crdld-rgbd")
        data = [root / "train"]
        val = val or root / "test"
    if args.input_size < 64 or args.input_size % 32:  # the stem and four poolings halve it five times
        raise UsageError("--input-size must be a multiple of 32, at least 64")
    for d in data + ([val] if val else []):
        if not (d / "image").is_dir() or not (d / "label").is_dir():
            raise UsageError(f"{d}: expected image/ and label/ folders (CRDLD layout)")
    cfg = TrainConfig(
        data=data,
        out=Path(args.out),
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        seed=args.seed,
        val=val,
        threads=args.threads,
        limit=args.limit,
        extra_weight=args.weight or [],
        full_res=not args.half_res_head,
        input_size=args.input_size,
    )
    summary = train(cfg)
    print(f"trained {summary['parameters']} parameters on {summary['train_frames']} frames in {summary['minutes']} min -> {cfg.out}")
    return 0


def _cmd_detect(args: argparse.Namespace) -> int:
    from navigator.detect_cli import run_batch
    from navigator.perception.pipeline import Detector
    from navigator.perception.segment import ModelError

    try:
        detector = Detector(weights=args.weights, threads=args.threads)
    except ModelError as exc:
        raise UsageError(str(exc)) from exc
    overlays = Path(args.overlays) if args.overlays else None
    return run_batch([Path(p) for p in args.paths], Path(args.out), grey=False, process=detector, overlays=overlays)


def _cmd_tsm(args: argparse.Namespace) -> int:
    from navigator.detect_cli import run_batch
    from navigator.perception.pipeline import analyse_mask

    overlays = Path(args.overlays) if args.overlays else None
    return run_batch([Path(p) for p in args.paths], Path(args.out), grey=True, process=analyse_mask, overlays=overlays)


def _cmd_sim_render(args: argparse.Namespace) -> int:
    from navigator.robot.sim.commands import render_run
    from navigator.robot.sim.field import FieldConfigError

    if args.frames < 1:
        raise UsageError("--frames must be at least 1")
    if args.fps <= 0:
        raise UsageError("--fps must be positive")
    try:
        return render_run(args.field, args.seed, args.frames, Path(args.out), fps=args.fps, speed=args.speed)
    except FieldConfigError as exc:
        raise UsageError(str(exc)) from exc


def _cmd_sim_dataset(args: argparse.Namespace) -> int:
    from navigator.robot.sim.commands import make_dataset

    if args.n < 1:
        raise UsageError("--n must be at least 1")
    return make_dataset(args.n, Path(args.out), seed=args.seed, size=args.size)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rownav", description="Vision-based navigation for arable fields")
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("detect", help="central crop row, EOR and turning direction of RGB images -> CSV")
    d.add_argument("paths", nargs="+", metavar="PATH", help="image files or folders of images")
    d.add_argument("--out", required=True, metavar="FILE.csv")
    d.add_argument("--weights", default=None, help="ONNX weights (default: the committed model)")
    d.add_argument("--threads", type=int, default=None)
    d.add_argument("--overlays", metavar="DIR", help="also write a picture of each result (mask, row line, EOR) there")
    d.set_defaults(func=_cmd_detect)

    m = sub.add_parser("tsm", help="the same CSV from given skeleton masks (white rows on black), no network")
    m.add_argument("paths", nargs="+", metavar="PATH", help="mask files or folders of masks")
    m.add_argument("--out", required=True, metavar="FILE.csv")
    m.add_argument("--overlays", metavar="DIR", help="also write a picture of each result there")
    m.set_defaults(func=_cmd_tsm)

    sim = sub.add_parser("sim", help="the simulated field and robot")
    simsub = sim.add_subparsers(dest="sim_command", required=True)
    r = simsub.add_parser("render", help="drive along the first row and write RGB, depth, masks and ground truth")
    r.add_argument("--field", default="paper-sugar-beet", help="preset name or TOML file")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--frames", type=int, default=30)
    r.add_argument("--out", required=True, metavar="DIR")
    r.add_argument("--fps", type=float, default=30.0, help="camera frame rate (default 30)")
    r.add_argument("--speed", type=float, default=0.3, help="forward speed, m/s (default 0.3)")
    r.set_defaults(func=_cmd_sim_render)
    ds = simsub.add_parser("dataset", help="a randomised training set in the CRDLD layout")
    ds.add_argument("--n", type=int, required=True)
    ds.add_argument("--out", required=True, metavar="DIR")
    ds.add_argument("--seed", type=int, default=0)
    ds.add_argument("--size", type=int, default=512)
    ds.set_defaults(func=_cmd_sim_dataset)

    t = sub.add_parser("train", help="train the crop-row skeleton U-Net")
    t.add_argument("--data", action="append", help="training folder(s) in CRDLD layout (default: shared train split)")
    t.add_argument("--weight", action="append", type=float, help="sampling weight of each --data folder")
    t.add_argument("--val", help="validation folder (default: shared test split)")
    t.add_argument("--out", default="navigator/perception/weights", help="output folder for rownet.pt/.onnx")
    t.add_argument("--epochs", type=int, default=40)
    t.add_argument("--batch-size", type=int, default=16)
    t.add_argument("--lr", type=float, default=3e-3)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--threads", type=int, default=2)
    t.add_argument("--half-res-head", action="store_true", help="predict at half the input resolution (faster, coarser)")
    t.add_argument("--input-size", type=int, default=256, help="network input in pixels a side (default 256)")
    t.add_argument("--limit", type=int, default=None, help="use only the first N frames of each folder (smoke runs)")
    t.set_defaults(func=_cmd_train)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(f"rownav: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rownav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
