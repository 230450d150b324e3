"""Sweeping line sums from the anchor A to the image border on one side of the central row
(the scan behind both the re-entry point and the initial turning direction)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from navigator.perception.linescan import line_sums
from navigator.perception.triangle_scan import RowLine


def border_points(width: int, height: int, side: str, y_top: float, step: float = 1.0) -> np.ndarray:
    """Points on the image border on one side, ordered from the top of the side edge down
    and along the bottom edge towards the other side ((N,2) x, y)."""
    if side not in ("left", "right"):
        raise ValueError("side must be 'left' or 'right'")
    x_edge = 0.0 if side == "left" else width - 1.0
    ys = np.arange(max(0.0, y_top), height - 1, step, dtype=np.float32)
    edge = np.stack([np.full_like(ys, x_edge), ys], axis=1)
    xs = np.arange(0.0, width, step, dtype=np.float32)
    if side == "right":
        xs = xs[::-1]
    bottom = np.stack([xs, np.full_like(xs, height - 1.0)], axis=1)
    return np.concatenate([edge, bottom])


def side_sweep(
    mask: np.ndarray,
    line: RowLine,
    side: str,
    exclusion_deg: float = 8.0,
    scale: float = 1.0,
    step: float | None = None,
    samples: int | None = 160,
) -> tuple[np.ndarray, np.ndarray]:
    """Border points P on ``side`` whose ray from A leaves the central row by more than
    ``exclusion_deg``, and the mask sums along each A->P. The central row itself is blanked
    first (a band of four line widths), so rays leaving A do not count its pixels."""
    H, W = mask.shape
    mask = without_central_row(mask, line)
    pts = border_points(W, H, side, line.anchor_y, step or max(1.0, (H + W) / 384))
    a = np.array([line.anchor_x, line.anchor_y], np.float32)
    d = pts - a
    ang = np.degrees(np.arctan2(d[:, 0], d[:, 1]))  # 0 = straight down, + = towards the right
    central = math.degrees(math.atan2(line.bottom_x - line.anchor_x, H - 1 - line.anchor_y))
    keep = ang < central - exclusion_deg if side == "left" else ang > central + exclusion_deg
    keep &= d[:, 1] > 1.0
    pts = pts[keep]
    if len(pts) == 0:
        return pts, np.zeros(0, np.float32)
    return pts, line_sums(mask, a, pts, samples=samples, scale=scale)


def without_central_row(mask: np.ndarray, line: RowLine, widths: float = 4.0) -> np.ndarray:
    """A copy of the mask with the central row line blanked."""
    H, W = mask.shape
    out = mask.copy()
    thick = max(3, int(round(widths * W / 85)))
    p0 = (int(round(line.top_x * 16)), 0)
    p1 = (int(round(line.bottom_x * 16)), int(round((H - 1) * 16)))
    cv2.line(out, p0, p1, 0, thick, cv2.LINE_8, shift=4)
    return out
