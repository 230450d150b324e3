"""The field-scale automation with scripted detections: EOR confirmation, gaps, turning
direction votes, the last row."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigator.behaviour.field import FieldNavigationConfig, FieldNavigator, Outcome, RowPrior
from navigator.robot.protocols import Pose2D
from tests.helpers.navsynth import MOUNT, K, NoSimilarity, detection, frame, line_for_row, v_for_distance

DT = 0.1


def make(**cfg) -> FieldNavigator:
    return FieldNavigator(K, MOUNT, FieldNavigationConfig(**cfg), similarity=NoSimilarity())


def drive(nav: FieldNavigator, x: float, det_for_x, steps: int, events: list[str] | None = None):
    """Step along +x at the commanded speed with ``det_for_x(x)`` as each frame's detection."""
    out = None
    for i in range(steps):
        out = nav.step(DT, Pose2D(x, 0.0, 0.0), frame(i, i * DT), det_for_x(x))
        if events is not None:
            events.extend(e.text for e in out.events)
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
    assert out.outcome is Outcome.FAILED and out.failure.startswith("turn direction unknown")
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


def _histogram(masses: dict[float, float]) -> np.ndarray:
    """A lateral histogram (left positive) with the given row-pixel mass at each lateral (m)."""
    from navigator.perception.spacing import BIN_M, EXTENT_M

    hist = np.zeros(int(round(2 * EXTENT_M / BIN_M)))
    for lateral, mass in masses.items():
        hist[int((lateral + EXTENT_M) / BIN_M)] += mass
    return hist


@pytest.mark.parametrize(
    ("right_neighbour", "last", "warned"), [(0.0, True, False), (2.0, True, False), (15.0, True, True), (40.0, False, False)]
)
def test_the_last_row_says_why_and_a_row_seen_beyond_it_warns_or_keeps_the_field_going(right_neighbour, last, warned):
    """O_F sees the field edge wherever the outermost row has lost its plants: the operator is told
    what made the row the last, warned when a little of a row was seen on the edge side (a tenth
    of the other side's), and from a fifth on that row is taken for a row with gaps: the field
    goes on, and the switch goes to it."""
    nav = make(initial_turn="left")
    nav.status.row_index = 1  # the next turn is to the right; O_F says the field ends on the right
    hist = _histogram({0.0: 200.0, 0.6: 100.0, -0.6: right_neighbour})
    nav.beside.add(hist)
    events: list[str] = []
    drive(nav, 0.0, eor_at(6.0, turn="left"), 400, events)
    assert nav.switcher is not None and nav.switcher.plan.side == "right" and nav.switcher.plan.finish is last
    assert any(e.startswith("row 2 is the last: O_F saw the field edge on the right on ") for e in events) is last
    assert any(e.startswith("warning: a row 0.6") and "to the right" in e for e in events) is warned
    assert any("a row with gaps, not the field's edge: switching to it" in e for e in events) is (not last)


def test_a_middle_row_is_not_the_last():
    nav = make(initial_turn="left")
    nav.status.row_index = 5
    drive(nav, 0.0, eor_at(6.0, turn="none"), 400)
    assert nav.switcher is not None and not nav.switcher.plan.finish


def test_row_lost_without_an_end_stops_and_asks_for_help():
    """A lost row is not the end of the run: the robot stops and the automation asks for help
    (the navigator makes it a takeover request and holds)."""
    nav = make(initial_turn="left")
    drive(nav, 0.0, lambda x: detection(), 5)
    events: list[str] = []
    x, out = drive(nav, 0.5, lambda x: detection(found=False), 600, events)
    assert out.cmd.linear == 0 and out.outcome is None and nav.status.help_needed.startswith("row lost")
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
    from navigator.core.geometry import row_pose_from_image_line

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


def test_line_for_a_turned_row_matches_the_ground_projection():
    from navigator.core.geometry import row_pose_from_image_line

    top, bottom = line_for_row(0.0, angle=math.radians(8.0))
    rp = row_pose_from_image_line(K, MOUNT, top, bottom)
    # the robot is turned 8 degrees right of the row: heading error -8 degrees
    assert math.degrees(rp.heading_error) == pytest.approx(-8.0, abs=0.3)


