"""End of row (EOR): where the central crop row stops inside the image.

Along the TSM line, each image row y gets the central row's occupancy (the mask's max in a
window around the line). The row ends at the topmost occupied y of the run that reaches
up from the bottom; it is an end of row, not a gap, when the rows beside it stop there
too (little mask anywhere in the image above that y), as on a headland.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from navigator.perception.linescan import PreparedMask, prepare_mask
from navigator.perception.triangle_scan import RowLine


@dataclass(frozen=True)
class EorConfig:
    window: float = 1 / 40  # half-width of the window around the line, fraction of W
    present: float = 0.3  # occupancy that counts as row present
    smooth: float = 1 / 40  # occupancy smoothing, fraction of H
    min_y: float = 0.18  # ends above this fraction of H are not reported: there rows meet the horizon
    min_run: float = 0.15  # the run below the end must cover this fraction of H
    max_gap: float = 0.08  # gaps shorter than this (fraction of H) inside the run are bridged
    above_ratio: float = 0.3  # mask density above the end / below it, at most


@dataclass(frozen=True)
class EndOfRow:
    found: bool
    y: float | None = None  # image row of the horizontal EOR line (mask pixels)
    occupancy_above: float = 0.0
    occupancy_below: float = 0.0

    def scaled(self, sy: float) -> EndOfRow:
        if not self.found or self.y is None:
            return self
        return EndOfRow(True, (self.y + 0.5) * sy - 0.5, self.occupancy_above, self.occupancy_below)


def line_occupancy(mask: np.ndarray, line: RowLine, half_window: int, scale: float = 1.0) -> np.ndarray:
    """(H,) max of the mask within +-half_window px of the line at each image row."""
    H = mask.shape[0]
    ys = np.arange(H, dtype=np.float32)
    xs = (line.top_x + (line.bottom_x - line.top_x) * ys / (H - 1)).astype(np.float32)
    offs = np.arange(-half_window, half_window + 1, dtype=np.float32)
    mapx = xs[:, None] + offs[None, :]
    mapy = np.repeat(ys[:, None], len(offs), axis=1)
    vals = cv2.remap(mask, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return vals.max(axis=1).astype(np.float32) * scale


def end_of_row(mask: np.ndarray | PreparedMask, line: RowLine, cfg: EorConfig = EorConfig()) -> EndOfRow:
    """The EOR line of the central row given by TSM, if the row ends inside the image."""
    if not line.found:
        return EndOfRow(False)
    m, scale = prepare_mask(mask)
    H, W = m.shape
    occ = line_occupancy(m, line, max(1, int(round(cfg.window * W))), scale)
    k = max(1, int(round(cfg.smooth * H)))
    occ = cv2.blur(occ.reshape(-1, 1), (1, k), borderType=cv2.BORDER_REPLICATE).ravel()
    present = occ >= cfg.present
    if not present[int(H * 0.85) :].any():
        return EndOfRow(False)  # the row does not come up from the bottom: nothing to end
    # bridge short gaps, then find the run that touches the bottom part of the image
    gap = max(1, int(round(cfg.max_gap * H)))
    bridged = cv2.dilate(present.astype(np.uint8).reshape(-1, 1), np.ones((gap, 1), np.uint8)).ravel()
    bridged = cv2.erode(bridged.reshape(-1, 1), np.ones((gap, 1), np.uint8)).ravel().astype(bool) | present
    absent = np.flatnonzero(~bridged[: int(H * 0.85)])
    if absent.size == 0:
        return EndOfRow(False)
    top_of_run = int(absent.max()) + 1  # first present row below the last absent one
    run_rows = present[top_of_run:]
    if top_of_run < cfg.min_y * H or len(run_rows) < cfg.min_run * H:
        return EndOfRow(False)
    # the end of a row or a gap in it? Neighbouring rows stop at the same image row on a headland.
    density = m.mean(axis=1, dtype=np.float32) * scale
    span = max(2, int(0.15 * H))
    above = float(density[max(0, top_of_run - span) : top_of_run].mean()) if top_of_run > 0 else 0.0
    below = float(density[top_of_run : top_of_run + span].mean())
    if below <= 0 or above > cfg.above_ratio * below:
        return EndOfRow(False, None, above, below)
    first = top_of_run + int(np.argmax(run_rows))
    return EndOfRow(True, float(first), above, below)


def rows_beyond(mask: np.ndarray | PreparedMask, eor_y: float, min_y: float = 0.18, band: float = 0.16) -> tuple[float, float]:
    """Row-pixel density of the mask beyond an EOR line (image rows min_y*H to just above it)
    and just below it (a band of ``band``*H), in the mask's pixels. Beyond a headland the mask is
    empty; beyond a gap the rows resume, 1-2 m further on and still in view."""
    m, scale = prepare_mask(mask)
    H = m.shape[0]
    rows = m >= 0.5 / scale
    y = int(round(eor_y))
    lo = int(min_y * H)
    above = rows[lo : max(lo + 1, y - 2)]
    below = rows[min(H - 1, y + 2) : min(H, y + 2 + max(1, int(band * H)))]
    return float(above.mean()) if above.size else 0.0, float(below.mean()) if below.size else 0.0
