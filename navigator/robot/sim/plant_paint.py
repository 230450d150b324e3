"""The crop plants of a rendered frame, ray-cast on the canopy plane: rosettes in the stylised look,
the texture bank's sprites in the real one."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from navigator.robot.protocols import Pose2D

if TYPE_CHECKING:
    from navigator.robot.sim.render import FieldRenderer


def draw_plants(rd: FieldRenderer, pose: Pose2D, rgb_flat, plant_mask, depth) -> None:
    f, cfg = rd.field, rd.field.config
    sp, ss = np.float32(cfg.row_spacing), np.float32(cfg.seed_spacing)
    idx = rd._canopy_px
    cx, cy = rd.world_points(pose, rd._c_xy)
    u = cy - f.curve(cx)
    i = np.rint(u * (1 / sp)).astype(np.int32)
    r_max = np.float32(f.plant_radius.max() * 1.05)
    inside = (i >= 0) & (i < f.rows) & (cx > -r_max) & (cx < np.float32(cfg.row_length) + r_max)
    np.clip(i, 0, f.rows - 1, out=i)
    e = u - i * sp
    if f.row_offset.any():
        e -= f.row_offset.astype(np.float32)[i]
    cand = inside & (np.abs(e) < r_max + np.float32(f.sown_off))
    sel = np.flatnonzero(cand)
    if sel.size == 0:
        return
    idx, cx, e, i_c = idx[sel], cx[sel], e[sel], i[sel]
    best = np.full(len(idx), np.inf, np.float32)
    best_rel = np.zeros(len(idx), np.float32)
    best_tone = np.zeros(len(idx), np.float32)
    slots = f.plant_x.shape[1]
    j_lo = np.floor(cx * (1 / ss)).astype(np.int32)
    flat_x, flat_dy = f.plant_x.ravel().astype(np.float32), f.plant_dy.ravel().astype(np.float32)
    flat_r = f.plant_radius.ravel().astype(np.float32)
    flat_present, flat_angle, flat_leaves = f.present.ravel(), f.plant_angle.ravel(), f.plant_leaves.ravel()
    base = i_c * slots
    if rd._sprites is not None:
        draw_plant_sprites(rd, rgb_flat, plant_mask, depth, idx, sel, cx, e, j_lo, base)
        return
    for dj in (0, 1):  # the two seed slots either side of the pixel
        kf = base + np.clip(j_lo + dj, 0, slots - 1)
        dx = cx - flat_x[kf]
        dy = e - flat_dy[kf]
        rho2 = dx * dx + dy * dy
        R = flat_r[kf]
        near = (rho2 < R * R) & flat_present[kf]
        n = np.flatnonzero(near)
        if n.size == 0:
            continue
        kn = kf[n]
        theta = np.arctan2(dy[n], dx[n]) - flat_angle[kn]
        shape = 0.35 + 0.65 * np.abs(np.cos(flat_leaves[kn] * 0.5 * theta)) ** 0.7
        rel = np.sqrt(rho2[n]) / (R[n] * shape)
        keep = (rel < 1.0) & (rel < best[n])
        n, rel, kn = n[keep], rel[keep], kn[keep]
        best[n] = rel
        best_rel[n] = rel
        best_tone[n] = (kn * 17 % 13) / 13.0
    hit = np.flatnonzero(np.isfinite(best))
    if hit.size == 0:
        return
    px = idx[hit]
    rel = best_rel[hit][:, None]
    tone = best_tone[hit][:, None]
    leaf = np.array([0.20, 0.48, 0.12], np.float32) * (0.8 + 0.35 * tone) * (0.7 + 0.45 * rel)
    vein = np.exp(-((rel - 0.5) ** 2) / 0.02) * 0.08
    rgb_flat[px] = (np.clip(leaf + vein, 0, 1) * 255).astype(np.uint8)
    plant_mask[px] = 255
    depth[px] = rd._c_depth_px[sel[hit]]


def draw_plant_sprites(rd: FieldRenderer, rgb_flat, plant_mask, depth, idx, sel, cx, e, j_lo, base) -> None:
    """The real look: each plant is one of the bank's plant sprites, turned by the plant's
    orientation and scaled to its canopy radius (the nearest plant's pixel on overlaps)."""
    f, sprites = rd.field, rd._sprites
    n_sprites, size = len(sprites), sprites.shape[1]
    slots = f.plant_x.shape[1]
    flat_x, flat_dy = f.plant_x.ravel().astype(np.float32), f.plant_dy.ravel().astype(np.float32)
    flat_r = f.plant_radius.ravel().astype(np.float32)
    flat_present, flat_angle = f.present.ravel(), f.plant_angle.ravel().astype(np.float32)
    best = np.full(len(idx), np.inf, np.float32)
    colour = np.zeros((len(idx), 3), np.uint8)
    half = np.float32((size - 1) / 2)
    for dj in (0, 1):
        kf = base + np.clip(j_lo + dj, 0, slots - 1)
        dx = cx - flat_x[kf]
        dy = e - flat_dy[kf]
        rho2 = dx * dx + dy * dy
        R = flat_r[kf]
        n = np.flatnonzero((rho2 < R * R) & flat_present[kf])
        if n.size == 0:
            continue
        kn = kf[n]
        c, s = np.cos(flat_angle[kn]), np.sin(flat_angle[kn])
        ux = (dx[n] * c + dy[n] * s) / R[n]
        uy = (dy[n] * c - dx[n] * s) / R[n]
        sx = np.clip(np.rint(ux * half + half), 0, size - 1).astype(np.int32)
        sy = np.clip(np.rint(uy * half + half), 0, size - 1).astype(np.int32)
        sid = (kn * 7919 + f.seed) % n_sprites
        texel = sprites[sid, sy, sx]
        rel = np.sqrt(rho2[n]) / R[n]
        keep = (texel[:, 3] > 127) & (rel < best[n])
        n = n[keep]
        best[n] = rel[keep]
        colour[n] = texel[keep, :3]
    hit = np.flatnonzero(np.isfinite(best))
    if hit.size == 0:
        return
    px = idx[hit]
    rgb_flat[px] = colour[hit]
    plant_mask[px] = 255
    depth[px] = rd._c_depth_px[sel[hit]]
