"""Reading images robustly: a bad file is a clear error, never a crash of the batch."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp"}


class ImageReadError(ValueError):
    """A file that is missing, unreadable, truncated or not an image."""


def list_images(folder: Path) -> list[Path]:
    """Image files of a folder, in natural (numeric-aware) order."""
    files = [p for p in Path(folder).iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES]
    return sorted(files, key=_natural_key)


def _natural_key(path: Path) -> tuple:
    stem = path.stem
    return (0, int(stem), path.name) if stem.isdigit() else (1, 0, path.name)


def expand_paths(paths: list[Path]) -> tuple[list[Path], list[str]]:
    """Files named directly plus the images inside named folders; missing paths are errors."""
    files: list[Path] = []
    errors: list[str] = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            files.extend(list_images(p))
        elif p.is_file():
            files.append(p)
        else:
            errors.append(f"{p}: no such file or folder")
    return files, errors


def read_image(path: Path, grey: bool = False) -> np.ndarray:
    """RGB uint8 (H,W,3), or grey uint8 (H,W); raises ImageReadError with the reason."""
    path = Path(path)
    try:
        data = np.fromfile(str(path), dtype=np.uint8)
    except OSError as exc:
        raise ImageReadError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    if data.size == 0:
        raise ImageReadError(f"{path}: empty file")
    if path.suffix.lower() in {".jpg", ".jpeg"} and not _jpeg_complete(data):
        raise ImageReadError(f"{path}: truncated JPEG")
    if path.suffix.lower() == ".png" and not _png_complete(data):
        raise ImageReadError(f"{path}: truncated PNG")
    flag = cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_COLOR
    img = cv2.imdecode(data, flag)
    if img is None:
        raise ImageReadError(f"{path}: not a readable image")
    if img.size == 0 or min(img.shape[:2]) < 8:
        raise ImageReadError(f"{path}: image too small ({img.shape[1]}x{img.shape[0]})")
    return img if grey else cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _jpeg_complete(data: np.ndarray) -> bool:
    if data.size < 4 or data[0] != 0xFF or data[1] != 0xD8:
        return True  # not a JPEG at all: let the decoder say so
    tail = data[-64:]
    return bool(np.any((tail[:-1] == 0xFF) & (tail[1:] == 0xD9)))


def _png_complete(data: np.ndarray) -> bool:
    if data.size < 8 or bytes(data[:8]) != b"\x89PNG\r\n\x1a\n":
        return True
    return b"IEND" in bytes(data[-32:])
