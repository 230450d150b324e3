"""The deviation monitor on signals built for each check, its severities and their clearing, the
run's alert board, resuming a switch from where an operator left the robot, the simulator's
disturbances, and a trial's alert figures."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from navigator.behaviour.deviation import Candidate, DeviationConfig, DeviationMonitor, DeviationSignals, band_entry
from navigator.core.messages import AlertKind, PoseMsg, RowSwitchState, Severity
from navigator.runtime.alerts import AlertBoard, Where

C = DeviationConfig()


def run(monitor: DeviationMonitor, signals, seconds: float, dt: float = 0.1):
    """Step the monitor with ``signals(t)`` for ``seconds``; every change with its time."""
    changes, t = [], 0.0
    while t < seconds - 1e-9:
        for ch in monitor.update(signals(t)):
            changes.append((round(t, 2), ch))
        t += dt
    return changes


def row(t, **kw) -> DeviationSignals:
    base = dict(t=t, in_row=True, along=2.0 + 0.3 * t, lateral_m=0.0, heading_deg=0.0, rows_seen=((0.0, 0.0),), row_spacing=0.5,
                support=0.9, commanded_v=0.3, odom_v=0.3)  # fmt: skip
    base.update(kw)
    return DeviationSignals(**base)


def kinds(changes):
    return [(ch.kind, ch.severity) for _, ch in changes]


def test_a_robot_on_its_row_raises_nothing():
    assert run(DeviationMonitor(), lambda t: row(t), 10.0) == []


def test_off_its_row_a_warning_then_a_takeover_request():
    changes = run(DeviationMonitor(), lambda t: row(t, lateral_m=0.10, rows_seen=((0.10, 0.0),)), 1.0)
    assert (AlertKind.OFF_ROW, Severity.WARNING) in kinds(changes)
    first = next(t for t, ch in changes if ch.kind is AlertKind.OFF_ROW)
    assert first == pytest.approx(C.raise_after_s, abs=0.11)  # held 0.3 s before it is raised
    changes = run(DeviationMonitor(), lambda t: row(t, lateral_m=0.16, rows_seen=((0.16, 0.0),)), 1.0)
    assert (AlertKind.OFF_ROW, Severity.TAKEOVER_REQUEST) in kinds(changes)
    assert "16 cm left of its row" in next(ch.cause for _, ch in changes if ch.kind is AlertKind.OFF_ROW)


def test_off_its_row_but_turned_back_towards_it_is_no_warning():
    """10 cm left and turned 10 degrees right at 0.3 m/s: within 8 cm of the row in 1 s (the
    steering's correction, or at a curved row's start TSM's chord): nothing. Turned away, or
    straight, it warns; a takeover's distance is never waved through."""
    back = run(DeviationMonitor(), lambda t: row(t, lateral_m=0.10, heading_deg=-10.0, rows_seen=((0.10, -10.0),)), 1.0)
    assert not any(ch.kind is AlertKind.OFF_ROW for _, ch in back)
    away = run(DeviationMonitor(), lambda t: row(t, lateral_m=0.10, heading_deg=5.0, rows_seen=((0.10, 5.0),)), 1.0)
    assert (AlertKind.OFF_ROW, Severity.WARNING) in kinds(away)
    far = run(DeviationMonitor(), lambda t: row(t, lateral_m=0.15, heading_deg=-20.0, rows_seen=((0.15, -20.0),)), 1.0)
    assert (AlertKind.OFF_ROW, Severity.TAKEOVER_REQUEST) in kinds(far)


def test_a_wheel_predicted_to_cross_the_row_ahead():
    # turned 14 degrees: the row runs towards the right wheels, reached in under 2 s at 0.3 m/s
    changes = run(DeviationMonitor(), lambda t: row(t, heading_deg=14.0, rows_seen=((0.0, 14.0),)), 1.0)
    wheel = [ch for _, ch in changes if ch.kind is AlertKind.WHEEL_ON_ROW]
    assert wheel and wheel[0].severity is Severity.WARNING and "right wheels will reach a row" in wheel[0].cause
    # the straddled row drifting across at 0.25 m/s (a slope's sideslip): warned before it reaches the wheels
    changes = run(DeviationMonitor(), lambda t: row(t, lateral_m=0.25 * t, rows_seen=((0.25 * t, 0.0),)), 0.8)
    assert any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in changes)
    assert band_entry(0.0, 0.0, 0.13, 0.29) is None and band_entry(0.2, 0.0, 0.13, 0.29) == 0.0
    assert band_entry(0.0, 0.1, 0.13, 0.29) == pytest.approx(1.3)
    assert band_entry(0.5, -0.1, 0.13, 0.29) == pytest.approx(2.1)  # a neighbour coming under a wheel


