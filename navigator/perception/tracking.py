"""Row tracking across frames: the central row searched near where it was last seen.

TSM finds the central row from scratch in every frame. Near a row's end, where the anchor
band has to move down past the end of the row, it can lock onto a neighbouring row for many
frames in a row. A robot that is following a row knows where the row was a tenth of a second
ago: ``scan_near`` searches only lines close to that prior (top and bottom point each within
a window) and returns the best as a ``RowLine``, or nothing if no line there is filled enough.
"""

from __future__ import annotations

import numpy as np

from navigator.perception.linescan import PreparedMask, line_sums, prepare_mask
from navigator.perception.triangle_scan import RowLine


def scan_near(
    mask: np.ndarray | PreparedMask,
    top_x: float,
    bottom_x: float,
    y_from: float = 0.3,
    top_window: float = 0.06,
    bottom_window: float = 0.1,
    steps: int = 17,
    min_fill: float = 0.3,
) -> RowLine:
    """The strongest line of the mask whose x at y = y_from*H lies within top_window*W of the
    prior's and whose bottom point lies within bottom_window*W of the prior's (prior and
    result in the mask's pixels, the prior given by its x at the top and bottom rows). The
    line sum runs from y_from*H to the bottom, so a row ending above y_from is no obstacle."""
    m, scale = prepare_mask(mask)
    H, W = m.shape
    y0 = float(y_from * (H - 1))
    prior_x0 = top_x + (bottom_x - top_x) * y0 / (H - 1)
    tops = prior_x0 + np.linspace(-top_window * W, top_window * W, steps, dtype=np.float32)
    bottoms = bottom_x + np.linspace(-bottom_window * W, bottom_window * W, steps, dtype=np.float32)
    starts = np.stack([np.repeat(tops, steps), np.full(steps * steps, y0, np.float32)], axis=1)
    ends = np.stack([np.tile(bottoms, steps), np.full(steps * steps, H - 1.0, np.float32)], axis=1)
    n = max(8, int(H - y0))
    sums = line_sums(m, starts, ends, samples=n, scale=scale)
    k = int(np.argmax(sums))
    ax, bx = float(starts[k, 0]), float(ends[k, 0])
    length = float(np.hypot(bx - ax, H - 1 - y0))
    fill = float(sums[k]) / max(1.0, length)
    if fill < min_fill:
        return RowLine(False, width=W, height=H, fill=fill)
    top = ax + (bx - ax) * (0 - y0) / (H - 1 - y0)
    return RowLine(True, float(top), bx, ax, y0, W, H, 0.0, fill, -1)
