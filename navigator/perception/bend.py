"""The bend of the central row on the ground, from its mask pixels.

TSM fits one straight line to the row in view. A row that bends within the view (radius down to
some 15 m on a curved field, seen from 1.2 m to 5 m ahead) lies beside that chord: the chord's
direction is the row's some 2 m ahead and its foot extrapolated to the robot lies inside the
bend. Steered on the chord, the robot cuts inside every bend. Here the row's mask pixels near
the chord are projected onto flat ground and a parabola ``y = a + b x + c x²`` (robot frame,
x forward, y left) is fitted to them: its value and slope at x = 0 are the robot against the
row where the robot is, and ``2c`` is the row's curvature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigator.core.geometry import CameraIntrinsics, CameraMount, RowPose, row_pose_from_image_line
from navigator.perception.linescan import PreparedMask, prepare_mask
from navigator.perception.triangle_scan import RowLine


@dataclass(frozen=True)
class BendConfig:
    enabled: bool = True  # False: always steer on TSM's chord, as the paper
    band_m: float = 0.2  # mask pixels this far across the chord are the row's (half a spacing or less)
    refit_band_m: float = 0.06  # then those this near the first parabola, for the final fit
    from_v: float = 0.3  # image rows below this share of the height (the row well resolved)
    min_points: int = 40
    min_span_m: float = 1.5  # the fitted pixels must cover this much of the row's length
    min_sagitta_m: float = 0.02  # a bend smaller than this over the fitted span is no bend: the chord is kept
    min_t: float = 6.0  # ...and the curvature must stand this many standard errors clear of zero
    max_curvature: float = 0.2  # 1/m: a sharper "bend" is a fit to something else (a neighbour, weeds)
    latch_frames: int = 10  # a field's rows bend once one is seen bending one way on this many frames running
    memory_near_m: float = 0.9  # each frame's row pixels this far beyond the nearest are remembered...
    memory_per_frame: int = 20  # ...this many of them...
    memory_behind_m: float = 0.8  # ...until they lie this far behind the robot centre
    memory_reach_m: float = 0.3  # the remembered row is used once it reaches this near the robot
    memory_min_points: int = 60
    memory_ahead_m: float = 0.6  # with no bend in this frame, the remembered row alone is steered on while it reaches this far ahead


@dataclass(frozen=True, eq=False)
class RowBend:
    """The row's parabola in the robot frame: where the robot is against it, and how it bends."""

    pose: RowPose  # the robot against the row's tangent at the robot
    curvature: float  # 1/m, positive: the row bends left
    sagitta_m: float  # how far the row leaves the chord over the fitted span
    span_m: tuple[float, float]  # the ground distances ahead the fit covers
    t: float  # the curvature over its standard error
    xy: np.ndarray  # (N, 2) the row's ground points fitted, robot frame (forward, left)

    def near_points(self, length_m: float) -> np.ndarray:
        """The points of the row's nearest ``length_m`` of ground, the best resolved."""
        return self.xy[self.xy[:, 0] <= self.span_m[0] + length_m]