def test_a_row_slanted_from_the_followed_one_is_no_row_for_the_wheels():
    """At a curved row's start TSM's line is a chord across the curve: 21 cm right at the robot
    and turned 9 degrees from the row followed (rows run side by side, so it is no other row).
    A line that far right and parallel to the followed row is one the wheels will meet."""
    slanted = run(DeviationMonitor(), lambda t: row(t, heading_deg=-3.0, rows_seen=((0.0, -3.0), (0.21, -11.9))), 1.0)
    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in slanted)
    parallel = run(DeviationMonitor(), lambda t: row(t, heading_deg=-3.0, rows_seen=((0.0, -3.0), (0.21, -3.5)), row_spacing=None), 1.0)
    assert (AlertKind.WHEEL_ON_ROW, Severity.TAKEOVER_REQUEST) in kinds(parallel)


def test_in_a_gap_of_the_followed_row_a_slanted_line_is_still_no_row_for_the_wheels():
    """gappy, seed 2 (held out): the followed row runs into a gap and only TSM's slanted line on a
    neighbour is left, 25 cm right and turned 9 degrees; a takeover request was raised on it. The
    followed row's last heading, carried on by odometry's turning, rules it out; a parallel line
    there is still met."""

    def gap(lines):
        return lambda t: row(t) if t < 0.3 else row(t, lateral_m=None, heading_deg=None, rows_seen=lines)

    slanted = run(DeviationMonitor(), gap(((0.25, -9.2),)), 1.5)
    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in slanted)
    parallel = run(DeviationMonitor(), gap(((0.2, 0.5),)), 1.5)
    assert (AlertKind.WHEEL_ON_ROW, Severity.TAKEOVER_REQUEST) in kinds(parallel)

    def long_gap(t):
        return row(t) if t < 0.3 else row(t, lateral_m=None, heading_deg=None, rows_seen=((0.18, 11.9),) if t > 4 else ())

    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in run(DeviationMonitor(), long_gap, 5.5))  # seed 2 S2: 4 s into a gap

    def turned(lines):  # the robot turns left at 10 deg/s in the gap, then a line comes into view
        w = math.radians(10.0)
        return lambda t: (
            row(t)
            if t < 0.3
            else row(t, lateral_m=None, heading_deg=None, rows_seen=lines if t > 1.5 else (), odom_w=w if t < 1.3 else 0.0)
        )

    parallel_now = run(DeviationMonitor(), turned(((0.2, 10.0),)), 2.5)
    assert (AlertKind.WHEEL_ON_ROW, Severity.TAKEOVER_REQUEST) in kinds(parallel_now)
    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in run(DeviationMonitor(), turned(((0.2, 0.0),)), 2.5))


def test_a_row_entered_with_only_its_neighbours_in_view_takes_their_heading():
    """gappy, seed 2 S2: after a re-entry the followed row was not seen, only its neighbour 48 cm
    left and parallel; 9 s on, TSM's line turned 12 degrees 18 cm beside the robot raised a
    takeover request. The neighbours' heading rules the slanted line out; a parallel one is met."""

    def neighbours_then(line):
        return lambda t: row(t, lateral_m=None, heading_deg=None, rows_seen=((-0.48, 0.3),) if t < 3.0 else (line,))

    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in run(DeviationMonitor(), neighbours_then((0.18, 12.0)), 4.5))
    assert (AlertKind.WHEEL_ON_ROW, Severity.TAKEOVER_REQUEST) in kinds(run(DeviationMonitor(), neighbours_then((0.18, 1.0)), 4.5))


