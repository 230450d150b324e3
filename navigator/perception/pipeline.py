"""The perception pipeline of one frame: segmentation -> TSM -> EOR -> turning direction.

Pure function of the frame (plus the loaded network); results are in the input image's
pixels. Row following and row switching consume ``Detection``; the CLI writes it as CSV.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from navigator.perception.end_of_row import EndOfRow, EorConfig, end_of_row
from navigator.perception.orientation import OrientationConfig, TurnDecision, turning_direction
from navigator.perception.triangle_scan import RowLine, TsmConfig, triangle_scan


@dataclass(frozen=True)
class PerceptionConfig:
    tsm: TsmConfig = field(default_factory=TsmConfig)
    eor: EorConfig = field(default_factory=EorConfig)
    orientation: OrientationConfig = field(default_factory=OrientationConfig)


@dataclass(frozen=True)
class Detection:
    """One frame's perception, in the input image's pixels."""

    width: int
    height: int
    line: RowLine
    eor: EndOfRow
    turn: TurnDecision
    latency_ms: float
    mask: np.ndarray | None = None  # the mask the scans ran on (network output or given)
    mask_line: RowLine | None = None  # the line in the mask's pixels

    @property
    def eor_y(self) -> float | None:
        return self.eor.y if self.eor.found else None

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
) -> Detection:
    """Scans of a skeleton mask; results scaled to a width x height image (default: the mask's).
    With the RGB frame, the turning direction also checks for a verge beyond the outermost row."""
    t0 = time.perf_counter()
    h, w = mask.shape[:2]
    W, H = width or w, height or h
    line = triangle_scan(mask, cfg.tsm)
    eor = end_of_row(mask, line, cfg.eor) if line.found else EndOfRow(False)
    turn = turning_direction(mask, line, cfg.orientation, rgb)
    sx, sy = W / w, H / h
    out_line = line.scaled(sx, sy, W, H) if (W, H) != (w, h) else line
    return Detection(W, H, out_line, eor.scaled(sy), turn, (time.perf_counter() - t0) * 1000, mask, line)


class Detector:
    """RGB frame -> Detection, with the skeleton U-Net loaded once."""

    def __init__(self, cfg: PerceptionConfig = PerceptionConfig(), weights=None, threads: int | None = None) -> None:
        from navigator.perception.segment import RowSegmenter

        self.cfg = cfg
        self.segmenter = RowSegmenter(weights, threads=threads)

    def __call__(self, rgb: np.ndarray) -> Detection:
        t0 = time.perf_counter()
        skel = self.segmenter(rgb)
        det = analyse_mask(skel.prob, rgb.shape[1], rgb.shape[0], self.cfg, rgb)
        return Detection(det.width, det.height, det.line, det.eor, det.turn, (time.perf_counter() - t0) * 1000, det.mask, det.mask_line)
