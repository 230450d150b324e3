import csv

import cv2
import numpy as np
import pytest

from navigator.cli import main
from navigator.evaluate.labels import central_labelled_row
from navigator.perception.imageio import read_image
from navigator.perception.orientation import turning_direction
from navigator.perception.pipeline import Detector
from navigator.perception.segment import ModelError, RowSegmenter
from navigator.perception.triangle_scan import triangle_scan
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


def test_real_frames_are_segmented_sensibly(shared_data, detector):
    """On unseen real frames the skeleton lies on the labelled rows and TSM finds the central
    one on nearly all of them (the full figures are in scripts/bench_perception.py)."""
    hits = 0
    names = [f"{i}.jpg" for i in range(20)]
    for name in names:
        img = read_image(shared_data / "test" / "image" / name)
        label = cv2.imread(str(shared_data / "test" / "label" / name), cv2.IMREAD_GRAYSCALE)
        det = detector(img)
        prob = det.mask
        lab = cv2.resize(label, prob.shape[::-1], interpolation=cv2.INTER_AREA) > 40
        near_label = cv2.dilate(lab.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        predicted = prob > 0.5
        assert 0.01 < predicted.mean() < 0.25, name
        assert (predicted & near_label).sum() / predicted.sum() > 0.6, name  # predictions lie on rows
        gt = central_labelled_row(label)
        s = img.shape[1] / label.shape[1]
        hits += (
            det.line.found
            and abs(det.line.angle_deg - gt.angle_deg) < 5
            and abs(det.line.bottom_x - gt.bottom_x * s) < 25 * img.shape[1] / 512
        )
    assert hits >= 17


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


@pytest.mark.parametrize(
    "row,heading,expected",
    [(0, 0.0, "left"), (0, np.pi, "right"), (19, 0.0, "right"), (19, np.pi, "left"), (9, 0.0, "none"), (10, np.pi, "none")],
)
def test_turning_direction_on_simulated_edge_and_middle_rows(detector, row, heading, expected):
    """Next to the field edge (grass verge beyond the outermost row) the robot must turn
    towards the field; in the middle of the field neither way is signalled."""
    f = generate_field(load_field_config("paper-sugar-beet"), 7)
    r = FieldRenderer(f)
    x = 0.5 if heading == 0.0 else 5.5
    frame = r.render(Pose2D(x, float(f.row_y(row, x)), heading), 0)
    assert detector(frame.rgb).turn.turn == expected


@pytest.mark.parametrize("frame", ["693", "694", "696", "697"])
def test_real_tramline_frames_are_no_field_edge(shared_data, detector, frame):
    """Real CRDLD train frames looking along a tyre track, the central row by the image border:
    O_F called a field edge on the side out of view, on the network's mask and the labels alike."""
    img = cv2.resize(read_image(shared_data / "train" / "image" / f"{frame}.jpg"), (512, 512))
    assert detector(img).turn.turn == "none"
    label = cv2.imread(str(shared_data / "train" / "label" / f"{frame}.jpg"), cv2.IMREAD_GRAYSCALE)
    assert turning_direction(label, triangle_scan(label)).turn == "none"