def test_in_a_gap_the_imu_carries_the_heading_through_a_turn_odometry_misses():
    """A heading kick (the wheels do not count it, the IMU does) in a gap of the followed row: the
    row then seen turned with the robot is a row the wheels meet, not a slanted line."""

    def kicked(t):
        imu_w = math.radians(20.0) if 0.5 <= t < 1.0 else 0.0
        if t < 0.3:
            return row(t, imu_w=0.0)
        return row(t, lateral_m=None, heading_deg=None, rows_seen=((0.2, 10.0),) if t > 1.2 else (), odom_w=0.0, imu_w=imu_w)

    assert (AlertKind.WHEEL_ON_ROW, Severity.TAKEOVER_REQUEST) in kinds(run(DeviationMonitor(), kicked, 2.5))


def test_a_row_is_watched_once_the_robot_has_entered_it():
    """curved, seed 2 S2: at the row's start TSM's chord put the row 13.5 cm beside the robot (4.5
    cm in truth) while the steering still brought it in, turned 8 degrees; a takeover request was
    raised 0.5 m in. Until the robot has been on the row's line once, or ``settle_max_m`` in, the
    row is not watched; after that the same offset is."""

    def entering(t, converged_at=None):
        on_line = converged_at is not None and converged_at <= t < converged_at + 0.5
        lat, hd = (0.0, 1.0) if on_line else (-0.136, 8.5)
        return row(t, along=0.4 + 0.3 * t, lateral_m=lat, heading_deg=hd, rows_seen=((lat, hd),))

    assert run(DeviationMonitor(), entering, (C.settle_max_m - 0.4) / 0.3 - 0.2) == []
    late = run(DeviationMonitor(), entering, (C.settle_max_m - 0.4) / 0.3 + 1.0)
    assert late and late[0][0] >= (C.settle_max_m - 0.4) / 0.3 - 0.1
    entered = run(DeviationMonitor(), lambda t: entering(t, converged_at=0.5), 2.0)
    assert (AlertKind.WHEEL_ON_ROW, Severity.TAKEOVER_REQUEST) in kinds(entered)
    assert entered[0][0] < 1.5


def test_a_bending_row_is_entered_on_its_tangent_not_on_the_chord():
    """curved, seed 2: at a row's start, before the row's remembered stretch reaches the robot,
    its place is TSM's chord, which swung from 10 cm right to 6 cm left of the robot while it
    truly ran within 1 cm of its row. On the chord of a bending row the robot is never taken for
    entered; it is once on the tangent's line, or ``settle_bend_max_m`` into the row."""

    def entering(t, tangent_from=None):
        on_tangent = tangent_from is not None and t >= tangent_from
        lat, hd = (0.0, 1.0) if on_tangent or int(t * 10) % 4 == 0 else (-0.136, 8.5)  # the chord: on the line on some frames
        return row(t, along=0.4 + 0.3 * t, lateral_m=lat, heading_deg=hd, rows_seen=((lat, hd),), chord_on_bend=not on_tangent)

    assert run(DeviationMonitor(), entering, (C.settle_bend_max_m - 0.4) / 0.3 - 0.2) == []
    late = run(DeviationMonitor(), entering, (C.settle_bend_max_m - 0.4) / 0.3 + 1.0)
    assert late and late[0][0] >= (C.settle_bend_max_m - 0.4) / 0.3 - 0.1
    seen = run(DeviationMonitor(), lambda t: entering(t, tangent_from=2.0) if t < 3.0 else row(t, lateral_m=-0.136, heading_deg=8.5), 4.0)
    assert seen and 3.0 <= seen[0][0] < 3.6  # entered on the tangent: the same offset after it is watched
    straight = run(DeviationMonitor(), lambda t: replace(entering(t), chord_on_bend=False), 2.0)
    assert straight and straight[0][0] < 1.5  # a straight row's chord is its line: entered on the first frame on it


def test_a_row_seen_nearer_the_followed_one_than_half_the_spacing_is_the_followed_row():
    """Rows lie a spacing apart: TSM's line 11 cm from the followed row (a chord on a curved row,
    the trial's false takeover request) is that row seen worse, not one under a wheel. A row a
    spacing away, slanting towards a wheel, is still one the wheels meet."""
    chord = dict(lateral_m=0.05, heading_deg=-4.6, rows_seen=((0.05, -4.6), (0.16, -8.5)), row_spacing=0.6)
    same = run(DeviationMonitor(), lambda t: row(t, **chord), 1.0)
    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in same)
    neighbour = dict(lateral_m=0.05, heading_deg=3.0, rows_seen=((0.05, 3.0), (-0.3, 6.0)), row_spacing=0.6)
    beside = run(DeviationMonitor(), lambda t: row(t, **neighbour), 1.0)
    assert any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in beside)


