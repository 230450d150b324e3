"""The seven-state row switching machine, driven by scripted perception and an ideal robot."""

from __future__ import annotations

import math

import pytest

from navigator.behaviour.switch.machine import RowSwitcher
from navigator.behaviour.switch.plan import RowSwitchConfig, SwitchInput
from navigator.robot.protocols import Pose2D
from tests.helpers.switching import DT, IdealRobot, S, good_script, plan, run  # noqa: F401


def test_full_manoeuvre_visits_every_state_in_order():
    sw = RowSwitcher(plan())
    robot = IdealRobot(Pose2D(3.2, 0.0, 0.0))
    states, events = run(sw, robot, good_script())
    assert states == [S.A_EOR_DETECTED, S.B_EXIT_ROW, S.C_ENTER_HEADLAND, S.D_TURN_1, S.E_CROSS, S.F_TURN_2, S.G_REENTER, S.DONE]
    assert sw.d_r == pytest.approx(0.6)
    poses = dict((s.value, p) for s, p in sw.transitions)
    # B: the robot's front at the row's end (6 m): drop at 4.76 + blind zone (1.24 - L/2)
    c = RowSwitchConfig()
    assert poses["B"].x + c.robot_length / 2 == pytest.approx(6.0, abs=0.05)
    # C: L_R + clearance further
    assert poses["C"].x - poses["B"].x == pytest.approx(c.robot_length + c.clearance, abs=0.05)
    # D: turned 90° left, E: d_r across, F: facing back along the row
    assert math.degrees(poses["D"].yaw) == pytest.approx(90, abs=1)
    assert poses["E"].y == pytest.approx(0.6, abs=0.03)
    assert abs(math.degrees(poses["F"].yaw)) == pytest.approx(180, abs=1)
    # G: entered the next row past its end
    assert robot.pose.x < 6.0 - c.inside + 0.05
    assert any("re-entry point found" in e for e in events)


def test_right_turn_turns_clockwise():
    sw = RowSwitcher(plan(side="right"))
    robot = IdealRobot(Pose2D(3.2, 0.0, 0.0))
    states, _ = run(sw, robot, good_script(next_row_y=-0.6))
    assert states[-1] is S.DONE
    poses = dict((s.value, p) for s, p in sw.transitions)
    assert math.degrees(poses["D"].yaw) == pytest.approx(-90, abs=1)
    assert poses["E"].y == pytest.approx(-0.6, abs=0.03)


def test_heading_targets_come_from_the_row_frame_not_the_robot():
    # the robot is 4° off the row at A: the turns still square up to the row
    sw = RowSwitcher(plan())
    robot = IdealRobot(Pose2D(3.2, 0.0, math.radians(4)))
    run(sw, robot, good_script())
    poses = dict((s.value, p) for s, p in sw.transitions)
    assert math.degrees(poses["D"].yaw) == pytest.approx(90, abs=1)


def test_last_row_exits_into_the_headland_and_stops():
    sw = RowSwitcher(plan(finish=True))
    robot = IdealRobot(Pose2D(3.2, 0.0, 0.0))
    states, events = run(sw, robot, good_script())
    assert states == [S.A_EOR_DETECTED, S.B_EXIT_ROW, S.C_ENTER_HEADLAND, S.DONE]
    assert "field complete" in events


def test_no_reentry_point_and_no_fallback_fails_with_a_cause():
    sw = RowSwitcher(plan())
    states, _ = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), lambda s, p: {"row_found": True})
    assert states[-1] is S.FAILED
    assert sw.failure == "re-entry failed: no next row in view"


def test_no_reentry_point_uses_the_fallback_d_r():
    sw = RowSwitcher(plan(fallback_dr=0.55))
    script = good_script()
    states, events = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), lambda s, p: {} if s is S.A_EOR_DETECTED else script(s, p))
    assert states[-1] is S.DONE and sw.d_r == 0.55
    assert any("from earlier rows" in e for e in events)


def test_implausible_d_r_is_rejected():
    sw = RowSwitcher(plan(fallback_dr=0.6))
    script = good_script(next_row_y=3.0)  # 3 m across: not the next row
    states, events = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), script)
    assert any("rejected" in e for e in events) and sw.d_r == 0.6


def test_similarity_dropping_far_too_early_is_not_believed():
    sw = RowSwitcher(plan())
    robot = IdealRobot(Pose2D(3.2, 0.0, 0.0))
    run(sw, robot, good_script(similarity_drop_x=3.3))
    b = dict((s.value, p) for s, p in sw.transitions)["B"]
    assert b.x > 5.0  # not 2 m short of the row's end


