"""The photo-textured look: its texture bank, its frames, and the same ground truth as the stylised look."""

from __future__ import annotations

import numpy as np
import pytest

from navigator.robot.protocols import Pose2D
from navigator.robot.sim.field import FieldConfig, generate_field
from navigator.robot.sim.render import FieldRenderer
from navigator.robot.sim.textures import (
    BANK_PATH,
    CANOPY_SHARE,
    TextureBankError,
    build_bank,
    fit_to_canopy,
    load_bank,
    quilt,
    vegetation_mask,
)


def _frames(look: str, seed: int = 3, k: int = 2):
    f = generate_field(FieldConfig(rows=6, weeds={"enabled": True, "strength": 0.4}), seed)
    r = FieldRenderer(f, look=look)
    return [r.render(Pose2D(1.0 + 0.7 * i, float(f.row_y(2, 1.0)), 0.0), i) for i in range(k)], r


def test_the_shipped_bank_holds_plants_soil_and_grass_and_says_where_they_came_from():
    bank = load_bank()
    assert bank.plants.shape[1:] == (48, 48, 4) and len(bank.plants) >= 100
    assert bank.soil.shape[1:] == (64, 64, 3) and len(bank.soil) >= 50 and len(bank.grass) >= 10
    assert "rownav sim textures" in bank.about["command"] and bank.about["frames_used"] > 0
    assert BANK_PATH.stat().st_size < 8e6  # a few MB, not the dataset
    assert vegetation_mask(bank.plants[..., :3])[bank.plants[..., 3] > 200].mean() > 0.7  # the sprites are plants


def test_the_real_look_is_deterministic_for_a_seed_and_unlike_the_stylised_one():
    a, _ = _frames("real")
    b, _ = _frames("real")
    s, _ = _frames("stylised")
    for x, y in zip(a, b):
        assert np.array_equal(x.rgb, y.rgb) and np.array_equal(x.plants, y.plants)
    assert np.abs(a[0].rgb.astype(int) - s[0].rgb.astype(int)).mean() > 10


def test_the_ground_truth_is_the_same_in_both_looks():
    real, rr = _frames("real")
    styl, rs = _frames("stylised")
    for x, y in zip(real, styl):
        assert np.array_equal(x.skeleton, y.skeleton)  # the labelled rows
        assert np.array_equal(np.isnan(x.depth), np.isnan(y.depth))
        ground = ~(x.plants.astype(bool) | y.plants.astype(bool))
        assert np.allclose(x.depth[ground], y.depth[ground], equal_nan=True)  # the same ground, the same noise
    pose = Pose2D(2.0, float(rr.field.row_y(2, 2.0)), 0.0)
    assert rr.ground_truth(pose) == rs.ground_truth(pose)
    assert real[0].plants.any()  # the plants are drawn from the sprites


def _reach(sprite: np.ndarray, share: float = CANOPY_SHARE) -> float:
    size = sprite.shape[0]
    c = (size - 1) / 2
    yy, xx = np.mgrid[:size, :size]
    return float(np.quantile(np.hypot(xx - c, yy - c)[sprite[..., 3] > 127] / c, share))


def test_sprites_are_drawn_to_the_canopy_radius():
    bank = load_bank()
    fitted = fit_to_canopy(bank.plants)
    before = np.array([_reach(s) for s in bank.plants])
    after = np.array([_reach(s) for s in fitted])
    assert np.median(before) < 0.95  # cut with a margin: the plant fell short of its canopy
    miss = np.abs(after[before < 1.0] - 1.0)
    assert np.median(miss) < 0.03 and miss.max() < 0.1  # now it reaches it (to the pixel)
    assert np.array_equal(fitted[before >= 1.0], bank.plants[before >= 1.0])  # never shrunk
    # a disc of radius 0.5 is doubled; its colour is kept
    disc = np.zeros((1, 48, 48, 4), np.uint8)
    yy, xx = np.mgrid[:48, :48]
    disc[0][np.hypot(xx - 23.5, yy - 23.5) < 12] = (40, 160, 30, 255)
    big = fit_to_canopy(disc)[0]
    assert abs(_reach(big) - 1.0) < 0.08 and tuple(big[24, 24]) == (40, 160, 30, 255)


def test_the_real_look_draws_as_much_plant_as_the_stylised_one():
    """The same plants, the same canopy radius: within a third of the stylised look's plant pixels."""
    (real,), _ = _frames("real", k=1)
    (styl,), _ = _frames("stylised", k=1)
    share = real.plants.astype(bool).sum() / styl.plants.astype(bool).sum()
    assert 0.67 < share < 1.5, share


def test_quilting_covers_every_texel_and_wraps():
    rng = np.random.default_rng(0)
    patches = rng.integers(60, 200, size=(8, 64, 64, 3)).astype(np.uint8)
    tex = quilt(patches, 256, np.random.default_rng(1))
    assert tex.shape == (256, 256, 3) and tex.min() > 0.1  # no black holes
    assert np.array_equal(quilt(patches, 256, np.random.default_rng(1)), tex)


def test_a_folder_without_frames_is_one_clear_error(tmp_path):
    with pytest.raises(TextureBankError, match="no frames"):
        build_bank(tmp_path)
    (tmp_path / "bank.npz").write_bytes(b"not a bank")
    with pytest.raises(TextureBankError, match="not a texture bank"):
        load_bank(tmp_path / "bank.npz")
    with pytest.raises(TextureBankError, match="no texture bank"):
        load_bank(tmp_path / "missing.npz")


def test_the_bank_command_on_a_handful_of_frames(tmp_path, shared_data, capsys):
    from navigator.cli import main

    shared_train = shared_data / "train"
    out = tmp_path / "bank.npz"
    assert main(["sim", "textures", "--data", str(shared_train), "--out", str(out), "--frames", "12"]) == 0
    bank = load_bank(out)
    assert len(bank.plants) > 0 and len(bank.soil) > 0 and len(bank.grass) > 0
    assert 0 < bank.about["frames_used"] <= 12 and "wrote" in capsys.readouterr().err
    f = generate_field(FieldConfig(rows=4), 0)
    frame = FieldRenderer(f, look="real", bank=bank).render(Pose2D(1.0, 0.0, 0.0))
    assert frame.plants.any()
    assert main(["sim", "textures", "--data", str(tmp_path), "--out", str(out)]) == 2
    assert "image/ and label/" in capsys.readouterr().err


def test_the_real_look_without_its_bank_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    from navigator.cli import main
    from navigator.robot.sim import textures

    monkeypatch.setattr(textures, "BANK_PATH", tmp_path / "gone.npz")
    for argv in (["trial", "--field", "tiny", "--look", "real", "--out", str(tmp_path / "t")], ["serve", "--look", "real"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "no texture bank" in err and "rownav sim textures" in err and "Traceback" not in err
    with pytest.raises(SystemExit) as exc:
        main(["trial", "--field", "tiny", "--look", "photo", "--out", str(tmp_path / "t")])
    assert exc.value.code == 2 and "invalid choice" in capsys.readouterr().err
