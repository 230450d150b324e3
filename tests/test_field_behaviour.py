"""The field-scale automation with scripted detections: EOR confirmation, gaps, turning
direction votes, the last row."""

from __future__ import annotations

import math

import pytest

from navigator.behaviour.field import FieldNavigationConfig, FieldNavigator
from navigator.robot.protocols import Pose2D
from tests.navsynth import MOUNT, K, NoSimilarity, detection, frame, line_for_row, v_for_distance

DT = 0.1


def make(**cfg) -> FieldNavigator:
    return FieldNavigator(K, MOUNT, FieldNavigationConfig(**cfg), similarity=NoSimilarity())


def drive(nav: FieldNavigator, x: float, det_for_x, steps: int, events: list[str] | None = None):
    """Step along +x at the commanded speed with ``det_for_x(x)`` as each frame's detection."""
    out = None
    for i in range(steps):
        out = nav.step(DT, Pose2D(x, 0.0, 0.0), frame(i, i * DT), det_for_x(x))
        if events is not None:
            events.extend(out.events)
        x += out.cmd.linear * DT
        if nav.status.behaviour != "row_following":
            break
    return x, out


def eor_at(end: float, turn: str = "left"):
    def det(x: float):
        return detection(eor_y=v_for_distance(end - x), turn=turn)

    return det


def test_a_persistent_eor_within_reach_starts_the_switch():
    nav = make()
    x, _ = drive(nav, 0.0, eor_at(6.0), 400)
    assert nav.status.behaviour == "row_switching"
    # the switch starts when the EOR is about eor_trigger ahead, not when first seen
    assert 6.0 - x == pytest.approx(nav.config.eor_trigger, abs=0.15)
    assert nav.status.direction == "left" and nav.status.direction_source == "O_F"


def test_one_frame_of_eor_is_not_an_end_of_row():
    nav = make()
    calls = {"n": 0}

    def det(x):
        calls["n"] += 1
        return detection(eor_y=v_for_distance(2.0) if calls["n"] == 30 else None, turn="left")

    drive(nav, 0.0, det, 100)
    assert nav.status.behaviour == "row_following"


def test_eor_estimates_that_disagree_on_the_ground_do_not_confirm():
    nav = make()
    calls = {"n": 0}

    def det(x):
        calls["n"] += 1
        # an EOR that jumps around by a metre from frame to frame (noise, weeds)
        return detection(eor_y=v_for_distance(1.5 + (calls["n"] % 3) * 0.5), turn="left")

    drive(nav, 0.0, det, 60)
    assert nav.status.behaviour == "row_following"


def test_a_gap_short_of_the_known_row_length_is_doubted_and_slowed_for():
    nav = make()
    nav.row_length = 6.0  # learnt on the first row
    events: list[str] = []

    def det(x):
        # from x = 1.0 to 1.6 the row seems to end at 3.5 m (a gap); then it goes on
        return detection(eor_y=v_for_distance(3.5 - x) if 1.0 <= x < 1.6 else None, turn="none")

    x, out = drive(nav, 0.0, det, 150, events)
    assert nav.status.behaviour == "row_following"
    assert any("doubted" in e for e in events)
    assert any("was a gap" in e for e in events)
    assert out.cmd.linear == pytest.approx(nav.config.follow.speed)


def test_speed_drops_while_in_doubt():
    nav = make()
    nav.row_length = 6.0
    speeds = []
    x = 0.0
    for i in range(30):
        out = nav.step(DT, Pose2D(x, 0.0, 0.0), frame(i), detection(eor_y=v_for_distance(3.5 - x)))
        speeds.append(out.cmd.linear)
        x += out.cmd.linear * DT
    assert nav.status.eor_doubted
    assert speeds[-1] == pytest.approx(nav.config.doubt_speed)


def test_a_doubted_end_that_holds_long_enough_is_believed():
    nav = make(initial_turn="left")
    nav.row_length = 6.0
    x, _ = drive(nav, 0.0, eor_at(4.0), 600)
    assert nav.status.behaviour == "row_switching"


