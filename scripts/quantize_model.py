#!/usr/bin/env python
"""INT8 static quantisation of the row network with ONNX Runtime, calibrated on CRDLD train
frames (never on the test split the figures are reported on).

    python scripts/quantize_model.py [--weights navigator/perception/weights/rownet.onnx]
        [--train ../shared/data/crdld-rgbd/train] [--frames 64] [--seed 0]
        [--out navigator/perception/weights/rownet-int8.onnx]

QDQ format, weights per channel (int8), activations uint8, MinMax calibration over ``--frames``
train frames drawn with ``--seed``, preprocessed exactly as ``RowSegmenter`` does. The same
arguments give the same file. Before quantising, each upsampling whose output size the export
computes from a skip connection's shape at run time is given its fixed scale (the network's input
size is fixed): the same values, but ONNX Runtime then fuses the quantised graph without the
layout changes and float round trips around every upsampling (about 6 % of its time).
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
from navigator.perception.segment import DEFAULT_ONNX, INPUT_SIZE, INT8_ONNX  # noqa: E402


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


def static_resizes(source: str, out: str) -> int:
    """``source`` with every Resize that takes run-time ``sizes`` given constant ``scales`` instead
    (their ratio at the network's fixed input size, whole numbers only), written to ``out``; checked
    to give the same output on a random batch. Returns how many were changed."""
    import onnx
    import onnxruntime as ort
    from onnx import numpy_helper

    model = onnx.load(source)
    fixed = onnx.load(source)
    fixed.graph.input[0].type.tensor_type.shape.dim[0].dim_value = 1
    inferred = onnx.shape_inference.infer_shapes(fixed, data_prop=True).graph
    shapes = {v.name: [d.dim_value for d in v.type.tensor_type.shape.dim] for v in [*inferred.value_info, *inferred.input]}
    graph, changed = model.graph, 0
    for node in graph.node:
        if node.op_type != "Resize" or len(node.input) != 4 or not node.input[3]:
            continue
        before, after = shapes.get(node.input[0]), shapes.get(node.output[0])
        if not before or not after or 0 in before + after or any(b % a for a, b in zip(before, after)):
            continue
        name = f"{node.name.strip('/').replace('/', '_')}_static_scales"
        scales = np.array([b / a for a, b in zip(before, after)], np.float32)
        graph.initializer.append(numpy_helper.from_array(scales, name))
        node.input[2] = name
        del node.input[3]
        changed += 1
    while True:  # the shape arithmetic that fed the sizes, now unused
        used = {i for n in graph.node for i in n.input} | {o.name for o in graph.output}
        dead = [n for n in graph.node if not set(n.output) & used]
        if not dead:
            break
        for n in dead:
            graph.node.remove(n)
    del graph.value_info[:]
    onnx.checker.check_model(model)
    onnx.save(model, out)
    size = model_input_size(source)
    x = np.random.default_rng(0).random((2, 3, size, size), dtype=np.float32)
    ref, got = (ort.InferenceSession(p, providers=["CPUExecutionProvider"]).run(None, {"image": x})[0] for p in (source, out))
    if np.abs(ref - got).max() > 1e-4:
        raise SystemExit(f"the fixed-scale upsampling changed the network's output by {np.abs(ref - got).max():.2g}")
    return changed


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
    ap.add_argument("--out", default=str(INT8_ONNX))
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
        pre, static = Path(tmp) / "pre.onnx", Path(tmp) / "static.onnx"
        fixed = static_resizes(a.weights, str(static))
        # the symbolic shape pass cannot follow constant-scale Resizes of a symbolic batch; ONNX's
        # own shape inference, which quant_pre_process runs as well, can
        quant_pre_process(str(static), str(pre), skip_symbolic_shape=True)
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
    print(f"{a.out}: {Path(a.out).stat().st_size} bytes, calibrated on {len(frames)} frames of {root}; {fixed} upsamplings fixed")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
