"""Synthetic skeleton masks with known answers."""

from __future__ import annotations

import cv2
import numpy as np


def perspective_rows(
    size: int = 512,
    vp: tuple[float, float] = (256.0, -100.0),
    bottoms: tuple[float, ...] = (-44.0, 256.0, 556.0),
    y_start: float = 0.0,
    thickness: int = 6,
    ends: dict[int, float] | None = None,
) -> np.ndarray:
    """Rows as lines from a vanishing point to bottom-edge points, drawn from y_start
    (or ends[k] for row k) down to the bottom edge."""
    m = np.zeros((size, size), np.uint8)
    for k, bx in enumerate(bottoms):
        y0 = (ends or {}).get(k, y_start)
        t = (y0 - vp[1]) / (size - 1 - vp[1])
        x0 = vp[0] + (bx - vp[0]) * t
        cv2.line(m, (int(round(x0)), int(round(y0))), (int(round(bx)), size - 1), 255, thickness, cv2.LINE_AA)
    return m


def x_on_line(vp: tuple[float, float], bx: float, y: float, size: int = 512) -> float:
    t = (y - vp[1]) / (size - 1 - vp[1])
    return vp[0] + (bx - vp[0]) * t
