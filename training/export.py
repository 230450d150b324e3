"""The bridge from PyTorch to the runtime: batches as tensors, and the ONNX export that
``navigator.perception.segment`` runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from navigator.perception.segment import INPUT_SIZE


def to_tensor(batch_rgb: np.ndarray):
    """(N,H,W,3) uint8 RGB -> float tensor (N,3,H,W) in [0,1]."""
    import torch

    return torch.from_numpy(np.ascontiguousarray(batch_rgb.transpose(0, 3, 1, 2))).float().div_(255.0)


def export_onnx(model, path: Path, size: int = INPUT_SIZE, metadata: dict[str, str] | None = None) -> None:
    """The network as ONNX with a dynamic batch axis; ``metadata`` goes into the model's properties
    (how ``RowSegmenter`` is to run it)."""
    import warnings

    import torch

    model.eval()
    dummy = torch.zeros(1, 3, size, size)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notices
        torch.onnx.export(
            model,
            dummy,
            str(path),
            input_names=["image"],
            output_names=["logits"],
            opset_version=17,
            dynamo=False,
            dynamic_axes={"image": {0: "batch"}, "logits": {0: "batch"}},
        )
    if metadata:
        import onnx

        proto = onnx.load(str(path))
        onnx.helper.set_model_props(proto, {**{p.key: p.value for p in proto.metadata_props}, **metadata})
        onnx.save(proto, str(path))
