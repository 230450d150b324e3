"""The ``rownav`` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from navigator.paths import shared_dataset


class UsageError(Exception):
    """A user mistake: reported in one line, exit code 2."""


def _cmd_train(args: argparse.Namespace) -> int:
    from navigator.perception.training import TrainConfig, TrainInputError, train

    data = [Path(d) for d in args.data] if args.data else []
    val = Path(args.val) if args.val else None
    if not data:
        root = shared_dataset()
        if root is None:
            raise UsageError("no training data: pass --data DIR (CRDLD layout) or put the dataset at ../shared/data/crdld-rgbd")
        data = [root / "train"]
        val = val or root / "test"
    _check_threads(args.threads)
    out = _folder(args.out, "--out")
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
        init=Path(args.init) if args.init else None,
        emphasis=Path(args.emphasis) if args.emphasis else None,
        emphasis_factor=args.emphasis_factor,
    )
    try:
        summary = train(cfg)
    except TrainInputError as exc:
        raise UsageError(str(exc)) from None
    print(f"trained {summary['parameters']} parameters on {summary['train_frames']} frames in {summary['minutes']} min -> {cfg.out}")
    return 0


def _cmd_detect(args: argparse.Namespace) -> int:
    from navigator.detect_cli import OutputPathError, check_outputs, run_batch
    from navigator.perception.pipeline import Detector, PerceptionConfig
    from navigator.perception.segment import ModelError
    from navigator.perception.triangle_scan import TsmConfig

    _check_threads(args.threads)
    overlays = Path(args.overlays) if args.overlays else None
    try:
        check_outputs(Path(args.out), overlays)
        detector = Detector(PerceptionConfig(tsm=TsmConfig.profile(args.tsm_profile)), weights=args.weights, threads=args.threads)
    except (ModelError, OutputPathError) as exc:
        raise UsageError(str(exc)) from exc
    return run_batch([Path(p) for p in args.paths], Path(args.out), grey=False, process=detector, overlays=overlays)


def _folder(path: str, flag: str) -> Path:
    """An output folder given on the command line: it may not exist yet, but may not be a file."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{flag} {out} exists and is not a folder")
    return out


def _check_threads(n: int | None) -> None:
    if n is not None and n < 1:
        raise UsageError("--threads must be at least 1")


def _cmd_tsm(args: argparse.Namespace) -> int:
    from functools import partial

    from navigator.detect_cli import OutputPathError, check_outputs, run_batch
    from navigator.perception.pipeline import PerceptionConfig, analyse_mask
    from navigator.perception.triangle_scan import TsmConfig

    overlays = Path(args.overlays) if args.overlays else None
    try:
        check_outputs(Path(args.out), overlays)
    except OutputPathError as exc:
        raise UsageError(str(exc)) from exc
    process = partial(analyse_mask, cfg=PerceptionConfig(tsm=TsmConfig.profile(args.tsm_profile)))
    return run_batch([Path(p) for p in args.paths], Path(args.out), grey=True, process=process, overlays=overlays)


def _cmd_sim_render(args: argparse.Namespace) -> int:
    from navigator.robot.sim.commands import render_run
    from navigator.robot.sim.field import FieldConfigError

    if args.frames < 1:
        raise UsageError("--frames must be at least 1")
    if args.fps <= 0:
        raise UsageError("--fps must be positive")
    if not 0 < args.speed <= 1.0:
        raise UsageError("--speed must be in (0, 1] m/s (the robot's top speed is 1 m/s)")
    out = _folder(args.out, "--out")
    try:
        return render_run(args.field, args.seed, args.frames, out, fps=args.fps, speed=args.speed)
    except FieldConfigError as exc:
        raise UsageError(str(exc)) from exc


