"""Initial turning direction and last-row signal from the asymmetry of rows beside the
central one (paper eq. 3-4): O_F = peak sweep sum left / peak sweep sum right.

Next to the left field edge there are rows only to the right, so 1/O_F is large and the
robot must turn right; O_F > threshold means turn left; otherwise it is a middle row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.perception.linescan import prepare_mask
from navigator.perception.sweeps import side_sweep
from navigator.perception.triangle_scan import RowLine


@dataclass(frozen=True)
class OrientationConfig:
    threshold: float = 6.0  # paper's empirical O_F threshold
    exclusion_deg: float = 8.0  # rays this close to the central row belong to it
    min_peak: float = 0.05  # the stronger side's peak must reach this fraction of H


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


def turning_direction(mask: np.ndarray, line: RowLine, cfg: OrientationConfig = OrientationConfig()) -> TurnDecision:
    if not line.found:
        return TurnDecision("none", math.nan, 0.0, 0.0)
    m, scale = prepare_mask(mask)
    H = m.shape[0]
    peaks = []
    for side in ("left", "right"):
        _, sums = side_sweep(m, line, side, cfg.exclusion_deg, scale)
        peaks.append(float(sums.max()) if sums.size else 0.0)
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
    return TurnDecision(turn, o_f, left, right)


def is_last_row(decision: TurnDecision, next_turn: str) -> bool:
    """The field ends on the side the robot would turn to next: no row to switch to."""
    return decision.edge_side is not None and decision.edge_side == next_turn
