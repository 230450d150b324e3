"""The INT8 network (``scripts/quantize_model.py``): it is selectable beside the default, it finds the rows
the float network it was made from finds, and the script makes the same file from the same
arguments, with the upsamplings at a fixed scale."""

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
from navigator.perception.segment import DEFAULT_ONNX, INT8_ONNX, RowSegmenter

ROOT = Path(__file__).resolve().parent.parent
DATA = shared_dataset()
needs_data = pytest.mark.skipif(DATA is None, reason="needs ../shared/data/crdld-rgbd (the CRDLD frames)")


@needs_data
def test_the_int8_network_finds_the_rows_the_float_one_finds():
    frames = [cv2.resize(read_image(p), (512, 512)) for p in list_images(DATA / "test" / "image")[:12]]
    fp, q8 = Detector(threads=1), Detector(weights=INT8_ONNX, threads=1)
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
    import onnx

    graph = onnx.load_from_string(outs[0]).graph
    assert not [n for n in graph.node if n.op_type in ("Shape", "Gather")]  # no run-time sizes left


def test_the_default_network_is_the_float_one_and_the_int8_one_is_selectable(monkeypatch):
    monkeypatch.delenv("ROWNAV_WEIGHTS", raising=False)
    assert RowSegmenter(threads=1).path == DEFAULT_ONNX and DEFAULT_ONNX.name == "rownet.onnx"
    assert RowSegmenter(INT8_ONNX, threads=1).path == INT8_ONNX
    monkeypatch.setenv("ROWNAV_WEIGHTS", str(INT8_ONNX))
    assert RowSegmenter(threads=1).path == INT8_ONNX


def test_two_threads_give_the_same_probabilities_as_one():
    """At two threads the frame and its mirror image run side by side, each on a thread of its own."""
    rgb = np.random.default_rng(0).integers(0, 255, (240, 320, 3), np.uint8)
    for weights in (DEFAULT_ONNX, INT8_ONNX):
        one, two = RowSegmenter(weights, threads=1), RowSegmenter(weights, threads=2)
        assert two._mirror_worker is not None and one._mirror_worker is None
        assert np.array_equal(one(rgb).prob, two(rgb).prob)