def test_a_sideslip_while_no_row_is_in_view_carries_the_straddled_row_to_the_wheels():
    """Leaving a row (state B) the camera sees past its end: no row line, but the plants still
    in view slide across at 0.13 m/s. The row last seen under the robot's centre is carried on
    by that slide and reaches the wheels; with the plants at rest, or none matched, nothing."""

    def leaving(t: float, sideways: float | None) -> DeviationSignals:
        if t < 0.5:
            return row(t, ground_sideways=0.0)
        return row(t, lateral_m=None, heading_deg=None, rows_seen=(), ground_sideways=sideways)

    slid = run(DeviationMonitor(), lambda t: leaving(t, -0.13), 2.0)
    wheel = [(t, ch) for t, ch in slid if ch.kind is AlertKind.WHEEL_ON_ROW]
    assert wheel and wheel[0][0] < 0.5 + (C.wheel_inner_m - C.plant_margin_m) / 0.13  # before it is under the wheel
    assert "right wheels" in wheel[0][1].cause and "not in view" in wheel[0][1].cause
    assert (AlertKind.WHEEL_ON_ROW, Severity.TAKEOVER_REQUEST) in kinds(slid)
    assert run(DeviationMonitor(), lambda t: leaving(t, 0.0), 4.0) == []
    assert run(DeviationMonitor(), lambda t: leaving(t, 0.03), 4.0) == []  # slower than the camera's noise
    assert run(DeviationMonitor(), lambda t: leaving(t, None), 4.0) == []
    late = run(DeviationMonitor(), lambda t: leaving(t, -0.13 if t > 0.5 + C.unseen_track_s else 0.0), 6.0)
    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in late)  # the row not seen for longer than it is carried: forgotten
    assert kinds(late) == [(AlertKind.SLIP, Severity.WARNING)]  # (the slide itself is a sideslip)


def test_the_plants_sliding_across_are_a_sideslip_even_before_the_row_is_entered():
    """A slope pushes the robot left at 12 cm/s in a row begun in a gap (not yet entered: no row
    line seen): the plants in view slide right, which the wheels do not count. A warning once it has
    held ``raise_after_s``, cleared when the slide stops; the camera's noise, the row's first
    ``settle_m`` and a switch (not in a row) raise nothing."""

    def gap(t: float, sideways: float, **kw) -> DeviationSignals:
        kw = {"along": 0.6 + 0.15 * t, **kw}
        return row(t, lateral_m=None, heading_deg=None, rows_seen=(), ground_sideways=sideways, **kw)

    slid = run(DeviationMonitor(), lambda t: gap(t, -0.12 if 1.0 <= t < 2.0 else 0.0), 4.0)
    slip = [(t, ch) for t, ch in slid if ch.kind is AlertKind.SLIP]
    assert [ch.severity for _, ch in slip] == [Severity.WARNING, None]
    assert slip[0][0] == pytest.approx(1.0 + C.raise_after_s, abs=0.11)
    assert "slides left at 12 cm/s" in slip[0][1].cause
    assert slip[1][0] == pytest.approx(2.0 + C.clear_after_s, abs=0.15)
    assert run(DeviationMonitor(), lambda t: gap(t, 0.05), 3.0) == []  # slower than a push: the camera's noise
    assert run(DeviationMonitor(), lambda t: gap(t, 0.12, along=0.2 + 0.05 * t), 3.0) == []  # still entering the row
    assert run(DeviationMonitor(), lambda t: gap(t, 0.12, in_row=False), 3.0) == []  # switching: the turn moves the view


def test_camera_noise_on_the_row_is_no_drift():
    noise = [0.0, 0.02, -0.015, 0.025, -0.02, 0.01, -0.025, 0.02]
    changes = run(DeviationMonitor(), lambda t: row(t, rows_seen=((noise[int(round(t * 10)) % 8], 0.0),)), 10.0)
    assert changes == []


