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
    blanked: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Border points P on ``side`` whose ray from A leaves the central row by more than
    ``exclusion_deg``, and the mask sums along each A->P. The central row itself is blanked
    first (a band of four line widths; blank it whole beforehand with ``without_central_row``'s
    ``row_level``, and say ``blanked``), so rays leaving A do not count its pixels."""
    H, W = mask.shape
    if not blanked:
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


def without_central_row(
    mask: np.ndarray, line: RowLine, widths: float = 4.0, row_level: float | None = None, reach: float = 0.15
) -> np.ndarray:
    """A copy of the mask with the central row line blanked: a band of ``widths`` line widths
    along the TSM line and, with ``row_level``, on each image row the whole run of pixels at or
    above it that the band touches (up to ``reach`` W either side of the line). The straight
    band alone leaves the edges of a wide, bent or slightly missed row, and rays from A that
    graze them would count the central row as a neighbour."""
    H, W = mask.shape
    out = mask.copy()
    thick = max(3, int(round(widths * W / 85)))
    p0 = (int(round(line.top_x * 16)), 0)
    p1 = (int(round(line.bottom_x * 16)), int(round((H - 1) * 16)))
    if row_level is not None:  # on each image row, a window of +/- reach W around the line
        r = max(1, int(reach * W))
        offs = np.arange(-r, r + 1)
        ys = np.arange(H)[:, None]
        xs = np.round(line.top_x + (line.bottom_x - line.top_x) * ys / max(1, H - 1)).astype(np.int64) + offs[None, :]
        inside = (xs >= 0) & (xs < W)
        xs = np.clip(xs, 0, W - 1)
        on = (mask[ys, xs] >= row_level) & inside
        band = on & (np.abs(offs) <= thick / 2)[None, :]
        seed = np.where(band, np.abs(offs)[None, :], 2 * r + 2).argmin(axis=1)  # the row's pixel nearest the line
        k = np.arange(2 * r + 1)[None, :]
        last_off = np.maximum.accumulate(np.where(on, -1, k), axis=1)[ys[:, 0], seed]  # the run's ends
        next_off = np.minimum.accumulate(np.where(on, 2 * r + 1, k)[:, ::-1], axis=1)[:, ::-1][ys[:, 0], seed]
        run = band.any(axis=1)[:, None] & (k > last_off[:, None]) & (k < next_off[:, None])
        out[np.broadcast_to(ys, xs.shape)[run], xs[run]] = 0
    cv2.line(out, p0, p1, 0, thick, cv2.LINE_8, shift=4)
    return out
