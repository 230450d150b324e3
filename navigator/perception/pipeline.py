"""The perception pipeline of one frame: segmentation -> TSM -> EOR -> turning direction.

Pure function of the frame (plus the loaded network); results are in the input image's
pixels. Row following and row switching consume ``Detection`` and ask it further questions
about the same frame; the CLI writes it as CSV.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from navigator.perception.bend import BendConfig, RowBend, row_bend
from navigator.perception.end_of_row import EndOfRow, EorConfig, end_of_row, rows_beyond
from navigator.perception.linescan import PreparedMask
from navigator.perception.orientation import OrientationConfig, TurnDecision, turning_direction
from navigator.perception.reentry import ReentryPoint, reentry_point
from navigator.perception.spacing import lateral_histogram
from navigator.perception.tracking import scan_near
from navigator.perception.triangle_scan import RowLine, TsmConfig, triangle_scan


@dataclass(frozen=True)
class PerceptionConfig:
    tsm: TsmConfig = field(default_factory=TsmConfig)
    eor: EorConfig = field(default_factory=EorConfig)
    orientation: OrientationConfig = field(default_factory=OrientationConfig)


@dataclass(frozen=True)
class RowCandidate:
    """A row line found in a frame, in the image's pixels and in the mask's."""

    line: RowLine
    mask_line: RowLine


@dataclass(frozen=True, eq=False)
class Detection:
    """One frame's perception, in the input image's pixels, and the questions behaviour asks
    about the same frame (a row near a line, rows beyond an EOR, O_F around another row, the
    rows beside a row, the re-entry point). The mask is prepared for the scans once; every
    answer is computed when first asked and kept."""

    width: int
    height: int
    line: RowLine
    eor: EndOfRow
    turn: TurnDecision
    latency_ms: float
    mask: np.ndarray | None = None  # the mask the scans ran on (network output or given)
    mask_line: RowLine | None = None  # the line in the mask's pixels
    _answers: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def eor_y(self) -> float | None:
        return self.eor.y if self.eor.found else None

    # -- the mask and its pixels -------------------------------------------------------------
    @property
    def prepared(self) -> PreparedMask | None:
        if self.mask is None:
            return None
        return self._answer("prepared", lambda: PreparedMask.of(self.mask))

    @property
    def mask_size(self) -> tuple[int, int]:
        """(width, height) of the mask."""
        assert self.mask is not None
        h, w = self.mask.shape[:2]
        return w, h

    def to_mask(self, line: RowLine) -> RowLine:
        mw, mh = self.mask_size
        return line.scaled(mw / self.width, mh / self.height, mw, mh)

    def to_image(self, mask_line: RowLine) -> RowLine:
        mw, mh = self.mask_size
        return mask_line.scaled(self.width / mw, self.height / mh, self.width, self.height)

    def y_to_mask(self, y: float) -> float:
        return (y + 0.5) * self.mask_size[1] / self.height - 0.5

    def point_to_image(self, x: float, y: float) -> tuple[float, float]:
        mw, mh = self.mask_size
        return (x + 0.5) * self.width / mw - 0.5, (y + 0.5) * self.height / mh - 0.5

    def _answer(self, key, compute):
        if key not in self._answers:
            self._answers[key] = compute()
        return self._answers[key]

    # -- questions ------------------------------------------------------------------------------
    def row_near(self, mask_top_x: float, mask_bottom_x: float) -> RowCandidate | None:
        """The strongest row near a line given in the mask's pixels."""
        if self.mask is None:
            return None

        def scan() -> RowCandidate | None:
            ml = scan_near(self.prepared, mask_top_x, mask_bottom_x)
            return RowCandidate(self.to_image(ml), ml) if ml.found else None

        return self._answer(("near", mask_top_x, mask_bottom_x), scan)

    def eor_of(self, mask_line: RowLine) -> float | None:
        """The EOR line (image pixels) of a row other than TSM's, given in the mask's pixels."""

        def find() -> float | None:
            eor = end_of_row(self.prepared, mask_line)
            return eor.scaled(self.height / self.mask_size[1]).y if eor.found else None

        return self._answer(("eor", mask_line), find)

    def rows_beyond(self, eor_y: float) -> tuple[float, float]:
        """Row-pixel density beyond an EOR line (image pixels) and just below it."""
        return self._answer(("beyond", eor_y), lambda: rows_beyond(self.prepared, self.y_to_mask(eor_y)))

    def turn_around(self, mask_line: RowLine, cfg: OrientationConfig, rgb: np.ndarray | None) -> TurnDecision:
        """O_F around a row other than the one TSM chose."""
        return self._answer(("turn", mask_line, cfg), lambda: turning_direction(self.prepared, mask_line, cfg, rgb))

    def lateral_histogram(self, mask_line: RowLine, k, mount) -> np.ndarray | None:
        """The rows beside ``mask_line`` by their ground distance across it (``k``: the camera's intrinsics)."""
        mw, mh = self.mask_size
        return self._answer(("beside", mask_line), lambda: lateral_histogram(self.prepared, k.scaled(mw, mh), mount, mask_line))

    def bend(self, mask_line: RowLine, k, mount, cfg: BendConfig) -> RowBend | None:
        """The bend of the row on ``mask_line`` on the ground (``k``: the camera's intrinsics)."""
        mw, mh = self.mask_size
        return self._answer(("bend", mask_line, cfg), lambda: row_bend(self.prepared, k.scaled(mw, mh), mount, mask_line, cfg))

    def reentry(self, mask_line: RowLine, eor_y: float, side: str, depth, intrinsics) -> ReentryPoint:
        """The next row's re-entry point R beyond an EOR line (image pixels), in the mask's pixels."""
        key = ("reentry", mask_line, eor_y, side)
        return self._answer(key, lambda: reentry_point(self.prepared, mask_line, self.y_to_mask(eor_y), side, depth, intrinsics))

    def support(self, mask_line: RowLine, start: float = 0.35, halfwidth: int = 2, level: float = 0.5) -> float | None:
        """The row's support in the mask: the share of the line's image rows, from ``start`` of the
        height down, on which the mask shows the row within ``halfwidth`` pixels of it."""
        if self.mask is None or not mask_line.found:
            return None

        def share() -> float:
            m = self.mask
            h, w = m.shape[:2]
            ys = np.arange(int(start * h), h)
            xs = np.rint(mask_line.top_x + (mask_line.bottom_x - mask_line.top_x) * ys / max(h - 1, 1)).astype(int)
            cols = np.clip(xs[:, None] + np.arange(-halfwidth, halfwidth + 1)[None, :], 0, w - 1)
            vals = m[ys[:, None], cols].max(axis=1).astype(np.float32)
            if m.dtype == np.uint8:
                vals /= 255.0
            inside = (xs >= 0) & (xs < w)
            return float(np.mean(vals[inside] >= level)) if inside.any() else 0.0

        return self._answer(("support", mask_line), share)

    def csv_row(self, image: str) -> dict[str, str]:
        def f(v: float | None, nd: int = 2) -> str:
            return "" if v is None or not math.isfinite(v) else f"{v:.{nd}f}"

        ln = self.line
        return {
            "image": image,
            "top_x": f(ln.top_x) if ln.found else "",
            "bottom_x": f(ln.bottom_x) if ln.found else "",
            "angle_deg": f(ln.angle_deg, 3) if ln.found else "",
            "offset_px": f(ln.offset_px) if ln.found else "",
            "turn": self.turn.turn,
            "eor_y": f(self.eor_y, 1),
            "latency_ms": f(self.latency_ms, 2),
        }


