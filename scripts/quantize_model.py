#!/usr/bin/env python
"""INT8 static quantisation of the row network with ONNX Runtime, calibrated on CRDLD train
frames (never on the test split the figures are reported on).

    python scripts/quantize_model.py [--weights navigator/perception/weights/rownet.onnx]
        [--train ../shared/data/crdld-rgbd/train] [--frames 64] [--seed 0]
        [--out navigator/perception/weights/rownet-int8.onnx]

QDQ format, weights per channel (int8), activations uint8, MinMax calibration over ``--frames``
train frames drawn with ``--seed``, preprocessed exactly as ``RowSegmenter`` does. The same
arguments give the same file.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from navigator.core.paths import shared_dataset  # noqa: E402
from navigator.perception.imageio import list_images, read_image  # noqa: E402
from navigator.perception.segment import DEFAULT_ONNX, INPUT_SIZE  # noqa: E402


def model_input_size(weights: str) -> int:
    """The square input the network takes, from its ONNX input shape."""
    import onnx

    dims = onnx.load(weights, load_external_data=False).graph.input[0].type.tensor_type.shape.dim
    return int(dims[2].dim_value) if len(dims) == 4 and dims[2].dim_value > 0 else INPUT_SIZE


def keep_metadata(source: str, out: str) -> None:
    """The source network's metadata properties (how it is to be run) on the quantised one."""
    import onnx

    props = {p.key: p.value for p in onnx.load(source, load_external_data=False).metadata_props}
    if props:
        q = onnx.load(out)
        onnx.helper.set_model_props(q, {**{p.key: p.value for p in q.metadata_props}, **props})
        onnx.save(q, out)


def calibration_frames(train: Path, n: int, seed: int, size: int = INPUT_SIZE) -> list[np.ndarray]:
    images = list_images(train / "image")
    if not images:
        raise SystemExit(f"no train frames under {train / 'image'}")
    pick = np.random.default_rng(seed).choice(len(images), min(n, len(images)), replace=False)
    out = []
    for i in sorted(pick):
        small = cv2.resize(read_image(images[i]), (size, size), interpolation=cv2.INTER_AREA)
        out.append(small.transpose(2, 0, 1)[None].astype(np.float32) * np.float32(1 / 255))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", default=str(DEFAULT_ONNX))
    ap.add_argument("--train", default=None)
    ap.add_argument("--frames", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(DEFAULT_ONNX.with_name("rownet-int8.onnx")))
    a = ap.parse_args()
    from onnxruntime.quantization import CalibrationDataReader, CalibrationMethod, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    root = Path(a.train) if a.train else (shared_dataset() / "train" if shared_dataset() else None)
    if root is None or not root.exists():
        print("the CRDLD train split was not found: pass --train", file=sys.stderr)
        return 2
    frames = calibration_frames(root, a.frames, a.seed, model_input_size(a.weights))

    class Frames(CalibrationDataReader):
        def __init__(self) -> None:
            self.it = iter({"image": f} for f in frames)

        def get_next(self):
            return next(self.it, None)

    with tempfile.TemporaryDirectory() as tmp:
        pre = Path(tmp) / "pre.onnx"
        quant_pre_process(a.weights, str(pre))
        quantize_static(
            str(pre),
            a.out,
            Frames(),
            quant_format=QuantFormat.QDQ,
            per_channel=True,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            calibrate_method=CalibrationMethod.MinMax,
        )
    keep_metadata(a.weights, a.out)
    print(f"{a.out}: {Path(a.out).stat().st_size} bytes, calibrated on {len(frames)} frames of {root}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