def test_similarity_that_never_drops_hands_over_to_odometry():
    sw = RowSwitcher(plan())
    robot = IdealRobot(Pose2D(3.2, 0.0, 0.0))
    _, events = run(sw, robot, good_script(similarity_drop_x=99.0))
    assert "similarity did not drop: end of row by odometry" in events
    b = dict((s.value, p) for s, p in sw.transitions)["B"]
    c = RowSwitchConfig()
    assert b.x + c.robot_length / 2 == pytest.approx(6.0 + c.similarity_max_extra, abs=0.05)


def test_reentry_without_a_row_in_view_enters_on_odometry():
    script = good_script()
    sw = RowSwitcher(plan())
    robot = IdealRobot(Pose2D(3.2, 0.0, 0.0))
    states, events = run(sw, robot, lambda s, p: {} if s is S.G_REENTER else script(s, p))
    assert states[-1] is S.DONE and any("on odometry" in e for e in events)
    assert robot.pose.y == pytest.approx(0.6, abs=0.05)  # on the line of the next row
    assert robot.pose.x == pytest.approx(6.0 - RowSwitchConfig().blind_entry, abs=0.1)


def test_reentry_that_goes_nowhere_fails():
    cfg = RowSwitchConfig(blind_entry=99.0)  # never enter blind: only the search limit remains
    script = good_script()
    sw = RowSwitcher(plan(), cfg)
    states, _ = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), lambda s, p: {} if s is S.G_REENTER else script(s, p))
    assert states[-1] is S.FAILED and sw.failure == "re-entry failed: no row in view"


@pytest.mark.parametrize("state", ["A", "B", "C", "D", "E", "F", "G"])
def test_every_state_times_out_with_a_named_failure(state):
    timeouts = {s: 1e9 for s in "ABCDEFG"}
    timeouts[state] = 0.5
    cfg = RowSwitchConfig(timeouts=timeouts, reentry_frames=10**6)
    sw = RowSwitcher(plan(), cfg)
    robot = IdealRobot(Pose2D(3.2, 0.0, 0.0))
    script = good_script()

    def stuck(s, p):
        # in the state under test the robot makes no progress (a stuck wheel, no perception)
        return {} if s.value == state else script(s, p)

    for _ in range(5000):
        out = sw.step(SwitchInput(DT, robot.pose, **stuck(sw.state, robot.pose)))
        if not sw.active:
            break
        if sw.state.value != state:
            robot.apply(out.cmd)
    assert sw.state is S.FAILED
    assert sw.failure.startswith(f"row switch {state}: timed out")


def test_side_must_be_left_or_right():
    with pytest.raises(ValueError):
        RowSwitcher(plan(side="up"))


def test_a_re_entry_point_two_rows_away_is_rejected_against_the_row_spacing():
    # the next row's end lies in a gap: R is found on the row beyond it, 1.2 m across
    sw = RowSwitcher(plan(spacing=0.6))
    script = good_script(next_row_y=1.2)
    states, events = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), script)
    assert any("the rows are 0.60 m apart" in e for e in events)
    assert states[-1] is S.DONE and sw.d_r == 0.6  # the row spacing seen in the row
    assert any("the row spacing seen in the row" in e for e in events)
    # earlier rows' d_r, where there is one, comes before the spacing
    sw = RowSwitcher(plan(spacing=0.6, fallback_dr=0.58))
    run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), script)
    assert sw.d_r == 0.58


def test_a_re_entry_point_that_agrees_with_the_spacing_is_taken():
    sw = RowSwitcher(plan(spacing=0.6))
    run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), good_script(next_row_y=0.66))
    assert sw.d_r == pytest.approx(0.66)


def test_without_a_reference_image_the_row_is_left_on_odometry():
    # the switch began with no EOR line in view (end of row by odometry): no similarity to watch
    sw = RowSwitcher(plan(reference=False))
    robot = IdealRobot(Pose2D(3.2, 0.0, 0.0))
    seen = []

    def script(state, pose):
        seen.append(sw.needs)
        return good_script()(state, pose)

    states, events = run(sw, robot, script)
    assert states[-1] is S.DONE
    assert not any(n.similarity for n in seen)
    assert "no reference image of the row's end: end of row by odometry" in events
    b = dict((s.value, p) for s, p in sw.transitions)["B"]
    assert b.x + RowSwitchConfig().robot_length / 2 == pytest.approx(6.0, abs=0.05)


