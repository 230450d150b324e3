"""Navigation metrics against hand-computed trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigator.evaluate.metrics import (
    coverage_summary,
    row_traversals,
    switch_transition_errors,
    track_errors,
    transition_table,
)

ROW = np.array([[0.0, 0.0], [6.0, 0.0]])


def test_constant_offset_is_the_cross_track_error_with_no_heading_error():
    x = np.linspace(0, 6, 300)
    xte, head = track_errors(np.stack([x, np.full_like(x, 0.025)], 1), ROW)
    assert np.median(xte) == pytest.approx(0.025, abs=1e-6)
    assert np.max(np.degrees(head)) < 1e-6


def test_a_slanted_track_has_the_slope_as_heading_error():
    x = np.linspace(0, 6, 300)
    xte, head = track_errors(np.stack([x, 0.01 * x], 1), ROW)
    assert np.degrees(np.median(head)) == pytest.approx(math.degrees(math.atan(0.01)), abs=1e-3)
    assert np.median(xte) == pytest.approx(0.03, abs=1e-3)


def test_direction_of_travel_does_not_change_the_errors():
    x = np.linspace(6, 0, 300)
    xte, head = track_errors(np.stack([x, -0.01 * (6 - x)], 1), ROW)
    assert np.degrees(np.median(head)) == pytest.approx(math.degrees(math.atan(0.01)), abs=1e-3)


def test_the_spline_smooths_millimetre_jitter():
    rng = np.random.default_rng(0)
    x = np.linspace(0, 6, 600)
    y = 0.02 + rng.normal(0, 0.002, x.size)
    xte, head = track_errors(np.stack([x, y], 1), ROW)
    assert np.median(xte) == pytest.approx(0.02, abs=0.002)
    assert np.degrees(np.median(head)) < 0.3  # raw point-to-point angles would be several degrees


def test_errors_against_a_curved_row():
    xs = np.linspace(0, 6, 200)
    row = np.stack([xs, 0.2 * np.sin(xs / 2)], 1)
    # a track 3 cm to the left of the curve, along its normal
    dy = 0.1 * np.cos(xs / 2)
    n = np.stack([-dy, np.ones_like(dy)], 1) / np.sqrt(1 + dy**2)[:, None]
    xte, head = track_errors(row + 0.03 * n, row)
    assert np.median(xte) == pytest.approx(0.03, abs=0.002)
    assert np.degrees(np.median(head)) < 0.5


def test_traversal_coverage_and_overlap():
    x = np.linspace(-1, 7, 400)
    full = np.stack([x, np.full_like(x, 0.05)], 1)
    half = np.stack([np.linspace(3, 7, 200), np.full(200, 0.05)], 1)
    off = np.stack([x, np.full_like(x, 0.5)], 1)  # beside the row, outside the corridor
    traj = np.concatenate([full, off, half, off, full])
    ts = row_traversals(traj, ROW, 0, corridor=0.2)
    assert [round(t.coverage, 2) for t in ts] == [1.0, 0.5, 1.0]
    assert [t.full for t in ts] == [True, False, True]
    summary = coverage_summary([ts, []])
    assert summary["rows_total"] == 2 and summary["rows_traversed"] == 1
    assert summary["coverage_pct"] == 50.0
    assert summary["overlap_pct"] == 50.0  # one extra full pass over two rows
    assert summary["skipped_rows"] == [1] and summary["overlapped_rows"] == [0]


def test_switch_transition_errors_from_known_poses():
    L = 0.526
    poses = {
        "A": (3.2, 0.0, 0.0),
        "B": (6.0 - L / 2 + 0.10, 0.01, 0.0),  # front 10 cm past the row's end
        "C": (6.0 - L / 2 + 0.10 + 0.70, 0.01, 0.0),  # 70 cm further (intended 72.6)
        "D": (6.56, 0.01, math.radians(88.0)),  # 2° short of the quarter turn
        "E": (6.56, 0.63, math.radians(88.0)),  # 62 cm across for a 60 cm spacing
        "F": (6.56, 0.63, math.radians(180 + 3.0)),  # 3° past the reverse direction, towards the turn
    }
    e = switch_transition_errors(poses, 0.0, (6.0, 0.0), "left", 0.60, L, L + 0.2)
    assert e["A->B"] == pytest.approx(0.10)
    assert e["B->C"] == pytest.approx(0.70 - (L + 0.2))
    assert e["C->D"] == pytest.approx(-2.0)
    assert e["D->E"] == pytest.approx(0.02)
    assert e["E->F"] == pytest.approx(3.0)


def test_transition_table_alpha_normalises_by_the_largest_error_of_the_type():
    errs = [
        {"A->B": 0.20, "B->C": 0.05, "C->D": -2.0, "D->E": 0.10, "E->F": 4.0},
        {"A->B": 0.40, "B->C": 0.07, "C->D": 2.0, "D->E": -0.10, "E->F": 8.0},
    ]
    t = transition_table(errs)
    assert t["A->B"]["median"] == pytest.approx(30.0)  # cm
    assert t["A->B"]["alpha_pct"] == pytest.approx(100 * 30 / 40)
    assert t["B->C"]["median_abs"] == pytest.approx(6.0)
    assert t["C->D"]["median"] == pytest.approx(0.0)
    assert t["E->F"]["alpha_pct"] == pytest.approx(100 * 6 / 8)
    assert t["D->E"]["n"] == 2
