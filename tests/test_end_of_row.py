import numpy as np
import pytest

from navigator.perception.end_of_row import end_of_row, rows_beyond
from navigator.perception.triangle_scan import triangle_scan
from tests.helpers.synth import perspective_rows


def test_rows_ending_on_a_headland():
    m = perspective_rows(y_start=200)
    r = triangle_scan(m)
    e = end_of_row(m, r)
    assert e.found
    assert e.y == pytest.approx(200, abs=6)


def test_rows_running_to_the_top_have_no_end():
    m = perspective_rows()
    assert not end_of_row(m, triangle_scan(m)).found


def test_a_gap_in_the_central_row_is_not_an_end():
    m = perspective_rows(ends={1: 250})  # only the central row stops; its neighbours go on
    r = triangle_scan(m)
    assert r.found
    assert not end_of_row(m, r).found


def test_end_near_the_horizon_is_not_reported():
    m = perspective_rows(y_start=40)
    assert not end_of_row(m, triangle_scan(m)).found


def test_no_row_no_end():
    m = np.zeros((512, 512), np.uint8)
    assert not end_of_row(m, triangle_scan(m)).found


def test_beyond_a_headland_the_mask_is_empty_beyond_a_gap_across_the_rows_it_is_not():
    headland = perspective_rows(y_start=200)
    above, below = rows_beyond(headland, 200)
    assert above < 0.001 and below > 0.01
    # every row has a gap from y = 175 to 200 (a gap across several rows): the rows resume beyond
    gap = np.maximum(perspective_rows(y_start=200), perspective_rows(y_start=0) * (np.arange(512) < 175)[:, None])
    above, below = rows_beyond(gap, 200)
    assert above > 0.3 * below and above > 0.01
