"""What training reads: the configuration, CRDLD-layout folders preloaded at the network's input
size, the skeleton targets, and the seeded draw of augmented batches."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from navigator.perception.frame_groups import load_frame_groups
from navigator.perception.imageio import list_images, read_image
from navigator.perception.segment import INPUT_SIZE
from training.paste import augment, paste_tramline, paste_verge, paste_weeds, vegetation_patches, weed_patches


class TrainInputError(ValueError):
    """A training input that cannot be used (a --init file that is not a checkpoint of this
    network, --emphasis groups that name no frame); the message says why."""


@dataclass
class TrainConfig:
    data: list[Path]
    out: Path
    epochs: int = 40
    batch_size: int = 16
    lr: float = 3e-3
    seed: int = 0
    widths: tuple[int, ...] = (16, 32, 48, 64, 96)
    full_res: bool = True
    val: Path | None = None
    threads: int = 2
    limit: int | None = None
    input_size: int = INPUT_SIZE  # network input, pixels a side
    extra_weight: list[float] = field(default_factory=list)
    verge_paste: float = 0.0  # share of samples given a pasted field edge (a verge) on one side
    weed_paste: float = 0.0  # share of samples given weeds scattered between the rows
    tramline_paste: float = 0.0  # share of samples given a tramline (one or two rows taken out beside the central row)
    init: Path | None = None  # a rownet.pt to start from (fine-tuning) instead of a random initialisation
    emphasis: Path | None = None  # frame groups (TOML) of the first folder drawn more often; their weeds are pasted
    emphasis_factor: float = 3.0  # how many times as often an emphasised frame is drawn
    distil: Path | None = None  # a teacher ONNX network: learn its mirror-averaged prediction, for one pass
    distil_weight: float = 0.5  # the teacher's share of the loss (the labels' is the rest)


def load_split(
    folder: Path, limit: int | None = None, size: int = INPUT_SIZE, names_out: list[str] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Images (N,S,S,3) uint8 RGB and skeleton labels (N,S,S) uint8 {0,255} at the network input
    size S; the file names of the frames loaded are appended to ``names_out`` when given."""
    names = list_images(folder / "image")
    if limit:
        names = names[:limit]
    images, labels = [], []
    for path in names:
        label_path = folder / "label" / path.name
        if not label_path.exists():
            candidates = list((folder / "label").glob(path.stem + ".*"))
            if not candidates:
                continue
            label_path = candidates[0]
        rgb = read_image(path)
        lab = cv2.imread(str(label_path), cv2.IMREAD_GRAYSCALE)
        if lab is None:
            continue
        images.append(cv2.resize(rgb, (size, size), interpolation=cv2.INTER_AREA))
        lab = cv2.resize(lab, (size, size), interpolation=cv2.INTER_LINEAR)
        labels.append(np.where(lab >= 128, 255, 0).astype(np.uint8))
        if names_out is not None:
            names_out.append(path.name)
    return np.stack(images), np.stack(labels)


def label_to_target(label: np.ndarray, full_res: bool = False) -> np.ndarray:
    """256 px skeleton label (0/255) -> float target at the head's resolution (256, or 128)."""
    thick = cv2.dilate(label, np.ones((3, 3), np.uint8))
    if full_res:
        return (thick >= 128).astype(np.float32)
    small = cv2.resize(thick, (label.shape[1] // 2, label.shape[0] // 2), interpolation=cv2.INTER_AREA)
    return (small >= 64).astype(np.float32)


def draw_weights(emphasised: np.ndarray, share: float, factor: float) -> np.ndarray:
    """Per-frame draw weights of one folder: the folder gets ``share`` of all draws, and within
    it an emphasised frame is drawn ``factor`` times as often as the others."""
    per_frame = np.where(emphasised, factor, 1.0)
    return share * per_frame / max(1e-12, per_frame.sum())


def _batches(n: int, draws: int, batch: int, rng: np.random.Generator, weights: np.ndarray) -> list[np.ndarray]:
    """One epoch: ``draws`` samples of the n frames, drawn with the folders' shares."""
    order = rng.choice(n, size=draws, replace=True, p=weights / weights.sum())
    return [order[i : i + batch] for i in range(0, draws - batch + 1, batch)]


def _training_data(cfg: TrainConfig):
    """The frames of every --data folder with their sampling weights, and the vegetation patches
    pasted as verges and weeds. An epoch is as many draws as the first folder has frames."""
    parts, weights = [], []
    emphasised = np.zeros(0, bool)
    for i, folder in enumerate(cfg.data):
        names: list[str] = []
        x, y = load_split(folder, cfg.limit, cfg.input_size, names)
        w = cfg.extra_weight[i] if i < len(cfg.extra_weight) else 1.0
        parts.append((x, y))
        marked = np.zeros(len(x), bool)
        if i == 0 and cfg.emphasis is not None:
            group = set().union(*load_frame_groups(cfg.emphasis).values())
            marked = emphasised = np.array([n in group for n in names], bool)
            if not marked.any():
                raise TrainInputError(f"{cfg.emphasis}: names none of the frames of {folder}")
            print(f"{int(marked.sum())} frames of {folder} drawn {cfg.emphasis_factor:g}x as often", file=sys.stderr)
        weights.append(draw_weights(marked, w, cfg.emphasis_factor))
        print(f"loaded {len(x)} frames from {folder} (sampling weight {w})", file=sys.stderr)
    images = np.concatenate([p[0] for p in parts])
    labels = np.concatenate([p[1] for p in parts])
    sample_w = np.concatenate(weights)
    patches = vegetation_patches(parts[0][0], seed=cfg.seed) if cfg.verge_paste > 0 or cfg.weed_paste > 0 else None
    weeds = patches
    if cfg.weed_paste > 0 and emphasised.any():
        weeds = weed_patches(parts[0][0][emphasised], parts[0][1][emphasised], seed=cfg.seed)
    if patches is not None:
        print(f"verge paste on {cfg.verge_paste:.0%}, weed paste on {cfg.weed_paste:.0%} of samples, "
              f"{len(patches)} vegetation patches, {len(weeds)} weed patches", file=sys.stderr)  # fmt: skip
    return images, labels, sample_w, patches, weeds, len(parts[0][0])


def _samples(images, labels, idx, patches, weeds, cfg: TrainConfig, rng: np.random.Generator):
    """One batch's inputs and targets: verges and weeds pasted on some, then augmented."""
    xs, ts = [], []
    for i in idx:
        img, lab = images[i], labels[i]
        if patches is not None and rng.random() < cfg.verge_paste:
            img, lab = paste_verge(img, lab, patches, rng)
        if patches is not None and cfg.weed_paste > 0 and rng.random() < cfg.weed_paste:
            img, lab = paste_weeds(img, lab, weeds, rng)
        if cfg.tramline_paste > 0 and rng.random() < cfg.tramline_paste:
            img, lab = paste_tramline(img, lab, rng)
        a, b = augment(img, lab, rng)
        xs.append(a)
        ts.append(label_to_target(b, cfg.full_res))
    return xs, ts
