"""Camera geometry: the ground projection and its inverse, and the row spacing seen from a row."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from navigator.core.geometry import image_line_from_row_pose, row_pose_from_image_line
from navigator.perception.spacing import lateral_histogram, neighbour_masses, spacing_from_histogram
from navigator.perception.triangle_scan import RowLine
from tests.helpers.navsynth import MOUNT, H, K, W, line_for_row


@pytest.mark.parametrize(("heading_error", "lateral"), [(0.0, 0.0), (0.1, -0.2), (-0.15, 0.35), (0.05, 0.6)])
def test_the_image_line_of_a_row_pose_projects_back_to_that_pose(heading_error, lateral):
    top_x, bottom_x = image_line_from_row_pose(K, MOUNT, heading_error, lateral)
    rp = row_pose_from_image_line(K, MOUNT, top_x, bottom_x)
    assert rp.heading_error == pytest.approx(heading_error, abs=1e-9)
    assert rp.lateral_offset == pytest.approx(lateral, abs=1e-9)


def test_the_image_line_of_a_row_to_the_left_matches_the_ground_search():
    # a row 0.3 m to the robot's left, parallel: the robot is 0.3 m right of it (lateral -0.3)
    assert image_line_from_row_pose(K, MOUNT, 0.0, -0.3) == pytest.approx(line_for_row(0.3), abs=1e-6)


def test_ground_points_match_ground_point_and_optical_inverts_robot():
    us = np.array([10.0, 160.0, 300.0, 160.0])
    vs = np.array([230.0, 200.0, 150.0, 0.0])  # the last one is above the horizon
    g = MOUNT.ground_points(K, us, vs)
    for i in range(3):
        assert g[i] == pytest.approx(MOUNT.ground_point(K, us[i], vs[i]))
    assert np.isnan(g[3]).all() and MOUNT.ground_point(K, us[3], vs[3]) is None
    p = np.array([[0.3, -0.2, 1.5], [1.0, 0.5, 4.0]])
    back = np.array([MOUNT.to_robot(q) for q in p])
    assert MOUNT.to_optical(back) == pytest.approx(p)


def rows_mask(spacing: float, rows: range, heading: float = 0.0, offset: float = 0.0) -> np.ndarray:
    """A W x H mask with straight rows ``spacing`` apart, the robot ``offset`` left of row 0."""
    m = np.zeros((H, W), np.uint8)
    for k in rows:
        top, bottom = image_line_from_row_pose(K, MOUNT, heading, offset - k * spacing)
        cv2.line(m, (round(top), 0), (round(bottom), H - 1), 255, 1)
    return m


@pytest.mark.parametrize("spacing", [0.5, 0.6, 0.75, 0.9])
def test_the_row_spacing_is_found_from_the_rows_beside_the_central_one(spacing):
    hist = None
    for heading, offset in ((0.0, 0.0), (0.04, 0.03), (-0.03, -0.04)):
        m = rows_mask(spacing, range(-3, 4), heading, offset)
        top, bottom = image_line_from_row_pose(K, MOUNT, heading, offset)
        h = lateral_histogram(m, K, MOUNT, RowLine(True, top, bottom, top, 0.0, W, H, 0.0, 1.0, 0))
        hist = h if hist is None else hist + h
    assert spacing_from_histogram(hist) == pytest.approx(spacing, abs=0.03)


def test_rows_on_one_side_only_still_give_the_spacing():
    m = rows_mask(0.6, range(0, 4))  # a field edge on the robot's left
    top, bottom = image_line_from_row_pose(K, MOUNT, 0.0, 0.0)
    hist = lateral_histogram(m, K, MOUNT, RowLine(True, top, bottom, top, 0.0, W, H, 0.0, 1.0, 0))
    assert spacing_from_histogram(hist) == pytest.approx(0.6, abs=0.03)


def test_no_spacing_without_a_row_beside_the_central_one():
    m = rows_mask(0.6, range(0, 1))
    top, bottom = image_line_from_row_pose(K, MOUNT, 0.0, 0.0)
    hist = lateral_histogram(m, K, MOUNT, RowLine(True, top, bottom, top, 0.0, W, H, 0.0, 1.0, 0))
    assert hist.sum() > 0 and spacing_from_histogram(hist) is None
    assert lateral_histogram(m, K, MOUNT, RowLine(False, width=W, height=H)) is None
    assert spacing_from_histogram(np.zeros(200)) is None


def test_neighbour_masses_tell_a_row_with_gaps_from_a_field_edge():
    top, bottom = image_line_from_row_pose(K, MOUNT, 0.0, 0.0)
    line = RowLine(True, top, bottom, top, 0.0, W, H, 0.0, 1.0, 0)
    rows = rows_mask(0.6, range(0, 4))  # rows 0.6 m apart to the robot's left, none to its right
    left, right = neighbour_masses(lateral_histogram(rows, K, MOUNT, line), 0.6)
    assert left > 0 and right == 0
    beside = rows_mask(0.6, range(-1, 0))  # a row on the right...
    beside[: int(0.75 * H)] = 0  # ...seen only near the robot (its plants missing further on)
    left, right = neighbour_masses(lateral_histogram(rows | beside, K, MOUNT, line), 0.6)
    assert 0 < right < left
