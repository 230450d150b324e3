"""`rownav train` end to end on a tiny simulated set: reproducible from its seed, and the
exported ONNX model runs in the inference segmenter."""

import json
from pathlib import Path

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


def test_train_refuses_fewer_frames_than_one_batch(tiny_set, tmp_path, capsys):
    assert main(["train", "--data", str(tiny_set), "--batch-size", "16", "--epochs", "1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "8 training frames are fewer than one batch of 16" in err and "Traceback" not in err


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


def _synthetic_field(s: int = 256):
    """Soil with five straight labelled rows converging to the top, the middle one central."""
    import cv2

    rgb = np.full((s, s, 3), (120, 100, 80), np.uint8)
    label = np.zeros((s, s), np.uint8)
    for top, bottom in ((100, -60), (114, 40), (128, 128), (142, 216), (156, 316)):
        cv2.line(label, (top, 0), (bottom, s - 1), 255, 1)
    return rgb, label


def test_verge_paste_covers_the_rows_beyond_a_kept_row_with_vegetation_and_drops_their_labels():
    from navigator.perception.orientation import vegetation
    from training.paste import _row_lines, paste_verge

    rgb, label = _synthetic_field()
    rows_before = len(_row_lines(label))
    green = np.zeros((200, 32, 32, 3), np.uint8)
    green[..., 1] = np.random.default_rng(0).integers(120, 200, size=(200, 32, 32))
    for seed in range(12):
        rng = np.random.default_rng(seed)
        img, lab = paste_verge(rgb, label, green, rng)
        changed = np.abs(img.astype(int) - rgb.astype(int)).sum(axis=2) > 30
        assert changed.mean() > 0.03  # a verge was pasted
        rows_after = _row_lines(lab)
        assert 1 <= len(rows_after) < rows_before  # covered rows leave the label...
        bottoms = [a * 255 + c for _, a, c in rows_after]
        assert min(abs(b - 128) for b in bottoms) < 3  # ...the central row never does
        # what was pasted is vegetation, and no labelled row is left under it
        assert vegetation(img, 0.06)[changed].mean() > 0.8
        assert ((lab >= 128) & erode(changed, 4)).sum() == 0


def test_a_row_the_verge_leaves_in_view_keeps_its_label():
    from training.paste import paste_verge

    rgb, label = _synthetic_field()
    green = np.zeros((200, 32, 32, 3), np.uint8)
    green[..., 1] = np.random.default_rng(0).integers(120, 200, size=(200, 32, 32))
    for seed in range(12):
        img, lab = paste_verge(rgb, label, green, np.random.default_rng(seed))
        changed = np.abs(img.astype(int) - rgb.astype(int)).sum(axis=2) > 30
        dropped = (label >= 128) & (lab < 128)
        # a label pixel leaves only under the verge: never a row's part still in view
        assert (dropped & ~dilate(changed, 2)).sum() == 0


def test_tramline_paste_lets_in_a_bare_strip_and_keeps_the_rows_beyond():
    import cv2

    from navigator.perception.orientation import vegetation
    from training.paste import _row_lines, paste_tramline

    s = 256
    rgb = np.full((s, s, 3), (120, 100, 80), np.uint8)
    label = np.zeros((s, s), np.uint8)
    for k in range(-3, 4):  # seven rows 40 px apart at the bottom, converging to the top
        cv2.line(label, (128 + 8 * k, 0), (128 + 40 * k, s - 1), 255, 1)
        cv2.line(rgb, (128 + 8 * k, 0), (128 + 40 * k, s - 1), (60, 140, 40), 5)  # plants along each row
    for seed in range(10):
        img, lab = paste_tramline(rgb, label, np.random.default_rng(seed))
        before, after = _row_lines(label), _row_lines(lab)
        assert 3 <= len(after) <= len(before)  # the rows beyond stay labelled (the far ones may leave the image)
        b_before = sorted(a * (s - 1) + c for _, a, c in before)
        b_after = sorted(a * (s - 1) + c for _, a, c in after)
        assert min(abs(b - 128) for b in b_after) < 3  # the central row is where it was
        gaps = np.diff(b_after)
        spacing = np.median(np.diff(b_before))
        assert gaps.max() > 1.8 * spacing  # a bare strip of two spacings or more beside a row...
        centre = int(np.argmin([abs(b - 128) for b in b_after]))
        neighbours = [gaps[centre - 1] if centre > 0 else np.inf, gaps[centre] if centre < len(gaps) else np.inf]
        assert min(neighbours) < 1.2 * spacing < 1.8 * spacing < max(neighbours)  # ...on one side of the central row
        assert vegetation(img, 0.06)[lab >= 128].mean() > 0.5  # the labels still lie on plants


def test_tramline_paste_leaves_a_frame_without_a_neighbour_alone():
    from training.paste import paste_tramline

    rgb = np.zeros((64, 64, 3), np.uint8)
    label = np.zeros((64, 64), np.uint8)
    label[:, 32] = 255
    img, lab = paste_tramline(rgb, label, np.random.default_rng(0))
    assert img is rgb and lab is label


def dilate(m: np.ndarray, r: int) -> np.ndarray:
    import cv2

    return cv2.dilate(m.astype(np.uint8), np.ones((2 * r + 1, 2 * r + 1), np.uint8)) > 0


def erode(m: np.ndarray, r: int) -> np.ndarray:
    """Inside ``m`` by ``r`` px, the image's border counting as outside."""
    import cv2

    k = np.ones((2 * r + 1, 2 * r + 1), np.uint8)
    return cv2.erode(m.astype(np.uint8), k, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0


def test_verge_paste_leaves_a_frame_with_a_single_row_alone():
    from training.paste import paste_verge

    rgb = np.zeros((64, 64, 3), np.uint8)
    label = np.zeros((64, 64), np.uint8)
    label[:, 32] = 255
    img, lab = paste_verge(rgb, label, np.full((4, 16, 16, 3), 200, np.uint8), np.random.default_rng(0))
    assert img is rgb and lab is label


def test_train_rejects_a_verge_paste_share_outside_0_1(tiny_set, tmp_path, capsys):
    assert main(["train", "--data", str(tiny_set), "--verge-paste", "1.5", "--out", str(tmp_path / "o")]) == 2
    assert "--verge-paste" in capsys.readouterr().err


def test_weed_paste_scatters_vegetation_between_the_rows_and_leaves_the_label_alone():
    import cv2

    from navigator.perception.orientation import vegetation
    from training.paste import paste_weeds

    rgb, label = _synthetic_field()
    green = np.zeros((200, 32, 32, 3), np.uint8)
    green[..., 1] = np.random.default_rng(0).integers(120, 200, size=(200, 32, 32))
    dist = cv2.distanceTransform((label < 128).astype(np.uint8), cv2.DIST_L2, 3)
    for seed in range(8):
        img, lab = paste_weeds(rgb, label, green, np.random.default_rng(seed))
        assert lab is label  # weeds are not rows
        changed = np.abs(img.astype(int) - rgb.astype(int)).sum(axis=2) > 30
        assert 0.002 < changed.mean() < 0.5  # weeds were scattered, the field is not covered
        assert vegetation(img, 0.06)[changed].mean() > 0.8
        assert not changed[dist <= 1.5].any()  # never on a labelled row


def test_train_rejects_a_weed_paste_share_outside_0_1(tiny_set, tmp_path, capsys):
    assert main(["train", "--data", str(tiny_set), "--weed-paste", "-0.1", "--out", str(tmp_path / "o")]) == 2
    assert "--weed-paste" in capsys.readouterr().err


def test_draw_weights_keep_the_folder_share_and_emphasise_the_named_frames():
    from training.data import draw_weights

    marked = np.array([True, True] + [False] * 6)
    w = draw_weights(marked, 0.7, 4.0)
    assert w.sum() == pytest.approx(0.7)
    assert w[0] == pytest.approx(4 * w[5])
    assert w[:2].sum() / w.sum() == pytest.approx(8 / 14)
    assert np.allclose(draw_weights(np.zeros(5, bool), 0.3, 4.0), 0.06)


def test_weed_patches_come_from_between_the_rows_never_from_a_row():
    from training.paste import weed_patches

    rgb, label = _synthetic_field()
    rng = np.random.default_rng(0)
    weedy = rgb.copy()
    weedy[rng.random(label.shape) < 0.5] = (60, 150, 50)  # a weed carpet everywhere ...
    weedy[label > 0] = (255, 0, 255)  # ... and rows of a colour no weed has
    patches = weed_patches(weedy[None], label[None], size=16)
    assert len(patches) > 20
    assert not (patches == (255, 0, 255)).all(axis=-1).any()  # no patch holds a labelled row
    bare = weed_patches(rgb[None], label[None], size=16)
    assert len(bare) == 0  # bare soil has no weeds to cut


def test_fine_tuning_starts_from_the_checkpoint(tiny_set, tmp_path):
    a = _train(tmp_path / "a", tiny_set, 3)
    args = ["train", "--data", str(tiny_set), "--val", str(tiny_set), "--epochs", "1", "--batch-size", "4", "--lr", "1e-9"]
    assert main(args + ["--init", str(tmp_path / "a" / "rownet.pt"), "--out", str(tmp_path / "b")]) == 0
    b = torch.load(tmp_path / "b" / "rownet.pt", weights_only=True)["state_dict"]
    for k in a:
        if a[k].is_floating_point() and "running" not in k:
            assert torch.allclose(a[k], b[k], atol=1e-5), k  # a vanishing learning rate leaves it where it started
    fresh = _train(tmp_path / "c", tiny_set, 4)
    assert any(not torch.allclose(a[k].float(), fresh[k].float(), atol=1e-3) for k in a)


def test_fine_tuning_at_another_input_size(tiny_set, tmp_path):
    """The network is fully convolutional: a checkpoint trained at 256 px is fine-tuned at 192."""
    args = ["train", "--data", str(tiny_set), "--val", str(tiny_set), "--epochs", "1", "--batch-size", "4", "--half-res-head"]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    assert main(args + ["--input-size", "192", "--init", str(tmp_path / "a" / "rownet.pt"), "--out", str(tmp_path / "b")]) == 0
    assert torch.load(tmp_path / "b" / "rownet.pt", weights_only=True)["input_size"] == 192
    assert RowSegmenter(tmp_path / "b" / "rownet.onnx").input_size == 192


def test_fine_tuning_refuses_a_checkpoint_of_another_shape(tiny_set, tmp_path, capsys):
    _train(tmp_path / "a", tiny_set, 3)  # a full-resolution head
    args = ["train", "--data", str(tiny_set), "--epochs", "1", "--half-res-head", "--init", str(tmp_path / "a" / "rownet.pt")]
    assert main(args + ["--out", str(tmp_path / "b")]) == 2
    assert "another shape" in capsys.readouterr().err
    assert main(["train", "--data", str(tiny_set), "--init", str(tmp_path / "nope.pt"), "--out", str(tmp_path / "b")]) == 2
    assert "no such checkpoint" in capsys.readouterr().err
    (tmp_path / "photo.pt").write_bytes(b"\xff\xd8 not a checkpoint")
    assert main(["train", "--data", str(tiny_set), "--init", str(tmp_path / "photo.pt"), "--out", str(tmp_path / "b")]) == 2
    assert "not a rownet.pt checkpoint" in capsys.readouterr().err


def test_emphasis_draws_named_frames_and_cuts_weeds_from_them(tiny_set, tmp_path, capsys):
    groups = tmp_path / "weeds.toml"
    groups.write_text('[dense_weeds]\nframes = ["0-2"]\n')
    args = ["train", "--data", str(tiny_set), "--val", str(tiny_set), "--epochs", "1", "--batch-size", "4"]
    args += ["--emphasis", str(groups), "--emphasis-factor", "5", "--weed-paste", "0.5", "--out", str(tmp_path / "o")]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "3 frames of" in err and "drawn 5x as often" in err and "weed patches" in err
    for bad, why in (('[x]\nframes = ["a-b"]\n', "not N or A-B"), ("[x\n", "not valid TOML"), ("[x]\nabout = 1\n", "needs frames")):
        groups.write_text(bad)
        assert main(args) == 2
        assert why in capsys.readouterr().err
    groups.write_text('[dense_weeds]\nframes = ["9000-9010"]\n')
    assert main(args) == 2
    assert "names none of the frames" in capsys.readouterr().err
    groups.write_text('[dense_weeds]\nframes = ["0-2"]\n')
    assert main(args[:-2] + ["--emphasis-factor", "0", "--out", str(tmp_path / "o")]) == 2
    assert "--emphasis-factor must be above 0" in capsys.readouterr().err


def test_a_distilled_network_learns_its_teacher_and_runs_in_one_pass(tiny_set, tmp_path):
    """--distil: the student's loss includes the teacher's mirror-averaged prediction; the export
    says so, the segmenter then runs it in one pass, and the INT8 script keeps the mark."""
    _train(tmp_path / "teacher", tiny_set, 3)
    teacher = tmp_path / "teacher" / "rownet.onnx"
    assert RowSegmenter(teacher).flip  # an ordinary network: the frame and its mirror image
    args = ["train", "--data", str(tiny_set), "--epochs", "1", "--batch-size", "4", "--seed", "3"]
    assert main(args + ["--distil", str(teacher), "--distil-weight", "1.0", "--out", str(tmp_path / "s")]) == 0
    student = RowSegmenter(tmp_path / "s" / "rownet.onnx")
    assert not student.flip
    assert RowSegmenter(tmp_path / "s" / "rownet.onnx", flip=True).flip  # the caller may still ask for both
    a = torch.load(tmp_path / "s" / "rownet.pt", weights_only=True)["state_dict"]
    b = torch.load(tmp_path / "teacher" / "rownet.pt", weights_only=True)["state_dict"]
    assert any(not torch.equal(a[k], b[k]) for k in a)  # the same seed without the teacher gives the teacher
    import importlib.util

    import onnx

    spec = importlib.util.spec_from_file_location("quantize_model", Path(__file__).parent.parent / "scripts" / "quantize_model.py")
    quantize_model = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(quantize_model)
    bare = onnx.load(str(tmp_path / "s" / "rownet.onnx"))
    del bare.metadata_props[:]
    onnx.save(bare, str(tmp_path / "bare.onnx"))
    assert RowSegmenter(tmp_path / "bare.onnx").flip
    quantize_model.keep_metadata(str(tmp_path / "s" / "rownet.onnx"), str(tmp_path / "bare.onnx"))
    assert not RowSegmenter(tmp_path / "bare.onnx").flip  # what a quantised copy of the student gets


@pytest.mark.parametrize(
    "extra, msg",
    [(["--distil", "nope.onnx"], "no such network"), (["--distil-weight", "0"], "--distil-weight")],
)
def test_distillation_arguments_are_checked(tiny_set, tmp_path, capsys, extra, msg):
    assert main(["train", "--data", str(tiny_set), "--out", str(tmp_path / "o"), *extra]) == 2
    assert msg in capsys.readouterr().err