def test_the_steering_at_its_limit_the_line_jumping_and_a_weak_row():
    changes = run(DeviationMonitor(), lambda t: row(t, steering_saturated=True), 1.5)
    assert [ch.kind for t, ch in changes if t < C.steering_limit_s] == []
    assert (AlertKind.STEERING, Severity.WARNING) in kinds(changes)
    jumps = run(DeviationMonitor(), lambda t: row(t, lateral_m=0.0 if t < 0.5 else -0.25), 1.0)
    assert (AlertKind.LINE_JUMP, Severity.WARNING) in kinds(jumps)
    weak = run(DeviationMonitor(), lambda t: row(t, support=0.1), 1.0)
    assert kinds(weak) == [(AlertKind.WEAK_ROW, Severity.NOTICE)]


def test_stuck_and_slip_from_the_robots_own_motion():
    stuck = run(DeviationMonitor(), lambda t: row(t, odom_v=0.0), 3.5)
    assert kinds(stuck) == [(AlertKind.STUCK, Severity.WARNING), (AlertKind.STUCK, Severity.TAKEOVER_REQUEST)]
    slip = run(DeviationMonitor(), lambda t: row(t, in_row=False, odom_w=0.6, imu_w=0.3), 1.5)
    assert kinds(slip) == [(AlertKind.SLIP, Severity.WARNING)]
    turning = run(DeviationMonitor(), lambda t: row(t, in_row=False, odom_w=0.6, imu_w=0.56), 3.0)
    assert turning == []  # the headland's ordinary slip is no alarm
    video = run(DeviationMonitor(), lambda t: row(t, odom_v=0.0, odom_w=0.6, imu_w=0.0, motion_known=False), 3.5)
    assert video == []  # a replayed video has no odometry: its standing pose is no stuck robot


def test_an_alert_clears_when_its_cause_has_gone():
    changes = run(DeviationMonitor(), lambda t: row(t, lateral_m=0.10 if t < 2.0 else 0.0), 5.0)
    (raised, cleared) = [(t, ch) for t, ch in changes if ch.kind is AlertKind.OFF_ROW]
    assert raised[1].severity is Severity.WARNING and cleared[1].severity is None
    assert cleared[0] == pytest.approx(2.0 + C.clear_after_s, abs=0.15)


def _where(t: float) -> Where:
    return Where(t, PoseMsg(x=1.0, y=0.0, yaw=0.0), 3, None, 42)


def test_the_board_numbers_alerts_and_keeps_what_became_of_them():
    board = AlertBoard()
    for i in range(4):
        board.step(row(0.1 * i, lateral_m=0.10), _where(0.1 * i))
    (a,) = board.listed
    assert a.id == 1 and a.severity is Severity.WARNING and a.row == 3 and a.frame == 42 and board.warning()
    assert board.acknowledge(1, 0.5) and board.listed[0].acknowledged
    for i in range(4, 8):
        board.step(row(0.1 * i, lateral_m=0.16), _where(0.1 * i))
    assert board.takeover_request() is not None and not board.listed[0].acknowledged  # escalated: it calls again
    assert not board.acknowledge(1, 0.8)  # a takeover request is acted on, not acknowledged away
    board.acted_on("taken_over", 1.0)
    assert board.listed == [] and board.records[0].resolution == "taken_over"
    assert [h.get("severity") for h in board.records[0].history if "severity" in h] == ["takeover_request"]


def test_a_lost_row_is_a_takeover_request_at_once():
    board = AlertBoard()
    lost = Candidate(AlertKind.ROW_LOST, Severity.TAKEOVER_REQUEST, "row lost at 3.0 m into row 3", instant=True)
    board.step(row(0.0), _where(0.0), [lost])
    assert board.takeover_request().cause == "row lost at 3.0 m into row 3"