def test_at_the_start_a_row_beside_the_robot_is_not_taken_for_its_own():
    """Set down at the start of the first row, the robot may see a neighbour before its own row
    (a curved row, a gap at the start): a row 30 cm to the side is not steered on."""
    nav = make(initial_turn="left")
    neighbour = line_for_row(-0.3)
    events: list[str] = []
    cmds = []
    for i in range(8):
        out = nav.step(DT, Pose2D(0.03 * i, 0.0, 0.0), frame(i), detection(top_x=neighbour[0], bottom_x=neighbour[1]))
        events += [e.text for e in out.events]
        cmds.append(out.cmd.angular)
    assert any("not taken" in e for e in events)
    assert max(abs(w) for w in cmds) < 0.05  # drives on along its own line instead of turning
    # its own row, a few centimetres off, is taken
    near = line_for_row(0.05)
    out = nav.step(DT, Pose2D(0.3, 0.0, 0.0), frame(9), detection(top_x=near[0], bottom_x=near[1]))
    assert nav.status.view is not None and nav.status.follow_status == "tracking"


def test_at_the_start_a_row_across_the_robots_heading_is_not_taken():
    nav = make(initial_turn="left")
    slanted = line_for_row(0.0, angle=math.radians(30.0))
    nav.step(DT, Pose2D(0.0, 0.0, 0.0), frame(0), detection(top_x=slanted[0], bottom_x=slanted[1]))
    assert nav.status.view is None


def follow(nav: FieldNavigator, steps: int, line: tuple[float, float] | None = None, x: float = 0.0, y: float = 0.0) -> float:
    """``steps`` frames along +x (3 cm apart) that each show ``line`` (default: the row under
    the robot); returns where the robot ends."""
    top, bottom = line or line_for_row(0.0)
    for i in range(steps):
        nav.step(DT, Pose2D(x, y, 0.0), frame(i), detection(top_x=top, bottom_x=bottom))
        x += 0.03
    return x


def _new_row_after_switch(nav: FieldNavigator, aimed_lateral: float, d_r: float = 0.6) -> None:
    """The state after a switch: the robot at the origin facing +x, the switch's aimed line
    ``aimed_lateral`` m to its left."""
    c = nav.config
    nav.start_row(RowPrior(0.0, (0.0, aimed_lateral), c.reentry_gate * d_r, c.row_prior_heading_gate_deg), (0.0, 0.0))


def test_a_new_row_off_the_aimed_line_by_less_than_the_reentry_gate_is_taken():
    """d_r and the turns carry errors: the row entered may lie 20 cm from the line the switch
    aimed at; it is the row (the neighbours are a whole spacing away) and replaces the guess."""
    nav = make(initial_turn="left")
    _new_row_after_switch(nav, aimed_lateral=0.2)
    follow(nav, nav.config.row_prior_frames + 5)
    assert nav.status.follow_status == "tracking"
    assert abs(nav.following.row_line.line().point[1]) < 0.02  # the row line is now the row's own, not the aimed one


def test_once_the_row_is_known_the_narrow_gate_applies():
    nav = make(initial_turn="left")
    _new_row_after_switch(nav, aimed_lateral=0.0)
    x = follow(nav, nav.config.row_prior_frames + 5)
    off = line_for_row(0.2)  # 20 cm off the known row line: a neighbour's edge, not the row
    nav.step(DT, Pose2D(x, 0.0, 0.0), frame(99), detection(top_x=off[0], bottom_x=off[1]))
    assert nav.status.view is None


def test_a_new_row_slanted_against_the_last_rows_direction_is_not_taken():
    """Rows are parallel: a line turned 9 degrees from the last row's direction is TSM pivoting on
    the edge of a gap, and neither steers the robot nor teaches the row's direction."""
    nav = make(initial_turn="left")
    _new_row_after_switch(nav, aimed_lateral=0.0)
    slanted = line_for_row(0.0, angle=math.radians(9.0))
    for _ in range(nav.config.row_prior_frames + 5):
        follow(nav, 1, slanted)
        assert nav.status.view is None
    assert abs(nav.following.row_line.line().heading) < 1e-9


