"""The photo-textured look: a bank of real image patches (crop plants, bare soil, grass) cut from
labelled field frames, and the ground textures and plant sprites the renderer makes of them.

The bank is built once by ``rownav sim textures --data DIR --out FILE`` from CRDLD-layout frames
(``image/N.jpg``, ``label/N.jpg``):

- plants: connected blobs of excess-green pixels that touch a labelled row, cut as RGBA sprites
  (alpha from the vegetation mask, feathered), from the near half of the frame where they are
  sharpest;
- soil: square patches between the rows with almost no vegetation;
- grass: square patches almost all vegetation and away from the labelled rows (dense weeds, the
  green beyond the crop), the material of a verge.

It holds a few hundred small patches, never whole frames. The renderer quilts the soil and
grass patches into tileable textures and draws each plant as one of the sprites, turned and
scaled to the plant; the ground truth does not depend on the look.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

BANK_PATH = Path(__file__).parent / "textures" / "crdld-bank.npz"
SPRITE = 48  # px a side of a plant sprite
PATCH = 64  # px a side of a soil or grass patch
EXG = 0.06  # normalised excess green above which a pixel is vegetation (as O_F's verge check)


class TextureBankError(ValueError):
    """A texture bank that cannot be built or read: one line for the user."""


@dataclass(frozen=True)
class TextureBank:
    plants: np.ndarray  # (N, SPRITE, SPRITE, 4) uint8 RGBA
    soil: np.ndarray  # (M, PATCH, PATCH, 3) uint8
    grass: np.ndarray  # (K, PATCH, PATCH, 3) uint8
    about: dict  # where it came from: the command, the folder, the frames used

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(tmp, plants=self.plants, soil=self.soil, grass=self.grass, about=np.array(json.dumps(self.about)))
        tmp.replace(path)


def load_bank(path: Path | None = None) -> TextureBank:
    p = Path(path or BANK_PATH)
    try:
        with np.load(p, allow_pickle=False) as z:
            bank = TextureBank(z["plants"], z["soil"], z["grass"], json.loads(str(z["about"])))
    except FileNotFoundError:
        raise TextureBankError(f"{p}: no texture bank (make one with: rownav sim textures --data DIR --out FILE)") from None
    except (OSError, KeyError, ValueError) as exc:
        raise TextureBankError(f"{p}: not a texture bank ({exc})") from None
    if min(len(bank.plants), len(bank.soil), len(bank.grass)) == 0:
        raise TextureBankError(f"{p}: the texture bank lacks plants, soil or grass")
    return bank


CANOPY_SHARE = 0.95  # the share of a sprite's leaf pixels that lies within the plant's canopy radius


def fit_to_canopy(sprites: np.ndarray, share: float = CANOPY_SHARE) -> np.ndarray:
    """Each sprite zoomed about its centre so that ``share`` of its opaque pixels lie within the
    inscribed circle: the renderer maps that circle to the plant's canopy radius, and a sprite
    cut with its margin drew the plant at about 0.8 of its radius (half its leaf area)."""
    n, size = len(sprites), sprites.shape[1]
    c = (size - 1) / 2
    yy, xx = np.mgrid[:size, :size]
    radius = np.hypot(xx - c, yy - c) / c
    out = np.empty_like(sprites)
    for i in range(n):
        opaque = sprites[i, ..., 3] > 127
        reach = float(np.quantile(radius[opaque], share)) if opaque.any() else 1.0
        zoom = 1.0 / min(max(reach, 0.5), 1.0)  # never shrunk; at most doubled
        m = cv2.getRotationMatrix2D((c, c), 0.0, zoom)
        out[i] = cv2.warpAffine(sprites[i], m, (size, size), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out


def vegetation_mask(rgb: np.ndarray, exg: float = EXG) -> np.ndarray:
    f = rgb.astype(np.float32)
    total = f.sum(axis=-1) + 1e-3
    return (2 * f[..., 1] - f[..., 0] - f[..., 2]) / total > exg


def _plants_of(rgb: np.ndarray, rows: np.ndarray, veg: np.ndarray, rng: np.random.Generator, limit: int) -> list[np.ndarray]:
    """RGBA sprites of the vegetation blobs on the labelled rows, in the lower half of the frame."""
    h = rgb.shape[0]
    n, comp, stats, _ = cv2.connectedComponentsWithStats(veg.astype(np.uint8), connectivity=8)
    on_row = np.unique(comp[rows & veg])
    out = []
    for k in rng.permutation(on_row[on_row > 0]):
        x, y, w, hh, area = stats[k]
        if y < h // 2 or area < 150 or max(w, hh) > h // 3 or area < 0.2 * w * hh:
            continue
        side = max(w, hh) + 4
        cx, cy = x + w // 2, y + hh // 2
        x0, y0 = max(0, cx - side // 2), max(0, cy - side // 2)
        crop = rgb[y0 : y0 + side, x0 : x0 + side]
        alpha = (comp[y0 : y0 + side, x0 : x0 + side] == k).astype(np.float32)
        if crop.shape[0] != side or crop.shape[1] != side:
            continue
        alpha = cv2.GaussianBlur(alpha, (0, 0), 0.8)
        rgba = np.dstack([crop, (alpha * 255).astype(np.uint8)])
        out.append(cv2.resize(rgba, (SPRITE, SPRITE), interpolation=cv2.INTER_AREA))
        if len(out) >= limit:
            break
    return out


def _patches_of(
    rgb: np.ndarray, allowed: np.ndarray, veg: np.ndarray, want_veg: bool, rng: np.random.Generator, limit: int
) -> list[np.ndarray]:
    """Square patches from the lower half where ``allowed`` holds everywhere: with almost no
    vegetation (soil) or almost all vegetation (grass)."""
    h, w = rgb.shape[:2]
    out = []
    for _ in range(60):
        y, x = int(rng.integers(h // 2, h - PATCH)), int(rng.integers(0, w - PATCH))
        if not allowed[y : y + PATCH, x : x + PATCH].all():
            continue
        share = float(veg[y : y + PATCH, x : x + PATCH].mean())
        patch = rgb[y : y + PATCH, x : x + PATCH]
        r, g, b = patch.reshape(-1, 3).mean(axis=0)
        lit = 45 <= (r + g + b) / 3 <= 215 and r >= b - 4  # not in a deep (bluish) shadow, not burnt out
        if lit and ((want_veg and share >= 0.8) or (not want_veg and share <= 0.01)):
            out.append(patch.copy())
            if len(out) >= limit:
                break
    return out


def _typical(patches: list[np.ndarray], keep: float = 0.75) -> list[np.ndarray]:
    """The patches whose colour (chromaticity) lies nearest the median one: a purple cast or a
    rare stain would otherwise repeat over the whole quilt."""
    if len(patches) < 4:
        return patches
    means = np.array([p.reshape(-1, 3).mean(axis=0) for p in patches])
    chroma = means / means.sum(axis=1, keepdims=True)
    dist = np.linalg.norm(chroma - np.median(chroma, axis=0), axis=1)
    order = np.argsort(dist)[: max(1, int(round(keep * len(patches))))]
    return [patches[i] for i in sorted(order)]


def build_bank(
    data: Path, n_plants: int = 240, n_soil: int = 160, n_grass: int = 80, seed: int = 0, frames: int | None = None
) -> TextureBank:
    """Patches cut from the frames of a CRDLD-layout folder (``image/``, ``label/``)."""
    from navigator.perception.imageio import list_images, read_image

    images = list_images(data / "image") if (data / "image").is_dir() else []
    if not images:
        raise TextureBankError(f"{data}: no frames (expected {data}/image/*.jpg and {data}/label/*.jpg)")
    rng = np.random.default_rng(seed)
    order = list(rng.permutation(len(images)))[:frames]
    plants: list[np.ndarray] = []
    soil: list[np.ndarray] = []
    grass: list[np.ndarray] = []
    used = []
    for i in order:
        p = images[i]
        lp = data / "label" / p.name
        label = cv2.imread(str(lp), cv2.IMREAD_GRAYSCALE)
        if label is None:
            continue
        try:
            rgb = read_image(p)
        except (OSError, ValueError):
            continue
        h, w = rgb.shape[:2]
        rows = cv2.resize((label >= 128).astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST) > 0
        near_rows = cv2.dilate(rows.astype(np.uint8), np.ones((9, 9), np.uint8)) > 0
        far_rows = cv2.dilate(rows.astype(np.uint8), np.ones((61, 61), np.uint8)) == 0
        veg = vegetation_mask(rgb)
        took = 0
        if len(plants) < n_plants:
            got = _plants_of(rgb, near_rows, veg, rng, 3)
            plants += got
            took += len(got)
        if len(soil) < n_soil:
            got = _patches_of(rgb, far_rows, veg, False, rng, 2)
            soil += got
            took += len(got)
        if len(grass) < n_grass:
            got = _patches_of(rgb, far_rows, veg, True, rng, 2)
            grass += got
            took += len(got)
        if took:
            used.append(p.name)
        if len(plants) >= n_plants and len(soil) >= n_soil and len(grass) >= n_grass:
            break
    soil = _typical(soil)
    if not plants or not soil:
        raise TextureBankError(f"{data}: found no plants or no bare soil to cut (are these labelled crop-row frames?)")
    if not grass:  # no dense vegetation away from the rows: the crop's own leaves make the grass
        grass = [cv2.resize(s[..., :3], (PATCH, PATCH)) for s in plants[: max(1, n_grass // 4)]]
    plants, soil, grass = plants[:n_plants], soil[:n_soil], grass[:n_grass]
    about = {
        "command": "rownav sim textures --data " + str(data) + " --out FILE",
        "source": str(data),
        "frames_used": len(used),
        "frames": used,
        "plants": len(plants),
        "soil": len(soil),
        "grass": len(grass),
        "seed": seed,
    }
    return TextureBank(np.stack(plants), np.stack(soil), np.stack(grass), about)


# -- what the renderer makes of a bank ------------------------------------------------------


def quilt(patches: np.ndarray, size: int, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    """A tileable texture (float32 RGB 0..1, ``size`` a side) of patches laid over each other at
    random with feathered edges, wrapping around, each scaled by ``scale`` and turned by a right
    angle; a grid of them first, so every texel is covered."""
    out = np.zeros((size, size, 3), np.float32)
    p = max(8, int(round(patches.shape[1] * scale)))
    ramp = np.clip(np.minimum(np.arange(p) + 1, p - np.arange(p)) / (p / 8), 0, 1).astype(np.float32)
    alpha = np.minimum.outer(ramp, ramp)[..., None]
    mean = patches.reshape(-1, 3).mean(axis=0).astype(np.float32)
    step = max(4, (3 * p) // 4)
    grid = [(y, x) for y in range(0, size, step) for x in range(0, size, step)]
    scatter = [(int(rng.integers(0, size)), int(rng.integers(0, size))) for _ in range(len(grid) // 2)]
    for n, (y, x) in enumerate(grid + scatter):
        tile = patches[int(rng.integers(0, len(patches)))]
        tile = np.rot90(tile, int(rng.integers(0, 4)))
        tile = cv2.resize(tile, (p, p), interpolation=cv2.INTER_AREA).astype(np.float32)
        tile = tile * (mean / np.maximum(tile.reshape(-1, 3).mean(axis=0), 1.0)) ** 0.5  # patches' lighting evened out
        ys, xs = (np.arange(p) + y) % size, (np.arange(p) + x) % size
        a = alpha if n >= len(grid) // 4 else np.ones_like(alpha)  # the first ones lay the ground whole
        block = out[np.ix_(ys, xs)]
        out[np.ix_(ys, xs)] = block * (1 - a) + tile * a
    return np.clip(out / 255.0, 0, 1)


def main_textures(data: str, out: str, frames: int | None = None) -> int:
    """``rownav sim textures``: build a bank and say what is in it."""
    bank = build_bank(Path(data), frames=frames)
    bank.save(Path(out))
    a = bank.about
    size = Path(out).stat().st_size / 1e6
    what = f"{a['plants']} plants, {a['soil']} soil and {a['grass']} grass patches from {a['frames_used']} frames"
    print(f"wrote {out} ({size:.1f} MB): {what}", file=sys.stderr)
    return 0
