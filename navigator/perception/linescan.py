"""Vectorised pixel sums along many line segments at once (the primitive of every scan).

Each segment is sampled at the same number of points with bilinear interpolation
(``cv2.remap``, zero outside the image); the mean sample times the segment length is
the line integral of the mask in pixel units, so segments of different length compare.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np


@lru_cache(maxsize=64)
def _unit_steps(m: int) -> np.ndarray:
    return np.linspace(0.0, 1.0, m, dtype=np.float32)


def line_sums(mask: np.ndarray, start: np.ndarray, end: np.ndarray, samples: int | None = None, scale: float = 1.0) -> np.ndarray:
    """Sum of ``mask * scale`` along the segments start[i] -> end[i] ((N,2) or (2,) arrays of x, y;
    one side may be a single point). ``samples`` points per segment (default: one per pixel of
    the longest segment). Kept lean: it runs a dozen times per frame on small batches."""
    start = np.asarray(start, dtype=np.float32).reshape(-1, 2)
    end = np.asarray(end, dtype=np.float32).reshape(-1, 2)
    d = end - start
    if start.shape[0] < d.shape[0]:
        start = np.broadcast_to(start, d.shape)
    length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    m = samples or int(length.max()) + 2
    t = _unit_steps(m)
    xs = start[:, :1] + d[:, :1] * t
    ys = start[:, 1:] + d[:, 1:] * t
    vals = cv2.remap(mask, xs, ys, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return vals.sum(axis=1, dtype=np.float32) * (length * (scale / m))


@dataclass(frozen=True, eq=False)
class PreparedMask:
    """A mask made ready for the scans once per frame: ``array * scale`` lies in [0, 1]. Every
    scan accepts it where it accepts a raw mask, and skips the preparation."""

    array: np.ndarray
    scale: float

    @classmethod
    def of(cls, mask: np.ndarray | PreparedMask) -> PreparedMask:
        if isinstance(mask, PreparedMask):
            return mask
        return cls(*prepare_array(mask))

    @property
    def shape(self) -> tuple[int, ...]:
        return self.array.shape


def prepare_mask(mask: np.ndarray | PreparedMask) -> tuple[np.ndarray, float]:
    """A mask as (array, scale) with array*scale in [0,1]; a ``PreparedMask`` as it is."""
    if isinstance(mask, PreparedMask):
        return mask.array, mask.scale
    return prepare_array(mask)


def prepare_array(mask: np.ndarray) -> tuple[np.ndarray, float]:
    """uint8 0..255 masks stay uint8 (no conversion pass: bilinear sampling works on them
    directly); anything else becomes float32 in [0, 1]."""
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
    on the plateau a thick line gives. (Plain Python on a short window: it is called on small
    arrays several times per frame, where numpy's per-call overhead dominates.)"""
    lo0 = max(0, i - 64)
    v = values[lo0 : i + 65].tolist()
    j = i - lo0
    peak = v[j]
    if peak <= 0:
        return float(i)
    floor = rel * peak
    lo, hi = j, j + 1
    while lo > 0 and v[lo - 1] >= floor:
        lo -= 1
    while hi < len(v) and v[hi] >= floor:
        hi += 1
    total = moment = 0.0
    for k in range(lo, hi):
        w = v[k] - floor
        total += w
        moment += k * w
    return lo0 + (moment / total if total > 0 else float(j))
