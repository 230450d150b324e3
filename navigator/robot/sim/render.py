"""RGB-D camera renderer for the procedural field, ray-cast and vectorised.

The ground is flat and the camera is rigid on the robot, so every pixel's ray hits the
ground (and the canopy plane at plant height) at a fixed point in the robot's frame:
those are computed once, and a frame costs one 2D rigid transform of them plus shading.
Plants are ray-cast on the canopy plane (so they show parallax against the soil), with
rosette-shaped canopies; the skeleton label is drawn on the ground centre line of each
planted row segment at a constant width in pixels, like the real dataset's labels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from navigator.core.geometry import CameraIntrinsics, CameraMount
from navigator.robot.protocols import Pose2D
from navigator.robot.sim.field import Field

TEXEL = 0.004  # m per soil texture pixel
TEX_SIZE = 1024
LOOKS = ("stylised", "real")  # cartoon plants on procedural soil, or real image patches (a texture bank)
TYRE_HALF_WIDTH = 0.19  # m: half a sprayer tyre's track along an unsown row (tramline)


def default_intrinsics(width: int = 640, height: int = 480) -> CameraIntrinsics:
    """RealSense D435i-like colour camera: about 69 x 42 degrees."""
    return CameraIntrinsics.from_fov(width, height, 69.0, 42.0)


@dataclass(frozen=True)
class RenderedFrame:
    rgb: np.ndarray  # (H,W,3) uint8
    depth: np.ndarray  # (H,W) float32 metres along the optical axis, NaN = no return
    skeleton: np.ndarray  # (H,W) uint8 0/255 crop-row centre lines
    plants: np.ndarray  # (H,W) uint8 0/255 crop plant pixels


def _fbm(rng: np.random.Generator, size: int, octaves: int = 5) -> np.ndarray:
    """Tileable fractal noise in [0,1] from upsampled random grids (wrap-around)."""
    out = np.zeros((size, size), np.float32)
    amp, total = 1.0, 0.0
    for o in range(octaves):
        n = 4 * 2**o
        g = rng.random((n, n)).astype(np.float32)
        g = np.tile(g, (3, 3))
        up = cv2.resize(g, (3 * size, 3 * size), interpolation=cv2.INTER_CUBIC)[size : 2 * size, size : 2 * size]
        out += amp * up
        total += amp
        amp *= 0.55
    out /= total
    return (out - out.min()) / max(1e-6, np.ptp(out))


def _soil_texture(rng: np.random.Generator) -> np.ndarray:
    """Soil with clods, stones and pebbles (float32 RGB 0..1)."""
    n = _fbm(rng, TEX_SIZE)
    fine = rng.random((TEX_SIZE, TEX_SIZE)).astype(np.float32)
    fine = cv2.GaussianBlur(fine, (0, 0), 1.0)
    base = np.array([0.40, 0.35, 0.32], np.float32)  # grey-brown soil
    tex = base * (0.65 + 0.55 * n[..., None]) * (0.85 + 0.3 * fine[..., None])
    stones = np.zeros((TEX_SIZE, TEX_SIZE), np.float32)
    for _ in range(2600):
        c = (int(rng.integers(0, TEX_SIZE)), int(rng.integers(0, TEX_SIZE)))
        big = rng.random() < 0.15
        ax = (int(rng.integers(2, 7 if big else 4)), int(rng.integers(1, 5 if big else 3)))
        cv2.ellipse(stones, c, ax, float(rng.uniform(0, 180)), 0, 360, float(rng.uniform(0.25, 0.8)), -1)
    stones = cv2.GaussianBlur(stones, (0, 0), 0.8)
    stone_col = np.array([0.62, 0.60, 0.58], np.float32)
    tex = tex * (1 - stones[..., None]) + stone_col * stones[..., None] * (0.8 + 0.3 * fine[..., None])
    return np.clip(tex, 0, 1)


def _grass_texture(rng: np.random.Generator) -> np.ndarray:
    n = _fbm(rng, TEX_SIZE, 6)
    blades = cv2.GaussianBlur(rng.random((TEX_SIZE, TEX_SIZE)).astype(np.float32), (0, 0), 0.7)
    base = np.array([0.22, 0.42, 0.16], np.float32)
    return np.clip(base * (0.6 + 0.5 * n[..., None]) * (0.75 + 0.5 * blades[..., None]), 0, 1)


def _wrap_texels(x: np.ndarray) -> np.ndarray:
    """World metres -> texture coordinates wrapped into [0, TEX_SIZE), via 1/16-texel fixed
    point (a bitwise and instead of a float modulo, which costs several times more)."""
    fixed = (x * np.float32(16 / TEXEL)).astype(np.int32) & (TEX_SIZE * 16 - 1)
    return fixed.astype(np.float32) * np.float32(1 / 16)


def _remap_flat(src: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear, wrapping lookups at N points (cv2.remap wants maps under 32767 a side)."""
    n = len(x)
    if n == 0:
        return np.zeros((0,) + src.shape[2:], src.dtype)
    cols = 1024
    rows = -(-n // cols)
    pad = rows * cols - n
    mx = np.pad(x, (0, pad)).reshape(rows, cols)
    my = np.pad(y, (0, pad)).reshape(rows, cols)
    out = cv2.remap(src, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    return out.reshape(rows * cols, -1)[:n]


def sky_image(k: CameraIntrinsics) -> np.ndarray:
    """The sky: a vertical gradient, blue at the top to haze at the horizon."""
    v = np.arange(k.height, dtype=np.float32)[:, None, None]
    top = np.array([0.45, 0.62, 0.86], np.float32)
    horizon = np.array([0.85, 0.88, 0.90], np.float32)
    w = np.clip(v / max(1.0, k.height * 0.25), 0, 1)
    return (np.broadcast_to(top * (1 - w) + horizon * w, (k.height, k.width, 3)) * 255).astype(np.uint8)


def robot_shadow_mask(gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """The robot's soft shadow on the ground ahead, over the image (robot-frame ground points)."""
    inside = (gx > 0.3) & (gx < 1.3 + 0.4 * np.abs(gy)) & (np.abs(gy) < 0.45)
    return cv2.GaussianBlur(inside.astype(np.float32), (0, 0), 4.0)


class FieldRenderer:
    """Renders frames of a field from robot poses; deterministic for (field seed, frame index)."""

    def __init__(
        self,
        field: Field,
        intrinsics: CameraIntrinsics | None = None,
        mount: CameraMount | None = None,
        look: str = "stylised",
        bank=None,
    ) -> None:
        if look not in LOOKS:
            raise ValueError(f"look must be one of {', '.join(LOOKS)}")
        self.field = field
        self.look = look
        self.k = intrinsics or default_intrinsics()
        self.mount = mount or CameraMount()
        k, m = self.k, self.mount
        rng = np.random.default_rng(field.seed + 7919)
        soil, grass = _soil_texture(rng), _grass_texture(rng)  # drawn in either look: the depth noise after them stays the same
        self._sprites = None
        if look == "real":
            from navigator.robot.sim.textures import fit_to_canopy, load_bank, quilt

            bank = bank or load_bank()
            quilt_rng = np.random.default_rng(field.seed + 104729)
            soil, grass = quilt(bank.soil, TEX_SIZE, quilt_rng), quilt(bank.grass, TEX_SIZE, quilt_rng)
            self._sprites = fit_to_canopy(bank.plants)
        # two texture levels (near, and blurred for far ground) as uint8 for cache-friendly lookups
        self._soil = (soil * 255).astype(np.uint8)
        self._soil_far = (cv2.GaussianBlur(soil, (0, 0), 3.0) * 255).astype(np.uint8)
        self._grass = (grass * 255).astype(np.uint8)
        self._grass_far = (cv2.GaussianBlur(grass, (0, 0), 3.0) * 255).astype(np.uint8)
        u, v = np.meshgrid(np.arange(k.width, dtype=np.float64), np.arange(k.height, dtype=np.float64))
        rx, ry = (u - k.cx) / k.fx, (v - k.cy) / k.fy
        p = math.radians(m.pitch_deg)
        # camera axes in the robot frame (x forward, y left, z up)
        z_c = np.array([math.cos(p), 0.0, -math.sin(p)])
        x_c = np.array([0.0, -1.0, 0.0])
        y_c = np.cross(z_c, x_c)
        self._cam_axes = np.stack([x_c, y_c, z_c], axis=1)  # columns: optical x, y, z in robot frame
        d = rx[..., None] * x_c + ry[..., None] * y_c + z_c  # optical z component = 1, so t = depth
        dz = d[..., 2]
        self.sky = dz > -1e-4
        dz_safe = np.where(self.sky, -1e-4, dz)
        t0 = m.height / -dz_safe
        self.sky |= t0 > 60.0
        self.ground_depth = np.where(self.sky, np.nan, t0).astype(np.float32)
        self._g_local = (m.forward + t0 * d[..., 0], m.lateral + t0 * d[..., 1])
        hp = field.config.plant_height + field.config.plant_height_var / 2
        self.canopy_height = hp
        t1 = (m.height - hp) / -dz_safe
        self._c_depth = t1.astype(np.float32)
        self._c_local = (m.forward + t1 * d[..., 0], m.lateral + t1 * d[..., 1])
        # only pixels that can see the canopy plane nearby are worth a plant test
        self._canopy_px = np.flatnonzero((~self.sky & (t1 < 20.0)).ravel())
        self._c_xy = tuple(a.ravel()[self._canopy_px].astype(np.float32) for a in self._c_local)
        self._c_depth_px = self._c_depth.ravel()[self._canopy_px]
        # ground pixels, far ones (blurred texture level) first. Without camera roll the horizon
        # is an image row, so in raster order they are one contiguous block of far rows
        # followed by near rows, and the frame is filled with slice copies, not scatters.
        ground = np.flatnonzero(~self.sky.ravel())
        far = t0.ravel()[ground] > 3.0
        self._ground_px = np.concatenate([ground[far], ground[~far]])
        self._n_far = int(far.sum())
        contiguous = bool(np.all(np.diff(self._ground_px) == 1)) if len(ground) > 1 else False
        self._ground_slice = slice(int(self._ground_px[0]), int(self._ground_px[-1]) + 1) if contiguous else None
        self._g_xy = tuple(a.ravel()[self._ground_px].astype(np.float32) for a in self._g_local)
        self._t0_g = t0.ravel()[self._ground_px].astype(np.float32)
        self._label_halfwidth = (3.0 * k.width / 512) * self._t0_g / k.fx  # 6 px at 512 px width, in metres
        self._sky_rgb = sky_image(k)
        self._depth_noise = [rng.standard_normal(self.ground_depth.shape).astype(np.float32) for _ in range(4)]
        self._robot_shadow = robot_shadow_mask(*self._g_local)

    # -- per frame -----------------------------------------------------------------------
    def _draw_unsown_tracks(self, col: np.ndarray, u: np.ndarray, gx: np.ndarray, grass: np.ndarray) -> None:
        """A tramline: the sprayer's tyre runs along each unsown row, a band of compacted,
        darker soil with a faint tread across it."""
        f, sp = self.field, self.field.config.row_spacing
        i_row = np.clip(np.rint(u / sp), 0, f.rows - 1).astype(np.int64)
        e = u - i_row * sp - f.row_offset[i_row]
        on = ~f.sown[i_row] & (np.abs(e) < TYRE_HALF_WIDTH) & ~grass
        if not on.any():
            return
        tread = np.float32(0.9) + np.float32(0.1) * np.cos(gx[on] * np.float32(2 * np.pi / 0.09)).astype(np.float32)
        shade = (col[on].astype(np.float32) * 0.6 + np.array([20, 16, 13], np.float32)) * tread[:, None]
        col[on] = np.clip(shade, 0, 255).astype(np.uint8)

    @staticmethod
    def world_points(pose: Pose2D, local: tuple[np.ndarray, np.ndarray]):
        """Robot-frame ground points -> world (float32)."""
        c, s = np.float32(math.cos(pose.yaw)), np.float32(math.sin(pose.yaw))
        lx, ly = local
        return lx * c - ly * s + np.float32(pose.x), lx * s + ly * c + np.float32(pose.y)

    def render(self, pose: Pose2D, frame_index: int = 0) -> RenderedFrame:
        f, cfg, k = self.field, self.field.config, self.k
        H, W = k.height, k.width
        n_px = H * W
        sp = cfg.row_spacing
        gidx = self._ground_px
        gx, gy = self.world_points(pose, self._g_xy)
        u = gy - f.curve(gx)
        # regions: grass verge beyond the outermost rows and beyond the headlands
        y_lo = f.row_y(0, 0.0) - f.curve(0.0) - cfg.verge - sp / 2
        y_hi = f.row_y(f.rows - 1, 0.0) - f.curve(0.0) + cfg.verge + sp / 2
        grass = (u < y_lo) | (u > y_hi) | (gx < -cfg.headland) | (gx > cfg.row_length + cfg.headland)
        tx, ty = _wrap_texels(gx), _wrap_texels(-gy)
        rgb_flat = self._sky_rgb.reshape(-1, 3).copy()
        col = rgb_flat[self._ground_slice] if self._ground_slice is not None else np.empty((len(gidx), 3), np.uint8)
        nf = self._n_far
        col[:nf] = _remap_flat(self._soil_far, tx[:nf], ty[:nf])
        col[nf:] = _remap_flat(self._soil, tx[nf:], ty[nf:])
        if grass.any():
            g = np.flatnonzero(grass)
            gf, gn = g[g < nf], g[g >= nf]
            col[gf] = _remap_flat(self._grass_far, tx[gf], ty[gf])
            col[gn] = _remap_flat(self._grass, tx[gn], ty[gn])
        # tyre tracks of tramlines: smooth, darker, compacted soil in the inter-rows
        if f.tramline_rows.size:
            kk = np.floor(u / sp).astype(np.int64)
            lut = np.zeros(f.rows + 2, bool)
            lut[np.clip(f.tramline_rows, 0, f.rows)] = True
            on = lut[np.clip(kk, 0, f.rows + 1)] & (np.abs(u - (kk + 0.5) * sp) < 0.12 + 0.08 * cfg.tramlines.strength)
            on &= ~grass
            col[on] = (col[on] * 0.55 + np.array([23, 19, 16], np.float32)).astype(np.uint8)
        if not f.sown.all():
            self._draw_unsown_tracks(col, u, gx, grass)
        if self._ground_slice is None:
            rgb_flat[gidx] = col
        # weeds: at most one per 10 cm cell, from a hash of the cell (deterministic, no storage)
        if f.weed_density > 0.005:
            self._draw_weeds(rgb_flat, gidx, gx, gy, grass)
        # crop plants on the canopy plane
        plant_mask = np.zeros(n_px, np.uint8)
        depth = self.ground_depth.copy().ravel()
        self._draw_plants(pose, rgb_flat, plant_mask, depth)
        # skeleton label on the ground centre lines of planted row segments
        skeleton = np.zeros(n_px, np.uint8)
        i_row = np.clip(np.rint(u / sp), 0, f.rows - 1).astype(np.int64)
        e = u - i_row * sp - f.row_offset[i_row]
        cell = np.rint(gx / f.cell).astype(np.int64)
        ok = (cell >= 0) & (cell < f.row_coverage.shape[1]) & (np.abs(e) < self._label_halfwidth)
        ok[ok] = f.row_coverage[i_row[ok], cell[ok]]
        skeleton[gidx[ok]] = 255
        rgb = self._light(rgb_flat.reshape(H, W, 3), pose, gidx, gx)
        # depth: noise growing with range, no return beyond 10 m, on the sky, and at a few plant edges
        z = depth.reshape(H, W)
        noise = self._depth_noise[frame_index % 4]
        shift = (frame_index * 7919 + f.seed) % (H * W)
        noise = np.roll(noise.ravel(), shift).reshape(H, W)
        z = z + noise * (np.float32(0.001) + np.float32(0.0025) * z * z)
        z[(z > 10.0) | ~np.isfinite(z)] = np.nan
        return RenderedFrame(rgb, z.astype(np.float32, copy=False), skeleton.reshape(H, W), plant_mask.reshape(H, W))

    @staticmethod
    def _sample(near: np.ndarray, far: np.ndarray, tx: np.ndarray, ty: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Texture lookup, blending to a blurred level with distance (a two-level mipmap)."""
        a = _remap_flat(near, tx.ravel(), ty.ravel())
        b = _remap_flat(far, tx.ravel(), ty.ravel())
        return a + (b - a) * w

    def _draw_weeds(self, rgb_flat, gidx, gx, gy, grass) -> None:
        f = self.field
        inv = np.float32(10.0)  # 10 cm cells
        ix = np.floor(gx * inv).astype(np.int32)
        iy = np.floor(gy * inv).astype(np.int32)
        h = (ix * np.int32(73856093)) ^ (iy * np.int32(19349663)) ^ np.int32(f.seed * 83492791 & 0x7FFFFFFF)
        h = (h.astype(np.uint32) * np.uint32(2654435761)).astype(np.uint32)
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
        if self._sprites is not None:  # the real look: the leaves of the grass texture
            g = sel[hit]
            col = _remap_flat(self._grass, _wrap_texels(gx[g] * np.float32(1.7)), _wrap_texels(-gy[g] * np.float32(1.7))) * shade
        else:
            col = np.array([0.35, 0.50, 0.15], np.float32) * np.float32(255) * shade
        rgb_flat[gidx[sel[hit]]] = np.clip(col, 0, 255).astype(np.uint8)

    def _draw_plants(self, pose: Pose2D, rgb_flat, plant_mask, depth) -> None:
        f, cfg = self.field, self.field.config
        sp, ss = np.float32(cfg.row_spacing), np.float32(cfg.seed_spacing)
        idx = self._canopy_px
        cx, cy = self.world_points(pose, self._c_xy)
        u = cy - f.curve(cx)
        i = np.rint(u * (1 / sp)).astype(np.int32)
        r_max = np.float32(f.plant_radius.max() * 1.05)
        inside = (i >= 0) & (i < f.rows) & (cx > -r_max) & (cx < np.float32(cfg.row_length) + r_max)
        np.clip(i, 0, f.rows - 1, out=i)
        e = u - i * sp
        if f.row_offset.any():
            e -= f.row_offset.astype(np.float32)[i]
        cand = inside & (np.abs(e) < r_max)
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
        if self._sprites is not None:
            self._draw_plant_sprites(rgb_flat, plant_mask, depth, idx, sel, cx, e, j_lo, base)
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
        depth[px] = self._c_depth_px[sel[hit]]

    def _draw_plant_sprites(self, rgb_flat, plant_mask, depth, idx, sel, cx, e, j_lo, base) -> None:
        """The real look: each plant is one of the bank's plant sprites, turned by the plant's
        orientation and scaled to its canopy radius (the nearest plant's pixel on overlaps)."""
        f, sprites = self.field, self._sprites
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
        depth[px] = self._c_depth_px[sel[hit]]

    def _light(self, rgb: np.ndarray, pose: Pose2D, gidx, gx) -> np.ndarray:
        ill = self.field.config.illumination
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
            bands = 0.5 + 0.5 * np.sin(gx * np.float32(2 * np.pi / (3.0 + 2 * s)) + np.float32(self.field.seed))
            shade[gidx] = np.clip((bands - 0.55) * 4, 0, 1)
            shade = np.maximum(shade.reshape(rgb.shape[:2]), self._robot_shadow)
            shade[self.sky] = 0
            factor = ((1 - (0.35 + 0.3 * s) * shade) * 255).astype(np.uint8)
            out = cv2.multiply(out, cv2.merge([factor, factor, factor]), scale=1 / 255)
        return out

    # -- ground truth ---------------------------------------------------------------------
    def to_camera(self, pose: Pose2D, world_xyz: np.ndarray) -> np.ndarray:
        """World points (N,3) -> camera optical frame (N,3)."""
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        d = world_xyz[:, :2] - np.array([pose.x, pose.y])
        lx = c * d[:, 0] + s * d[:, 1] - self.mount.forward
        ly = -s * d[:, 0] + c * d[:, 1] - self.mount.lateral
        lz = world_xyz[:, 2] - self.mount.height
        local = np.stack([lx, ly, lz], axis=1)
        return local @ self._cam_axes

    def project_world(self, pose: Pose2D, world_xyz: np.ndarray) -> np.ndarray:
        return self.k.project(self.to_camera(pose, world_xyz))

    def ground_truth(self, pose: Pose2D) -> tuple[float | None, float | None, float | None]:
        """(top_x, bottom_x, eor_y) of the central row in this camera's pixels (None = not visible)."""
        return central_row_truth(self, pose)


def central_row_truth(renderer: FieldRenderer, pose: Pose2D) -> tuple[float | None, float | None, float | None]:
    """(top_x, bottom_x, eor_y) of the central row in this camera's pixels (None = not visible)."""
    f, k = renderer.field, renderer.k
    i = int(f.nearest_row(pose.x, pose.y))
    x0, x1 = f.row_extent(i)
    forward = math.cos(pose.yaw) >= 0
    xs = np.arange(x0, x1 + 1e-6, 0.02)
    pts = np.stack([xs, f.row_y(i, xs), np.zeros_like(xs)], axis=1)
    cam = renderer.to_camera(pose, pts)
    uv = k.project(cam)
    vis = (cam[:, 2] > 0.05) & (uv[:, 1] >= 0) & (uv[:, 1] <= k.height - 1)
    if vis.sum() < 3 or np.ptp(uv[vis, 1]) < 0.1 * k.height:
        return None, None, None
    a, b = np.polyfit(uv[vis, 1], uv[vis, 0], 1)
    end = np.array([[x1 if forward else x0, float(f.row_y(i, x1 if forward else x0)), 0.0]])
    cam_end = renderer.to_camera(pose, end)
    eor = None
    if cam_end[0, 2] > 0.05:
        ue, ve = k.project(cam_end)[0]
        if 0 <= ve <= k.height - 1:
            eor = float(ve)
    return float(b), float(a * (k.height - 1) + b), eor