def _in_g_reenter(nav: FieldNavigator, d_r: float = 0.6) -> Pose2D:
    """Drive the first row to its end and jump the switch to G: the robot in the headland on
    the next row's line (d_r to the left), facing back into the field."""
    from navigator.core.messages import RowSwitchState

    drive(nav, 0.0, eor_at(6.0), 400)
    sw = nav.switcher
    assert sw is not None and sw.plan.side == "left"
    sw.d_r = d_r
    along = sw.eor_along + 0.6
    h = sw.plan.row_heading
    pose = Pose2D(
        sw.plan.origin[0] + along * math.cos(h) - d_r * math.sin(h),
        sw.plan.origin[1] + along * math.sin(h) + d_r * math.cos(h),
        h + math.pi,
    )
    sw.enter(RowSwitchState.G_REENTER, pose)
    nav.follower.reset()
    return pose


def test_re_entry_does_not_steer_on_a_line_slanted_across_the_rows():
    """Seen from the headland, a row whose first plants are missing can be joined by TSM to a
    neighbour (a line from the neighbour's far end to the row's first plants): it passes near
    the next row's line but runs across the rows, and must not pull the robot round."""
    nav = make(initial_turn="left")
    pose = _in_g_reenter(nav)
    events: list[str] = []
    slanted = line_for_row(0.0, angle=math.radians(10.0))
    for i in range(5):
        out = nav.step(DT, pose, frame(500 + i), detection(top_x=slanted[0], bottom_x=slanted[1], eor_y=None))
        events += [e.text for e in out.events]
        assert nav.status.view is None
        assert abs(out.cmd.angular) < 0.05
    assert any("deg off the next row" in e for e in events)
    # the next row itself, parallel to the last, is taken
    row = line_for_row(0.03)
    nav.step(DT, pose, frame(600), detection(top_x=row[0], bottom_x=row[1], eor_y=None))
    assert nav.status.view is not None and nav.status.fsm_state == "G"


def test_a_frame_without_the_row_steers_along_the_row_line_not_on_the_last_command():
    """A stale command held through a missed frame can swing the robot tens of degrees: with a
    row line known, a frame without the row steers along that line."""
    nav = make(initial_turn="left")
    x = follow(nav, 20)
    # the last frame with a row asked for a hard turn (the row seen 15 cm to the left)...
    left = line_for_row(0.1)
    out = nav.step(DT, Pose2D(x, 0.0, 0.0), frame(20), detection(top_x=left[0], bottom_x=left[1]))
    assert out.cmd.angular > 0.05
    # ...the next frame has no row: the robot on the row line, along it, does not keep turning
    out = nav.step(DT, Pose2D(x + 0.03, 0.0, 0.0), frame(21), detection(found=False))
    assert nav.status.follow_status == "holding"
    assert abs(out.cmd.angular) < 0.02


def test_after_a_takeover_the_row_is_picked_up_where_the_operator_left_the_robot():
    """The operator drove the robot 30 cm sideways onto the row (e.g. round an obstacle) and
    released it: the row under it is followed, not rejected for being off the old row line."""
    nav = make(initial_turn="left")
    x = follow(nav, 40)
    nav.on_resume(Pose2D(x, 0.3, 0.0))
    follow(nav, 10, x=x, y=0.3)
    assert nav.status.view is not None and nav.status.follow_status == "tracking"


@pytest.mark.parametrize("turned_deg", [12.0, -12.0])
def test_after_a_takeover_that_left_the_robot_turned_on_its_row_the_row_is_taken(turned_deg):
    """The operator left the robot over its row but turned (a gamepad's stick let go late):
    odometry counted the turn, so the row seen turned the other way is the row, not a line
    across the robot's heading, and the robot steers back onto it instead of driving on blind."""
    nav = make(initial_turn="left")
    x = follow(nav, 40)
    yaw = math.radians(turned_deg)
    nav.on_resume(Pose2D(x, 0.0, yaw))
    top, bottom = line_for_row(0.0, angle=-yaw)  # the row along +x, seen from the turned robot
    out = None
    for i in range(5):
        pose = Pose2D(x + 0.03 * i * math.cos(yaw), 0.03 * i * math.sin(yaw), yaw)
        out = nav.step(DT, pose, frame(50 + i), detection(top_x=top, bottom_x=bottom))
    assert nav.status.view is not None and nav.status.follow_status == "tracking"
    assert out is not None and out.cmd.angular * turned_deg < 0  # turning back towards the row


