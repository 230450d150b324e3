"""Crop plants off the row line, remembered on the ground: the wheels' tracks checked against
plants the camera saw, not only against the row line.

The camera's view begins about 1.2 m ahead of the robot's centre, so a plant that the wheels
will reach is out of view for the last 4 s before they do. A plant sown off its row (a kinked
stretch of sowing) is a crop plant the row line does not pass through: the row-line checks of
``navigator.behaviour.deviation`` cannot see it. So each frame's vegetation (excess green) is
cut into blobs, each placed on the ground (camera geometry) and kept in the odometry frame
while the robot drives over it. A blob counts as a crop plant when it is about as large on the
ground as the plants on the followed row line, measured in the same frames: the rule follows
the crop's growth, and small weeds between the rows do not pass it. Where the followed line
is not known this frame, nothing is added.

The same blobs (all of them whole in the image, row line or not) measure how the ground moves
under the camera (``GroundMotion``): plants move towards the robot by what it really drove,
whatever the wheels count, so a wheel slip that the IMU cannot see (driving straight) shows as
the ground passing slower than odometry says, and a sideslip as the plants sliding across. Pure NumPy/OpenCV; no simulator truth.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from navigator.core.geometry import CameraIntrinsics, CameraMount


@dataclass(frozen=True)
class PlantMapConfig:
    exg_min: int = 40  # 2G - R - B above this: vegetation (0-255 image)
    work_width: int = 160  # the frame is cut into blobs at this width
    min_px: int = 4  # blobs smaller than this (pixels at work width) are noise
    range_m: float = 2.6  # blobs placed up to this far ahead (farther ones are too few pixels to measure)
    on_line_m: float = 0.05  # a blob this close to the followed row line is one of its plants (the size reference)
    crop_share: float = 0.6  # a blob off the line at least this share of the row's median plant area: a crop plant
    canopy_share: float = 6.0  # and at most this many times it (larger: grass, a verge, canopy grown together)
    reference_kept: int = 60  # the row's plants the median area is taken over
    behind_m: float = 0.5  # plants are forgotten this far behind the robot's centre (past its rear wheels)
    merge_m: float = 0.04  # sightings within this of each other are one plant
    sightings: int = 2  # a plant seen in this many frames is believed
    motion_window_s: float = 1.0  # the ground's motion is summed over this long
    motion_max_step_m: float = 0.08  # a plant moving more than this between frames is another plant


@dataclass
class _Plant:
    x: float  # odometry frame
    y: float
    seen: int


def vegetation_blobs(rgb: np.ndarray, k: CameraIntrinsics, mount: CameraMount, c: PlantMapConfig) -> np.ndarray:
    """(N, 4): each vegetation blob's ground point (forward, left m, robot frame), its area on the
    ground (m²) and whether it lies whole in the image (1.0; 0.0 where cut by the image's edge),
    for blobs within range."""
    h, w = rgb.shape[:2]
    small = cv2.resize(rgb, (c.work_width, max(1, round(h * c.work_width / w))), interpolation=cv2.INTER_AREA)
    r, g, b = (small[..., i].astype(np.int16) for i in range(3))
    veg = ((2 * g - r - b) > c.exg_min).astype(np.uint8)
    _, _, stats, centroids = cv2.connectedComponentsWithStats(veg, connectivity=8)
    keep = np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] >= c.min_px) + 1
    if keep.size == 0:
        return np.zeros((0, 4))
    ks = k.scaled(small.shape[1], small.shape[0])
    u, v = centroids[keep, 0], centroids[keep, 1]
    # the ground under a pixel, and a pixel's footprint there (the ground's Jacobian by finite differences)
    g0 = mount.ground_points(ks, u, v)
    gu = mount.ground_points(ks, u + 1.0, v)
    gv = mount.ground_points(ks, u, v + 1.0)
    footprint = np.abs((gu[:, 0] - g0[:, 0]) * (gv[:, 1] - g0[:, 1]) - (gu[:, 1] - g0[:, 1]) * (gv[:, 0] - g0[:, 0]))
    area = stats[keep, cv2.CC_STAT_AREA] * footprint
    st = stats[keep]
    whole = (st[:, cv2.CC_STAT_LEFT] > 0) & (st[:, cv2.CC_STAT_TOP] > 0)
    whole &= st[:, cv2.CC_STAT_LEFT] + st[:, cv2.CC_STAT_WIDTH] < small.shape[1]
    whole &= st[:, cv2.CC_STAT_TOP] + st[:, cv2.CC_STAT_HEIGHT] < small.shape[0]
    ok = np.isfinite(g0[:, 0]) & np.isfinite(area) & (g0[:, 0] <= c.range_m)
    return np.column_stack([g0[ok], area[ok], whole[ok].astype(float)])


def line_offsets(blobs: np.ndarray, line: tuple[float, float]) -> np.ndarray:
    """Each blob's distance from the followed row line, (lateral, heading rad) in the robot frame
    (the robot left of it and turned left of it positive)."""
    lateral, heading = line
    return np.abs(blobs[:, 1] - (-lateral - blobs[:, 0] * math.tan(heading)))


class PlantMap:
    """Crop-sized plants off the followed row line, in the odometry frame."""

    def __init__(self, config: PlantMapConfig = PlantMapConfig()) -> None:
        self.config = config
        self.plants: list[_Plant] = []
        self.reference: deque[float] = deque(maxlen=config.reference_kept)

    def reset(self) -> None:
        self.plants.clear()

    def observe(self, blobs: np.ndarray, odom_pose, line: tuple[float, float] | None) -> None:
        """One frame's ``vegetation_blobs``; ``line``: the followed row (None: no row this frame,
        nothing added)."""
        self._forget(odom_pose)
        if line is None or blobs.size == 0:
            return
        c, ref = self.config, self.reference
        x, y, area, whole = blobs.T
        off = line_offsets(blobs, line)
        ref.extend(area[(off <= c.on_line_m) & (whole > 0)].tolist())
        if len(ref) < 5:
            return
        typical = float(np.median(np.asarray(ref)))
        crop = (off > c.on_line_m) & (area >= c.crop_share * typical) & (area <= c.canopy_share * typical)
        cy, sy = math.cos(odom_pose.yaw), math.sin(odom_pose.yaw)
        for bx, by in zip(x[crop], y[crop]):
            self._add(odom_pose.x + cy * bx - sy * by, odom_pose.y + sy * bx + cy * by)

    def _add(self, x: float, y: float) -> None:
        for p in self.plants:
            if abs(p.x - x) <= self.config.merge_m and abs(p.y - y) <= self.config.merge_m:
                p.x, p.y, p.seen = (p.x * p.seen + x) / (p.seen + 1), (p.y * p.seen + y) / (p.seen + 1), p.seen + 1
                return
        self.plants.append(_Plant(x, y, 1))

    def _forget(self, pose) -> None:
        cy, sy = math.cos(pose.yaw), math.sin(pose.yaw)
        self.plants = [p for p in self.plants if cy * (p.x - pose.x) + sy * (p.y - pose.y) >= -self.config.behind_m]

    def ahead(self, odom_pose) -> tuple[tuple[float, float], ...]:
        """The believed plants in the robot frame (forward, left m), nearest first."""
        cy, sy = math.cos(odom_pose.yaw), math.sin(odom_pose.yaw)
        out = []
        for p in self.plants:
            if p.seen >= self.config.sightings:
                dx, dy = p.x - odom_pose.x, p.y - odom_pose.y
                out.append((cy * dx + sy * dy, -sy * dx + cy * dy))
        return tuple(sorted(out))


class GroundMotion:
    """How far the ground passed under the camera against how far odometry says the robot drove:
    the plants in view, matched frame to frame (each to the nearest one beside it that was up to
    a step farther ahead, odometry's turning undone), move towards the robot by what it really
    drove. Needs plants in view and a robot driving more or less straight: a row, its end, a
    leg of a turn into the next row; while turning on the spot the IMU checks the wheels."""

    def __init__(self, config: PlantMapConfig = PlantMapConfig()) -> None:
        self.config = config
        self._last: tuple[np.ndarray, object] | None = None  # the plants (forward, left m) and the odometry pose
        self.steps: deque[tuple[float, float, float, float]] = deque()  # (t, seen m, odometry m, seen m to the left)

    def reset(self) -> None:
        self._last = None
        self.steps.clear()

    def observe(self, t: float, blobs: np.ndarray, odom_pose) -> None:
        c = self.config
        pts = blobs[blobs[:, 3] > 0, :2] if blobs.size else np.zeros((0, 2))
        last, self._last = self._last, (pts, odom_pose)
        while self.steps and t - self.steps[0][0] > c.motion_window_s:
            self.steps.popleft()
        if last is None or len(pts) == 0 or len(last[0]) == 0:
            return
        prev, p0 = last
        turned = odom_pose.yaw - p0.yaw
        cos_t, sin_t = math.cos(turned), math.sin(turned)  # the last frame's plants as seen turned by what odometry turned
        px, py = cos_t * prev[:, 0] + sin_t * prev[:, 1], -sin_t * prev[:, 0] + cos_t * prev[:, 1]
        driven = math.cos(p0.yaw) * (odom_pose.x - p0.x) + math.sin(p0.yaw) * (odom_pose.y - p0.y)
        dx = px[None, :] - pts[:, 0:1]  # (now, last): how far each plant of the last frame lies beyond each of now
        fits = (np.abs(py[None, :] - pts[:, 1:2]) <= c.motion_max_step_m / 2) & (dx >= -0.01) & (dx <= c.motion_max_step_m)
        nearest = np.where(fits, dx, np.inf).argmin(axis=1)
        matched = np.flatnonzero(fits[np.arange(len(pts)), nearest])
        if matched.size >= 2:
            j = nearest[matched]
            ahead, left = float(np.median(dx[matched, j])), float(np.median(pts[matched, 1] - py[j]))
            self.steps.append((t, ahead, driven, left))

    def speeds(self, now: float) -> tuple[float, float] | None:
        """(m/s the ground passed the camera, m/s odometry counted) over the window, or None
        while it holds too few matched frames, or none of late."""
        s, w = self.steps, self.config.motion_window_s
        if len(s) < 5 or now - s[-1][0] > 0.3 or s[-1][0] - s[0][0] < 0.6 * w:
            return None
        span = s[-1][0] - s[0][0]
        return sum(a for _, a, _, _ in list(s)[1:]) / span, sum(b for _, _, b, _ in list(s)[1:]) / span

    def sideways(self, now: float, window_s: float = 0.4) -> float | None:
        """m/s the plants in view move to the robot's left (the robot sliding right: a slope's
        sideslip, which odometry does not count) over the last ``window_s``, or None."""
        recent = [p for p in self.steps if now - p[0] <= window_s + 1e-9]
        if len(recent) < 4 or now - recent[-1][0] > 0.3:
            return None
        return sum(p[3] for p in recent[1:]) / (recent[-1][0] - recent[0][0])
