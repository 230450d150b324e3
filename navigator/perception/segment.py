"""Crop-row skeleton segmentation: RGB frame -> skeleton probability map.

Inference runs the committed ONNX export with ONNX Runtime on the CPU (about 2.5x faster
than eager PyTorch here); the PyTorch checkpoint beside it is for training and fine-tuning.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

WEIGHTS_DIR = Path(__file__).parent / "weights"
# the network every command runs unless told otherwise (--weights, ROWNAV_WEIGHTS): the float one,
# what `rownav train` makes
DEFAULT_ONNX = WEIGHTS_DIR / "rownet.onnx"
# DEFAULT_ONNX in INT8, made by scripts/quantize_model.py: selectable, not the default (docs/MODEL.md)
INT8_ONNX = WEIGHTS_DIR / "rownet-int8.onnx"
INPUT_SIZE = 256
# ONNX metadata property: "off" for a network trained to run in one pass (a distilled student that
# learnt its teacher's mirror average, ``rownav train --distil``)
SINGLE_PASS_KEY = "rownav.mirror_average"


class ModelError(RuntimeError):
    """The segmentation weights are missing or unusable."""


@dataclass(frozen=True)
class SkeletonMap:
    """Skeleton probabilities at the network's output resolution, plus the scale back to
    the input image's pixels (x_in = x_map * scale_x, likewise y)."""

    prob: np.ndarray  # float32 (h, w) in [0, 1]
    scale_x: float
    scale_y: float


class RowSegmenter:
    """Skeleton segmentation of RGB frames of any size (resized to the network input).

    With ``flip`` (default) the frame and its mirror image go through the network together
    and the mirrored prediction is flipped back and averaged: rows are left-right symmetric
    structures, and the average is steadier where the network hesitates (2 % more frames
    within 5 deg / 25 px on the validation split). ``flip=None`` takes what the network's
    metadata says (``SINGLE_PASS_KEY``): a distilled network runs in one pass."""

    def __init__(self, onnx_path: Path | None = None, threads: int | None = None, flip: bool | None = None) -> None:
        path = Path(onnx_path or weights_from_env())
        if not path.exists():
            raise ModelError(f"segmentation weights not found at {path}; train them with `rownav train`")
        threads = threads or min(2, os.cpu_count() or 1)
        self._session = open_session(path, threads)
        shape = self._session.get_inputs()[0].shape
        self.input_size = int(shape[2]) if isinstance(shape[2], int) else INPUT_SIZE
        self._batched = not isinstance(shape[0], int) or shape[0] != 1
        meta = self._session.get_modelmeta().custom_metadata_map
        self.flip = meta.get(SINGLE_PASS_KEY) != "off" if flip is None else flip
        self._mirror_worker: ThreadPoolExecutor | None = None
        if self.flip and threads >= 2:
            # the frame and its mirror image each on a thread of their own, start to end: a small
            # network's layers are too short to share between threads without waiting on each other
            self._session = open_session(path, threads // 2)
            self._mirror_worker = ThreadPoolExecutor(1, thread_name_prefix="rownet-mirror")
        self.path = path
        self(np.zeros((self.input_size, self.input_size, 3), np.uint8))  # warm-up: first runs are slow

    def preprocess(self, rgb: np.ndarray, mirrored: bool = False) -> np.ndarray:
        """The network's input batch: the frame at its input size, scaled to [0, 1], and with
        ``mirrored`` its mirror image after it (flipped in uint8, a quarter of the bytes)."""
        s = self.input_size
        small = cv2.resize(rgb, (s, s), interpolation=cv2.INTER_AREA)
        batch = np.stack([small, cv2.flip(small, 1)]) if mirrored else small[None]
        return batch.transpose(0, 3, 1, 2).astype(np.float32) * np.float32(1 / 255)

    def __call__(self, rgb: np.ndarray) -> SkeletonMap:
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"expected an RGB image (H,W,3), got shape {rgb.shape}")
        x = self.preprocess(rgb, mirrored=self.flip)
        if not self.flip:
            logits = self._session.run(None, {"image": x})[0][0, 0]
        else:
            out = self._run_pair(x)
            logits = 0.5 * (out[0, 0] + out[1, 0, :, ::-1])
        prob = 1.0 / (1.0 + np.exp(-logits))
        h, w = prob.shape
        return SkeletonMap(prob.astype(np.float32), rgb.shape[1] / w, rgb.shape[0] / h)

    def _run_pair(self, x: np.ndarray) -> np.ndarray:
        """The network's output for the frame and its mirror image (a batch of two)."""
        if self._mirror_worker is not None:
            mirror = self._mirror_worker.submit(self._session.run, None, {"image": x[1:]})
            first = self._session.run(None, {"image": x[:1]})[0]
            return np.concatenate([first, mirror.result()[0]])
        if self._batched:
            return self._session.run(None, {"image": x})[0]
        return np.concatenate([self._session.run(None, {"image": x[i : i + 1]})[0] for i in range(2)])


def weights_from_env() -> Path:
    """The network ``ROWNAV_WEIGHTS`` names for every command, ``DEFAULT_ONNX`` where it is unset
    or empty."""
    return Path(os.environ.get("ROWNAV_WEIGHTS") or DEFAULT_ONNX)


def check_weights(path: Path) -> None:
    """A ``ModelError`` unless ``path`` is a network ONNX Runtime loads."""
    if not path.is_file():
        raise ModelError(f"{path}: no such network file (the shipped ones: {DEFAULT_ONNX}, {INT8_ONNX})")
    open_session(path, 1)


def open_session(path: Path, threads: int):
    """An ONNX Runtime CPU session on ``threads`` threads; a bad file is a ``ModelError``."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    opts.log_severity_level = 3
    # no busy-waiting of ORT's threads after each run: the scans, the simulator and the server
    # share these two cores
    opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
    try:
        return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    except Exception as exc:  # noqa: BLE001 - any ORT load failure is a bad weights file
        raise ModelError(f"cannot load segmentation weights {path}: {exc}") from exc