def _fit(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Least-squares parabola; (coefficients a, b, c; their standard errors; residual RMS)."""
    A = np.stack([np.ones_like(x), x, x * x], axis=1)
    coef, _, rank, _ = np.linalg.lstsq(A, y, rcond=None)
    if rank < 3:
        return None
    r = y - A @ coef
    dof = max(1, len(x) - 3)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.pinv(A.T @ A)
    return coef, np.sqrt(np.maximum(np.diag(cov), 0.0)), math.sqrt(s2)


def row_bend(
    mask: np.ndarray | PreparedMask,
    k: CameraIntrinsics,
    mount: CameraMount,
    line: RowLine,
    cfg: BendConfig = BendConfig(),
    threshold: float = 0.5,
) -> RowBend | None:
    """The central row's parabola fitted to its mask pixels around ``line`` (mask, intrinsics and
    line in the mask's pixels); None when too few pixels or too short a stretch of row carry it."""
    if not line.found:
        return None
    chord = row_pose_from_image_line(k, mount, line.top_x, line.bottom_x)
    if chord is None:
        return None
    arr, scale = prepare_mask(mask)
    v0 = int(cfg.from_v * arr.shape[0])
    vs, us = np.nonzero(arr[v0:] >= threshold / scale)
    if len(vs) < cfg.min_points:
        return None
    g = mount.ground_points(k, us.astype(np.float64), vs.astype(np.float64) + v0)
    g = g[np.isfinite(g[:, 0]) & (g[:, 0] > 0.0)]
    # the chord as y = y0 + slope x in the robot frame (its heading error is the robot's against it)
    slope = math.tan(-chord.heading_error)
    y0 = -chord.lateral_offset / math.cos(chord.heading_error)
    near = np.abs(g[:, 1] - (y0 + slope * g[:, 0])) * math.cos(chord.heading_error) <= cfg.band_m
    x, y = g[near, 0], g[near, 1]
    if len(x) < cfg.min_points:
        return None
    first = _fit(x, y)
    if first is None:
        return None
    a, b, c = first[0]
    keep = np.abs(y - (a + b * x + c * x * x)) <= cfg.refit_band_m
    x, y = x[keep], y[keep]
    if len(x) < cfg.min_points:
        return None
    lo, hi = float(np.percentile(x, 2)), float(np.percentile(x, 98))
    if hi - lo < cfg.min_span_m:
        return None
    fit = _fit(x, y)
    if fit is None:
        return None
    (a, b, c), se, _ = fit
    heading = math.atan(b)
    pose = RowPose(-heading, -a * math.cos(heading))
    t = abs(c) / se[2] if se[2] > 0 else math.inf
    return RowBend(pose, float(2 * c), float(abs(c) * (hi - lo) ** 2 / 4), (lo, hi), float(t), np.stack([x, y], axis=1))


def tangent_with_memory(bend: RowBend, memory: np.ndarray | None, cfg: BendConfig = BendConfig()) -> RowPose | None:
    """The robot against the row's tangent at the robot, from this frame's row and the row's near
    stretch remembered from earlier frames (robot frame, (N, 2)), which now lies beside and
    behind the camera's view. The parabola of one frame, extrapolated 1.2 m back to the robot,
    misses a row that bends back and forth within a few metres by up to some 10 cm; a cubic
    through both does not. The remembered stretch may lie offset against this frame's (a
    sideslip odometry did not see): the offset is fitted where they overlap, so only its shape
    carries over, and where the row is comes from this frame. (Fitting a turn of it as well
    leaves too little to pin the shape: some 3 cm rms against 1 cm on the curved fields.) None
    until the remembered row reaches the robot: the parabola alone misses by up to 20 cm, more
    than the chord."""
    if memory is None or len(memory) < cfg.memory_min_points or float(memory[:, 0].min()) > cfg.memory_reach_m:
        return None
    x = np.concatenate([bend.xy[:, 0], memory[:, 0]])
    y = np.concatenate([bend.xy[:, 1], memory[:, 1]])
    m = np.concatenate([np.zeros(len(bend.xy)), np.ones(len(memory))])
    w = np.sqrt(np.concatenate([np.full(len(bend.xy), 1.0 / len(bend.xy)), np.full(len(memory), 1.0 / len(memory))]))
    A = np.stack([np.ones_like(x), x, x * x, x * x * x, m], axis=1)
    coef, _, rank, _ = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)
    if rank < 5:
        return None
    heading = math.atan(float(coef[1]))
    return RowPose(-heading, -float(coef[0]) * math.cos(heading))


def tangent_from_memory(memory: np.ndarray | None, cfg: BendConfig = BendConfig()) -> tuple[RowPose, float] | None:
    """The robot against the row's tangent at the robot, and the row's curvature there, from the
    remembered stretch alone: where this frame shows no bend to fit (the row's end in view, or
    past the view's bottom edge, a frame of weeds), the row the robot drives over is still the
    one it saw. None unless the stretch reaches the robot and ``memory_ahead_m`` beyond it."""
    if memory is None or len(memory) < cfg.memory_min_points:
        return None
    x, y = memory[:, 0], memory[:, 1]
    if float(x.min()) > cfg.memory_reach_m or float(x.max()) < cfg.memory_ahead_m:
        return None
    fit = _fit(x, y)
    if fit is None:
        return None
    a, b, c = fit[0]
    heading = math.atan(float(b))
    return RowPose(-heading, -float(a) * math.cos(heading)), float(2 * c)


def is_bent(bend: RowBend | None, cfg: BendConfig = BendConfig()) -> bool:
    """Does the row bend enough, and the fit say so clearly enough, to steer on its tangent?"""
    return (
        cfg.enabled
        and bend is not None
        and bend.sagitta_m >= cfg.min_sagitta_m
        and bend.t >= cfg.min_t
        and abs(bend.curvature) <= cfg.max_curvature
    )
