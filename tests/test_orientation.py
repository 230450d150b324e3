import math

import numpy as np
import pytest

from navigator.perception.orientation import OrientationConfig, is_last_row, turning_direction
from navigator.perception.triangle_scan import triangle_scan
from navigator.perception.view import neighbour_view_share, ray_length_in_view
from tests.helpers.synth import perspective_rows, x_on_line

VP = (256.0, 20.0)  # horizon inside the image, as on the real camera


def _decide(bottoms):
    m = perspective_rows(vp=VP, bottoms=bottoms)
    return turning_direction(m, triangle_scan(m))


def test_left_field_edge_turns_right():
    d = _decide((256.0, 540.0, 830.0))  # rows only to the right of the central row
    assert d.turn == "right"
    assert d.o_f < 1 / 6
    assert d.edge_side == "left"


def test_right_field_edge_turns_left():
    d = _decide((-320.0, -30.0, 256.0))
    assert d.turn == "left"
    assert d.o_f > 6
    assert d.edge_side == "right"


def test_middle_of_the_field_is_none():
    d = _decide((-320.0, -30.0, 256.0, 540.0, 830.0))
    assert d.turn == "none"
    assert 1 / 6 < d.o_f < 6


def test_no_rows_is_none():
    m = np.zeros((512, 512), np.uint8)
    d = turning_direction(m, triangle_scan(m))
    assert d.turn == "none" and math.isnan(d.o_f)


def test_single_row_without_neighbours_is_none():
    d = _decide((256.0,))
    assert d.turn == "none"


def test_last_row_when_the_edge_is_on_the_turning_side():
    d = _decide((-320.0, -30.0, 256.0))  # field edge on the right
    assert is_last_row(d, "right")
    assert not is_last_row(d, "left")
    assert not is_last_row(_decide((-320.0, -30.0, 256.0, 540.0, 830.0)), "right")


def _field_frame(grass_left: bool):
    """A 512 px frame and mask: rows from a vanishing point, soil between; with ``grass_left``
    the outermost "row" on the left is the boundary of a grass verge, as a network marks it."""
    import cv2

    from tests.helpers.synth import perspective_rows

    bottoms = (-60.0, 120.0, 256.0, 392.0, 572.0)
    mask = perspective_rows(vp=(256.0, -60.0), bottoms=bottoms)
    rgb = np.full((512, 512, 3), (110, 90, 75), np.uint8)  # soil
    if grass_left:
        poly = np.array([[0, 0], [256 + (120 - 256) * 60 / 571, 0], [120, 511], [0, 511]], np.int32)
        cv2.fillPoly(rgb, [poly], (60, 140, 40))  # grass beyond the row at x=120
        mask = perspective_rows(vp=(256.0, -60.0), bottoms=bottoms[1:])  # no crop row beyond: the verge edge is "a row"
    return rgb, mask


def test_a_verge_beyond_the_outermost_row_is_not_a_row():
    from navigator.perception.orientation import turning_direction
    from navigator.perception.triangle_scan import triangle_scan

    rgb, mask = _field_frame(grass_left=True)
    line = triangle_scan(mask)
    without = turning_direction(mask, line)  # the mask alone: a row on each side, symmetric enough
    with_rgb = turning_direction(mask, line, rgb=rgb)
    assert with_rgb.peak_left < without.peak_left
    assert with_rgb.turn == "right"  # the field edge is on the left


def test_soil_beyond_the_outermost_row_changes_nothing():
    from navigator.perception.orientation import turning_direction
    from navigator.perception.triangle_scan import triangle_scan

    rgb, mask = _field_frame(grass_left=False)
    line = triangle_scan(mask)
    a, b = turning_direction(mask, line), turning_direction(mask, line, rgb=rgb)
    assert a.turn == b.turn == "none" and a.peak_left == b.peak_left and a.peak_right == b.peak_right


def test_vegetation_index():
    from navigator.perception.orientation import vegetation

    img = np.array([[[60, 140, 40], [110, 90, 75], [200, 200, 200]]], np.uint8)
    assert vegetation(img, 0.06).tolist() == [[True, False, False]]


def _edge_row_on_the_right():
    """Soft network-like map: the robot's row and two rows to its left; the field ends on the right."""
    import cv2

    mask = perspective_rows(vp=VP, bottoms=(-320.0, -30.0, 256.0)).astype(np.float32) / 255
    return cv2.GaussianBlur(mask, (0, 0), 1.5) / cv2.GaussianBlur(mask, (0, 0), 1.5).max()


def test_a_faint_line_beyond_the_edge_row_is_not_a_row():
    """A response well below the network's decision level (a verge's foot, a line of weeds)
    beyond the outermost row must not make an edge row look like a middle one."""
    import cv2

    from navigator.perception.orientation import OrientationConfig

    mask = _edge_row_on_the_right()
    faint = np.zeros_like(mask)
    cv2.line(faint, (int(x_on_line(VP, 256.0, 60.0)) + 40, 60), (600, 511), 0.3, 12, cv2.LINE_AA)
    mask = np.maximum(mask, faint)
    line = triangle_scan(mask)
    assert turning_direction(mask, line).turn == "left"
    soft = turning_direction(mask, line, OrientationConfig(row_level=None))  # summing the soft map, as before
    assert soft.turn == "none" and soft.peak_right > 0


