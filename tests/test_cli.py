import csv
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from navigator.cli import main
from navigator.perception.pipeline import CSV_COLUMNS
from tests.helpers.synth import perspective_rows


def _rows(path):
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == CSV_COLUMNS
        return list(reader)


@pytest.fixture()
def masks(tmp_path):
    d = tmp_path / "masks"
    d.mkdir()
    cv2.imwrite(str(d / "2.png"), perspective_rows(vp=(256.0, 20.0)))
    cv2.imwrite(str(d / "10.png"), np.zeros((480, 640), np.uint8))  # no row at all
    cv2.imwrite(str(d / "1.jpg"), cv2.resize(perspective_rows(vp=(256.0, 20.0), y_start=200), (1024, 1024)))
    return d


def test_tsm_folder_to_csv(masks, tmp_path):
    out = tmp_path / "out.csv"
    assert main(["tsm", str(masks), "--out", str(out)]) == 0
    rows = _rows(out)
    assert [r["image"] for r in rows] == ["1.jpg", "2.png", "10.png"]  # natural order
    by = {r["image"]: r for r in rows}
    r = by["2.png"]
    top, bottom = float(r["top_x"]), float(r["bottom_x"])
    assert bottom == pytest.approx(256, abs=2)
    assert float(r["angle_deg"]) == pytest.approx(np.degrees(np.arctan2(bottom - top, 512)), abs=3e-3)  # CSV rounding
    assert float(r["offset_px"]) == pytest.approx(bottom - 256, abs=1e-2)
    assert r["turn"] == "none" and r["eor_y"] == ""
    assert float(r["latency_ms"]) > 0
    # results are in the input image's own pixels
    big = by["1.jpg"]
    assert float(big["bottom_x"]) == pytest.approx(512, abs=5)
    assert float(big["eor_y"]) == pytest.approx(400, abs=14)
    empty = by["10.png"]
    assert empty["top_x"] == "" and empty["bottom_x"] == "" and empty["turn"] == "none"


def test_overlays_are_written_for_each_result(masks, tmp_path):
    ov = tmp_path / "ov"
    assert main(["tsm", str(masks), "--out", str(tmp_path / "o.csv"), "--overlays", str(ov)]) == 0
    pics = sorted(p.name for p in ov.iterdir())
    assert pics == ["1.png", "10.png", "2.png"]
    pic = cv2.imread(str(ov / "2.png"))
    assert pic.shape[:2] == (512, 512)
    assert (pic[:, :, 2].astype(int) - pic[:, :, 1] > 100).any()  # the red row line is drawn