def test_no_field_edge_in_the_first_row_stops_with_a_cause():
    nav = make()
    _, out = drive(nav, 0.0, eor_at(6.0, turn="none"), 400)
    assert out.outcome is not None and out.outcome.startswith("failed: turn direction unknown")
    assert nav.status.behaviour == "failed"


def test_user_direction_overrides_o_f():
    nav = make(initial_turn="right")
    drive(nav, 0.0, eor_at(6.0, turn="left"), 400)
    assert nav.status.direction == "right" and nav.status.direction_source == "user"
    assert nav.switcher is not None and nav.switcher.plan.side == "right"


def test_user_row_count_marks_the_last_row():
    nav = make(initial_turn="left", rows=1)
    drive(nav, 0.0, eor_at(6.0), 400)
    assert nav.switcher is not None and nav.switcher.plan.finish


def test_o_f_marks_the_last_row_when_the_edge_is_on_the_turn_side():
    nav = make(initial_turn="left")
    nav.status.row_index = 1  # second row: the next turn is to the right
    # O_F says "turn left" in every frame: rows only to the left, the field edge on the right
    drive(nav, 0.0, eor_at(6.0, turn="left"), 400)
    assert nav.switcher is not None and nav.switcher.plan.side == "right" and nav.switcher.plan.finish


def test_a_middle_row_is_not_the_last():
    nav = make(initial_turn="left")
    nav.status.row_index = 5
    drive(nav, 0.0, eor_at(6.0, turn="none"), 400)
    assert nav.switcher is not None and not nav.switcher.plan.finish


def test_row_lost_without_an_end_fails_safely():
    nav = make(initial_turn="left")
    drive(nav, 0.0, lambda x: detection(), 5)
    events: list[str] = []
    x, out = drive(nav, 0.5, lambda x: detection(found=False), 600, events)
    assert out.cmd.linear == 0 and out.outcome is not None and "row lost" in out.outcome
    assert any("a gap?" in e for e in events)
    assert x - 0.5 == pytest.approx(nav.config.gap_travel, abs=0.4)  # drove on along the row first, then stopped


def test_a_gap_is_bridged_along_the_row_line_and_a_neighbour_is_not_picked_up():
    nav = make(initial_turn="left")
    events: list[str] = []
    neighbour = line_for_row(0.6)  # the next row, 60 cm to the left

    def det(x):
        if 1.0 <= x < 2.8:  # a 1.8 m gap in the row; only the neighbouring row is in view
            return detection(top_x=neighbour[0], bottom_x=neighbour[1])
        return detection()

    x, out = drive(nav, 0.0, det, 400, events)
    assert out.outcome is None and nav.status.behaviour == "row_following"
    assert any("a gap?" in e for e in events) and any("row found again" in e for e in events)
    assert x > 3.0


def test_line_for_row_matches_the_ground_projection():
    from navigator.geometry import row_pose_from_image_line

    top, bottom = line_for_row(-0.1)
    rp = row_pose_from_image_line(K, MOUNT, top, bottom)
    assert rp.lateral_offset == pytest.approx(0.1, abs=0.005) and abs(rp.heading_error) < 1e-3


def test_switch_plan_uses_the_row_frame():
    nav = make(initial_turn="left")
    # the robot is 3° left of the row: the TSM line leans accordingly; the plan's row heading
    # is the row's direction, not the robot's
    yaw = math.radians(3.0)
    x = 0.0
    for i in range(200):
        # a row along +x seen by a robot yawed left: the image line shifts right
        det = detection(top_x=160 + 233 * math.tan(yaw) / math.cos(math.radians(17)), bottom_x=160 + 233 * math.tan(yaw) * 0.9)
        det = detection(top_x=det.line.top_x, bottom_x=det.line.bottom_x, eor_y=v_for_distance(6.0 - x), turn="left")
        nav.step(DT, Pose2D(x, 0.0, yaw), frame(i), det)
        x += 0.03
        if nav.switcher is not None:
            break
    assert nav.switcher is not None
    assert abs(math.degrees(nav.switcher.plan.row_heading)) < 1.5