def test_after_a_heading_kick_odometry_missed_the_row_along_the_robot_is_taken():
    """A kick odometry never counted: the operator aligned the robot by sight, so in odometry the
    robot stands turned from the old row line while the row runs along its heading."""
    nav = make(initial_turn="left")
    x = follow(nav, 40)
    yaw = math.radians(-15.0)
    nav.on_resume(Pose2D(x, 0.0, yaw))
    top, bottom = line_for_row(0.0)
    for i in range(5):
        pose = Pose2D(x + 0.03 * i * math.cos(yaw), 0.03 * i * math.sin(yaw), yaw)
        nav.step(DT, pose, frame(60 + i), detection(top_x=top, bottom_x=bottom))
    assert nav.status.view is not None and nav.status.follow_status == "tracking"


def test_without_a_takeover_a_row_30_cm_off_the_row_line_is_a_neighbour():
    nav = make(initial_turn="left")
    x = follow(nav, 40)
    follow(nav, 1, x=x, y=0.3)
    assert nav.status.view is None


def test_a_gap_longer_than_the_gap_travel_is_driven_through_while_the_rows_beside_it_go_on():
    nav = make(initial_turn="left")
    events: list[str] = []
    neighbour = line_for_row(0.6)

    def det(x):
        if 1.0 <= x < 6.0:  # 5 m without this row's plants; the next row is in view all along
            return detection(top_x=neighbour[0], bottom_x=neighbour[1])
        return detection()

    x, out = drive(nav, 0.0, det, 800, events)
    assert nav.config.gap_travel < 5.0
    assert out.outcome is None and nav.status.behaviour == "row_following"
    found = [float(e.split("after ")[1].split(" m")[0]) for e in events if "row found again" in e]
    assert found and found[0] > nav.config.gap_travel + 1.0

    # the same gap with nothing in view: the row is lost after the gap travel
    nav = make(initial_turn="left")
    _, out = drive(nav, 0.0, lambda x: detection(found=1.0 > x or x >= 6.0), 800)
    assert out.outcome is None and out.cmd.linear == 0 and nav.status.help_needed.startswith("row lost")


def test_when_tsm_picks_a_neighbour_the_row_on_the_row_line_is_searched_in_the_mask():
    from tests.helpers.navsynth import masked_detection

    # the robot starts on a sparse row; TSM locks onto the dense neighbour 34 cm to the left
    nav = make(initial_turn="left")
    events: list[str] = []
    x, out = drive(nav, 0.0, lambda x: masked_detection([0.0, 0.34, -0.6], tsm=0.34), 30, events)
    view = nav.status.view
    assert view is not None and view.source in ("expected", "tracked")
    own = line_for_row(0.0)
    assert view.line.bottom_x == pytest.approx(own[1], abs=3) and view.line.top_x == pytest.approx(own[0], abs=6)
    assert nav.status.follow_status == "tracking" and abs(out.cmd.angular) < 0.05
    assert any("not taken" in e for e in events)
    # TSM found nothing at all: the row on the line is still found (then tracked from there)
    nav = make(initial_turn="left")
    drive(nav, 0.0, lambda x: masked_detection([0.0, 0.6], tsm=None), 1)
    assert nav.status.view is not None and nav.status.view.source == "expected"
    # and with no row on the line in the mask, nothing is taken
    nav = make(initial_turn="left")
    drive(nav, 0.0, lambda x: masked_detection([0.34, -0.6], tsm=0.34), 5)
    assert nav.status.view is None


def test_the_rows_beside_the_first_row_give_the_spacing_for_the_first_switch():
    from tests.helpers.navsynth import masked_detection

    nav = make(initial_turn="left")
    assert nav.row_spacing is None
    drive(nav, 0.0, lambda x: masked_detection([-1.2, -0.6, 0.0, 0.6, 1.2], tsm=0.0, turn="left"), 40)
    assert nav.row_spacing == pytest.approx(0.6, abs=0.03)


