import numpy as np
import pytest

from navigator.core.geometry import CameraIntrinsics
from navigator.perception.end_of_row import end_of_row
from navigator.perception.reentry import depth_at, reentry_point
from navigator.perception.triangle_scan import triangle_scan
from tests.helpers.synth import perspective_rows, x_on_line

VP = (256.0, -100.0)


@pytest.fixture()
def headland_view():
    m = perspective_rows(vp=VP, bottoms=(-44.0, 256.0, 556.0), y_start=200)
    line = triangle_scan(m)
    eor = end_of_row(m, line)
    assert eor.found
    return m, line, eor


@pytest.mark.parametrize("side,bottom", [("left", -44.0), ("right", 556.0)])
def test_reentry_point_on_the_next_row(headland_view, side, bottom):
    m, line, eor = headland_view
    rp = reentry_point(m, line, eor.y, side)
    assert rp.found
    assert rp.y == eor.y
    assert rp.x == pytest.approx(x_on_line(VP, bottom, eor.y), abs=4)
    assert (rp.x < line.x_at(eor.y)) == (side == "left")


def test_distance_to_next_row_from_depth(headland_view):
    m, line, eor = headland_view
    k = CameraIntrinsics.from_fov(512, 512, 69, 42)
    depth = np.full((256, 256), 2.5, np.float32)  # lower-resolution aligned depth
    depth[:5] = np.nan
    rp = reentry_point(m, line, eor.y, "left", depth, k)
    expected = abs((rp.x - k.cx) / k.fx * 2.5)
    assert rp.d_r == pytest.approx(expected, rel=0.02)
    assert rp.point_3d[2] == pytest.approx(2.5)


def test_no_depth_return_leaves_d_r_unknown(headland_view):
    m, line, eor = headland_view
    k = CameraIntrinsics.from_fov(512, 512, 69, 42)
    rp = reentry_point(m, line, eor.y, "right", np.full((512, 512), np.nan, np.float32), k)
    assert rp.found and rp.d_r is None


def test_no_next_row_on_that_side():
    m = perspective_rows(vp=VP, bottoms=(256.0, 556.0), y_start=200)  # nothing on the left
    line = triangle_scan(m)
    eor = end_of_row(m, line)
    assert not reentry_point(m, line, eor.y, "left").found
    assert reentry_point(m, line, eor.y, "right").found


def test_bad_side_is_an_error(headland_view):
    m, line, eor = headland_view
    with pytest.raises(ValueError):
        reentry_point(m, line, eor.y, "up")


def test_depth_at_ignores_invalid_values():
    d = np.array([[np.nan, 0.0, 2.0], [2.0, np.inf, 4.0], [0.0, 0.0, 0.0]], np.float32)
    assert depth_at(d, 1, 1, radius=1) == pytest.approx(2.0)
    assert depth_at(np.zeros((3, 3), np.float32), 1, 1) is None
