"""``rownav train``: train the crop-row skeleton U-Net (needs PyTorch: ``scripts/setup.sh`` installs it for the tests)."""

from __future__ import annotations

import argparse
from pathlib import Path

from navigator.cli.common import Help, UsageError, check_threads, output_folder
from navigator.core.paths import shared_dataset


def cmd_train(args: argparse.Namespace) -> int:
    from training.fit import TrainConfig, TrainInputError, train

    data = [Path(d) for d in args.data] if args.data else []
    val = Path(args.val) if args.val else None
    if not data:
        root = shared_dataset()
        if root is None:
            raise UsageError("no training data: pass --data DIR (CRDLD layout) or put the dataset at ../shared/data/crdld-rgbd")
        data = [root / "train"]
        val = val or root / "test"
    check_threads(args.threads)
    out = output_folder(args.out, "--out")
    for flag, value in (("--epochs", args.epochs), ("--batch-size", args.batch_size), ("--limit", args.limit)):
        if value is not None and value < 1:
            raise UsageError(f"{flag} must be at least 1")
    if args.lr <= 0:
        raise UsageError("--lr must be above 0")
    if args.weight and (len(args.weight) > max(1, len(data)) or min(args.weight) <= 0):
        raise UsageError("--weight: one positive sampling weight per --data folder")
    if not 0.0 <= args.verge_paste <= 1.0:
        raise UsageError("--verge-paste must be a share between 0 and 1")
    if not 0.0 <= args.weed_paste <= 1.0:
        raise UsageError("--weed-paste must be a share between 0 and 1")
    if not 0.0 <= args.tramline_paste <= 1.0:
        raise UsageError("--tramline-paste must be a share between 0 and 1")
    if args.emphasis_factor <= 0:
        raise UsageError("--emphasis-factor must be above 0")
    if args.init and not Path(args.init).is_file():
        raise UsageError(f"--init {args.init}: no such checkpoint (a rownet.pt)")
    if args.emphasis:
        from navigator.perception.frame_groups import FrameGroupError, load_frame_groups

        try:
            load_frame_groups(Path(args.emphasis))
        except FrameGroupError as exc:
            raise UsageError(f"--emphasis {exc}") from None
    _check_distil(args)
    if args.input_size < 64 or args.input_size % 32:  # the stem and four poolings halve it five times
        raise UsageError("--input-size must be a multiple of 32, at least 64")
    for d in data + ([val] if val else []):
        if not (d / "image").is_dir() or not (d / "label").is_dir():
            raise UsageError(f"{d}: expected image/ and label/ folders (CRDLD layout)")
    cfg = TrainConfig(
        data=data,
        out=out,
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
        verge_paste=args.verge_paste,
        weed_paste=args.weed_paste,
        tramline_paste=args.tramline_paste,
        init=Path(args.init) if args.init else None,
        emphasis=Path(args.emphasis) if args.emphasis else None,
        emphasis_factor=args.emphasis_factor,
        distil=Path(args.distil) if args.distil else None,
        distil_weight=args.distil_weight,
    )
    try:
        summary = train(cfg)
    except TrainInputError as exc:
        raise UsageError(str(exc)) from None
    print(f"trained {summary['parameters']} parameters on {summary['train_frames']} frames in {summary['minutes']} min -> {cfg.out}")
    return 0


def _check_distil(args: argparse.Namespace) -> None:
    if args.distil and not Path(args.distil).is_file():
        raise UsageError(f"--distil {args.distil}: no such network (a rownet.onnx)")
    if not 0.0 < args.distil_weight <= 1.0:
        raise UsageError("--distil-weight must be a share above 0, at most 1")


def add_parser(sub) -> None:
    t = sub.add_parser(formatter_class=Help, name="train", help="train the crop-row skeleton U-Net")
    t.add_argument("--data", action="append", help="training folder(s) in CRDLD layout (default: shared train split)")
    t.add_argument("--weight", action="append", type=float, help="sampling weight of each --data folder")
    t.add_argument("--val", help="validation folder (default: shared test split)")
    t.add_argument("--out", default="navigator/perception/weights", help="output folder for rownet.pt/.onnx")
    t.add_argument("--epochs", type=int, default=40, help="training epochs")
    t.add_argument("--batch-size", type=int, default=16, help="frames per batch")
    t.add_argument("--lr", type=float, default=3e-3, help="learning rate")
    t.add_argument("--seed", type=int, default=0, help="seed of the initialisation and the data order")
    t.add_argument("--threads", type=int, default=2, help="CPU threads")
    t.add_argument("--half-res-head", action="store_true", help="predict at half the input resolution (faster, coarser)")
    t.add_argument("--input-size", type=int, default=256, help="network input in pixels a side (default 256)")
    t.add_argument("--limit", type=int, default=None, help="use only the first N frames of each folder (smoke runs)")
    t.add_argument("--verge-paste", type=float, default=0.0,
                   help="share of samples given a field edge: real vegetation pasted beyond the outermost row")  # fmt: skip
    t.add_argument("--weed-paste", type=float, default=0.0,
                   help="share of samples given weeds: real vegetation clumps scattered between the rows")  # fmt: skip
    t.add_argument("--tramline-paste", type=float, default=0.0,
                   help="share of samples given a tramline: 1-2 bare spacings let in beside the row, rows beyond kept")  # fmt: skip
    t.add_argument("--init", metavar="FILE.pt", default=None,
                   help="fine-tune this checkpoint (a rownet.pt of the same shape) instead of a random start")  # fmt: skip
    t.add_argument("--emphasis", metavar="FILE.toml", default=None,
                   help="frame groups of the first --data folder to draw more often; with --weed-paste, "
                        "the weeds pasted are cut from between their rows (e.g. scripts/crdld_train_weeds.toml)")  # fmt: skip
    t.add_argument("--emphasis-factor", type=float, default=3.0, help="how many times as often an emphasised frame is drawn")
    t.add_argument(
        "--distil",
        metavar="TEACHER.onnx",
        default=None,
        help="learn this network's mirror-averaged prediction besides the labels; the result runs in one pass",
    )
    t.add_argument("--distil-weight", type=float, default=0.5, help="the teacher's share of the loss (default: 0.5)")
    t.set_defaults(func=cmd_train)
