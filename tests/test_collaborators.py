"""Each collaborator of the field automation on its own, through its public methods."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigator.behaviour.eor_vote import EorVote
from navigator.behaviour.gaps import GapWatch
from navigator.behaviour.row_line import RowLineEstimate, RowPrior, offset_from_line
from navigator.behaviour.switch.machine import RowSwitcher, planned_path
from navigator.behaviour.switch.plan import RowSwitchConfig, SwitchInput, SwitchPlan
from navigator.behaviour.switch.supervisor import SwitchSupervisor
from navigator.behaviour.votes import RowsBeside, TurnVote, last_row_evidence
from navigator.core.events import OperatorWarning
from navigator.core.geometry import Line2D, RowPose
from navigator.core.messages import RowSwitchState
from navigator.robot.protocols import Pose2D
from tests.helpers.built import lateral_histogram


# -- Line2D --------------------------------------------------------------------------------------
def test_a_line_gives_along_and_lateral_coordinates_and_parallels():
    line = Line2D(math.pi / 2, (1.0, 2.0))  # pointing +y through (1, 2)
    p = Pose2D(0.0, 5.0, 0.0)
    assert line.along(p) == pytest.approx(3.0) and line.lateral(p) == pytest.approx(1.0)  # left of +y is -x
    assert line.along((0.0, 5.0)) == line.along(p)
    assert line.at(3.0) == pytest.approx((1.0, 5.0))
    left = line.shifted(0.5)
    assert left.lateral(p) == pytest.approx(0.5) and left.heading == line.heading
    back = line.reversed()
    assert back.along(p) == pytest.approx(-3.0) and back.lateral(p) == pytest.approx(-1.0)


# -- the row line ------------------------------------------------------------------------------
def _estimate() -> RowLineEstimate:
    return RowLineEstimate(frames=30, prior_frames=10, gate_m=0.12, gate_deg=12.0)


def test_the_row_line_is_the_prior_until_enough_frames_have_seen_the_row():
    est = _estimate()
    est.restart(RowPrior(0.0, (0.0, 0.3), gate_m=0.25, gate_deg=5.0))
    assert est.line() == Line2D(0.0, (0.0, 0.3))
    assert est.gate() == pytest.approx((0.25, math.radians(5.0)))  # wide across, narrow in angle
    for i in range(10):  # the row itself runs along y = 0
        est.observe(Pose2D(0.1 * i, 0.05, 0.0), RowPose(0.0, 0.05))
    line = est.line()
    assert line.point[1] == pytest.approx(0.0, abs=1e-9) and line.heading == pytest.approx(0.0)
    assert est.gate() == pytest.approx((0.12, math.radians(12.0)))


def test_one_frame_on_a_neighbour_cannot_drag_the_row_line():
    est = _estimate()
    for i in range(20):
        est.observe(Pose2D(0.1 * i, 0.0, 0.0), RowPose(0.0, 0.0))
    est.observe(Pose2D(2.0, 0.0, 0.0), RowPose(0.0, -0.6))  # TSM on the row 60 cm to the left
    assert abs(est.line().lateral(Pose2D(2.0, 0.0, 0.0))) < 1e-9


def test_the_offset_of_a_row_in_view_from_a_line():
    line = Line2D(0.0, (0.0, 0.0))
    off = offset_from_line(Pose2D(1.0, 0.2, 0.0), line, RowPose(0.0, 0.2))  # the robot 20 cm left of the row it sees
    assert off.across == pytest.approx(0.0) and off.turned == pytest.approx(0.0)
    off = offset_from_line(Pose2D(1.0, 0.0, 0.0), line, RowPose(math.radians(10), -0.6))
    assert off.across == pytest.approx(0.6) and math.degrees(off.turned) == pytest.approx(-10.0)
    assert offset_from_line(Pose2D(0, 0, 0), line, None).across is None


# -- the EOR vote ----------------------------------------------------------------------------------
def _vote() -> EorVote:
    return EorVote(window=8, confirm=5, tolerance=0.3, gap_margin=0.15, doubt_travel=1.0)


def test_an_end_is_confirmed_by_frames_that_agree_on_the_ground():
    vote = _vote()
    for k in range(4):
        vote.add(6.0 + 0.05 * k)
        assert vote.verdict(0.1 * k, None).end is None
    vote.add(6.1)
    assert vote.verdict(0.5, None).end == pytest.approx(6.1, abs=0.1)


def test_ends_that_disagree_or_lie_outside_the_window_do_not_confirm():
    vote = _vote()
    for k in range(8):
        vote.add(4.0 + (k % 3))  # a metre apart frame to frame
    assert vote.confirmed() is None
    vote.reset()
    for _ in range(4):
        vote.add(6.0)
    for _ in range(8):
        vote.add(None)  # the old votes leave the window
    assert vote.confirmed() is None


def test_an_end_short_of_the_known_length_is_doubted_then_believed_or_dropped():
    vote = _vote()
    for _ in range(5):
        vote.add(3.0)
    v = vote.verdict(1.0, row_length=6.0)
    assert v.doubted and v.end is None and "doubted" in v.events[0].text
    assert vote.verdict(2.1, 6.0).end == pytest.approx(3.0)  # held over a metre of travel: believed
    vote.reset()
    for _ in range(5):
        vote.add(3.0)
    vote.verdict(1.0, 6.0)
    for _ in range(8):
        vote.add(None)
    v = vote.verdict(1.5, 6.0)
    assert not v.doubted and "was a gap" in v.events[0].text


# -- the turn vote and the rows beside -------------------------------------------------------
def test_the_first_turn_is_the_side_o_f_names_with_the_other_side_rarely_named():
    vote = TurnVote(min_frames=5, first_share=0.02, last_share=0.25)
    for _ in range(100):
        vote.add("none")
    for _ in range(8):
        vote.add("left")
    assert vote.first_turn() == "left"
    for _ in range(2):
        vote.add("right")  # a quarter of the left votes or fewer: still left
    assert vote.first_turn() == "left"
    vote.add("right")
    assert vote.first_turn() is None


def test_the_edge_is_on_a_side_when_enough_of_the_rows_frames_see_it():
    vote = TurnVote(min_frames=5, first_share=0.02, last_share=0.25)
    for _ in range(30):
        vote.add("none")
    for _ in range(9):
        vote.add("left")  # the edge on the right on 9/39 frames: under a quarter
    assert not vote.edge_on("right")
    vote.add("left")
    assert vote.edge_on("right") and not vote.edge_on("left")


def test_the_rows_beside_give_the_spacing_and_the_last_rows_warning():
    beside = RowsBeside()
    assert beside.spacing is None
    beside.add(lateral_histogram({0.0: 200.0, 0.6: 100.0, -0.6: 40.0}))
    assert beside.spacing == pytest.approx(0.6, abs=0.03)
    vote = TurnVote(5, 0.02, 0.25)
    for _ in range(20):
        vote.add("left")
    events = last_row_evidence(3, "right", vote, beside, warn_share=0.2)
    assert events[0].text.startswith("row 4 is the last: O_F saw the field edge on the right on 20/20 frames")
    assert isinstance(events[1], OperatorWarning) and "to the right" in events[1].text
    beside.new_row()  # a new row: its own histogram, the field's spacing kept
    assert beside.spacing == pytest.approx(0.6, abs=0.03) and beside.masses("right") is None
    assert len(last_row_evidence(3, "right", vote, beside, 0.2)) == 1


# -- the gap watch ---------------------------------------------------------------------------------
def test_a_gap_reaches_the_gap_travel_unless_the_rows_beside_go_on():
    gap = GapWatch(gap_travel=3.0)
    assert gap.update(1.0, None).started
    assert gap.update(3.9, None).within_reach and not gap.update(4.1, None).within_reach
    assert gap.close(4.1) == pytest.approx(3.1) and not gap.open
    gap.update(1.0, None)
    for along in np.arange(1.0, 6.0, 0.5):  # a neighbour in view all along: the gap counts from it
        gap.new_frame()
        gap.saw_neighbour()
        assert gap.update(float(along), None).within_reach
    gap.new_frame()
    v = gap.update(8.0, row_length=20.0)  # known long rows: the gap may reach the row's end
    assert v.within_reach and v.driven == pytest.approx(7.0)


# -- the switch supervisor -------------------------------------------------------------------------
def _done(d_r: float) -> RowSwitcher:
    sw = RowSwitcher(SwitchPlan("left", 0.0, (0.0, 0.0), 6.0, 1.2))
    sw.d_r, sw.state = d_r, RowSwitchState.DONE
    return sw


def test_the_fallback_d_r_comes_from_switches_that_agree_with_the_spacing():
    sup = SwitchSupervisor(RowSwitchConfig(), reentry_gate=0.4, heading_gate_deg=5.0)
    assert sup.fallback_dr(0.6) is None and sup.cross_scale() == 1.0
    sup.switches = [_done(1.21), _done(0.62), _done(0.60)]
    assert sup.fallback_dr(None) == pytest.approx(0.62)
    assert sup.fallback_dr(0.6) == pytest.approx(0.61)  # the one beyond a gap does not teach


def test_the_supervisor_learns_the_crossing_scale_from_where_g_saw_the_next_row():
    sup = SwitchSupervisor(RowSwitchConfig(), reentry_gate=0.4, heading_gate_deg=5.0)
    sw = sup.begin(SwitchPlan("left", 0.0, (0.0, 0.0), 6.0, 1.2, spacing=0.6))
    sw.d_r = 0.6
    sw.enter(RowSwitchState.G_REENTER, Pose2D(6.5, 0.6, math.pi))
    assert sup.wants_shortfall()
    for _ in range(5):
        sup.look_at_next_row(RowPose(0.0, 0.06))  # the row 6 cm further across: E came 6 cm short
    assert not sup.wants_shortfall()
    for _ in range(3):
        result = sup.step(SwitchInput(0.1, Pose2D(5.5, 0.6, math.pi), row_found=True, steer=0.0))
    assert result.ended is sw and sup.switcher is None and sup.switches == [sw]
    assert sup.cross_scales == [pytest.approx(0.6 / 0.54)]
    assert sup.cross_scale() == pytest.approx(0.6 / 0.54)


def test_in_g_only_the_next_row_passes_the_gate_and_the_operator_is_told_once():
    sup = SwitchSupervisor(RowSwitchConfig(), reentry_gate=0.4, heading_gate_deg=5.0)
    sw = sup.begin(SwitchPlan("left", 0.0, (0.0, 0.0), 6.0, 1.2))
    pose = Pose2D(6.5, 0.6, math.pi)
    assert sup.reentry_offset(pose, RowPose(0.0, 0.0)) is None  # not in G yet
    sw.d_r = 0.6
    sw.enter(RowSwitchState.G_REENTER, pose)
    on_row = sup.reentry_offset(pose, RowPose(0.0, 0.02))
    assert sup.passes_reentry_gate(on_row) == (True, None)
    slanted = sup.reentry_offset(pose, RowPose(math.radians(10), 0.0))
    passes, note = sup.passes_reentry_gate(slanted)
    assert not passes and "deg off the next row" in note.text
    assert sup.passes_reentry_gate(slanted) == (False, None)


def test_the_planned_path_is_the_switchers_own_plan():
    plan = SwitchPlan("left", 0.0, (0.0, 0.0), 6.0, 1.2, spacing=0.6, headland_end=6.0)  # an end checked against its headland
    sw = RowSwitcher(plan)
    c = sw.config
    path = planned_path(sw, Pose2D(3.2, 0.0, 0.0))
    exit_x = 6.0 - c.robot_length / 2 + c.robot_length + c.clearance
    assert path[0] == (3.2, 0.0) and path[1] == pytest.approx((exit_x, 0.0))
    assert path[2] == pytest.approx((exit_x, 0.6)) and path[3] == pytest.approx((6.0 - c.blind_entry, 0.6))
    sw.d_r = 0.62
    sw.enter(RowSwitchState.E_CROSS, Pose2D(exit_x, 0.1, math.pi / 2))
    path = planned_path(sw, Pose2D(exit_x, 0.1, math.pi / 2))
    assert len(path) == 3 and path[1] == pytest.approx((exit_x, 0.62))
    sw.enter(RowSwitchState.DONE, Pose2D(5.0, 0.62, math.pi))
    assert planned_path(sw, Pose2D(5.0, 0.62, math.pi)) == []
    last = RowSwitcher(SwitchPlan("left", 0.0, (0.0, 0.0), 6.0, 1.2, finish=True))
    assert len(planned_path(last, Pose2D(4.0, 0.0, 0.0))) == 2  # out of the row into the headland only
