"""What lies on the ground of a rendered frame besides the soil: tramlines' tyre tracks along unsown
rows, weeds, and the light of the field's illumination (with shadows)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from navigator.robot.protocols import Pose2D
from navigator.robot.sim.surfaces import TYRE_HALF_WIDTH, remap_flat, wrap_texels

if TYPE_CHECKING:
    from navigator.robot.sim.render import FieldRenderer


def draw_unsown_tracks(rd: FieldRenderer, col: np.ndarray, u: np.ndarray, gx: np.ndarray, grass: np.ndarray) -> None:
    """A tramline: the sprayer's tyre runs along each unsown row, a band of compacted,
    darker soil with a faint tread across it."""
    f, sp = rd.field, rd.field.config.row_spacing
    i_row = np.clip(np.rint(u / sp), 0, f.rows - 1).astype(np.int64)
    e = u - i_row * sp - f.row_offset[i_row]
    on = ~f.sown[i_row] & (np.abs(e) < TYRE_HALF_WIDTH) & ~grass
    if not on.any():
        return
    tread = np.float32(0.9) + np.float32(0.1) * np.cos(gx[on] * np.float32(2 * np.pi / 0.09)).astype(np.float32)
    shade = (col[on].astype(np.float32) * 0.6 + np.array([20, 16, 13], np.float32)) * tread[:, None]
    col[on] = np.clip(shade, 0, 255).astype(np.uint8)


def draw_weeds(rd: FieldRenderer, rgb_flat, gidx, gx, gy, grass) -> None:
    f = rd.field
    inv = np.float32(10.0)  # 10 cm cells
    ix = np.floor(gx * inv).astype(np.int32)
    iy = np.floor(gy * inv).astype(np.int32)
    h = (ix * np.int32(73856093)) ^ (iy * np.int32(19349663)) ^ np.int32(f.seed * 83492791 & 0x7FFFFFFF)
    h = (h.astype(np.uint32) * np.uint32(2654435761)).astype(np.uint32)
    if f.weed_patches:  # a dense patch (a disturbance) over the field's own density
        density = np.full(len(gx), f.weed_density, np.float32)
        for x0, x1, dense in f.weed_patches:
            density[(gx >= x0) & (gx <= x1)] = max(dense, f.weed_density)
        has = (h & np.uint32(0xFFFF)).astype(np.float32) < density * np.float32(65536)
    else:
        has = (h & np.uint32(0xFFFF)) < np.uint32(int(f.weed_density * 65536))
    has &= ~grass
    sel = np.flatnonzero(has)
    if sel.size == 0:
        return
    hh = h[sel]
    k = np.float32(0.6 / 255 / 10)
    cx = (ix[sel] + np.float32(0.2)) * np.float32(0.1) + ((hh >> 16) & 0xFF).astype(np.float32) * k
    cy = (iy[sel] + np.float32(0.2)) * np.float32(0.1) + ((hh >> 24) & 0xFF).astype(np.float32) * k
    r = np.float32(0.012) + ((hh >> 8) & 0xFF).astype(np.float32) * np.float32(0.028 / 255)
    dx, dy = gx[sel] - cx, gy[sel] - cy
    d2 = dx * dx + dy * dy
    hit = np.flatnonzero(d2 < r * r)
    if hit.size == 0:
        return
    rel = np.sqrt(d2[hit]) / r[hit]
    shade = (np.float32(1.1) - np.float32(0.35) * rel)[:, None]
    if rd._sprites is not None:  # the real look: the leaves of the grass texture
        g = sel[hit]
        col = remap_flat(rd._grass, wrap_texels(gx[g] * np.float32(1.7)), wrap_texels(-gy[g] * np.float32(1.7))) * shade
    else:
        col = np.array([0.35, 0.50, 0.15], np.float32) * np.float32(255) * shade
    rgb_flat[gidx[sel[hit]]] = np.clip(col, 0, 255).astype(np.uint8)


def light(rd: FieldRenderer, rgb: np.ndarray, pose: Pose2D, gidx, gx) -> np.ndarray:
    ill = rd.field.config.illumination
    s = ill.strength
    if ill.kind == "sunny":
        gain, tint, contrast = 1.1 + 0.25 * s, np.array([1.05, 1.0, 0.92]), 1.1 + 0.3 * s
    elif ill.kind == "cloudy":
        gain, tint, contrast = 0.95 - 0.15 * s, np.array([0.95, 0.98, 1.05]), 0.8 - 0.15 * s
    else:
        gain, tint, contrast = 1.15, np.array([1.05, 1.0, 0.92]), 1.2
    levels = np.arange(256)[:, None] / 255.0
    lut = np.clip(((levels * tint - 0.4) * contrast + 0.4) * gain, 0, 1) * 255
    out = cv2.LUT(rgb, lut.astype(np.uint8).reshape(256, 1, 3))
    if ill.kind == "shadows":
        shade = np.zeros(rgb.shape[0] * rgb.shape[1], np.float32)
        # world-fixed bands (tree shadows across the rows) and the robot's own front shadow
        bands = 0.5 + 0.5 * np.sin(gx * np.float32(2 * np.pi / (3.0 + 2 * s)) + np.float32(rd.field.seed))
        shade[gidx] = np.clip((bands - 0.55) * 4, 0, 1)
        shade = np.maximum(shade.reshape(rgb.shape[:2]), rd._robot_shadow)
        shade[rd.sky] = 0
        factor = ((1 - (0.35 + 0.3 * s) * shade) * 255).astype(np.uint8)
        out = cv2.multiply(out, cv2.merge([factor, factor, factor]), scale=1 / 255)
    return out
