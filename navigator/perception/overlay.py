"""The one painter of what perception saw over a camera frame: the skeleton mask tinted over
it, the central row (line, anchor), the EOR line, the re-entry point R and a caption. It draws
`rownav detect --overlays` and the supervisor's camera stream alike."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from navigator.perception.pipeline import Detection

TINT = (255, 0, 255)  # mask
ROW = (255, 40, 40)  # row line
ANCHOR = (255, 220, 0)
EOR = (40, 255, 40)
REENTRY = (40, 120, 255)


@dataclass(frozen=True)
class Overlay:
    """What to draw, in the frame's pixels (None: not drawn)."""

    mask: np.ndarray | None = None  # any size: stretched over the frame
    row: tuple[float, float] | None = None  # the row line's x at the top and at the bottom row
    anchor: tuple[float, float] | None = None
    eor_y: float | None = None
    reentry: tuple[float, float] | None = None
    caption: str = ""
    centre_mark: bool = False  # a tick at the bottom centre: where the robot's centre line meets the image


def draw_overlay(rgb: np.ndarray, o: Overlay) -> np.ndarray:
    """RGB uint8 image of the same size as the frame."""
    out = rgb.copy() if rgb.ndim == 3 else cv2.cvtColor(rgb, cv2.COLOR_GRAY2RGB)
    H, W = out.shape[:2]
    if o.mask is not None:
        m = np.asarray(o.mask, np.float32)
        if o.mask.dtype == np.uint8 or m.max(initial=0) > 1.5:
            m = m / 255.0
        m = np.clip(cv2.resize(m, (W, H), interpolation=cv2.INTER_LINEAR), 0, 1)[..., None] * 0.45
        out = (out * (1 - m) + np.array(TINT, np.float32) * m).astype(np.uint8)
    t = max(2, W // 240)
    if o.row is not None:
        p0 = (int(round(o.row[0] * 16)), 0)
        p1 = (int(round(o.row[1] * 16)), int(round((H - 1) * 16)))
        cv2.line(out, p0, p1, ROW, t, cv2.LINE_AA, shift=4)
    if o.anchor is not None:
        cv2.circle(out, (int(round(o.anchor[0])), int(round(o.anchor[1]))), 3 * t, ANCHOR, -1, cv2.LINE_AA)
    if o.eor_y is not None:
        cv2.line(out, (0, int(round(o.eor_y))), (W - 1, int(round(o.eor_y))), EOR, t, cv2.LINE_AA)
    if o.reentry is not None:
        cv2.circle(out, (int(round(o.reentry[0])), int(round(o.reentry[1]))), 4 * t, REENTRY, t, cv2.LINE_AA)
    if o.centre_mark:
        cv2.line(out, (W // 2, H - 12), (W // 2, H - 1), (255, 255, 255), 1)
    if o.caption:
        draw_caption(out, o.caption)
    return out


def draw_detection(rgb: np.ndarray, det: Detection) -> np.ndarray:
    """A detection as `rownav detect --overlays` writes it."""
    ln = det.line
    label = f"angle {ln.angle_deg:+.1f} deg   offset {ln.offset_px:+.0f} px   turn {det.turn.turn}" if ln.found else "no row"
    return draw_overlay(
        rgb,
        Overlay(
            mask=det.mask,
            row=(ln.top_x, ln.bottom_x) if ln.found else None,
            anchor=(ln.anchor_x, ln.anchor_y) if ln.found else None,
            eor_y=det.eor_y,
            caption=label,
        ),
    )


def draw_caption(img: np.ndarray, text: str) -> None:
    """Text on a dark translucent box at the top left: one stroke width for the glyphs (Hershey
    letter spacing grows with thickness, so an outline drawn thicker than the text garbles it),
    legible on sky and on soil alike."""
    H, W = img.shape[:2]
    scale = max(0.45, W / 900)
    thick = max(1, int(round(scale * 1.6)))
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thick)
    pad = max(4, int(6 * scale))
    x0, y0 = 6, 6
    x1, y1 = min(W - 1, x0 + tw + 2 * pad), min(H - 1, y0 + th + base + 2 * pad)
    box = img[y0:y1, x0:x1]
    box[:] = (box.astype(np.float32) * 0.35).astype(np.uint8)
    cv2.putText(img, text, (x0 + pad, y0 + pad + th), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), thick, cv2.LINE_AA)
