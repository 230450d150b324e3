"""Vectorised pixel sums along many line segments at once (the primitive of every scan).

Each segment is sampled at the same number of points with bilinear interpolation
(``cv2.remap``, zero outside the image); the mean sample times the segment length is
the line integral of the mask in pixel units, so segments of different length compare.
"""

from __future__ import annotations

import cv2
import numpy as np


def line_sums(mask: np.ndarray, start: np.ndarray, end: np.ndarray, samples: int | None = None, scale: float = 1.0) -> np.ndarray:
    """Sum of ``mask * scale`` along the segments start[i] -> end[i] ((N,2) or (2,) arrays of x, y).

    ``samples`` points per segment (default: one per pixel of the longest segment)."""
    start = np.broadcast_to(np.asarray(start, dtype=np.float32), np.broadcast_shapes(np.shape(start), np.shape(end)))
    end = np.broadcast_to(np.asarray(end, dtype=np.float32), start.shape)
    start, end = np.atleast_2d(start), np.atleast_2d(end)
    length = np.hypot(*(end - start).T)
    m = samples or int(max(2, np.ceil(length.max()) + 1))
    t = np.linspace(0.0, 1.0, m, dtype=np.float32)
    xs = start[:, :1] + (end[:, :1] - start[:, :1]) * t
    ys = start[:, 1:] + (end[:, 1:] - start[:, 1:]) * t
    vals = cv2.remap(mask, xs, ys, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return vals.mean(axis=1, dtype=np.float32) * (length * scale)


def prepare_mask(mask: np.ndarray) -> tuple[np.ndarray, float]:
    """A mask as (array, scale) with array*scale in [0,1]; uint8 0..255 masks stay uint8
    (no conversion pass: bilinear sampling works on them directly)."""
    m = np.asarray(mask)
    if m.ndim == 3:
        m = m.max(axis=2)
    if m.dtype == np.uint8 and m.max(initial=0) > 1:
        return np.ascontiguousarray(m), 1 / 255
    return as_float_mask(m), 1.0


def as_float_mask(mask: np.ndarray) -> np.ndarray:
    """Any mask (bool, uint8 0..255, float 0..1, or 3-channel) -> float32 (H,W) in [0,1]."""
    m = np.asarray(mask)
    if m.ndim == 3:
        m = m.max(axis=2)
    if m.dtype == np.bool_:
        return m.astype(np.float32)
    if np.issubdtype(m.dtype, np.integer):
        return m.astype(np.float32) * np.float32(1 / 255) if m.max(initial=0) > 1 else m.astype(np.float32)
    return np.clip(m, 0, 1).astype(np.float32, copy=False)


def peak_centre(values: np.ndarray, i: int, rel: float = 0.9) -> float:
    """Sub-sample position of the peak at index i: the centroid of the contiguous run around
    i above ``rel`` of the peak, weighted by the excess. Unlike a parabola this stays centred
    on the plateau a thick line gives."""
    v = np.asarray(values, dtype=np.float64)
    peak = v[i]
    if peak <= 0:
        return float(i)
    floor = rel * peak
    below = v < floor
    lo = i - int(np.argmax(below[i::-1])) + 1 if below[: i + 1].any() else 0
    hi = i + int(np.argmax(below[i:])) if below[i:].any() else len(v)
    w = v[lo:hi] - floor
    if w.sum() <= 0:
        return float(i)
    return float((np.arange(lo, hi) * w).sum() / w.sum())


def parabolic_peak(values: np.ndarray, i: int) -> float:
    """Sub-sample position of the peak at index i from its two neighbours."""
    if 0 < i < len(values) - 1:
        a, b, c = values[i - 1], values[i], values[i + 1]
        den = a - 2 * b + c
        if den < 0:
            return i + 0.5 * (a - c) / den
    return float(i)
