"""Ground truth from hand-drawn skeleton labels: the labelled central row as a line.

Each labelled row is a connected component of the label's lower part (where rows do not
yet converge); a least-squares line x = a*y + b is fitted to it, and the central row is
the one that crosses the bottom edge nearest the image midline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class LabelledRow:
    top_x: float
    bottom_x: float
    width: int
    height: int

    @property
    def angle_deg(self) -> float:
        return math.degrees(math.atan2(self.bottom_x - self.top_x, self.height))


def labelled_rows(label: np.ndarray, cut: float = 0.35, min_pixels_frac: float = 0.08) -> list[LabelledRow]:
    """Every labelled row line of a label image (white lines on black)."""
    lab = label if label.ndim == 2 else label.max(axis=2)
    H, W = lab.shape
    binary = (lab >= 128).astype(np.uint8)
    y0 = int(cut * H)
    n, comp = cv2.connectedComponents(binary[y0:], connectivity=8)
    rows = []
    for k in range(1, n):
        ys, xs = np.nonzero(comp == k)
        if len(ys) < min_pixels_frac * H or np.ptp(ys) < 0.1 * H:
            continue
        ys = ys + y0
        a, b = np.polyfit(ys.astype(np.float64), xs.astype(np.float64), 1)
        rows.append(LabelledRow(float(b), float(a * (H - 1) + b), W, H))
    return rows


def central_labelled_row(label: np.ndarray) -> LabelledRow | None:
    rows = labelled_rows(label)
    if not rows:
        return None
    W = rows[0].width
    return min(rows, key=lambda r: abs(r.bottom_x - W / 2))
