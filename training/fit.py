"""Training of the skeleton U-Net on CRDLD-layout folders (image/, label/), optionally mixed
with simulator frames in the same layout (``rownav sim dataset``).

Everything is preloaded at the network's input size, augmented with vectorised OpenCV
ops, and seeded so that one seed gives one model."""

from __future__ import annotations

import json
import random
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from training.data import TrainConfig, TrainInputError, _batches, _samples, _training_data, label_to_target, load_split


def _start_from(model, cfg: TrainConfig) -> None:
    """Fine-tune: the weights of a checkpoint of the same shape."""
    import torch

    try:
        checkpoint = torch.load(cfg.init, map_location="cpu")
    except Exception:  # torch raises many kinds for a file that is not a checkpoint
        checkpoint = None
    if not isinstance(checkpoint, dict) or not {"widths", "state_dict"} <= checkpoint.keys():
        raise TrainInputError(f"{cfg.init}: not a rownet.pt checkpoint")
    # checkpoints before 2026-12-14 (the shipped one) name only the widths; the network is fully
    # convolutional, so a checkpoint trained at another input size is fine-tuned at this one
    shape = (list(checkpoint["widths"]), checkpoint.get("full_res", cfg.full_res))
    if shape != (list(cfg.widths), cfg.full_res):
        raise TrainInputError(
            f"{cfg.init}: a network of another shape (widths {shape[0]}, full-resolution head {shape[1]}); "
            "train it with the same --half-res-head"
        )
    try:
        model.load_state_dict(checkpoint["state_dict"])
    except RuntimeError:
        raise TrainInputError(f"{cfg.init}: its weights do not fit this network (another --half-res-head?)") from None
    print(f"starting from {cfg.init}", file=sys.stderr)


def _save(model, cfg: TrainConfig, images, history: list, t_start: float) -> dict:
    """rownet.pt, rownet.onnx and training.json in the output folder."""
    import torch

    from training.export import export_onnx
    from training.unet import count_parameters

    cfg.out.mkdir(parents=True, exist_ok=True)
    model.eval()
    checkpoint = {"widths": list(cfg.widths), "full_res": cfg.full_res, "input_size": cfg.input_size, "state_dict": model.state_dict()}
    torch.save(checkpoint, cfg.out / "rownet.pt")
    from navigator.perception.segment import SINGLE_PASS_KEY

    export_onnx(model, cfg.out / "rownet.onnx", cfg.input_size, {SINGLE_PASS_KEY: "off"} if cfg.distil else None)
    summary = {
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()},
        "parameters": count_parameters(model),
        "train_frames": int(len(images)),
        "minutes": round((time.time() - t_start) / 60, 1),
        "history": history,
        "torch": torch.__version__,
    }
    summary["config"]["data"] = [str(d) for d in cfg.data]
    (cfg.out / "training.json").write_text(json.dumps(summary, indent=1))
    return summary


def train(cfg: TrainConfig) -> dict:
    import torch
    from torch.nn import functional as F

    from training.export import to_tensor
    from training.unet import RowUNet

    torch.manual_seed(cfg.seed)
    random.seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    torch.set_num_threads(cfg.threads)
    torch.use_deterministic_algorithms(True, warn_only=True)

    t_start = time.time()
    images, labels, sample_w, patches, weeds, draws = _training_data(cfg)
    val = load_split(cfg.val, cfg.limit, cfg.input_size) if cfg.val else None
    model = RowUNet(cfg.widths, full_res=cfg.full_res)
    if cfg.init is not None:
        _start_from(model, cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=1e-4)
    steps_per_epoch = draws // cfg.batch_size
    if steps_per_epoch == 0:
        raise TrainInputError(f"{draws} training frames are fewer than one batch of {cfg.batch_size}: lower --batch-size")
    total = cfg.epochs * steps_per_epoch
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=total, pct_start=0.1)
    pos_weight = torch.tensor(4.0)

    teacher = None
    if cfg.distil is not None:
        from training.distil import Teacher

        teacher = Teacher(cfg.distil, threads=cfg.threads)

    def loss_fn(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        bce = F.binary_cross_entropy_with_logits(logits, target, pos_weight=pos_weight)
        p = torch.sigmoid(logits)
        inter = (p * target).sum(dim=(1, 2, 3))
        dice = 1 - (2 * inter + 1) / (p.sum(dim=(1, 2, 3)) + target.sum(dim=(1, 2, 3)) + 1)
        return bce + dice.mean()

    history = []
    from tqdm import tqdm

    for epoch in range(cfg.epochs):
        model.train()
        losses = []
        bar = tqdm(
            _batches(len(images), draws, cfg.batch_size, rng, sample_w),
            desc=f"epoch {epoch + 1}/{cfg.epochs}",
            file=sys.stderr,
            leave=False,
        )
        for idx in bar:
            xs, ts = _samples(images, labels, idx, patches, weeds, cfg, rng)
            x = to_tensor(np.stack(xs))
            t = torch.from_numpy(np.stack(ts))[:, None]
            logits = model(x)
            loss = loss_fn(logits, t)
            if teacher is not None:
                soft = torch.from_numpy(teacher(xs, tuple(t.shape[2:])))
                soft_loss = F.binary_cross_entropy_with_logits(logits, soft, pos_weight=pos_weight)
                loss = (1 - cfg.distil_weight) * loss + cfg.distil_weight * soft_loss
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            losses.append(loss.item())
            bar.set_postfix(loss=f"{np.mean(losses[-20:]):.3f}")
        record = {"epoch": epoch + 1, "train_loss": float(np.mean(losses)), "elapsed_s": round(time.time() - t_start, 1)}
        if val is not None and ((epoch + 1) % 5 == 0 or epoch + 1 == cfg.epochs):
            record.update(evaluate_loss(model, val, loss_fn, cfg.full_res))
        history.append(record)
        print(json.dumps(record), file=sys.stderr)

    return _save(model, cfg, images, history, t_start)


def evaluate_loss(model, val: tuple[np.ndarray, np.ndarray], loss_fn, full_res: bool = False) -> dict:
    import torch

    from training.export import to_tensor

    model.eval()
    losses, inter, union = [], 0.0, 0.0
    with torch.inference_mode():
        for i in range(0, len(val[0]), 32):
            x = to_tensor(val[0][i : i + 32])
            t = torch.from_numpy(np.stack([label_to_target(lab, full_res) for lab in val[1][i : i + 32]]))[:, None]
            logits = model(x)
            losses.append(loss_fn(logits, t).item())
            pred = (logits > 0).float()
            inter += float((pred * t).sum())
            union += float(((pred + t) > 0).float().sum())
    return {"val_loss": float(np.mean(losses)), "val_iou": inter / max(union, 1.0)}