def test_a_row_end_seen_short_of_the_headland_is_driven_on_to_it():
    """Rows end on a common headland line: an end seen well short of where the earlier row on this
    headland ended is the camera missing the last plants (the real look among weeds), and is
    warned of. Within the tolerance (one missing last seed) the end seen is believed and no
    warning is given; either way B leaves the row with the robot's front at the headland line."""
    tol = RowSwitchConfig().headland_tolerance
    half = RowSwitchConfig().robot_length / 2
    for seen, headland, front, noted in ((5.6, 6.0, 6.0, True), (5.9, 6.0, 6.0, False), (5.9, 5.9, 5.9, False), (6.1, 5.9, 6.1, False)):
        sw = RowSwitcher(plan(eor_along=seen, headland_end=headland, reference=False))
        states, events = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), good_script())
        assert states[-1] is S.DONE
        b = dict((s.value, p) for s, p in sw.transitions)["B"]
        assert b.x + half == pytest.approx(front, abs=0.05), (seen, headland)
        short = [e for e in events if "short of where the rows ended on this headland" in e]
        assert (headland - seen > tol) == noted
        assert len(short) == (1 if noted else 0), events
        if noted:
            assert short[0].startswith(f"row end seen {headland - seen:.2f} m short")


def test_a_row_end_seen_a_little_short_is_a_notice_and_far_short_a_warning():
    """A row end seen 0.4 m short of the headland line is the robot's own to see to (it drives
    on to the line): a notice. Seen 0.8 m short, a metre of plants went unseen: a warning."""
    for seen, severity in ((5.6, "notice"), (5.2, "warning")):
        sw = RowSwitcher(plan(eor_along=seen, headland_end=6.0, reference=False))
        robot, script, severities = IdealRobot(Pose2D(3.2, 0.0, 0.0)), good_script(), []
        for _ in range(2000):
            out = sw.step(SwitchInput(DT, robot.pose, **script(sw.state, robot.pose)))
            if out.warning:
                severities.append(out.warning_severity)
            if not sw.active:
                break
            robot.apply(out.cmd)
        assert severities == [severity], (seen, severities)


def test_the_turns_clear_the_headland_line_where_this_row_ends_short_of_it():
    """A row whose first seeds are missing really ends short of the headland line, inside the
    tolerance, so its end is believed; but the next row may reach the line, and the spot turn F
    is made on that row's line. The manoeuvre must leave the robot's rear the clearance past the
    headland line, not past this row's end (curved seed 2: F turned 0.3 m out and a wheel ran
    over the next row's first plant)."""
    c = RowSwitchConfig()
    seen, headland = 5.82, 6.0  # 0.18 m short, within the tolerance
    assert headland - seen < c.headland_tolerance
    sw = RowSwitcher(plan(eor_along=seen, headland_end=headland, reference=False))
    states, _ = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), good_script())
    assert states[-1] is S.DONE
    poses = dict((s.value, p) for s, p in sw.transitions)
    rear_at_turn = poses["C"].x - c.robot_length / 2  # C's leg ends where D (the first turn) starts
    assert rear_at_turn >= headland + c.clearance - 0.05
    assert poses["E"].x - c.robot_length / 2 >= headland + c.clearance - 0.05  # F turns out there too
    assert poses["C"].x == pytest.approx(sw.exit_along, abs=0.05)  # and the plan drawn says so


def test_the_headland_is_where_the_last_row_driven_the_same_way_ended():
    from navigator.behaviour.switch.supervisor import SwitchSupervisor

    sup = SwitchSupervisor(RowSwitchConfig(), reentry_gate=0.5, heading_gate_deg=15.0)
    first = plan(eor_along=6.0, reference=False)
    assert sup.begin(first).plan.headland_end is None
    robot = IdealRobot(Pose2D(3.2, 0.0, 0.0))
    for _ in range(2000):
        extra = good_script()(sup.switcher.state, robot.pose)
        result = sup.step(SwitchInput(DT, robot.pose, **extra))
        if result.ended is not None:
            break
        robot.apply(result.output.cmd)
    assert result.ended.state is S.DONE
    back = plan(row_heading=math.pi, origin=(7.0, 0.6), eor_along=6.5)  # the next row, driven back: the other headland
    assert sup.begin(back).plan.headland_end is None
    again = plan(origin=(0.5, 1.2), eor_along=5.0)  # two rows over, driven the same way: 6 m from x = 0, so 5.5 from its origin
    assert sup.begin(again).plan.headland_end == pytest.approx(5.5)


def test_the_first_row_to_end_on_a_headland_leaves_it_the_tolerance_further():
    """No earlier row ended on this headland: the end seen cannot be checked, so B drives the
    tolerance past it (headland room, not the last plants, pays for an early look)."""
    tol = RowSwitchConfig().headland_tolerance
    half = RowSwitchConfig().robot_length / 2
    sw = RowSwitcher(plan(headland_end=None, reference=False))
    assert sw.unchecked_margin == tol
    states, events = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), good_script())
    assert states[-1] is S.DONE and not any("short of where" in e for e in events)
    poses = dict((s.value, p) for s, p in sw.transitions)
    assert poses["B"].x + half == pytest.approx(6.0 + tol, abs=0.05)
    assert poses["C"].x == pytest.approx(sw.exit_along, abs=0.05)
    assert RowSwitcher(plan()).unchecked_margin == 0.0
