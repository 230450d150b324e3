import math

import numpy as np

from navigator.perception.orientation import is_last_row, turning_direction
from navigator.perception.triangle_scan import triangle_scan
from tests.synth import perspective_rows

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