def _cmd_sim_dataset(args: argparse.Namespace) -> int:
    from navigator.robot.sim.commands import make_dataset

    if args.n < 1:
        raise UsageError("--n must be at least 1")
    if not 64 <= args.size <= 2048:
        raise UsageError("--size must be between 64 and 2048 pixels")
    out = _folder(args.out, "--out")
    for sub in ("image", "depth", "label"):
        if (out / sub).exists() and not (out / sub).is_dir():
            raise UsageError(f"--out {out}: {out / sub} exists and is not a folder")
    return make_dataset(args.n, out, seed=args.seed, size=args.size)


def _cmd_trial(args: argparse.Namespace) -> int:
    import json

    from navigator.robot.sim.field import FieldConfigError
    from navigator.trial import CORNERS, TrialError, TrialOptions, format_table, run_trial

    corners = CORNERS if args.corner == "all" else (args.corner,)
    try:
        w, h = (int(v) for v in args.camera.lower().split("x"))
    except ValueError:
        raise UsageError(f"--camera must look like 320x240, not {args.camera!r}") from None
    if not (64 <= w <= 1920 and 48 <= h <= 1440):
        raise UsageError("--camera must be between 64x48 and 1920x1440")
    if args.fps <= 0 or args.fps > 60:
        raise UsageError("--fps must be in (0, 60]")
    if args.rows is not None and args.rows < 1:
        raise UsageError("--rows must be at least 1")
    if args.jobs is not None and args.jobs < 1:
        raise UsageError("--jobs must be at least 1")
    out = _folder(args.out, "--out")
    opts = TrialOptions(
        field=args.field,
        seed=args.seed,
        corners=corners,
        out=out,
        camera=(w, h),
        fps=args.fps,
        direction=args.direction,
        rows=args.rows,
        record=not args.no_record,
        jobs=args.jobs,
    )
    try:
        result = run_trial(opts)
    except (FieldConfigError, TrialError) as exc:
        raise UsageError(str(exc)) from exc
    if args.json:
        s = {k: v for k, v in result.summary.items()}
        print(json.dumps(s))
    else:
        print(format_table(result.summary))
        print(
            f"\nwrote {out / 'trial.json'}, {out / 'trajectories.png'}"
            + (f" and {len(result.summary['recordings'])} .rrd" if result.summary["recordings"] else "")
        )
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    import os
    import secrets

    from navigator.robot.sim.field import FieldConfigError, load_field_config

    if args.robot != "sim":
        raise UsageError("only the simulated robot (--robot sim) is available in this version")
    try:
        load_field_config(args.field)
    except FieldConfigError as exc:
        raise UsageError(str(exc)) from exc
    for name in ("port", "viser_port", "rerun_port", "rerun_grpc_port"):
        v = getattr(args, name)
        if v is not None and not (1 <= v <= 65535):
            raise UsageError(f"--{name.replace('_', '-')} must be a port number (1-65535)")
    if args.rows is not None and args.rows < 1:
        raise UsageError("--rows must be at least 1")
    data = _folder(args.data, "--data")
    token = args.token or os.environ.get("ROWNAV_TOKEN")
    generated = token is None
    if generated:
        token = secrets.token_urlsafe(16)
    try:
        import uvicorn

        from server.app import ServeSettings, create_app
    except ImportError as exc:
        raise UsageError(f"the supervisor needs its packages ({exc.name}): run ./scripts/setup.sh") from exc
    settings = ServeSettings(
        token=token,
        data=data,
        field=args.field,
        seed=args.seed,
        direction=args.direction,
        rows=args.rows,
        host=args.host,
        port=args.port,
        viser_port=None if args.no_viser else args.viser_port,
        rerun_web_port=None if args.no_rerun else args.rerun_port,
        rerun_grpc_port=None if args.no_rerun else args.rerun_grpc_port,
    )
    app = create_app(settings)
    url = f"http://{args.host}:{args.port}/"
    print(f"rownav: dashboard at {url}  (simulated robot, field {args.field}, seed {args.seed})", flush=True)
    if generated:
        print(f"rownav: control token (printed once; set --token or ROWNAV_TOKEN to choose one): {token}", flush=True)
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    return 0


