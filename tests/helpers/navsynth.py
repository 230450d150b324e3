"""Scripted perception for navigation tests: detections with a known row, EOR and O_F."""

from __future__ import annotations

import math

import numpy as np

from navigator.core.geometry import CameraIntrinsics, CameraMount
from navigator.perception.end_of_row import EndOfRow
from navigator.perception.orientation import TurnDecision
from navigator.perception.pipeline import Detection
from navigator.perception.triangle_scan import RowLine
from navigator.robot.protocols import CameraFrame
from navigator.robot.sim.render import default_intrinsics

W, H = 320, 240
K = default_intrinsics(W, H)
MOUNT = CameraMount()


def v_for_distance(d: float, k: CameraIntrinsics = K, mount: CameraMount = MOUNT) -> float | None:
    """Image row whose centre pixel sees the ground ``d`` metres ahead of the robot centre."""
    lo, hi = 0.0, k.height - 1.0
    if (g := mount.ground_point(k, (k.width - 1) / 2, hi)) is None or d < g[0]:
        return None
    for _ in range(60):
        mid = (lo + hi) / 2
        g = mount.ground_point(k, (k.width - 1) / 2, mid)
        if g is None or g[0] > d:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def detection(
    top_x: float = W / 2, bottom_x: float = W / 2, eor_y: float | None = None, turn: str = "none", found: bool = True
) -> Detection:
    line = RowLine(True, top_x, bottom_x, top_x, 0.0, W, H, 1.0, 1.0, 0) if found else RowLine(False, width=W, height=H)
    eor = EndOfRow(eor_y is not None, eor_y)
    o_f = {"left": 50.0, "right": 0.02}.get(turn, 1.0)
    return Detection(W, H, line, eor, TurnDecision(turn, o_f, 1.0, 1.0), 0.0, None, None)


_PICTURE = np.random.default_rng(7).integers(40, 200, (H, W, 3), dtype=np.uint8)  # a picture, not a black frame


def frame(index: int = 0, t: float = 0.0) -> CameraFrame:
    """A frame the navigator accepts as a picture (its sensor checks refuse black ones); what is
    in it is the scripted detector's business."""
    return CameraFrame(index, t, _PICTURE, np.full((H, W), 2.0, np.float32), K)


class NoSimilarity:
    def set_reference(self, rgb, eor_y=None) -> int:
        return 100

    def score(self, rgb):
        class S:
            score = 1.0

        return S()


def line_for_row(lateral: float, k: CameraIntrinsics = K, mount: CameraMount = MOUNT, angle: float = 0.0) -> tuple[float, float]:
    """(top_x, bottom_x) of the image line of a straight row ``lateral`` metres to the robot's
    left (negative: right) at its centre, turned ``angle`` rad left of the robot's heading (0:
    parallel), by inverting the ground projection at two image rows."""
    slope_ground = math.tan(angle)

    def u_for(v: float) -> float:
        lo, hi = -4.0 * k.width, 5.0 * k.width
        for _ in range(80):
            mid = (lo + hi) / 2
            g = mount.ground_point(k, mid, v)
            if g[1] > lateral + slope_ground * g[0]:  # further left than wanted: move right in the image
                lo = mid
            else:
                hi = mid
        return (lo + hi) / 2

    v1, v2 = 0.5 * (k.height - 1), float(k.height - 1)
    u1, u2 = u_for(v1), u_for(v2)
    slope = (u2 - u1) / (v2 - v1)
    return u1 - slope * v1, u2


def masked_detection(rows: list[float], tsm: float | None, turn: str = "none") -> Detection:
    """A detection whose mask shows straight rows at the given lateral offsets (m, left
    positive) and whose TSM line is the row at ``tsm`` (None: TSM found nothing). The mask is
    at the image's size, so image and mask pixels agree."""
    import cv2

    mask = np.zeros((H, W), np.uint8)
    for lateral in rows:
        top, bottom = line_for_row(lateral)
        cv2.line(mask, (round(top), 0), (round(bottom), H - 1), 255, 2)
    if tsm is None:
        line = RowLine(False, width=W, height=H)
    else:
        top, bottom = line_for_row(tsm)
        line = RowLine(True, top, bottom, top, 0.0, W, H, 1.0, 1.0, 0)
    o_f = {"left": 50.0, "right": 0.02}.get(turn, 1.0)
    return Detection(W, H, line, EndOfRow(False), TurnDecision(turn, o_f, 1.0, 1.0), 0.0, mask, line)
