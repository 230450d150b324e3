"""Videos made from real CRDLD frames, for replay without odometry: a camera window that drives
forward along the rows of one frame (the window slides up the image) and sways a little across
them, as a robot between rows does. Each clip is one base frame, so no clip has a cut in it."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np


def clip_frames(image: np.ndarray, frames: int = 30, window: float = 0.75, sway_px: float = 12.0) -> list[np.ndarray]:
    """``frames`` RGB crops of ``image`` (``window`` of its size, resized back to the full size):
    the window's bottom moves from the image's bottom up by the rest of its height (driving
    forward) while it sways ``sway_px`` across the rows, once per clip."""
    h, w = image.shape[:2]
    ch, cw = int(round(h * window)), int(round(w * window))
    travel = h - ch
    margin = (w - cw) / 2.0
    out = []
    for i in range(frames):
        s = i / max(1, frames - 1)
        top = int(round(travel * (1.0 - s)))
        left = int(round(margin + min(sway_px, margin) * math.sin(2 * math.pi * s)))
        crop = image[top : top + ch, left : left + cw]
        out.append(cv2.resize(crop, (w, h), interpolation=cv2.INTER_LINEAR))
    return out


def write_clip(image_path: Path, folder: Path, frames: int = 30) -> Path:
    """The clip of one CRDLD frame as a folder of PNGs (name order is time order)."""
    bgr = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"cannot read {image_path}")
    folder.mkdir(parents=True, exist_ok=True)
    for i, frame in enumerate(clip_frames(bgr, frames)):
        cv2.imwrite(str(folder / f"f{i:04d}.png"), frame)
    return folder


def on_a_row(label_path: Path, offset: float = 0.15, angle_deg: float = 15.0) -> bool:
    """Does the frame's label show a camera on its row, as a robot following it sees it: the
    labelled central row's bottom within ``offset`` of the width from the centre, turned at most
    ``angle_deg`` (the dataset's augmented crops and rotations often do not)."""
    from navigator.evaluate.labels import central_labelled_row

    label = cv2.imread(str(label_path), cv2.IMREAD_GRAYSCALE)
    row = central_labelled_row(label) if label is not None else None
    return row is not None and abs(row.bottom_x - row.width / 2) <= offset * row.width and abs(row.angle_deg) <= angle_deg


def base_frames(root: Path, split: str = "test", count: int = 20, on_row: bool | None = True, start: int = 0) -> list[Path]:
    """``count`` of the split's frames taken evenly by number among those whose label shows the
    camera on a row (``on_row`` True), off one (False) or all (None): chosen by the labels only,
    never by what the navigator makes of them (``start``: where in each step, for another set)."""
    names = sorted((root / split / "image").glob("*.jpg"), key=lambda p: int(p.stem) if p.stem.isdigit() else p.stem)
    if on_row is not None:
        names = [p for p in names if on_a_row(root / split / "label" / p.name) == on_row]
    step = max(1, len(names) // count)
    return names[start::step][:count]
