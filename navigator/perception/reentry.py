"""Re-entry point of the next row (paper eq. 1-2) and the lateral distance d_r to it.

For a turn to the left: P_t maximises the mask sum along A->P for P on the left border
(down the left edge, then along the bottom edge towards the central row); A_t maximises the
sum along P_t->A_bar for A_bar on the anchor segment from A to the left edge. The line
A_t P_t is the next row; where it crosses the EOR line is the re-entry point R.

Near the end of a row the anchor has moved down the central row, away from where the rows
converge, so rays from A no longer run along the next row. The two scans are therefore
seeded by a coarse search over (A_bar, P) pairs of the same ROI and then alternated:
together they maximise the line sum over lines from the anchor segment to the border.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.core.geometry import CameraIntrinsics
from navigator.perception.linescan import PreparedMask, line_sums, peak_centre, prepare_mask
from navigator.perception.sweeps import side_sweep
from navigator.perception.triangle_scan import RowLine


@dataclass(frozen=True)
class ReentryPoint:
    found: bool
    side: str
    x: float = math.nan  # R in the mask's (or depth image's) pixels
    y: float = math.nan
    p_t: tuple[float, float] | None = None
    a_t: tuple[float, float] | None = None
    point_3d: tuple[float, float, float] | None = None  # camera optical frame, metres
    d_r: float | None = None  # lateral distance to the next row, metres


def reentry_point(
    mask: np.ndarray | PreparedMask,
    line: RowLine,
    eor_y: float,
    side: str,
    depth: np.ndarray | None = None,
    intrinsics: CameraIntrinsics | None = None,
    exclusion_deg: float = 8.0,
    min_fill: float = 0.1,
) -> ReentryPoint:
    """R for a turn to ``side``; with an aligned depth image (metres, NaN/0 = no return)
    and intrinsics of the mask's resolution, also its 3D point and d_r = |X_R|."""
    if side not in ("left", "right"):
        raise ValueError("side must be 'left' or 'right'")
    if not line.found or eor_y is None or not math.isfinite(eor_y):
        return ReentryPoint(False, side)
    m, scale = prepare_mask(mask)
    H, W = m.shape
    ax, ay = line.anchor_x, line.anchor_y
    margin = max(3.0, 3 * W / 85)  # keep clear of the central row itself
    # anchor segment A -> L1 (towards the side edge) and border path L1 -> L2 -> B
    if side == "left":
        tops = np.arange(0.0, ax - margin, 0.5, dtype=np.float32)
    else:
        tops = np.arange(W - 1.0, ax + margin, -0.5, dtype=np.float32)[::-1]
    border, _ = side_sweep(m, line, side, exclusion_deg, scale, samples=8)
    if tops.size < 2 or len(border) < 2:
        return ReentryPoint(False, side)
    # coarse search over (A_bar, P) pairs: the next row is the strongest line of the side ROI
    ti = np.linspace(0, len(tops) - 1, min(48, len(tops))).astype(int)
    bi = np.linspace(0, len(border) - 1, min(64, len(border))).astype(int)
    starts = np.repeat(np.stack([tops[ti], np.full(len(ti), ay, np.float32)], axis=1), len(bi), axis=0)
    ends = np.tile(border[bi], (len(ti), 1))
    coarse = line_sums(m, starts, ends, samples=96, scale=scale).reshape(len(ti), len(bi))
    a_i, p_i = np.unravel_index(int(np.argmax(coarse)), coarse.shape)
    a_t = np.array([tops[ti[a_i]], ay], np.float32)
    # refine with the paper's two scans: P_t (eq. 1) along A_t -> P, then A_t (eq. 2) along P_t -> A_bar
    for _ in range(2):
        s1 = line_sums(m, a_t, border, scale=scale)
        p_t = border[int(np.argmax(s1))]
        a_bars = np.stack([tops, np.full_like(tops, ay)], axis=1)
        s2 = line_sums(m, p_t, a_bars, scale=scale)
        j = int(np.argmax(s2))
        a_t = np.array([float(tops[0] + peak_centre(s2, j) * (tops[1] - tops[0])), ay], np.float32)
    length = float(np.hypot(*(p_t - a_t)))
    if length < 1 or float(s2[j]) / length < min_fill:
        return ReentryPoint(False, side)
    dy = p_t[1] - a_t[1]
    if abs(dy) < 1e-6:
        return ReentryPoint(False, side)
    rx = float(a_t[0] + (p_t[0] - a_t[0]) * (eor_y - a_t[1]) / dy)
    result = dict(found=True, side=side, x=rx, y=float(eor_y), p_t=(float(p_t[0]), float(p_t[1])), a_t=(float(a_t[0]), float(a_t[1])))
    if depth is not None and intrinsics is not None:
        z = depth_at(depth, rx * depth.shape[1] / W, eor_y * depth.shape[0] / H)
        if z is not None:
            k = intrinsics.scaled(depth.shape[1], depth.shape[0])
            p = k.backproject(rx * depth.shape[1] / W, eor_y * depth.shape[0] / H, z)
            result["point_3d"] = (float(p[0]), float(p[1]), float(p[2]))
            result["d_r"] = abs(float(p[0]))
    return ReentryPoint(**result)


def depth_at(depth: np.ndarray, u: float, v: float, radius: int = 4) -> float | None:
    """Median of the valid (finite, > 0) depths in a small window around (u, v); None if none."""
    H, W = depth.shape[:2]
    iu, iv = int(round(u)), int(round(v))
    if not (0 <= iu < W and 0 <= iv < H):
        # R can lie just outside the image; clamp to the border
        iu, iv = min(max(iu, 0), W - 1), min(max(iv, 0), H - 1)
    win = depth[max(0, iv - radius) : iv + radius + 1, max(0, iu - radius) : iu + radius + 1].astype(np.float64)
    win = win[np.isfinite(win) & (win > 0)]
    return float(np.median(win)) if win.size else None