CSV_COLUMNS = ["image", "top_x", "bottom_x", "angle_deg", "offset_px", "turn", "eor_y", "latency_ms"]


def analyse_mask(
    mask: np.ndarray,
    width: int | None = None,
    height: int | None = None,
    cfg: PerceptionConfig = PerceptionConfig(),
    rgb: np.ndarray | None = None,
    started: float | None = None,
) -> Detection:
    """Scans of a skeleton mask; results scaled to a width x height image (default: the mask's).
    With the RGB frame, the turning direction also checks for a verge beyond the outermost row."""
    t0 = time.perf_counter() if started is None else started
    h, w = mask.shape[:2]
    W, H = width or w, height or h
    prepared = PreparedMask.of(mask)
    line = triangle_scan(prepared, cfg.tsm)
    eor = end_of_row(prepared, line, cfg.eor) if line.found else EndOfRow(False)
    turn = turning_direction(prepared, line, cfg.orientation, rgb)
    sx, sy = W / w, H / h
    out_line = line.scaled(sx, sy, W, H) if (W, H) != (w, h) else line
    return Detection(W, H, out_line, eor.scaled(sy), turn, (time.perf_counter() - t0) * 1000, mask, line, {"prepared": prepared})


class Detector:
    """RGB frame -> Detection, with the skeleton U-Net loaded once."""

    def __init__(self, cfg: PerceptionConfig = PerceptionConfig(), weights=None, threads: int | None = None) -> None:
        from navigator.perception.segment import RowSegmenter

        self.cfg = cfg
        self.segmenter = RowSegmenter(weights, threads=threads)

    def __call__(self, rgb: np.ndarray) -> Detection:
        t0 = time.perf_counter()
        skel = self.segmenter(rgb)
        return analyse_mask(skel.prob, rgb.shape[1], rgb.shape[0], self.cfg, rgb, started=t0)