# -- resuming a switch where the operator left the robot ----------------------------------------------
@pytest.mark.parametrize(
    ("pose", "state"),
    [
        ((4.0, 0.02, 0.05), RowSwitchState.B_EXIT_ROW),  # still in the row, facing along it
        ((6.2, 0.0, 0.0), RowSwitchState.C_ENTER_HEADLAND),  # past the row's end, short of C's end
        ((7.3, 0.0, 0.0), RowSwitchState.D_TURN_1),  # out in the headland, not turned yet
        ((7.3, 0.3, math.pi / 2), RowSwitchState.E_CROSS),  # turned across, halfway to the next row
        ((7.3, 0.62, math.pi / 2), RowSwitchState.F_TURN_2),  # across, not turned back
        ((6.5, 0.6, math.pi), RowSwitchState.G_REENTER),  # on the next row's line, facing into it
        ((3.0, 1.5, math.pi / 4), None),  # nowhere the manoeuvre goes: the operator is asked to put it in a row
    ],
)
def test_a_switch_goes_on_from_the_state_that_fits_the_pose(pose, state):
    from navigator.behaviour.switch.machine import RowSwitcher, fit_state
    from navigator.robot.protocols import Pose2D
    from tests.helpers.switching import plan

    sw = RowSwitcher(plan())
    sw.d_r = 0.6
    assert fit_state(sw, Pose2D(*pose)) is state
    if state is not None:
        sw.resume_at(state, Pose2D(*pose))
        assert sw.state is state and sw.active


# -- the simulator's disturbances ---------------------------------------------------------------------
def test_disturbance_specs():
    from navigator.robot.sim.disturb import DisturbSpecError, parse_disturbances

    (d,) = parse_disturbances("push@12+1:25")
    assert (d.kind, d.start, d.duration, d.magnitude) == ("push", 12.0, 1.0, 25.0)
    assert parse_disturbances(["yaw@3+0.5", "gap@20+1:3"])[0].magnitude == 15.0  # the kind's default
    for bad, why in (("shove@1+1", "unknown kind"), ("push@x+1", "KIND@START"), ("slip@1+1:2", "share"), ("push@1+0", "> 0")):
        with pytest.raises(DisturbSpecError, match=why):
            parse_disturbances(bad)


def test_a_push_moves_the_robot_and_not_its_odometry():
    from navigator.core.messages import Start
    from navigator.robot.sim.disturb import parse_disturbances, with_disturbances
    from navigator.runtime.session import sim_session

    s = sim_session("paper-sugar-beet", 0, "S1", camera=(160, 120))
    nav, world = s.navigator, s.world
    with_disturbances(nav.robot, world, parse_disturbances("push@2+1:20,gap@1+1:2,weeds@1+1:2,kink@1+1:10"))
    nav.submit(Start())
    nav.run_lockstep(1.9)
    y_true, y_odom = world.robot.pose.y, world.robot.odom_pose.y
    nav.run_lockstep(1.2)
    assert world.robot.pose.y - y_true > 0.15 and abs(world.robot.odom_pose.y - y_odom) < 0.05  # true pose pushed, odometry not
    f = world.field
    assert f.weed_patches and not f.present[0][(f.plant_x[0] > 1.6) & (f.plant_x[0] < 3.4)].any()  # a weed patch, a gap


def test_mud_on_the_lens_covers_its_share():
    import numpy as np

    from navigator.core.geometry import CameraIntrinsics
    from navigator.robot.protocols import CameraFrame
    from navigator.robot.sim.disturb import occlude

    rgb = np.full((120, 160, 3), 200, np.uint8)
    frame = CameraFrame(0, 0.0, rgb, np.ones((120, 160), np.float32), CameraIntrinsics.from_fov(160, 120, 69, 42))
    out = occlude(frame, 0.3)
    covered = float(np.mean(np.any(out.rgb != 200, axis=2)))
    assert covered == pytest.approx(0.3, abs=0.05) and np.isnan(out.depth).mean() == pytest.approx(covered, abs=0.01)


def test_a_trial_reports_its_alerts_takeovers_and_unalerted_damage(tmp_path):
    from navigator.offline.trial import TrialOptions, run_trial

    opts = TrialOptions(field="paper-sugar-beet", corners=("S1",), out=tmp_path, record=False, stop_after=2, disturb=("push@12+1:25",),
                        operator="auto", camera=(320, 240))  # fmt: skip
    s = run_trial(opts).summary
    assert {"alerts", "takeovers", "damage_unalerted"} <= set(s)
    assert s["takeovers"] >= 1 and "wheel_on_row" in s["alerts"] and s["damage_unalerted"] == 0
    assert s["outcomes"]["S1"]["outcome"] == "stopped" and s["rows_traversed"] == 2  # the operator put it back, the run went on


