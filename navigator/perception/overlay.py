"""A picture of what perception saw: skeleton mask tinted over the frame, the central row
(TSM line, anchor), the EOR line and the turning decision."""

from __future__ import annotations

import cv2
import numpy as np

from navigator.perception.pipeline import Detection


def draw_detection(rgb: np.ndarray, det: Detection) -> np.ndarray:
    """RGB uint8 image of the same size as the frame."""
    out = rgb.copy() if rgb.ndim == 3 else cv2.cvtColor(rgb, cv2.COLOR_GRAY2RGB)
    H, W = out.shape[:2]
    if det.mask is not None:
        m = cv2.resize(det.mask.astype(np.float32) / (255.0 if det.mask.dtype == np.uint8 else 1.0), (W, H))
        tint = np.array([255, 0, 255], np.float32)
        out = (out * (1 - 0.45 * m[..., None]) + tint * 0.45 * m[..., None]).astype(np.uint8)
    t = max(2, W // 240)
    ln = det.line
    if ln.found:
        p0 = (int(round(ln.top_x * 16)), 0)
        p1 = (int(round(ln.bottom_x * 16)), int(round((H - 1) * 16)))
        cv2.line(out, p0, p1, (255, 40, 40), t, cv2.LINE_AA, shift=4)
        cv2.circle(out, (int(round(ln.anchor_x)), int(round(ln.anchor_y))), 3 * t, (255, 220, 0), -1, cv2.LINE_AA)
    if det.eor_y is not None:
        cv2.line(out, (0, int(round(det.eor_y))), (W - 1, int(round(det.eor_y))), (40, 255, 40), t, cv2.LINE_AA)
    label = f"angle {ln.angle_deg:+.1f} deg   offset {ln.offset_px:+.0f} px   turn {det.turn.turn}" if ln.found else "no row"
    draw_caption(out, label)
    return out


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