def test_o_f_is_voted_around_the_row_followed_not_around_the_neighbour_tsm_chose():
    from tests.helpers.navsynth import masked_detection

    # the robot in the field's first row (rows only to its left); TSM picks the neighbour, and
    # O_F around the neighbour (rows on both sides of it) says "none" on every frame
    nav = make()
    drive(nav, 0.0, lambda x: masked_detection([0.0, 0.6, 1.2, 1.8], tsm=0.6, turn="none"), 40)
    assert nav.status.votes.get("left", 0) > 20 and nav.status.votes.get("none", 0) == 0


def test_an_earlier_switch_that_skipped_a_row_does_not_teach_the_fallback_d_r():
    from navigator.behaviour.switch.machine import RowSwitcher
    from navigator.behaviour.switch.plan import SwitchPlan
    from navigator.core.messages import RowSwitchState
    from tests.helpers.navsynth import masked_detection

    def done(d_r: float) -> RowSwitcher:
        sw = RowSwitcher(SwitchPlan("left", 0.0, (0.0, 0.0), 6.0, 1.2))
        sw.d_r, sw.state = d_r, RowSwitchState.DONE
        return sw

    nav = make(initial_turn="left")
    nav.switching.switches = [done(1.21), done(0.62)]  # the first took the row beyond a gap
    rows = [-1.2, -0.6, 0.0, 0.6, 1.2]
    drive(nav, 0.0, lambda x: masked_detection(rows, tsm=0.0), 30)
    drive(nav, 0.3, eor_at(6.0), 400)
    plan = nav.switcher.plan
    assert plan.spacing == pytest.approx(0.6, abs=0.03) and plan.fallback_dr == 0.62
    assert plan.reference  # an EOR line was in view: B watches the similarity drop


def test_a_switch_begun_by_odometry_has_no_reference_image_to_compare():
    nav = make(initial_turn="left")
    nav.row_length = 6.0
    drive(nav, 0.0, lambda x: detection(found=x < 3.0), 600)  # the row's last metres show nothing
    assert nav.switcher is not None and not nav.switcher.plan.reference


def test_in_the_first_row_an_eor_with_rows_resuming_beyond_it_is_a_gap():
    from navigator.perception.end_of_row import EndOfRow
    from navigator.perception.pipeline import Detection
    from tests.helpers.navsynth import H, W, masked_detection

    def det_with_eor(end: float, resume: bool):
        def det(x: float):
            d = masked_detection([-0.6, 0.0, 0.6], tsm=0.0, turn="left")
            v = v_for_distance(end - x)
            mask = d.mask.copy()
            if v is not None:
                mask[: int(v)] = 0  # every row ends (or pauses) at the same place...
                if resume:  # ...and the rows go on a metre further
                    far = int(v_for_distance(end + 1.0 - x))
                    mask[:far] = d.mask[:far]
            eor = EndOfRow(v is not None, v)
            return Detection(W, H, d.line, eor, d.turn, 0.0, mask, d.line)

        return det

    nav = make(initial_turn="left")
    drive(nav, 0.0, det_with_eor(6.0, resume=False), 400)
    assert nav.status.behaviour == "row_switching"  # a headland: the row ends
    nav = make(initial_turn="left")
    x, _ = drive(nav, 0.0, det_with_eor(6.0, resume=True), 170)
    assert nav.status.behaviour == "row_following" and x > 5.0  # rows beyond: a gap, driven on


@pytest.mark.parametrize(("yaw", "kept"), [(0.05, True), (math.pi / 2, False)])
def test_a_takeover_near_the_rows_end_keeps_the_end_seen_before(yaw, kept):
    """Odometry counts the driving by hand, so an end seen before a takeover stays where it was
    on the ground while the robot still faces along its row: released within a couple of metres
    of it (closer than the camera sees), the robot must not drive on blind past it. Turned across
    the rows, the vote starts over."""
    nav = make()
    nav.start_row(None, (0.0, 0.0))
    f = nav.following
    f.row_line.restart_at(RowPrior(0.0, (0.0, 0.0), 0.3, 20.0))
    for _ in range(8):
        f.eor.add(6.5)
    assert f.eor.confirmed() == pytest.approx(6.5)
    nav.on_resume(Pose2D(5.4, 0.02, yaw), moved=True)
    assert (f.eor.confirmed() is not None) is kept
