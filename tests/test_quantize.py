"""The INT8 network (``scripts/quantize_model.py``): the shipped file loads and finds the rows the
float network finds, and the script makes the same file from the same arguments."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from navigator.core.paths import shared_dataset
from navigator.perception.imageio import list_images, read_image
from navigator.perception.pipeline import Detector
from navigator.perception.segment import DEFAULT_ONNX

ROOT = Path(__file__).resolve().parent.parent
INT8 = DEFAULT_ONNX.with_name("rownet-int8.onnx")
DATA = shared_dataset()
needs_data = pytest.mark.skipif(DATA is None, reason="needs ../shared/data/crdld-rgbd (the CRDLD frames)")


@needs_data
def test_the_int8_network_finds_the_rows_the_float_one_finds():
    frames = [cv2.resize(read_image(p), (512, 512)) for p in list_images(DATA / "test" / "image")[:12]]
    fp, q8 = Detector(weights=DEFAULT_ONNX, threads=1), Detector(weights=INT8, threads=1)
    angles = []
    for rgb in frames:
        a, b = fp(rgb), q8(rgb)
        assert a.line.found == b.line.found
        if a.line.found:
            angles.append(abs(a.line.angle_deg - b.line.angle_deg))
        assert np.corrcoef(a.mask.ravel(), b.mask.ravel())[0, 1] > 0.95
    assert np.median(angles) < 0.5


@needs_data
def test_the_same_arguments_make_the_same_file(tmp_path):
    outs = []
    for i in range(2):
        out = tmp_path / f"q{i}.onnx"
        args = [sys.executable, "scripts/quantize_model.py", "--frames", "6", "--seed", "3", "--out", str(out)]
        subprocess.run(args, cwd=ROOT, check=True, capture_output=True, timeout=300)
        outs.append(out.read_bytes())
    assert outs[0] == outs[1] and len(outs[0]) < DEFAULT_ONNX.stat().st_size / 2
