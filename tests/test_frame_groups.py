"""Frame groups (the CRDLD frames of a field condition, found by looking) from TOML."""

import pytest

from navigator.perception.frame_groups import FrameGroupError, load_frame_groups


def test_ranges_and_single_frames(tmp_path):
    f = tmp_path / "g.toml"
    f.write_text('[weeds]\nabout = "x"\nframes = ["3-5", "9"]\n[shadow]\nframes = ["1"]\n')
    assert load_frame_groups(f) == {"weeds": {"3.jpg", "4.jpg", "5.jpg", "9.jpg"}, "shadow": {"1.jpg"}}


@pytest.mark.parametrize(
    "text, why",
    [
        ('[a]\nframes = ["x"]\n', "not N or A-B"),
        ("[a]\nframes = 3\n", "needs frames"),
        ("a = 1\n", "needs frames"),
        ("[a\n", "not valid TOML"),
    ],
)
def test_a_bad_file_says_where_and_why(tmp_path, text, why):
    f = tmp_path / "g.toml"
    f.write_text(text)
    with pytest.raises(FrameGroupError, match=why):
        load_frame_groups(f)


def test_a_missing_file(tmp_path):
    with pytest.raises(FrameGroupError, match="cannot read"):
        load_frame_groups(tmp_path / "none.toml")


def test_the_committed_groups_parse():
    from pathlib import Path

    scripts = Path(__file__).resolve().parent.parent / "scripts"
    conditions = load_frame_groups(scripts / "crdld_conditions.toml")
    assert len(conditions["dense_weeds"]) == 31
    weeds = load_frame_groups(scripts / "crdld_train_weeds.toml")
    assert len(weeds["dense_weeds"]) == 78