def test_damage_with_no_warning_before_it_is_counted():
    from navigator.core.messages import AlertMsg
    from navigator.offline.operator import damage_unalerted
    from navigator.runtime.alerts import AlertRecord

    def rec(t, sev, resolved):
        a = AlertMsg(id=1, kind=AlertKind.OFF_ROW, severity=sev, cause="x", t=t, pose=PoseMsg(x=0, y=0, yaw=0), row=1)
        return AlertRecord(a, "cleared", resolved)

    times = {(0, 1): 10.0, (0, 2): 20.0}
    assert damage_unalerted(times, []) == 2
    assert damage_unalerted(times, [rec(9.0, Severity.WARNING, 9.5)]) == 1  # warned 0.5-1 s before the first
    assert damage_unalerted(times, [rec(9.0, Severity.NOTICE, None)]) == 2  # a notice is no warning
    assert damage_unalerted(times, [rec(15.0, Severity.TAKEOVER_REQUEST, None)]) == 1


def test_the_line_of_the_straddled_row_moving_faster_than_a_robot_can_drift_is_no_drift():
    """wide-long, seed 2, S2-S4 (on this machine): TSM's line on the followed row moved 8 cm
    between two frames and stayed; fitted over 0.6 s that step was a drift of 0.17 m/s, and a
    takeover request. More than ``drift_step_m`` between frames, the drift starts afresh; a push
    moving the row 3 cm a frame is still followed."""
    from dataclasses import replace

    seen = (-0.063, -0.060, -0.068, -0.065, -0.066, -0.064, -0.068, 0.017, 0.018, 0.020, 0.024, 0.025, 0.022)  # 22.7-23.9 s

    def step(t):
        lat = seen[min(int(round(t / 0.1)), len(seen) - 1)]
        return row(t, lateral_m=lat, heading_deg=0.8, rows_seen=((lat, 0.8),))

    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in run(DeviationMonitor(), step, 1.35))
    assert any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in run(DeviationMonitor(replace(C, drift_step_m=0.1)), step, 1.35))

    def push(t):  # 0.25 m/s to the right: the row slides left
        lat = -0.25 * t
        return row(t, lateral_m=lat, heading_deg=0.0, rows_seen=((lat, 0.0),))

    raised = [(t, ch) for t, ch in run(DeviationMonitor(), push, 0.6) if ch.kind is AlertKind.WHEEL_ON_ROW]
    assert raised and raised[0][0] <= 0.5  # before the row reaches the band (0.52 s)


def test_a_row_entered_unseen_takes_its_heading_from_the_row_line_followed():
    """gappy, seed 2 S4 (on this machine): re-entered with the row's first plants missing, the
    robot was 1.5 m in with no row seen when TSM's line turned 12 degrees came into view 21 cm
    beside it: a takeover request. The row line the robot follows (odometry) gives the rows'
    direction; a line along it is still met."""

    def unseen_then(line):
        return lambda t: row(t, lateral_m=None, heading_deg=None, row_line=(0.0, 0.1), rows_seen=() if t < 1.0 else (line,))

    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in run(DeviationMonitor(), unseen_then((-0.215, -11.8)), 2.0))
    assert (AlertKind.WHEEL_ON_ROW, Severity.TAKEOVER_REQUEST) in kinds(run(DeviationMonitor(), unseen_then((-0.215, -0.5)), 2.0))


def test_a_line_the_follower_did_not_take_near_its_row_line_is_that_row_unless_the_plants_slide():
    """curved, seed 2 S4 (on this machine): the follower refused TSM's line 12-13 cm beside the
    robot (its chord of the curved row; the robot 1-3 cm off), and the wheels' check took it for a
    row. Near the row line followed, and with the plants in view not sliding across, it is that
    row seen worse; with them sliding (a sideslip odometry did not count), a row the wheels meet."""

    def refused(sideways, row_line=(0.0, 1.0)):
        return lambda t: row(t, lateral_m=None, heading_deg=None, row_line=row_line, rows_seen=((-0.13, 1.5),), ground_sideways=sideways)

    assert not any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in run(DeviationMonitor(), refused(0.0), 2.0))
    assert any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in run(DeviationMonitor(), refused(0.0, row_line=None), 2.0))
    assert any(ch.kind is AlertKind.WHEEL_ON_ROW for _, ch in run(DeviationMonitor(), refused(-0.1), 2.0))
