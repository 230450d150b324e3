"""`rownav train` end to end on a tiny simulated set: reproducible from its seed, and the
exported ONNX model runs in the inference segmenter."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from navigator.cli import main  # noqa: E402
from navigator.perception.segment import RowSegmenter  # noqa: E402


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory):
    d = tmp_path_factory.mktemp("simset")
    assert main(["sim", "dataset", "--n", "8", "--out", str(d), "--seed", "5"]) == 0
    return d


def _train(out, data, seed):
    args = ["train", "--data", str(data), "--val", str(data), "--epochs", "1", "--batch-size", "4", "--seed", str(seed), "--out", str(out)]
    assert main(args) == 0
    return torch.load(out / "rownet.pt", weights_only=True)["state_dict"]


def test_training_is_reproducible_and_exports_a_usable_model(tiny_set, tmp_path):
    a = _train(tmp_path / "a", tiny_set, 3)
    b = _train(tmp_path / "b", tiny_set, 3)
    for k in a:
        assert torch.equal(a[k], b[k]), k
    c = _train(tmp_path / "c", tiny_set, 4)
    assert any(not torch.equal(a[k], c[k]) for k in a)
    summary = json.loads((tmp_path / "a" / "training.json").read_text())
    assert summary["history"][0]["epoch"] == 1 and "val_loss" in summary["history"][0]
    seg = RowSegmenter(tmp_path / "a" / "rownet.onnx")
    out = seg(np.zeros((300, 400, 3), np.uint8))
    assert np.isfinite(out.prob).all()


def test_train_rejects_a_folder_without_the_layout(tmp_path, capsys):
    assert main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "expected image/ and label/" in capsys.readouterr().err


def test_train_at_another_input_size(tiny_set, tmp_path):
    out = tmp_path / "small"
    args = ["train", "--data", str(tiny_set), "--epochs", "1", "--batch-size", "4", "--half-res-head", "--input-size", "128"]
    assert main(args + ["--val", str(tiny_set), "--out", str(out)]) == 0
    assert torch.load(out / "rownet.pt", weights_only=True)["input_size"] == 128
    seg = RowSegmenter(out / "rownet.onnx")
    assert seg.input_size == 128 and seg(np.zeros((480, 640, 3), np.uint8)).prob.shape == (64, 64)


def test_train_rejects_a_bad_input_size(tiny_set, tmp_path, capsys):
    assert main(["train", "--data", str(tiny_set), "--input-size", "100", "--out", str(tmp_path / "o")]) == 2
    assert "--input-size" in capsys.readouterr().err
