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
from navigator.robot.sim.ground_paint import draw_unsown_tracks, draw_weeds, light
from navigator.robot.sim.plant_paint import draw_plants
from navigator.robot.sim.surfaces import TEX_SIZE, grass_texture, remap_flat, soil_texture, wrap_texels

LOOKS = ("stylised", "real")  # cartoon plants on procedural soil, or real image patches (a texture bank)


def default_intrinsics(width: int = 640, height: int = 480) -> CameraIntrinsics:
    """RealSense D435i-like colour camera: about 69 x 42 degrees."""
    return CameraIntrinsics.from_fov(width, height, 69.0, 42.0)


@dataclass(frozen=True)
class RenderedFrame:
    rgb: np.ndarray  # (H,W,3) uint8
    depth: np.ndarray  # (H,W) float32 metres along the optical axis, NaN = no return
    skeleton: np.ndarray  # (H,W) uint8 0/255 crop-row centre lines
    plants: np.ndarray  # (H,W) uint8 0/255 crop plant pixels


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
        soil, grass = soil_texture(rng), grass_texture(rng)  # drawn in either look: the depth noise after them stays the same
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
        tx, ty = wrap_texels(gx), wrap_texels(-gy)
        rgb_flat = self._sky_rgb.reshape(-1, 3).copy()
        col = rgb_flat[self._ground_slice] if self._ground_slice is not None else np.empty((len(gidx), 3), np.uint8)
        nf = self._n_far
        col[:nf] = remap_flat(self._soil_far, tx[:nf], ty[:nf])
        col[nf:] = remap_flat(self._soil, tx[nf:], ty[nf:])
        if grass.any():
            g = np.flatnonzero(grass)
            gf, gn = g[g < nf], g[g >= nf]
            col[gf] = remap_flat(self._grass_far, tx[gf], ty[gf])
            col[gn] = remap_flat(self._grass, tx[gn], ty[gn])
        # tyre tracks of tramlines: smooth, darker, compacted soil in the inter-rows
        if f.tramline_rows.size:
            kk = np.floor(u / sp).astype(np.int64)
            lut = np.zeros(f.rows + 2, bool)
            lut[np.clip(f.tramline_rows, 0, f.rows)] = True
            on = lut[np.clip(kk, 0, f.rows + 1)] & (np.abs(u - (kk + 0.5) * sp) < 0.12 + 0.08 * cfg.tramlines.strength)
            on &= ~grass
            col[on] = (col[on] * 0.55 + np.array([23, 19, 16], np.float32)).astype(np.uint8)
        if not f.sown.all():
            draw_unsown_tracks(self, col, u, gx, grass)
        if self._ground_slice is None:
            rgb_flat[gidx] = col
        # weeds: at most one per 10 cm cell, from a hash of the cell (deterministic, no storage)
        if f.weed_density > 0.005 or f.weed_patches:
            draw_weeds(self, rgb_flat, gidx, gx, gy, grass)
        # crop plants on the canopy plane
        plant_mask = np.zeros(n_px, np.uint8)
        depth = self.ground_depth.copy().ravel()
        draw_plants(self, pose, rgb_flat, plant_mask, depth)
        # skeleton label on the ground centre lines of planted row segments
        skeleton = np.zeros(n_px, np.uint8)
        i_row = np.clip(np.rint(u / sp), 0, f.rows - 1).astype(np.int64)
        e = u - i_row * sp - f.row_offset[i_row]
        cell = np.rint(gx / f.cell).astype(np.int64)
        ok = (cell >= 0) & (cell < f.row_coverage.shape[1]) & (np.abs(e) < self._label_halfwidth)
        ok[ok] = f.row_coverage[i_row[ok], cell[ok]]
        skeleton[gidx[ok]] = 255
        rgb = light(self, rgb_flat.reshape(H, W, 3), pose, gidx, gx)
        # depth: noise growing with range, no return beyond 10 m, on the sky, and at a few plant edges
        z = depth.reshape(H, W)
        noise = self._depth_noise[frame_index % 4]
        shift = (frame_index * 7919 + f.seed) % (H * W)
        noise = np.roll(noise.ravel(), shift).reshape(H, W)
        z = z + noise * (np.float32(0.001) + np.float32(0.0025) * z * z)
        z[(z > 10.0) | ~np.isfinite(z)] = np.nan
        return RenderedFrame(rgb, z.astype(np.float32, copy=False), skeleton.reshape(H, W), plant_mask.reshape(H, W))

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
