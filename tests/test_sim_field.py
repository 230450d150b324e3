import numpy as np
import pytest

from navigator.robot.sim.field import FieldConfig, FieldConfigError, generate_field, load_field_config, preset_names


def test_presets_exist_and_load():
    names = preset_names()
    for name in ("paper-sugar-beet", "weedy", "gappy", "curved", "tiny"):
        assert name in names
        assert load_field_config(name).name == name


def test_paper_defaults():
    c = load_field_config("paper-sugar-beet")
    assert (c.row_spacing, c.seed_spacing, c.row_length, c.rows) == (0.60, 0.16, 6.0, 20)
    assert c.plant_height == 0.06 and c.plant_height_var == 0.03 and c.plant_orientation_var_deg == 145


def test_geometry_matches_the_config():
    c = load_field_config("paper-sugar-beet")
    f = generate_field(c, seed=3)
    assert f.present.shape[0] == 20
    ys = f.row_y(np.arange(20), 2.0)
    np.testing.assert_allclose(np.diff(ys), 0.60, atol=1e-9)
    spacing = np.diff(f.plant_x, axis=1)
    assert spacing.mean() == pytest.approx(0.16, abs=0.002)
    assert f.plant_x.min() >= 0 and f.plant_x.max() <= 6.0
    assert f.plant_height.min() >= 0.06 and f.plant_height.max() <= 0.09
    assert np.degrees(np.abs(f.plant_angle)).max() <= 145
    assert f.present.mean() > 0.9  # only a few seeds fail without the gap variation


def test_gaps_remove_plants_and_break_the_label():
    c = FieldConfig(rows=6, row_length=10.0, gaps={"enabled": True, "strength": 1.0, "length": 1.5, "per_row": 2.0})
    f = generate_field(c, seed=1)
    longest = 0.0
    for i in range(c.rows):
        xs = np.sort(f.plant_x[i][f.present[i]])
        longest = max(longest, float(np.diff(xs).max()))
    assert longest > 1.0  # at least one gap over a metre
    # the label does not run across a long gap
    i = int(np.argmax([np.diff(np.sort(f.plant_x[r][f.present[r]])).max() for r in range(c.rows)]))
    xs = np.sort(f.plant_x[i][f.present[i]])
    k = int(np.argmax(np.diff(xs)))
    mid = (xs[k] + xs[k + 1]) / 2
    assert not f.row_coverage[i, int(mid / f.cell)]


def test_irregular_spacing_and_curvature():
    c = FieldConfig(rows=8, irregular_spacing={"enabled": True, "strength": 1.0}, curvature={"enabled": True, "strength": 1.0})
    f = generate_field(c, seed=2)
    assert np.std(np.diff(f.row_y(np.arange(8), 0.0))) > 0.005
    assert np.ptp(f.row_y(0, np.linspace(0, 6, 50))) > 0.05


def test_same_seed_same_field():
    c = load_field_config("weedy")
    a, b = generate_field(c, 5), generate_field(c, 5)
    np.testing.assert_array_equal(a.plant_x, b.plant_x)
    assert not np.array_equal(a.plant_x, generate_field(c, 6).plant_x)


def test_bad_configs_are_clear_errors(tmp_path):
    with pytest.raises(FieldConfigError, match="unknown field preset"):
        load_field_config("no-such-field")
    bad = tmp_path / "bad.toml"
    bad.write_text("row_spacing = -1\n")
    with pytest.raises(FieldConfigError, match="row_spacing"):
        load_field_config(str(bad))
    broken = tmp_path / "broken.toml"
    broken.write_text("rows = [\n")
    with pytest.raises(FieldConfigError, match="invalid TOML"):
        load_field_config(str(broken))
