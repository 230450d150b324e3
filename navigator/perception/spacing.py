"""Row spacing seen from inside a row, before the first switch has measured one.

The first row switch needs the distance d_r to the next row; it takes it from the re-entry
point R, but where the next row's end lies in a gap R falls on the row beyond (2 d_r) or on
nothing. The rows beside the robot are in every frame of the first row: each mask pixel
below the horizon is projected onto flat ground and its distance across the central row's
line is histogrammed; summed over many frames the histogram peaks at multiples of the
spacing, and a comb search finds it.
"""

from __future__ import annotations

import math

import numpy as np

from navigator.core.geometry import CameraIntrinsics, CameraMount, row_pose_from_image_line
from navigator.perception.linescan import PreparedMask, prepare_mask
from navigator.perception.triangle_scan import RowLine

EXTENT_M = 2.0  # the histogram covers this far either side of the central row
BIN_M = 0.02


def lateral_histogram(
    mask: np.ndarray | PreparedMask, k: CameraIntrinsics, mount: CameraMount, line: RowLine, threshold: float = 0.5, from_v: float = 0.45
) -> np.ndarray | None:
    """Histogram (counts per BIN_M bin over +-EXTENT_M, left positive) of the row pixels of a
    skeleton mask by their ground distance across the central row's line; mask, intrinsics and
    line in the mask's pixels. Only image rows below ``from_v``*H (near ground, well resolved).
    None if the line does not reach the ground."""
    if not line.found:
        return None
    h = mask.shape[0]
    rp = row_pose_from_image_line(k, mount, line.top_x, line.bottom_x)
    if rp is None:
        return None
    arr, scale = prepare_mask(mask)
    m = arr >= threshold / scale
    v0 = int(from_v * h)
    vs, us = np.nonzero(m[v0:])
    n_bins = int(round(2 * EXTENT_M / BIN_M))
    if len(vs) == 0:
        return np.zeros(n_bins)
    g = mount.ground_points(k, us.astype(np.float64), vs.astype(np.float64) + v0)
    ok = np.isfinite(g[:, 0])
    normal = np.array([math.sin(rp.heading_error), math.cos(rp.heading_error)])
    across = g[ok] @ normal + rp.lateral_offset
    hist, _ = np.histogram(across, bins=n_bins, range=(-EXTENT_M, EXTENT_M))
    return hist.astype(np.float64)


def spacing_from_histogram(hist: np.ndarray, lo: float = 0.3, hi: float = 1.5, min_share: float = 0.15) -> float | None:
    """The row spacing s (m) that best explains a summed lateral histogram: the comb
    H(+-s) + H(+-2s)/2 highest, refined to the centroid of the peaks at +-s. None when
    the rows beside the central one carry less than ``min_share`` of the central row's mass
    (no neighbour seen well enough)."""
    n = len(hist)
    if n == 0 or not np.any(hist > 0):
        return None
    x = -EXTENT_M + BIN_M * (np.arange(n) + 0.5)
    k = np.exp(-0.5 * (np.arange(-6, 7) / 2.0) ** 2)
    smooth = np.convolve(hist, k / k.sum(), mode="same")

    def at(pos: np.ndarray) -> np.ndarray:
        return np.interp(pos, x, smooth, left=0.0, right=0.0)

    cand = np.arange(lo, hi + 1e-9, 0.005)
    score = at(cand) + at(-cand) + 0.5 * (at(2 * cand) + at(-2 * cand))
    s = float(cand[int(np.argmax(score))])
    central = float(hist[np.abs(x) <= 0.1].sum())
    window = 0.25 * s
    near = [(np.abs(x - side * s) <= window) for side in (1, -1)]
    side_mass = sum(float(hist[w].sum()) for w in near)
    if central <= 0 or side_mass < min_share * central:
        return None
    # centroid of each side's peak, folded onto +s
    pts = np.concatenate([np.abs(x[w]) for w in near])
    wts = np.concatenate([hist[w] for w in near])
    return float(np.average(pts, weights=wts)) if wts.sum() > 0 else s


def masses_across(hist: np.ndarray, spacing: float, side: str, max_k: int = 3, window: float = 0.25) -> tuple[float, list[float]]:
    """The central row's mass and, on ``side``, the row pixels within ``window`` * spacing of
    the lines 1, 2, ... ``max_k`` spacings across (as far as the histogram reaches)."""
    x = -EXTENT_M + BIN_M * (np.arange(len(hist)) + 0.5)
    sign = 1.0 if side == "left" else -1.0
    w = window * spacing
    central = float(hist[np.abs(x) <= 0.1].sum())
    ks = [k for k in range(1, max_k + 1) if k * spacing + w <= EXTENT_M]
    return central, [float(hist[np.abs(x - sign * k * spacing) <= w].sum()) for k in ks]


def neighbour_masses(hist: np.ndarray, spacing: float, window: float = 0.25) -> tuple[float, float]:
    """Row pixels of a lateral histogram within ``window`` * spacing of the neighbouring row
    lines, (left, right): how much of each neighbour was seen."""
    x = -EXTENT_M + BIN_M * (np.arange(len(hist)) + 0.5)
    w = window * spacing
    return float(hist[np.abs(x - spacing) <= w].sum()), float(hist[np.abs(x + spacing) <= w].sum())