class _Help(argparse.HelpFormatter):
    """Shows each option's default, unless its help already says it or there is none."""

    def _get_help_string(self, action: argparse.Action) -> str:
        h = action.help or ""
        d = action.default
        if "default" in h or d is None or d is False or d is argparse.SUPPRESS or not action.option_strings:
            return h
        return f"{h} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    pass


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("rownav")
    except Exception:  # noqa: BLE001 - not installed: running from the source tree
        return "0.1.0"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rownav", description="Vision-based navigation for arable fields", formatter_class=_Help)
    p.add_argument("--version", action="version", version=f"rownav {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    d = sub.add_parser(formatter_class=_Help, name="detect", help="central crop row, EOR and turning direction of RGB images -> CSV")
    d.add_argument("paths", nargs="+", metavar="PATH", help="image files or folders of images")
    d.add_argument("--out", required=True, metavar="FILE.csv", help="the CSV to write (one row per image)")
    d.add_argument("--weights", default=None, help="ONNX weights (default: the committed model, or $ROWNAV_WEIGHTS)")
    d.add_argument("--threads", type=int, default=None, help="CPU threads for the network (default: up to 2)")
    d.add_argument("--overlays", metavar="DIR", help="also write a picture of each result (mask, row line, EOR) there")
    d.add_argument(
        "--tsm-profile",
        choices=["rownav", "paper"],
        default="rownav",
        help="TSM variant: rownav (this project's, the default: better on CRDLD) or paper (the published script's parameters)",
    )
    d.set_defaults(func=_cmd_detect)

    m = sub.add_parser(formatter_class=_Help, name="tsm", help="the same CSV from given skeleton masks (white rows on black), no network")
    m.add_argument("paths", nargs="+", metavar="PATH", help="mask files or folders of masks")
    m.add_argument("--out", required=True, metavar="FILE.csv", help="the CSV to write (one row per mask)")
    m.add_argument("--overlays", metavar="DIR", help="also write a picture of each result there")
    m.add_argument(
        "--tsm-profile",
        choices=["rownav", "paper"],
        default="rownav",
        help="TSM variant: rownav (this project's, the default: better on CRDLD) or paper (the published script's parameters)",
    )
    m.set_defaults(func=_cmd_tsm)

    sim = sub.add_parser(formatter_class=_Help, name="sim", help="the simulated field and robot")
    simsub = sim.add_subparsers(dest="sim_command", metavar="render|dataset", parser_class=_Parser)
    r = simsub.add_parser(
        formatter_class=_Help, name="render", help="drive along the first row and write RGB, depth, masks and ground truth"
    )
    r.add_argument("--field", default="paper-sugar-beet", help="preset name or TOML file")
    r.add_argument("--seed", type=int, default=0, help="field seed")
    r.add_argument("--frames", type=int, default=30, help="frames to write")
    r.add_argument("--out", required=True, metavar="DIR", help="folder for rgb_i.png, depth_i.npy, mask_i.png and gt.csv")
    r.add_argument("--fps", type=float, default=30.0, help="camera frame rate (default 30)")
    r.add_argument("--speed", type=float, default=0.3, help="forward speed, m/s (default 0.3)")
    r.set_defaults(func=_cmd_sim_render)
    ds = simsub.add_parser(formatter_class=_Help, name="dataset", help="a randomised training set in the CRDLD layout")
    ds.add_argument("--n", type=int, required=True, help="number of frames")
    ds.add_argument("--out", required=True, metavar="DIR", help="folder for image/, depth/ and label/")
    ds.add_argument("--seed", type=int, default=0, help="seed of the random fields and poses")
    ds.add_argument("--size", type=int, default=512, help="image size in pixels a side")
    ds.set_defaults(func=_cmd_sim_dataset)

    tr = sub.add_parser(
        formatter_class=_Help,
        name="trial",
        help="the paper's field experiment in the simulator: cover the field from each corner",
        description="Run the field-scale navigation from corners S1-S4 of a simulated field and report coverage, "
        "overlap, switching success and in-row accuracy beside the paper's figures.",
    )
    tr.add_argument("--field", default="paper-sugar-beet", help="preset name or FieldConfig TOML (default: paper-sugar-beet)")
    tr.add_argument("--seed", type=int, default=0, help="field and robot noise seed (default 0)")
    tr.add_argument("--corner", default="all", choices=["S1", "S2", "S3", "S4", "all"], help="start corner (default: all)")
    tr.add_argument("--out", required=True, metavar="DIR", help="folder for trial.json, trajectories.png and the .rrd recordings")
    tr.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of the table")
    tr.add_argument("--direction", choices=["left", "right"], default=None, help="initial turn (default: from O_F)")
    tr.add_argument("--rows", type=int, default=None, help="rows to cover (default: the last row is found by O_F)")
    tr.add_argument("--camera", default="320x240", help="camera resolution WxH (default 320x240)")
    tr.add_argument("--fps", type=float, default=10.0, help="camera frames (navigator steps) per second (default 10)")
    tr.add_argument("--jobs", type=int, default=None, help="parallel processes (default: one per core)")
    tr.add_argument("--no-record", action="store_true", help="write no rerun recordings")
    tr.set_defaults(func=_cmd_trial)

    sv = sub.add_parser(
        formatter_class=_Help,
        name="serve",
        help="the supervisor and operator dashboard with the simulated robot",
        description="Start the navigator process with the simulated robot, the FastAPI supervisor with the dashboard, "
        "and the viser and rerun views.",
    )
    sv.add_argument("--robot", default="sim", choices=["sim"], help="robot to drive (default: sim)")
    sv.add_argument("--field", default="paper-sugar-beet", help="preset name or FieldConfig TOML (default: paper-sugar-beet)")
    sv.add_argument("--seed", type=int, default=0, help="field seed (default 0)")
    sv.add_argument("--direction", choices=["left", "right"], default=None, help="initial turn (default: from O_F)")
    sv.add_argument("--rows", type=int, default=None, help="rows to cover (default: the last row is found by O_F)")
    sv.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    sv.add_argument("--port", type=int, default=8000, help="dashboard and API port (default 8000)")
    sv.add_argument("--token", default=None, help="control token (default: $ROWNAV_TOKEN, else a random one, printed once)")
    sv.add_argument("--data", default="runs", help="folder for runs and recordings (default ./runs)")
    sv.add_argument("--viser-port", type=int, default=8081, help="viser 3D view port (default 8081)")
    sv.add_argument("--rerun-port", type=int, default=9090, help="rerun web viewer port (default 9090)")
    sv.add_argument("--rerun-grpc-port", type=int, default=9876, help="rerun live data port (default 9876)")
    sv.add_argument("--no-viser", action="store_true", help="no viser 3D view")
    sv.add_argument("--no-rerun", action="store_true", help="no live rerun viewer (recordings are still written)")
    sv.set_defaults(func=_cmd_serve)

    t = sub.add_parser(formatter_class=_Help, name="train", help="train the crop-row skeleton U-Net")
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
    t.add_argument("--init", metavar="FILE.pt", default=None,
                   help="fine-tune this checkpoint (a rownet.pt of the same shape) instead of a random start")  # fmt: skip
    t.add_argument("--emphasis", metavar="FILE.toml", default=None,
                   help="frame groups of the first --data folder to draw more often; with --weed-paste, "
                        "the weeds pasted are cut from between their rows (e.g. scripts/crdld_train_weeds.toml)")  # fmt: skip
    t.add_argument("--emphasis-factor", type=float, default=3.0, help="how many times as often an emphasised frame is drawn")
    t.set_defaults(func=_cmd_train)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    if args.command == "sim" and args.sim_command is None:
        print("rownav sim: choose what to simulate: `rownav sim render ...` (drive along a row, write frames and ground truth)"
              " or `rownav sim dataset ...` (a randomised training set); see `rownav sim --help`", file=sys.stderr)  # fmt: skip
        return 2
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