def test_bad_files_are_reported_and_the_rest_written(masks, tmp_path, capsys):
    (masks / "garbage.png").write_bytes(b"this is not an image")
    good = (masks / "2.png").read_bytes()
    (masks / "truncated.png").write_bytes(good[: len(good) // 2])
    (masks / "empty.jpg").write_bytes(b"")
    out = tmp_path / "out.csv"
    rc = main(["tsm", str(masks), str(tmp_path / "missing.png"), "--out", str(out)])
    assert rc == 1
    err = capsys.readouterr().err
    for name in ("garbage.png", "truncated.png", "empty.jpg", "missing.png"):
        lines = [ln for ln in err.splitlines() if name in ln]
        assert len(lines) == 1 and lines[0].startswith("rownav: error:")
    assert "Traceback" not in err
    assert {r["image"] for r in _rows(out)} == {"1.jpg", "2.png", "10.png"}


def test_sim_render_writes_frames_and_ground_truth(tmp_path):
    out = tmp_path / "run"
    assert main(["sim", "render", "--field", "tiny", "--seed", "3", "--frames", "3", "--out", str(out)]) == 0
    for i in range(3):
        assert (out / f"rgb_{i}.png").exists() and (out / f"mask_{i}.png").exists()
        d = np.load(out / f"depth_{i}.npy")
        assert d.dtype == np.float32 and d.shape == (480, 640)
    with open(out / "gt.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == ["frame", "top_x", "bottom_x", "eor_y"]
        rows = list(reader)
    assert [r["frame"] for r in rows] == ["0", "1", "2"]
    assert all(abs(float(r["bottom_x"]) - 319.5) < 5 for r in rows)
    # deterministic: the same command gives the same bytes
    again = tmp_path / "again"
    main(["sim", "render", "--field", "tiny", "--seed", "3", "--frames", "3", "--out", str(again)])
    assert (out / "rgb_2.png").read_bytes() == (again / "rgb_2.png").read_bytes()
    np.testing.assert_array_equal(np.load(out / "depth_1.npy"), np.load(again / "depth_1.npy"))


def test_sim_dataset_layout(tmp_path):
    out = tmp_path / "ds"
    assert main(["sim", "dataset", "--n", "3", "--out", str(out)]) == 0
    for sub, ext, shape in (("image", "jpg", (512, 512, 3)), ("depth", "png", (512, 512)), ("label", "png", (256, 256))):
        files = sorted((out / sub).glob(f"*.{ext}"))
        assert len(files) == 3
        img = cv2.imread(str(files[0]), cv2.IMREAD_UNCHANGED)
        assert img.shape == shape


def test_user_mistakes_are_one_line_errors(tmp_path, capsys):
    assert main(["sim", "render", "--field", "nowhere", "--frames", "1", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "unknown field preset" in err and "Traceback" not in err
    assert main(["sim", "render", "--frames", "0", "--out", str(tmp_path / "x")]) == 2
    assert main(["tsm", str(tmp_path / "empty_dir_missing"), "--out", str(tmp_path / "o.csv")]) == 1


def test_entry_point_is_installed():
    exe = shutil.which("rownav")
    cmd = [exe] if exe else [sys.executable, "-m", "navigator.cli"]
    res = subprocess.run(cmd + ["--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0
    for sub in ("detect", "tsm", "train", "sim"):
        assert sub in res.stdout


def test_out_pointing_at_a_folder_and_overlays_at_a_file_are_clear_errors(masks, tmp_path, capsys):
    assert main(["tsm", str(masks), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is a folder" in err and "Traceback" not in err
    f = tmp_path / "file.png"
    f.write_bytes(b"x")
    assert main(["tsm", str(masks), "--out", str(tmp_path / "o.csv"), "--overlays", str(f)]) == 2
    assert "is a file" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["sim", "render", "--frames", "1", "--out", "{f}"],
        ["sim", "dataset", "--n", "1", "--out", "{f}"],
        ["train", "--data", "{d}", "--out", "{f}"],
        ["trial", "--field", "tiny", "--out", "{f}"],
    ],
)
def test_an_output_folder_that_is_a_file_is_a_clear_error(argv, tmp_path, capsys):
    f = tmp_path / "taken.txt"
    f.write_text("keep me")
    assert main([a.format(f=f, d=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err
    assert f"{f} exists and is not a folder" in err and "Traceback" not in err
    assert f.read_text() == "keep me"


def test_same_file_names_in_two_folders_stay_apart(tmp_path):
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        cv2.imwrite(str(tmp_path / sub / "1.png"), perspective_rows(vp=(256.0, 20.0)))
    out, ov = tmp_path / "o.csv", tmp_path / "ov"
    assert main(["tsm", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(out), "--overlays", str(ov)]) == 0
    assert [r["image"] for r in _rows(out)] == ["a/1.png", "b/1.png"]
    assert sorted(p.name for p in ov.iterdir()) == ["a__1.png", "b__1.png"]


def test_tsm_refuses_a_photo(tmp_path, capsys):
    rng = np.random.default_rng(0)
    photo = cv2.GaussianBlur(rng.integers(0, 255, (240, 320, 3), dtype=np.uint8), (0, 0), 3)
    cv2.imwrite(str(tmp_path / "photo.jpg"), photo)
    assert main(["tsm", str(tmp_path / "photo.jpg"), "--out", str(tmp_path / "o.csv")]) == 1
    assert "not a skeleton mask" in capsys.readouterr().err
    assert _rows(tmp_path / "o.csv") == []


@pytest.mark.parametrize(
    "argv,msg",
    [
        (["detect", "x.jpg", "--out", "o.csv", "--threads", "0"], "--threads"),
        (["detect", "x.jpg", "--out", "o.csv", "--threads", "-2"], "--threads"),
        (["sim", "render", "--out", "d", "--speed", "-1"], "--speed"),
        (["train", "--data", "nowhere", "--threads", "0"], "--threads"),
        (["train", "--data", "nowhere", "--epochs", "0"], "--epochs must be at least 1"),
        (["train", "--data", "nowhere", "--batch-size", "0"], "--batch-size must be at least 1"),
        (["train", "--data", "nowhere", "--limit", "0"], "--limit must be at least 1"),
        (["train", "--data", "nowhere", "--lr", "-0.1"], "--lr must be above 0"),
        (["train", "--data", "nowhere", "--weight", "0"], "--weight"),
        (["train", "--data", "nowhere", "--weight", "1", "--weight", "2"], "one positive sampling weight per --data folder"),
        (["sim", "dataset", "--n", "2", "--out", "d", "--size", "3"], "--size must be between 64 and 2048"),
    ],
)
def test_bad_numbers_are_refused(argv, msg, capsys):
    assert main(argv) == 2
    assert msg in capsys.readouterr().err


def test_version_help_and_bare_subcommands(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    import navigator

    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"rownav {navigator.__version__}"
    assert main(["sim"]) == 2
    err = capsys.readouterr().err
    assert "rownav sim render" in err and "sim_command" not in err
    with pytest.raises(SystemExit):
        main(["sim", "render", "--help"])
    out = capsys.readouterr().out
    assert "(default: 0)" in out and "(default 0.3)" in out


def test_overlay_caption_is_readable_text():
    from navigator.perception.overlay import draw_caption

    img = np.full((512, 512, 3), 200, np.uint8)
    draw_caption(img, "angle +1.0 deg   offset +3 px   turn none")
    box = img[6:40, 6:400]
    assert box.min() < 100 and box.max() == 255  # dark box, white glyphs


def test_tsm_profile_option(masks, tmp_path):
    out = tmp_path / "p.csv"
    assert main(["tsm", str(masks), "--out", str(out), "--tsm-profile", "paper"]) == 0
    by = {r["image"]: r for r in _rows(out)}
    assert float(by["2.png"]["bottom_x"]) == pytest.approx(256, abs=3)
    with pytest.raises(SystemExit):
        main(["tsm", str(masks), "--out", str(out), "--tsm-profile", "other"])


@pytest.mark.parametrize("bad", ["missing.onnx", "not-a-network.onnx"])
def test_a_bad_rownav_weights_is_one_line_before_anything_starts(bad, tmp_path, capsys, monkeypatch):
    (tmp_path / "not-a-network.onnx").write_text("hello")
    monkeypatch.setenv("ROWNAV_WEIGHTS", str(tmp_path / bad))
    assert main(["serve", "--port", "1", "--no-viser", "--no-rerun", "--data", str(tmp_path / "data")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rownav: error: ROWNAV_WEIGHTS:") and bad in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "data").exists()


def test_an_empty_rownav_weights_is_the_default_network(monkeypatch):
    from navigator.perception.segment import DEFAULT_ONNX, INT8_ONNX, weights_from_env

    monkeypatch.setenv("ROWNAV_WEIGHTS", "")
    assert weights_from_env() == DEFAULT_ONNX
    monkeypatch.setenv("ROWNAV_WEIGHTS", str(INT8_ONNX))
    assert weights_from_env() == INT8_ONNX
