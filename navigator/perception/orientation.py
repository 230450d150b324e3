"""Initial turning direction and last-row signal from the asymmetry of rows beside the
central one (paper eq. 3-4): O_F = peak sweep sum left / peak sweep sum right.

Next to the left field edge there are rows only to the right, so 1/O_F is large and the
robot must turn right; O_F > threshold means turn left; otherwise it is a middle row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.perception.linescan import PreparedMask, prepare_mask
from navigator.perception.sweeps import side_sweep, without_central_row
from navigator.perception.triangle_scan import RowLine
from navigator.perception.view import nearest_row_point, neighbour_view_share


@dataclass(frozen=True)
class VergeConfig:
    """Beyond the outermost row of a field lies a verge: a wide, continuous band of vegetation
    with no row structure. A network that has never seen one marks the verge/soil boundary as
    one more row; this check looks at the RGB pixels beyond the outermost row on each side and,
    where they are mostly vegetation, does not count that "row"."""

    enabled: bool = True
    exg: float = 0.06  # normalised excess green 2g - r - b above which a pixel is vegetation
    min_vegetation: float = 0.6  # share of vegetation pixels beyond the outermost row that makes it a verge
    peak_rel: float = 0.35  # sweep maxima of at least this share of the side's highest count as rows
    rows_from: float = 0.3  # the check looks at image rows below this fraction of H
    min_region: float = 0.04  # the region beyond the row must cover this share of the checked image part


@dataclass(frozen=True)
class OrientationConfig:
    threshold: float = 6.0  # paper's empirical O_F threshold
    # O_F counts the pixels of at least this row probability, as on the paper's binary mask: a
    # little below the network's decision level (0.5), so rows it is unsure of (large crops
    # against the sun) still count, above faint responses (a verge's foot, 0.2-0.35); None sums
    # the soft map
    row_level: float | None = 0.4
    exclusion_deg: float = 8.0  # rays this close to the central row belong to it
    min_peak: float = 0.05  # the stronger side's peak must reach this fraction of H
    # an edge is called on a side only if a row there would be in view for at least this share of
    # the length of the nearest row seen on the other side (``view``; chosen on CRDLD train frames
    # 0-599, docs/MODEL.md); None: always
    min_view: float | None = 0.5
    view_rel: float = 0.35  # sweep maxima of at least this share of a side's highest count as rows
    verge: VergeConfig = VergeConfig()


@dataclass(frozen=True)
class TurnDecision:
    turn: str  # "left", "right" or "none"
    o_f: float  # peak_left / peak_right (inf when nothing on the right)
    peak_left: float
    peak_right: float

    @property
    def edge_side(self) -> str | None:
        """The side on which the field ends (no rows), if this is an edge row."""
        return {"left": "right", "right": "left"}.get(self.turn)


def vegetation(rgb: np.ndarray, exg: float) -> np.ndarray:
    """Vegetation pixels by normalised excess green (2g - r - b of the chromaticities)."""
    f = rgb.astype(np.float32)
    total = f.sum(axis=2) + 1e-3
    r, g, b = f[..., 0] / total, f[..., 1] / total, f[..., 2] / total
    return (2 * g - r - b) > exg


def outermost_row(sums: np.ndarray, rel: float) -> tuple[int, int, int] | None:
    """The outermost local maximum of a side sweep (rays ordered from the side edge's top
    inwards) of at least ``rel`` of the side's highest, with its extent (lo, peak, hi)."""
    if sums.size == 0 or sums.max() <= 0:
        return None
    floor = rel * float(sums.max())
    big = np.flatnonzero(sums >= floor)
    i = int(big[0])
    # climb to the top of that hill, then take the hill down to half its height each way
    while i + 1 < len(sums) and sums[i + 1] >= sums[i]:
        i += 1
    half = 0.5 * float(sums[i])
    lo = i
    while lo > 0 and sums[lo - 1] >= half:
        lo -= 1
    hi = i
    while hi + 1 < len(sums) and sums[hi + 1] >= half:
        hi += 1
    return lo, i, hi


