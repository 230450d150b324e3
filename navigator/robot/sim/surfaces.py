"""The simulated ground's surfaces: procedural soil and grass textures, and the wrapping texture
lookups every painter uses."""

from __future__ import annotations

import cv2
import numpy as np

TEXEL = 0.004  # m per soil texture pixel
TEX_SIZE = 1024
TYRE_HALF_WIDTH = 0.19  # m: half a sprayer tyre's track along an unsown row (tramline)


def fbm(rng: np.random.Generator, size: int, octaves: int = 5) -> np.ndarray:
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


def soil_texture(rng: np.random.Generator) -> np.ndarray:
    """Soil with clods, stones and pebbles (float32 RGB 0..1)."""
    n = fbm(rng, TEX_SIZE)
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


def grass_texture(rng: np.random.Generator) -> np.ndarray:
    n = fbm(rng, TEX_SIZE, 6)
    blades = cv2.GaussianBlur(rng.random((TEX_SIZE, TEX_SIZE)).astype(np.float32), (0, 0), 0.7)
    base = np.array([0.22, 0.42, 0.16], np.float32)
    return np.clip(base * (0.6 + 0.5 * n[..., None]) * (0.75 + 0.5 * blades[..., None]), 0, 1)


def wrap_texels(x: np.ndarray) -> np.ndarray:
    """World metres -> texture coordinates wrapped into [0, TEX_SIZE), via 1/16-texel fixed
    point (a bitwise and instead of a float modulo, which costs several times more)."""
    fixed = (x * np.float32(16 / TEXEL)).astype(np.int32) & (TEX_SIZE * 16 - 1)
    return fixed.astype(np.float32) * np.float32(1 / 16)


def remap_flat(src: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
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
