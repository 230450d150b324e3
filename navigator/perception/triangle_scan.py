"""Triangle Scan Method (TSM): the central crop row of a skeleton mask.

1. Anchor scan: column sums of a top band of height h = s*H over a column range give the
   anchor A (where the central row meets the top). If its support is too weak (end of row,
   gap) the band moves down by h, at most twice.
2. Line scan: from A to every candidate P on the bottom edge between B and C, the pixel
   sum along AP; the best P is P_r. A coarse pass (about 128 candidates x 128 samples)
   is refined at half-pixel steps, and both peaks are interpolated to sub-pixel.

Outputs are in the mask's own pixels; the row line is extended to the top (y=0) and
bottom (y=H-1) edges, so ``bottom_x`` can lie outside [0, W) for a steep row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from navigator.perception.linescan import PreparedMask, line_sums, peak_centre, prepare_mask


@dataclass(frozen=True)
class TsmConfig:
    band_fraction: float = 0.2  # s: anchor band height h = s*H
    column_range: tuple[float, float] = (0.1, 0.9)  # anchor search columns, fractions of W
    min_support: float = 0.15  # anchor support (fraction of band rows covered) to accept
    max_band_shifts: int = 2
    bottom_range: float = 1.0  # B, C = x_A -/+ bottom_range * W
    line_width: float = 1 / 85  # expected skeleton width, fraction of W (6 px at 512)
    min_line_fill: float = 0.15  # mean mask value along A-P_r below which no row is reported
    anchor_candidates: int = 3  # strongest anchor peaks whose line scans compete
    coarse_candidates: int = 128  # bottom points in the coarse pass (over B..C)
    coarse_samples: int = 48  # samples per line in the coarse pass (twice that in the fine passes)
    coarse_size: int = 256  # the coarse pass runs on the mask downsampled to at most this size
    refine_reach: float = 2.0  # how far (line widths) the refinement looks either side
    refine_passes: int = 1  # alternate refinements of A (with P_r fixed) and P_r after the scan
    vertical_prior: float = 0.25  # sigma (fraction of W) of a Gaussian preference for P below A (0 = off)
    centre_prior: float = 0.3  # sigma (fraction of W) of a Gaussian preference for P near the bottom centre, among rows (0 = off) ...
    centre_prior_fill: float = 0.5  # ... those lines at least this full relative to the line chosen without it
    method: str = "rownav"  # "rownav" (this project's scan) or "paper" (the published script; see PAPER_TSM)

    @classmethod
    def paper(cls) -> TsmConfig:
        """The published TSM (the authors' ``triangle_scan_rgb.py`` defaults): anchor columns
        100-350 of 512, band s = 0.2 with a 40-pixel threshold (moved down up to twice, else
        A = 277), bottom points B..C = clamp(A -/+ 100, 200, 450), mask thresholded at 200."""
        return cls(method="paper", band_fraction=0.2, max_band_shifts=2)

    @classmethod
    def profile(cls, name: str) -> TsmConfig:
        if name == "paper":
            return cls.paper()
        if name == "rownav":
            return cls()
        raise ValueError(f"unknown TSM profile {name!r}: rownav or paper")


@dataclass(frozen=True)
class RowLine:
    """The central crop row: A=(anchor_x, anchor_y), P_r=(bottom_x, H-1) in mask pixels."""

    found: bool
    top_x: float = math.nan
    bottom_x: float = math.nan
    anchor_x: float = math.nan
    anchor_y: float = math.nan
    width: int = 0
    height: int = 0
    support: float = 0.0  # anchor support in the accepted band
    fill: float = 0.0  # mean mask value along the row line
    band: int = 0  # how many times the anchor band moved down

    @property
    def angle_rad(self) -> float:
        """Signed angle error: positive when the row leans right towards the bottom."""
        return math.atan2(self.bottom_x - self.top_x, self.height) if self.found else math.nan

    @property
    def angle_deg(self) -> float:
        return math.degrees(self.angle_rad)

    @property
    def offset_px(self) -> float:
        """Signed displacement of P_r from the image midline (Delta L_x2)."""
        return self.bottom_x - self.width / 2 if self.found else math.nan

    def x_at(self, y: float) -> float:
        return self.top_x + (self.bottom_x - self.top_x) * y / (self.height - 1)

    def scaled(self, sx: float, sy: float, width: int, height: int) -> RowLine:
        """The same line in the pixels of an image scaled by (sx, sy) to width x height."""
        if not self.found:
            return RowLine(False, width=width, height=height, support=self.support, fill=self.fill)
        top_old = self.x_at(0.5 / sy - 0.5)
        bottom_old = self.x_at((height - 0.5) / sy - 0.5)
        return replace(
            self,
            top_x=(top_old + 0.5) * sx - 0.5,
            bottom_x=(bottom_old + 0.5) * sx - 0.5,
            anchor_x=(self.anchor_x + 0.5) * sx - 0.5,
            anchor_y=(self.anchor_y + 0.5) * sy - 0.5,
            width=width,
            height=height,
        )


def _box(profile: np.ndarray, k: int) -> np.ndarray:
    """Moving sum of width k (zero outside)."""
    k = max(1, int(k))
    return cv2.blur(profile.reshape(1, -1).astype(np.float32), (k, 1), borderType=cv2.BORDER_CONSTANT).ravel() * k


def anchor_candidates(
    mask: np.ndarray, cfg: TsmConfig = TsmConfig(), scale: float = 1.0, k: int = 1
) -> tuple[list[tuple[float, float]], float, int]:
    """Up to k anchor candidates [(x_A, support)], strongest first, with the band's y_A and
    index; an empty list when no band (after the allowed shifts) has enough support.

    Support is the fraction of the band's rows in which a ``1.5 * line_width`` wide strip
    around the column holds the mask (max, not sum): a vertical row scores 1 whatever its
    drawn thickness, a slanted one only the few rows it stays inside the strip."""
    H, W = mask.shape
    h = max(1, int(round(cfg.band_fraction * H)))
    lw = max(1.0, cfg.line_width * W)
    c0, c1 = int(cfg.column_range[0] * W), int(math.ceil(cfg.column_range[1] * W))
    if c1 <= c0:
        return [], 0.0, 0
    bias = 1.0 - 0.05 * np.abs(np.arange(c0, c1) - W / 2) / W  # breaks ties towards the centre
    for band in range(cfg.max_band_shifts + 1):
        y0 = band * h
        if y0 + h > H:
            break
        strip = cv2.dilate(mask[y0 : y0 + h], np.ones((1, int(round(lw * 1.5)) | 1), np.uint8))
        support = strip.mean(axis=0, dtype=np.float32) * scale
        window = support[c0:c1]
        score = window * bias
        peak = cv2.dilate(score.reshape(1, -1), np.ones((1, 2 * int(lw) + 1), np.uint8)).ravel()
        idx = np.flatnonzero((score >= peak) & (window >= cfg.min_support))
        if idx.size:
            idx = idx[np.argsort(-score[idx])][:k]
            # locate each peak by the column sums (sub-pixel), choose it by the coverage
            sums = _box(mask[y0 : y0 + h].sum(axis=0, dtype=np.float32), max(1, int(lw)))
            r = max(1, int(lw))
            cands = []
            for i in idx:
                j = int(c0 + i)
                lo_j, hi_j = max(0, j - r), min(W, j + r + 1)
                seg = sums[lo_j:hi_j]
                cands.append((float(lo_j + peak_centre(seg, int(np.argmax(seg)))), float(window[i])))
            return cands, y0 + (h - 1) / 2, band
    return [], 0.0, 0


def bottom_scan(
    mask: np.ndarray,
    ax: float,
    ay: float,
    xs: np.ndarray,
    samples: int,
    scale: float = 1.0,
    prior_sigma: float = 0.0,
) -> tuple[float, float]:
    """Best bottom point among candidates xs (evenly spaced) for lines from (ax, ay): (x, sum).

    With ``prior_sigma`` the sums are weighted by a Gaussian in the bottom point's offset from
    the anchor (in widths W): the row under the camera projects nearly vertical while its
    neighbours slant, and a slanted neighbour through the same anchor is often as strong."""
    H = mask.shape[0]
    ends = np.stack([xs, np.full_like(xs, H - 1)], axis=1)
    sums = line_sums(mask, np.array([ax, ay], np.float32), ends, samples=samples, scale=scale)
    raw = sums
    if prior_sigma > 0:
        W = mask.shape[1]
        sums = sums * np.exp(-0.5 * ((xs - ax) / (prior_sigma * W)) ** 2)
    i = int(np.argmax(sums))
    step = float(xs[1] - xs[0]) if len(xs) > 1 else 0.0
    return float(xs[0] + peak_centre(sums, i) * step), float(raw[i])


PAPER_TSM = {
    "columns": (100, 350),  # anchor search columns at 512 px
    "threshold_px": 40,  # column sum in the band that accepts an anchor
    "fallback_x": 277,  # A when no band passes
    "half_base": 100,  # B, C = A -/+ this ...
    "clamp": (200, 450),  # ... clamped to this range of the bottom edge
    "binary": 200,  # mask threshold (of 255)
}


def triangle_scan_paper(mask: np.ndarray | PreparedMask, cfg: TsmConfig | None = None) -> RowLine:
    """The published TSM, vectorised: parameters of the authors' script at 512 px, scaled to
    the mask's size. Integer pixel searches (first maximum wins), as the script does."""
    cfg = cfg or TsmConfig.paper()
    m, scale = prepare_mask(mask)
    H, W = m.shape
    if H < 4 or W < 4:
        return RowLine(False, width=W, height=H)
    binary = ((m.astype(np.float32) * scale) >= PAPER_TSM["binary"] / 255).astype(np.float32)
    sx, sy = W / 512, H / 512
    h = max(1, int(round(cfg.band_fraction * H)))
    c0, c1 = int(round(PAPER_TSM["columns"][0] * sx)), int(round(PAPER_TSM["columns"][1] * sx)) + 1
    ax, ay, band, support = PAPER_TSM["fallback_x"] * sx, 0.0, -1, 0.0
    for k in range(cfg.max_band_shifts + 1):
        y0 = k * h
        if y0 + h > H:
            break
        sums = binary[y0 : y0 + h, c0:c1].sum(axis=0)
        j = int(np.argmax(sums))
        if sums[j] >= PAPER_TSM["threshold_px"] * sy:
            ax, ay, band, support = float(c0 + j), float(y0), k, float(sums[j]) / h
            break
    lo, hi = (v * sx for v in PAPER_TSM["clamp"])
    b = min(max(ax - PAPER_TSM["half_base"] * sx, lo), hi)
    c = min(max(ax + PAPER_TSM["half_base"] * sx, lo), hi)
    xs = np.arange(np.ceil(b), np.floor(c) + 1, dtype=np.float32)
    if xs.size == 0:
        return RowLine(False, width=W, height=H)
    ends = np.stack([xs, np.full_like(xs, H - 1)], axis=1)
    n = int(H - ay) + 1  # one sample per image row, like a drawn pixel line
    s = line_sums(binary, np.array([ax, ay], np.float32), ends, samples=n)
    i = int(np.argmax(s))
    bx = float(xs[i])
    length = max(1.0, math.hypot(bx - ax, H - 1 - ay))
    fill = float(s[i]) / length
    if s[i] <= 0:
        return RowLine(False, width=W, height=H, support=support, fill=fill)
    top_x = ax + (bx - ax) * (0 - ay) / (H - 1 - ay) if H - 1 > ay else ax
    return RowLine(True, float(top_x), bx, float(ax), float(ay), W, H, support, fill, max(0, band))


def triangle_scan(mask: np.ndarray | PreparedMask, cfg: TsmConfig = TsmConfig()) -> RowLine:
    """Central crop row of a skeleton mask (bool, uint8 or float in [0,1]); never raises on content."""
    if cfg.method == "paper":
        return triangle_scan_paper(mask, cfg)
    m, scale = prepare_mask(mask)
    H, W = m.shape
    if H < 4 or W < 4:
        return RowLine(False, width=W, height=H)
    # the coarse stage (anchors, then every (anchor, bottom point) pair) runs on a mask of at
    # most coarse_size pixels a side; the fine stages below run on the full mask
    f = max(1, -(-max(H, W) // cfg.coarse_size))
    c = m if f == 1 else cv2.resize(m, (max(4, W // f), max(4, H // f)), interpolation=cv2.INTER_AREA)
    ch, cw = c.shape
    cands, cay, band = anchor_candidates(c, cfg, scale, cfg.anchor_candidates)
    if not cands:
        return RowLine(False, width=W, height=H)
    axs = np.array([a for a, _ in cands], np.float32)
    span = np.linspace(-cfg.bottom_range * cw, cfg.bottom_range * cw, cfg.coarse_candidates, dtype=np.float32)
    starts = np.repeat(np.stack([axs, np.full_like(axs, cay)], axis=1), len(span), axis=0)
    ends = np.stack([(axs[:, None] + span[None, :]).ravel(), np.full(axs.size * span.size, ch - 1, np.float32)], axis=1)
    sums = line_sums(c, starts, ends, samples=min(cfg.coarse_samples, int(ch - cay)), scale=scale).reshape(len(axs), len(span))
    fill = sums / np.hypot(span, ch - 1 - cay)[None, :] if cfg.centre_prior > 0 else None
    if cfg.vertical_prior > 0:
        sums = sums * np.exp(-0.5 * (span / (cfg.vertical_prior * cw)) ** 2)[None, :]
    if fill is not None:
        # the camera looks along its own row: of the lines about as full as the one the vertical
        # prior chose (a row, not pieces of two joined up), prefer the one ending under the camera
        best = fill.flat[int(np.argmax(sums))]
        rows = fill >= max(cfg.min_line_fill, cfg.centre_prior_fill * best)
        bottoms = axs[:, None] + span[None, :]
        sums = np.where(rows, sums * np.exp(-0.5 * ((bottoms - (cw - 1) / 2) / (cfg.centre_prior * cw)) ** 2), 0.0)
    k, i = np.unravel_index(int(np.argmax(sums)), sums.shape)
    support = cands[k][1]
    sx, sy = W / cw, H / ch
    ax = (float(axs[k]) + 0.5) * sx - 0.5
    ay = (cay + 0.5) * sy - 0.5
    step = float(span[1] - span[0]) * sx
    bx = (float(axs[k] + span[0]) + peak_centre(sums[k], int(i)) * float(span[1] - span[0]) + 0.5) * sx - 0.5
    n_rows = int(H - 1 - ay) + 1
    fs = max(0.5, W / 512)  # fine step: half a pixel up to 256 px wide masks, coarser above
    n_fine = min(2 * cfg.coarse_samples, n_rows)
    lw = max(1.0, cfg.line_width * W)
    if step > fs:
        fine = np.arange(bx - 1.5 * step, bx + 1.5 * step + fs / 2, fs, dtype=np.float32)
        bx, total = bottom_scan(m, ax, ay, fine, n_fine, scale, cfg.vertical_prior)
    else:
        total = float(line_sums(m, np.array([ax, ay]), np.array([bx, H - 1.0]), samples=n_fine, scale=scale)[0])
    for _ in range(cfg.refine_passes):  # A with P_r fixed, then P_r with A fixed
        reach = cfg.refine_reach * lw
        tops = np.arange(ax - reach, ax + reach + fs / 2, fs, dtype=np.float32)
        s_top = line_sums(
            m, np.array([bx, H - 1.0], np.float32), np.stack([tops, np.full_like(tops, ay)], axis=1), samples=n_fine, scale=scale
        )
        ax = float(tops[0] + peak_centre(s_top, int(np.argmax(s_top))) * fs)
        fine = np.arange(bx - reach, bx + reach + fs / 2, fs, dtype=np.float32)
        bx, total = bottom_scan(m, ax, ay, fine, n_fine, scale, cfg.vertical_prior)
    length = max(1.0, math.hypot(bx - ax, H - 1 - ay))
    fill = total / length
    if fill < cfg.min_line_fill:
        return RowLine(False, width=W, height=H, support=support, fill=fill)
    top_x = ax + (bx - ax) * (0 - ay) / (H - 1 - ay) if H - 1 > ay else ax
    return RowLine(True, float(top_x), float(bx), float(ax), float(ay), W, H, support, fill, band)


class ComplementaryFilter:
    """Exponential smoothing of the row line across video frames (strength 0.95 keeps 95 %
    of the previous estimate), so one bad frame cannot jerk the steering."""

    def __init__(self, strength: float = 0.95) -> None:
        if not 0.0 <= strength < 1.0:
            raise ValueError("filter strength must be in [0, 1)")
        self.strength = strength
        self._state: tuple[float, float] | None = None

    def reset(self) -> None:
        self._state = None

    def __call__(self, line: RowLine) -> RowLine:
        if not line.found:
            return line
        if self._state is None:
            self._state = (line.top_x, line.bottom_x)
        else:
            a = self.strength
            self._state = (a * self._state[0] + (1 - a) * line.top_x, a * self._state[1] + (1 - a) * line.bottom_x)
        return replace(line, top_x=self._state[0], bottom_x=self._state[1])