def test_the_central_rows_own_bent_pixels_are_not_a_neighbour():
    """A central row that bends or widens beside the TSM line (a large plant, a curve) is
    blanked with all its pixels, not just a straight band: rays grazing it find no row."""
    import cv2

    from navigator.perception.sweeps import without_central_row

    mask = _edge_row_on_the_right()
    x = x_on_line(VP, 256.0, 300.0)
    cv2.ellipse(mask, (int(x) + 14, 300), (22, 90), 0, 0, 360, 1.0, -1)  # a wide plant on the row's right
    line = triangle_scan(mask)
    band_only = without_central_row(mask, line)
    whole = without_central_row(mask, line, row_level=0.5)
    cols = np.arange(512)[None, :]
    right_of_line = cols > (line.top_x + (line.bottom_x - line.top_x) * np.arange(512)[:, None] / 511)
    right_of_line[:40] = False  # above the vanishing point the drawn rows cross
    left_over = (band_only[right_of_line] >= 0.5).sum(), (whole[right_of_line] >= 0.5).sum()
    assert left_over[0] > 1000 and left_over[1] < 0.1 * left_over[0]  # what stays are the plant's tips
    assert turning_direction(mask, line).turn == "left"


# -- tramlines: a bare strip beside the row is not the field's edge ----------------------------------------

SPACING_PX = 290.0  # at the image's bottom row


def _tramline_frame(unsown: int, canopy: bool):
    """Rows every SPACING_PX from a vanishing point, the central one at x=256; on the right,
    ``unsown`` rows are missing (a tramline's bare strip, 1-2 spacings of soil beyond the
    central row's neighbour line) and the rows resume beyond it. With ``canopy`` the crop
    beyond the strip has closed over the soil between its rows (dense green)."""
    import cv2

    left = (256.0 - 2 * SPACING_PX, 256.0 - SPACING_PX)
    right = tuple(256.0 + k * SPACING_PX for k in range(unsown + 1, unsown + 4))
    mask = perspective_rows(vp=VP, bottoms=(*left, 256.0, *right))
    rgb = np.full((512, 512, 3), (110, 90, 75), np.uint8)
    if canopy:
        b = 256.0 + (unsown + 0.5) * SPACING_PX  # half a spacing short of the first row beyond the strip
        poly = np.array([[x_on_line(VP, b, 0.0), 0], [511, 0], [511, 511], [b, 511]], np.int32)
        cv2.fillPoly(rgb, [poly], (60, 140, 40))
    return rgb, mask


@pytest.mark.parametrize("unsown", [1, 2])
@pytest.mark.parametrize("canopy", [False, True])
def test_rows_beyond_a_bare_strip_are_not_the_field_edge(unsown, canopy):
    rgb, mask = _tramline_frame(unsown, canopy)
    line = triangle_scan(mask)
    d = turning_direction(mask, line, rgb=rgb)
    assert d.turn == "none", d
    assert d.peak_right > 0  # the rows beyond the strip were counted


def test_a_true_edge_with_a_verge_is_still_the_edge():
    rgb, mask = _field_frame(grass_left=True)
    d = turning_direction(mask, triangle_scan(mask), rgb=rgb)
    assert d.edge_side == "left"


@pytest.mark.parametrize(
    "vp, bottoms, unchecked",
    [((470.0, 20.0), (-190.0, 150.0, 490.0), "left"), ((42.0, 20.0), (22.0, 362.0, 702.0), "right")],
)
def test_no_edge_is_called_on_a_side_the_image_does_not_show(vp, bottoms, unchecked):
    """The camera looks along a tyre track: the central row runs by an image border, and a row
    beyond it could not be in view (CRDLD train 693-697), so finding none there is no field edge."""
    m = perspective_rows(vp=vp, bottoms=bottoms)
    line = triangle_scan(m)
    assert turning_direction(m, line, OrientationConfig(min_view=None)).turn == unchecked
    assert turning_direction(m, line).turn == "none"


def test_an_edge_beside_a_row_off_centre_is_still_the_edge():
    """A row beyond the central one would be in view for most of the length of the row seen on
    the other side: none there is the field edge."""
    m = perspective_rows(vp=VP, bottoms=(-420.0, -90.0, 470.0))
    line = triangle_scan(m)
    assert line.bottom_x > 440  # the central row runs towards the bottom right corner
    assert turning_direction(m, line).turn == "left"


def test_the_view_share_of_a_symmetric_neighbour():
    from navigator.perception.triangle_scan import RowLine

    line = RowLine(True, 256.0, 256.0, 256.0, 20.0, 512, 512, 1.0, 1.0, 0)
    seen = np.array([0.0, 300.0])  # a row leaving A down to the left border
    assert neighbour_view_share(line, seen, 512, 512) == pytest.approx(1.0, abs=0.01)
    off = RowLine(True, 500.0, 500.0, 500.0, 20.0, 512, 512, 1.0, 1.0, 0)
    assert neighbour_view_share(off, np.array([100.0, 511.0]), 512, 512) < 0.1
    assert ray_length_in_view(10.0, 0.0, 0.0, 512, 512) == pytest.approx(511.0)
