"""``rownav detect`` and ``rownav tsm``: a CSV row per image, bad files reported and skipped."""

from __future__ import annotations

import argparse
import csv
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from navigator.cli.common import Help, UsageError, check_threads
from navigator.perception.imageio import ImageReadError, expand_paths, read_image
from navigator.perception.pipeline import CSV_COLUMNS, Detection


class OutputPathError(ValueError):
    """--out or --overlays names something that cannot be written to."""


def check_outputs(out: Path, overlays: Path | None) -> None:
    if out.is_dir():
        raise OutputPathError(f"--out {out} is a folder: give the CSV file to write, e.g. {out / 'results.csv'}")
    if out.parent.exists() and not out.parent.is_dir():
        raise OutputPathError(f"--out {out}: {out.parent} is not a folder")
    if overlays is not None and overlays.exists() and not overlays.is_dir():
        raise OutputPathError(f"--overlays {overlays} is a file: give a folder for the pictures")


def image_names(files: list[Path]) -> list[str]:
    """The ``image`` column: the file name when names are unique, otherwise each file's path
    relative to the files' common parent folder (so two 1.jpg in different folders differ)."""
    names = [f.name for f in files]
    if len(set(names)) == len(names):
        return names
    resolved = [f.resolve() for f in files]
    common = Path(os.path.commonpath([str(r.parent) for r in resolved]))
    return [r.relative_to(common).as_posix() for r in resolved]


def overlay_name(name: str) -> str:
    """Overlay file name for an ``image`` value: folders joined with '__', PNG."""
    stem = name.rsplit(".", 1)[0] if "." in Path(name).name else name
    return stem.replace("/", "__") + ".png"


class NotAMaskError(ValueError):
    """``rownav tsm`` was given a photo, not a skeleton mask."""


def check_mask(img: np.ndarray, path: Path, max_mid: float = 0.35) -> None:
    """A skeleton mask is nearly two-valued (white rows on black); a photo is mostly grey
    levels in between. Masks here have under 4 % of their pixels between 48 and 207, photos
    over 65 %."""
    mid = float(((img > 48) & (img < 207)).mean())
    if mid > max_mid:
        raise NotAMaskError(
            f"{path}: not a skeleton mask ({100 * mid:.0f} % grey levels; masks are white rows on black): use `rownav detect` for photos"
        )


def run_batch(paths: list[Path], out: Path, grey: bool, process: Callable[[np.ndarray], Detection], overlays: Path | None = None) -> int:
    """Process every image, write the CSV (also when some fail); exit code 1 if any failed.
    With ``overlays``, also a picture of each result there (named after the ``image`` column, PNG)."""
    from tqdm import tqdm

    check_outputs(out, overlays)
    files, errors = expand_paths(paths)
    names = dict(zip(files, image_names(files)))
    for e in errors:
        print(f"rownav: error: {e}", file=sys.stderr)
    failed = len(errors)
    out.parent.mkdir(parents=True, exist_ok=True)
    show_bar = len(files) > 1 and any(Path(p).is_dir() for p in paths)
    with open(out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        writer.writeheader()
        for path in tqdm(files, desc="images", unit="img", file=sys.stderr, disable=not show_bar):
            try:
                img = read_image(path, grey=grey)
                if grey:
                    check_mask(img, path)
                det = process(img)
            except (ImageReadError, NotAMaskError) as exc:
                tqdm.write(f"rownav: error: {exc}", file=sys.stderr)
                failed += 1
                continue
            except Exception as exc:  # noqa: BLE001 - one bad frame must not stop the batch
                tqdm.write(f"rownav: error: {path}: {type(exc).__name__}: {exc}", file=sys.stderr)
                failed += 1
                continue
            writer.writerow(det.csv_row(names[path]))
            fh.flush()
            if overlays is not None:
                import cv2

                from navigator.perception.overlay import draw_detection

                overlays.mkdir(parents=True, exist_ok=True)
                pic = draw_detection(img, det)
                cv2.imwrite(str(overlays / overlay_name(names[path])), cv2.cvtColor(pic, cv2.COLOR_RGB2BGR))
    if not files and not errors:
        print("rownav: error: no images found", file=sys.stderr)
        return 1
    return 1 if failed else 0


def cmd_detect(args: argparse.Namespace) -> int:
    from navigator.perception.pipeline import Detector, PerceptionConfig
    from navigator.perception.segment import ModelError
    from navigator.perception.triangle_scan import TsmConfig

    check_threads(args.threads)
    overlays = Path(args.overlays) if args.overlays else None
    try:
        check_outputs(Path(args.out), overlays)
        detector = Detector(PerceptionConfig(tsm=TsmConfig.profile(args.tsm_profile)), weights=args.weights, threads=args.threads)
    except (ModelError, OutputPathError) as exc:
        raise UsageError(str(exc)) from exc
    return run_batch([Path(p) for p in args.paths], Path(args.out), grey=False, process=detector, overlays=overlays)


def cmd_tsm(args: argparse.Namespace) -> int:
    from functools import partial

    from navigator.perception.pipeline import PerceptionConfig, analyse_mask
    from navigator.perception.triangle_scan import TsmConfig

    overlays = Path(args.overlays) if args.overlays else None
    try:
        check_outputs(Path(args.out), overlays)
    except OutputPathError as exc:
        raise UsageError(str(exc)) from exc
    process = partial(analyse_mask, cfg=PerceptionConfig(tsm=TsmConfig.profile(args.tsm_profile)))
    return run_batch([Path(p) for p in args.paths], Path(args.out), grey=True, process=process, overlays=overlays)


def _add_tsm_profile(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tsm-profile",
        choices=["rownav", "paper"],
        default="rownav",
        help="TSM variant: rownav (this project's, the default: better on CRDLD) or paper (the published script's parameters)",
    )


def add_parser(sub) -> None:
    d = sub.add_parser(formatter_class=Help, name="detect", help="central crop row, EOR and turning direction of RGB images -> CSV")
    d.add_argument("paths", nargs="+", metavar="PATH", help="image files or folders of images")
    d.add_argument("--out", required=True, metavar="FILE.csv", help="the CSV to write (one row per image)")
    d.add_argument(
        "--weights", default=None, help="ONNX weights (default: $ROWNAV_WEIGHTS, else the float network; INT8: rownet-int8.onnx)"
    )
    d.add_argument("--threads", type=int, default=None, help="CPU threads for the network (default: up to 2)")
    d.add_argument("--overlays", metavar="DIR", help="also write a picture of each result (mask, row line, EOR) there")
    _add_tsm_profile(d)
    d.set_defaults(func=cmd_detect)

    m = sub.add_parser(formatter_class=Help, name="tsm", help="the same CSV from given skeleton masks (white rows on black), no network")
    m.add_argument("paths", nargs="+", metavar="PATH", help="mask files or folders of masks")
    m.add_argument("--out", required=True, metavar="FILE.csv", help="the CSV to write (one row per mask)")
    m.add_argument("--overlays", metavar="DIR", help="also write a picture of each result there")
    _add_tsm_profile(m)
    m.set_defaults(func=cmd_tsm)
