#!/usr/bin/env python
"""How segmentation time scales with the network's input resolution (same architecture,
ONNX Runtime on the CPU, 2 threads). Needs torch (for the export).

    python scripts/bench_resolution.py [--sizes 192 256 320 384 512]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> int:
    import onnxruntime as ort
    import torch

    from training.export import export_onnx
    from training.unet import RowUNet

    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[192, 256, 320, 384, 512])
    ap.add_argument("--runs", type=int, default=50)
    args = ap.parse_args()
    widths = (
        tuple(
            json.loads((Path(__file__).resolve().parent.parent / "navigator/perception/weights/training.json").read_text())["config"][
                "widths"
            ]
        )
        if (Path(__file__).resolve().parent.parent / "navigator/perception/weights/training.json").exists()
        else (16, 32, 48, 64, 96)
    )
    torch.manual_seed(0)
    model = RowUNet(widths).eval()
    out = {}
    for s in args.sizes:
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "m.onnx"
            export_onnx(model, path, size=s)
            so = ort.SessionOptions()
            so.intra_op_num_threads = 2
            so.log_severity_level = 3
            sess = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
            x = np.random.default_rng(0).random((1, 3, s, s), dtype=np.float32)
            for _ in range(5):
                sess.run(None, {"image": x})
            t = []
            for _ in range(args.runs):
                t0 = time.perf_counter()
                sess.run(None, {"image": x})
                t.append((time.perf_counter() - t0) * 1000)
        out[s] = round(float(np.median(t)), 2)
        print(f"{s}x{s}: {out[s]:.2f} ms", flush=True)
    print(json.dumps({"widths": list(widths), "median_ms_by_input_size": out}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
