"""Augmentations pasted into real frames: weeds between the rows, a verge (a field edge) on one
side, a tramline (rows taken out beside the central row); flips and colour jitter."""

from __future__ import annotations

import cv2
import numpy as np


def _vegetation_windows(
    images: np.ndarray, size: int, min_share: float, limit: int, seed: int, allowed: list[np.ndarray] | None = None
) -> np.ndarray:
    """Square windows (K, size, size, 3), on a half-window grid, of at least ``min_share``
    vegetation pixels, whose centres ``allowed`` (one bool map per image, when given) permits;
    at most ``limit`` of them, drawn at random."""
    from navigator.perception.orientation import vegetation

    rng = np.random.default_rng(seed)
    out = []
    half = size // 2
    for n, img in enumerate(images):
        veg = vegetation(img, 0.06).astype(np.float32)
        share = cv2.boxFilter(veg, -1, (size, size), normalize=True)  # vegetation share of the window centred there
        ys, xs = np.mgrid[half : img.shape[0] - half + 1 : half, half : img.shape[1] - half + 1 : half]
        ok = share[ys, xs] >= min_share
        if allowed is not None:
            ok &= allowed[n][ys, xs]
        out.extend(img[y - half : y + half, x - half : x + half] for y, x in zip(ys[ok], xs[ok]))
    if not out:
        return np.zeros((0, size, size, 3), np.uint8)
    patches = np.stack(out)
    if len(patches) > limit:
        patches = patches[rng.choice(len(patches), limit, replace=False)]
    return patches


def vegetation_patches(images: np.ndarray, size: int = 32, min_share: float = 0.55, limit: int = 3000, seed: int = 0) -> np.ndarray:
    """Square patches of dense vegetation cut from the training frames (K, size, size, 3): the
    material a pasted verge is made of (real leaves and weeds, not a flat green)."""
    return _vegetation_windows(images, size, min_share, limit, seed)