def beyond_is_verge(
    rgb: np.ndarray, mask_shape: tuple[int, int], line: RowLine, p: np.ndarray, side: str, cfg: VergeConfig, veg: dict | None = None
) -> bool:
    """Is the image region beyond the line A->p (towards the ``side`` border) mostly vegetation?
    ``veg``: a dict kept for one frame, in which the frame's vegetation is worked out once."""
    Hm, Wm = mask_shape
    H, W = rgb.shape[:2]
    sx, sy = W / Wm, H / Hm
    ax, ay = (line.anchor_x + 0.5) * sx - 0.5, (line.anchor_y + 0.5) * sy - 0.5
    px, py = (p[0] + 0.5) * sx - 0.5, (p[1] + 0.5) * sy - 0.5
    step = max(1, W // 128)
    small = rgb[::step, ::step]
    ys = np.arange(small.shape[0], dtype=np.float32) * step
    xs = np.arange(small.shape[1], dtype=np.float32) * step
    y0 = cfg.rows_from * H
    if abs(py - ay) < 1e-3:
        return False
    x_line = ax + (px - ax) * (ys - ay) / (py - ay)  # the row line's x at each image row
    rows_ok = (ys >= y0) & (ys >= ay)  # the row line extended to the bottom edge
    region = (xs[None, :] < x_line[:, None]) if side == "left" else (xs[None, :] > x_line[:, None])
    region &= rows_ok[:, None]
    n = int(region.sum())
    if n == 0 or n < cfg.min_region * rows_ok.sum() * small.shape[1]:
        return False
    cached = veg if veg is not None else {}
    if "small" not in cached:
        cached["small"] = vegetation(small, cfg.exg)
    return float(cached["small"][region].mean()) >= cfg.min_vegetation


def turning_direction(
    mask: np.ndarray | PreparedMask, line: RowLine, cfg: OrientationConfig = OrientationConfig(), rgb: np.ndarray | None = None
) -> TurnDecision:
    """O_F from the mask; with the RGB frame, a "row" whose far side is a verge is not counted."""
    if not line.found:
        return TurnDecision("none", math.nan, 0.0, 0.0)
    m, scale = prepare_mask(mask)
    H = m.shape[0]
    if cfg.row_level is not None:
        # a faint response (a verge edge, a line of weeds) is no row: only what the network calls
        # row counts, and the central row goes with all of its own pixels, not just a straight band
        m, scale = (m.astype(np.float32) * scale >= cfg.row_level).astype(np.float32), 1.0
        m = without_central_row(m, line, row_level=0.5)  # runs of the 0/1 mask's ones
    peaks, sweeps, veg = [], [], {}
    for side in ("left", "right"):
        pts, sums = side_sweep(m, line, side, cfg.exclusion_deg, scale, blanked=cfg.row_level is not None)
        if rgb is not None and cfg.verge.enabled and sums.size:
            hill = outermost_row(sums, cfg.verge.peak_rel)
            if hill is not None and beyond_is_verge(rgb, m.shape, line, pts[hill[1]], side, cfg.verge, veg):
                sums = sums.copy()
                sums[: hill[2] + 1] = 0.0  # the verge boundary and anything beyond it
        peaks.append(float(sums.max()) if sums.size else 0.0)
        sweeps.append((pts, sums))
    left, right = peaks
    if max(left, right) < cfg.min_peak * H:
        return TurnDecision("none", math.nan, left, right)
    eps = 1e-6 * H
    o_f = left / right if right > eps else math.inf
    if o_f > cfg.threshold:
        turn = "left"
    elif o_f < 1 / cfg.threshold:
        turn = "right"
    else:
        turn = "none"
    if turn != "none" and cfg.min_view is not None and not edge_in_view(line, sweeps, turn, m.shape, cfg):
        turn = "none"
    return TurnDecision(turn, o_f, left, right)


def edge_in_view(line: RowLine, sweeps: list, turn: str, shape: tuple[int, int], cfg: OrientationConfig) -> bool:
    """Would a row on the edge side (the side opposite ``turn``) have been in view? (``view``)"""
    pts, sums = sweeps[0] if turn == "left" else sweeps[1]  # the side with the rows
    seen = nearest_row_point(pts, sums, cfg.view_rel)
    if seen is None:
        return True
    return neighbour_view_share(line, seen, shape[1], shape[0]) >= cfg.min_view


def is_last_row(decision: TurnDecision, next_turn: str) -> bool:
    """The field ends on the side the robot would turn to next: no row to switch to."""
    return decision.edge_side is not None and decision.edge_side == next_turn
