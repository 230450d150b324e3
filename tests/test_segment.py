import csv

import cv2
import numpy as np
import pytest

from navigator.cli import main
from navigator.evaluate.labels import central_labelled_row
from navigator.perception.imageio import read_image
from navigator.perception.pipeline import Detector
from navigator.perception.segment import ModelError, RowSegmenter
from navigator.robot.protocols import Pose2D
from navigator.robot.sim.field import generate_field, load_field_config
from navigator.robot.sim.render import FieldRenderer


@pytest.fixture(scope="module")
def detector(weights):
    return Detector()


def test_committed_weights_load_and_run_on_any_size(weights):
    seg = RowSegmenter(weights)
    for shape in ((512, 512, 3), (480, 640, 3), (100, 333, 3)):
        out = seg(np.zeros(shape, np.uint8))
        assert out.prob.dtype == np.float32 and out.prob.shape == (seg.input_size // 2, seg.input_size // 2)
        assert out.scale_x == pytest.approx(shape[1] / out.prob.shape[1])
    with pytest.raises(ValueError):
        seg(np.zeros((64, 64), np.uint8))


def test_missing_weights_are_a_clear_error(tmp_path):
    with pytest.raises(ModelError, match="not found"):
        RowSegmenter(tmp_path / "none.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(ModelError, match="cannot load"):
        RowSegmenter(bad)


@pytest.mark.parametrize("name", ["0.jpg", "5.jpg", "17.jpg", "42.jpg"])
def test_real_frames_are_segmented_sensibly(shared_data, detector, name):
    """On unseen real frames the skeleton lies on the labelled rows and TSM finds the central one."""
    img = read_image(shared_data / "test" / "image" / name)
    label = cv2.imread(str(shared_data / "test" / "label" / name), cv2.IMREAD_GRAYSCALE)
    det = detector(img)
    prob = det.mask
    lab = cv2.resize(label, prob.shape[::-1], interpolation=cv2.INTER_AREA) > 40
    near_label = cv2.dilate(lab.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    predicted = prob > 0.5
    assert 0.01 < predicted.mean() < 0.25
    assert (predicted & near_label).sum() / predicted.sum() > 0.6  # predictions are on rows
    gt = central_labelled_row(label)
    s = img.shape[1] / label.shape[1]
    assert det.line.found
    assert abs(det.line.angle_deg - gt.angle_deg) < 5
    assert abs(det.line.bottom_x - gt.bottom_x * s) < 25 * img.shape[1] / 512


def test_detect_cli_on_a_simulated_frame(tmp_path, weights):
    r = FieldRenderer(generate_field(load_field_config("paper-sugar-beet"), 2))
    pose = Pose2D(0.5, 3.0, 0.03)  # row 5, slight heading error
    frame = r.render(pose, 0)
    top, bottom, _ = r.ground_truth(pose)
    d = tmp_path / "frames"
    d.mkdir()
    cv2.imwrite(str(d / "rgb_0.png"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
    (d / "notes.txt").write_text("ignored: not an image suffix")
    (d / "broken.jpg").write_bytes(b"\xff\xd8\xff\xe0 truncated")
    out = tmp_path / "det.csv"
    assert main(["detect", str(d), "--out", str(out)]) == 1  # the broken file is reported
    rows = list(csv.DictReader(open(out)))
    assert [r["image"] for r in rows] == ["rgb_0.png"]
    row = rows[0]
    assert abs(float(row["bottom_x"]) - bottom) < 25 * 640 / 512
    assert abs(float(row["angle_deg"]) - np.degrees(np.arctan2(bottom - top, 480))) < 5
    assert row["turn"] == "none"
    assert float(row["latency_ms"]) > 0