def weed_patches(
    images: np.ndarray, labels: np.ndarray, size: int = 24, min_share: float = 0.2, limit: int = 3000, seed: int = 0
) -> np.ndarray:
    """Square patches of the vegetation *between* the labelled rows (K, size, size, 3): real weeds,
    cut from frames with a weed carpet (the crop's own leaves are kept out by a margin around each
    labelled row that widens towards the camera, as the plants do)."""
    allowed = []
    for lab in labels:
        s = lab.shape[0]
        dist = cv2.distanceTransform((lab < 128).astype(np.uint8), cv2.DIST_L2, 3)
        allowed.append(dist > size // 2 + 4.0 + 14.0 * np.arange(s, dtype=np.float32)[:, None] / s)
    return _vegetation_windows(images, size, min_share, limit, seed, allowed)


def _stamp(canvas: np.ndarray, patch: np.ndarray, soft: np.ndarray, cy: int, cx: int, f: float, angle: float) -> None:
    """Blend one patch, scaled by f and rotated, with a feathered round edge into ``canvas``
    (float32 RGB, in place) centred at (cy, cx)."""
    s_h, s_w = canvas.shape[:2]
    k = patch.shape[0]
    m = cv2.getRotationMatrix2D((k / 2, k / 2), angle, f)
    m[:, 2] += (cx - k / 2, cy - k / 2)
    size = int(k * f) + 2
    y0, x0 = max(0, cy - size // 2), max(0, cx - size // 2)
    y1, x1 = min(s_h, cy + size // 2 + 1), min(s_w, cx + size // 2 + 1)
    if y1 <= y0 or x1 <= x0:
        return
    m[:, 2] -= (x0, y0)
    warped = cv2.warpAffine(patch, m, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR).astype(np.float32)
    a = cv2.warpAffine(soft, m, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR)[..., None]
    canvas[y0:y1, x0:x1] = canvas[y0:y1, x0:x1] * (1 - a) + warped * a


def _feather(k: int) -> np.ndarray:
    yy, xx = np.mgrid[0:k, 0:k].astype(np.float32)
    return np.clip(1.6 - 1.6 * np.hypot(yy - k / 2 + 0.5, xx - k / 2 + 0.5) / (k / 2), 0, 1)


def vegetation_carpet(patches: np.ndarray, region: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A carpet of real vegetation over ``region`` (s x s bool): patches dropped at random in
    it with feathered edges, smaller towards the top of the image as the ground recedes (float32
    RGB, s x s; outside the region only the base colour)."""
    s, k = region.shape[0], patches.shape[1]
    canvas = np.empty((s, s, 3), np.float32)
    canvas[:] = np.median(patches[rng.integers(0, len(patches), 8)].reshape(-1, 3), axis=0) * rng.uniform(0.7, 0.95)
    soft = _feather(k)
    where = np.flatnonzero(region)
    n = int(min(150, 2 * region.sum() / (0.5 * k * k)))
    for c in rng.choice(where, size=n):
        cy, cx = divmod(int(c), s)
        f = (0.4 + 1.2 * cy / s) * rng.uniform(0.8, 1.25)  # patch scale: the ground recedes upwards
        angle = rng.uniform(-20, 20)
        _stamp(canvas, patches[int(rng.integers(0, len(patches)))], soft, cy, cx, f, angle)
    return canvas


def paste_weeds(rgb: np.ndarray, label: np.ndarray, patches: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Dense weeds: clumps of real vegetation scattered between the rows (never on a labelled
    row), smaller towards the top as the ground recedes; the label is unchanged, since weeds are
    not rows. Teaches the network not to bend a row's line towards a weed beside it."""
    if len(patches) == 0:
        return rgb, label
    s = label.shape[0]
    dist = cv2.distanceTransform((label < 128).astype(np.uint8), cv2.DIST_L2, 3)
    margin = 3.0 + 7.0 * np.arange(s, dtype=np.float32)[:, None] / s  # rows widen towards the camera
    where = np.flatnonzero(dist > margin)
    if len(where) == 0:
        return rgb, label
    canvas = rgb.astype(np.float32)
    soft = _feather(patches.shape[1])
    for c in rng.choice(where, size=int(rng.integers(20, 110))):
        cy, cx = divmod(int(c), s)
        f = (0.15 + 0.6 * cy / s) * rng.uniform(0.7, 1.4)
        f = min(f, 2.0 * (float(dist.flat[c]) - 2.0) / patches.shape[1])  # a clump stays 2 px clear of the row
        _stamp(canvas, patches[int(rng.integers(0, len(patches)))], soft, cy, cx, f, rng.uniform(0, 360))
    return np.clip(canvas, 0, 255).astype(np.uint8), label


def _row_lines(label: np.ndarray) -> list[tuple[np.ndarray, float, float]]:
    """The labelled rows as (component mask, a, c) with x = a * y + c fitted to each row's pixels,
    ordered left to right by where they cross the image's bottom row."""
    n, comp = cv2.connectedComponents((label >= 128).astype(np.uint8), connectivity=8)
    rows = []
    h = label.shape[0]
    for k in range(1, n):
        ys, xs = np.nonzero(comp == k)
        if len(ys) < 0.15 * h or ys.max() - ys.min() < 0.15 * h:
            continue
        a, c = np.polyfit(ys.astype(np.float64), xs.astype(np.float64), 1)
        rows.append((comp == k, float(a), float(c)))
    return sorted(rows, key=lambda r: r[1] * (h - 1) + r[2])


def paste_verge(rgb: np.ndarray, label: np.ndarray, patches: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A field edge: on one side of the central row, dense real vegetation from about half a row
    spacing beyond some row outwards, over the rows there. What it hides leaves the label (a
    verge is not a row); a row's part it leaves in view (its ragged edge, the haze at the top)
    keeps its label, so the network never learns to erase a row it can see beyond a bare strip.
    Returns the new image and label (unchanged if nothing fits)."""
    rows = _row_lines(label)
    s = label.shape[1]
    if len(patches) == 0 or len(rows) < 2:
        return rgb, label
    bottoms = np.array([a * (s - 1) + c for _, a, c in rows])
    centre = int(np.argmin(np.abs(bottoms - (s - 1) / 2)))
    sides = ["left", "right"] if rng.random() < 0.5 else ["right", "left"]
    for side in sides:
        inward = list(range(centre, -1, -1)) if side == "left" else list(range(centre, len(rows)))
        if len(inward) >= 2:
            break
    else:
        return rgb, label
    # the outermost row kept: at the most the central one (the robot in the field's outermost row)
    keep = inward[int(rng.integers(0, len(inward) - 1))]
    nxt = inward[inward.index(keep) + 1]
    y = np.arange(s, dtype=np.float64)
    x_keep = rows[keep][1] * y + rows[keep][2]
    x_next = rows[nxt][1] * y + rows[nxt][2]
    b = x_keep + rng.uniform(0.4, 0.7) * (x_next - x_keep)
    ragged = cv2.GaussianBlur(rng.normal(0, 1, (s, 1)).astype(np.float32), (0, 0), 5)[:, 0]
    b += ragged * rng.uniform(0, 0.5) * np.abs(x_next - x_keep)
    cols = np.arange(s)[None, :]
    region = cols < b[:, None] if side == "left" else cols > b[:, None]
    region[: int(rng.uniform(0, 0.08) * s)] = False  # the verge may fade into the haze near the horizon
    canvas = vegetation_carpet(patches, region, rng)
    grey = canvas.mean(axis=2, keepdims=True)
    canvas = grey + (canvas - grey) * rng.uniform(0.7, 1.2)  # from lush to dry grass
    canvas *= rng.uniform(0.75, 1.15)
    alpha = cv2.GaussianBlur(region.astype(np.float32), (0, 0), rng.uniform(1, 3))[..., None]
    new_label = label.copy()
    hidden = alpha[..., 0] >= 0.5
    for k in inward[inward.index(keep) + 1 :]:
        new_label[rows[k][0] & hidden] = 0
    out = rgb.astype(np.float32) * (1 - alpha) + canvas * alpha
    return np.clip(out, 0, 255).astype(np.uint8), new_label


def paste_tramline(rgb: np.ndarray, label: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A tramline, the opposite of a verge: between the central row and its neighbour on one
    side, one or two row spacings of bare soil are let in (in perspective: a spacing is as wide
    as the rows are apart on each image row), with a tyre track pressed along it; the field
    beyond moves out by as much, its rows staying in the image and in the label. So a bare
    strip of two to three spacings lies beside the row, and rows go on beyond it. Returns the
    new image and label (unchanged without a labelled neighbour)."""
    from navigator.perception.orientation import vegetation

    rows = _row_lines(label)
    s = label.shape[1]
    if len(rows) < 2:
        return rgb, label
    bottoms = np.array([a * (s - 1) + c for _, a, c in rows])
    centre = int(np.argmin(np.abs(bottoms - (s - 1) / 2)))
    sides = [d for d in (-1, 1) if 0 <= centre + d < len(rows)]
    d = sides[int(rng.integers(0, len(sides)))]
    y = np.arange(s, dtype=np.float64)
    x_c = rows[centre][1] * y + rows[centre][2]
    x_n = rows[centre + d][1] * y + rows[centre + d][2]
    gap = np.abs(x_n - x_c)  # one row spacing on each image row
    unsown = 2 if rng.random() < 0.3 else 1
    width = unsown * gap
    start = (x_c + x_n) / 2  # the soil let in begins midway between the two rows
    cols = np.arange(s, dtype=np.float64)[None, :]
    rel = (cols - start[:, None]) * d  # distance outwards from the insertion line
    map_x = np.where(rel >= width[:, None], cols - d * width[:, None], cols)
    inside = (rel >= 0) & (rel < width[:, None])
    # the new strip's soil: the inter-row soil beside the insertion line, mirrored back and forth
    back = np.abs(((rel / np.maximum(gap[:, None] * 0.35, 1.0)) % 2) - 1) * gap[:, None] * 0.35
    map_x = np.where(inside, start[:, None] - d * back, map_x).astype(np.float32)
    map_y = np.repeat(y[:, None], s, axis=1).astype(np.float32)
    out = cv2.remap(rgb, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    new_label = cv2.remap(label, map_x, map_y, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    new_label[inside] = 0
    plants = cv2.dilate((vegetation(out, 0.03) & inside).astype(np.uint8), np.ones((5, 5), np.uint8))
    out = cv2.inpaint(out, plants, 5, cv2.INPAINT_TELEA)  # a plant or weed copied into the strip
    # the sprayer's tyre runs where each unsown row would be: compacted, darker soil
    for k in range(unsown):
        track_x = start + d * (k + 0.5) * gap
        half = gap * rng.uniform(0.12, 0.22)
        track = np.abs(cols - track_x[:, None]) <= half[:, None]
        shade = cv2.GaussianBlur(track.astype(np.float32), (0, 0), 1.5) * rng.uniform(0.1, 0.35)
        out = np.clip(out.astype(np.float32) * (1 - shade[..., None]), 0, 255).astype(np.uint8)
    return out, new_label


def augment(rgb: np.ndarray, label: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Geometric (flip, scale, shift, small rotation) and photometric (light, colour, shadow,
    blur, noise) augmentation of one sample."""
    s = rgb.shape[0]
    if rng.random() < 0.5:
        rgb, label = rgb[:, ::-1], label[:, ::-1]
    angle = rng.normal(0, 6)
    scale = rng.uniform(1.0, 1.3)
    tx, ty = rng.normal(0, 0.06 * s, size=2)
    m = cv2.getRotationMatrix2D((s / 2, s / 2), angle, scale)
    m[:, 2] += (tx, ty)
    rgb = cv2.warpAffine(np.ascontiguousarray(rgb), m, (s, s), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    label = cv2.warpAffine(np.ascontiguousarray(label), m, (s, s), flags=cv2.INTER_LINEAR, borderValue=0)
    label = np.where(label >= 100, 255, 0).astype(np.uint8)
    img = rgb.astype(np.float32)
    img = img * rng.uniform(0.6, 1.4) + rng.uniform(-30, 30)
    mean = img.mean(axis=(0, 1), keepdims=True)
    img = (img - mean) * rng.uniform(0.7, 1.3) + mean
    img *= rng.uniform(0.85, 1.15, size=(1, 1, 3))
    grey = img.mean(axis=2, keepdims=True)
    img = grey + (img - grey) * rng.uniform(0.6, 1.4)
    if rng.random() < 0.35:  # a cast shadow: a dark half-plane or band
        yy, xx = np.mgrid[0:s, 0:s].astype(np.float32)
        theta = rng.uniform(0, np.pi)
        d = (xx - s / 2) * np.cos(theta) + (yy - s / 2) * np.sin(theta)
        c, w = rng.uniform(-s / 2, s / 2), rng.uniform(0.1 * s, s)
        band = (np.abs(d - c) < w / 2).astype(np.float32)
        band = cv2.GaussianBlur(band, (0, 0), rng.uniform(1, 6))
        img *= 1 - rng.uniform(0.3, 0.65) * band[..., None]
    if rng.random() < 0.25:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 1.5))
    if rng.random() < 0.3:
        img += rng.normal(0, rng.uniform(2, 10), size=img.shape).astype(np.float32)
    return np.clip(img, 0, 255).astype(np.uint8), label
