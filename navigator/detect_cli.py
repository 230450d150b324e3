"""``rownav detect`` and ``rownav tsm``: a CSV row per image, bad files reported and skipped."""

from __future__ import annotations

import csv
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from navigator.perception.imageio import ImageReadError, expand_paths, read_image
from navigator.perception.pipeline import CSV_COLUMNS, Detection


def run_batch(paths: list[Path], out: Path, grey: bool, process: Callable[[np.ndarray], Detection], overlays: Path | None = None) -> int:
    """Process every image, write the CSV (also when some fail); exit code 1 if any failed.
    With ``overlays``, also a picture of each result there (same file name, PNG)."""
    from tqdm import tqdm

    files, errors = expand_paths(paths)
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
                det = process(img)
            except ImageReadError as exc:
                tqdm.write(f"rownav: error: {exc}", file=sys.stderr)
                failed += 1
                continue
            except Exception as exc:  # noqa: BLE001 - one bad frame must not stop the batch
                tqdm.write(f"rownav: error: {path}: {type(exc).__name__}: {exc}", file=sys.stderr)
                failed += 1
                continue
            writer.writerow(det.csv_row(path.name))
            fh.flush()
            if overlays is not None:
                import cv2

                from navigator.perception.overlay import draw_detection

                overlays.mkdir(parents=True, exist_ok=True)
                pic = draw_detection(img, det)
                cv2.imwrite(str(overlays / (path.stem + ".png")), cv2.cvtColor(pic, cv2.COLOR_RGB2BGR))
    if not files and not errors:
        print("rownav: error: no images found", file=sys.stderr)
        return 1
    return 1 if failed else 0
