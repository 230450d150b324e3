"""A row bending in view: its parabola from the mask, its tangent at the robot with the remembered
stretch behind the view, and the follower steering on that tangent instead of TSM's chord."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigator.behaviour.row_shape import RowShapeMemory
from navigator.control.row_following import RowFollower
from navigator.core.geometry import CameraMount, row_pose_from_image_line
from navigator.perception.bend import BendConfig, is_bent, row_bend, tangent_from_memory, tangent_with_memory
from navigator.perception.triangle_scan import RowLine
from navigator.robot.protocols import Pose2D
from navigator.robot.sim.render import default_intrinsics

K = default_intrinsics(160, 120)
MOUNT = CameraMount()


def row_mask(row_y, x0: float = 0.5, x1: float = 9.0) -> np.ndarray:
    """A centre-line mask (uint8) of the row y = row_y(x) on flat ground (robot frame)."""
    x = np.linspace(x0, x1, 6000)
    px = K.project(MOUNT.to_optical(np.stack([x, row_y(x), np.zeros_like(x)], axis=1)))
    ok = np.all(np.isfinite(px), axis=1)
    u, v = np.rint(px[ok, 0]).astype(int), np.rint(px[ok, 1]).astype(int)
    inside = (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)
    mask = np.zeros((K.height, K.width), np.uint8)
    mask[v[inside], u[inside]] = 255
    return mask


def chord(row_y, near: float = 1.3, far: float = 4.5) -> RowLine:
    """TSM's line: the straight image line through the row at ``near`` and ``far`` metres."""
    x = np.array([near, far])
    px = K.project(MOUNT.to_optical(np.stack([x, row_y(x), np.zeros(2)], axis=1)))
    slope = (px[1, 0] - px[0, 0]) / (px[1, 1] - px[0, 1])
    top = px[0, 0] - slope * px[0, 1]
    return RowLine(True, float(top), float(top + slope * (K.height - 1)), float(px[1, 0]), float(px[1, 1]), K.width, K.height)


def sine(amp: float = 0.26, wavelength: float = 12.1, phase: float = 2.62, shift: float = 0.0):
    """A row bending back and forth through the robot centre (y = 0 at x = 0), as the curved preset."""
    k = 2 * math.pi / wavelength
    return lambda x: amp * np.sin(k * np.asarray(x) + phase) - amp * math.sin(phase) + shift


def test_a_straight_row_is_no_bend_and_its_pose_is_the_chords():
    def row(x):
        return -0.05 + math.tan(math.radians(3.0)) * np.asarray(x)

    bend = row_bend(row_mask(row), K, MOUNT, chord(row))
    assert bend is not None and not is_bent(bend)
    assert abs(bend.curvature) < 0.01
    assert bend.pose.lateral_offset == pytest.approx(0.05, abs=0.01)  # the robot left of a row on its right
    assert math.degrees(bend.pose.heading_error) == pytest.approx(-3.0, abs=0.5)


def test_an_arc_is_a_bend_of_its_curvature_and_the_chord_lies_inside_it():
    radius = 15.0

    def row(x):  # a left-hand arc tangent to the robot's heading at its centre
        return radius - np.sqrt(radius**2 - np.asarray(x) ** 2)

    line = chord(row)
    bend = row_bend(row_mask(row), K, MOUNT, line)
    assert bend is not None and is_bent(bend)
    assert bend.curvature == pytest.approx(1 / radius, rel=0.15)
    seen = row_pose_from_image_line(K, MOUNT, line.top_x, line.bottom_x)
    assert seen is not None and abs(seen.lateral_offset) > 0.04  # the chord puts a robot on its row beside it
    assert abs(bend.pose.lateral_offset) < 0.02
    assert abs(math.degrees(bend.pose.heading_error)) < 1.0


def test_disabled_bends_are_never_bent():
    radius = 15.0

    def row(x):
        return radius - np.sqrt(radius**2 - np.asarray(x) ** 2)

    bend = row_bend(row_mask(row), K, MOUNT, chord(row))
    assert is_bent(bend) and not is_bent(bend, BendConfig(enabled=False))


def test_the_remembered_stretch_puts_the_robot_on_a_row_that_bends_back_and_forth():
    row = sine()
    bend = row_bend(row_mask(row), K, MOUNT, chord(row))
    assert bend is not None and is_bent(bend)
    assert abs(bend.pose.lateral_offset) > 0.05  # the parabola alone, extrapolated to the robot, misses
    x = np.linspace(-0.8, 2.1, 200)
    truth = -math.atan((row(1e-4) - row(-1e-4)) / 2e-4)  # the robot's heading against the row where it is
    assert tangent_with_memory(bend, None) is None
    for offset in (0.0, 0.04):  # the remembered stretch offset by a sideslip odometry missed
        memory = np.stack([x, row(x) + offset], axis=1)
        tangent = tangent_with_memory(bend, memory)
        assert tangent is not None
        assert abs(tangent.lateral_offset) < 0.015
        assert math.degrees(tangent.heading_error - truth) == pytest.approx(0.0, abs=1.0)
    short = np.stack([x[x > 1.0], row(x[x > 1.0])], axis=1)  # not yet reaching the robot
    assert tangent_with_memory(bend, short) is None


def test_out_of_view_the_remembered_stretch_alone_puts_the_robot_on_its_row():
    """A row's end under the camera: no frame to fit, the stretch the camera saw still lies ahead."""
    row = sine(shift=0.03)  # the row 3 cm left of the robot
    x = np.linspace(-0.8, 1.2, 60)
    truth = -math.atan((row(1e-4) - row(-1e-4)) / 2e-4)
    found = tangent_from_memory(np.stack([x, row(x)], axis=1))
    assert found is not None
    tangent, curvature = found
    assert tangent.lateral_offset == pytest.approx(-0.03, abs=0.005)
    assert math.degrees(tangent.heading_error - truth) == pytest.approx(0.0, abs=1.0)
    assert curvature == pytest.approx(float(np.gradient(np.gradient(row(x), x), x)[30]), abs=0.02)
    assert tangent_from_memory(None) is None
    behind = x < 0.3  # the stretch ends before it reaches memory_ahead_m
    assert tangent_from_memory(np.stack([x[behind], row(x[behind])], axis=1)) is None
    ahead = x > 0.5  # it does not reach the robot yet
    assert tangent_from_memory(np.stack([x[ahead], row(x[ahead])], axis=1)) is None


def test_leaving_a_bending_row_the_switch_drives_along_what_it_remembers():
    from navigator.behaviour.switch.machine import RowSwitcher
    from navigator.behaviour.switch.plan import SwitchInput
    from tests.helpers.switching import plan

    sw, pose = RowSwitcher(plan()), Pose2D(5.0, 0.0, 0.0)
    assert sw.follow_or_hold(SwitchInput(0.1, pose, True, 0.2, remembered=-0.1), 0.2).angular == 0.2  # the row in view
    assert sw.follow_or_hold(SwitchInput(0.1, pose, False, None, remembered=-0.1), 0.2).angular == -0.1  # out of view
    assert sw.follow_or_hold(SwitchInput(0.1, pose, False, None), 0.2).angular == pytest.approx(0.0)  # straight rows: the row line


def test_row_memory_follows_the_robot_and_forgets_what_it_passed():
    row = sine()
    bend = row_bend(row_mask(row), K, MOUNT, chord(row))
    memory = RowShapeMemory(BendConfig())
    memory.add(Pose2D(0.0, 0.0, 0.0), bend)
    first = memory.in_robot_frame(Pose2D(0.0, 0.0, 0.0))
    assert first is not None and len(first) <= BendConfig.memory_per_frame
    assert first[:, 0].min() >= bend.span_m[0] - 1e-9
    moved = memory.in_robot_frame(Pose2D(1.0, 0.1, 0.0))
    assert moved is not None
    np.testing.assert_allclose(moved, first - [1.0, 0.1])
    turned = memory.in_robot_frame(Pose2D(0.0, 0.0, math.pi / 2))
    np.testing.assert_allclose(turned[:, 0], first[:, 1], atol=1e-9)
    assert memory.in_robot_frame(Pose2D(4.0, 0.0, 0.0)) is None  # passed: forgotten
    assert memory.in_robot_frame(Pose2D(0.0, 0.0, 0.0)) is None
    memory.add(Pose2D(0.0, 0.0, 0.0), bend)
    memory.reset()
    assert memory.in_robot_frame(Pose2D(0.0, 0.0, 0.0)) is None


def test_the_follower_steers_on_the_tangent_and_judges_the_chord():
    line = RowLine(True, 80.0, 85.0, 81.0, 30.0, 160, 120)
    plain, same, bent = RowFollower(), RowFollower(), RowFollower()
    for _ in range(5):
        a = plain.update(line, 0.1)
        b = same.update(line, 0.1, steer=line)
        c = bent.update(line, 0.1, steer=RowLine(True, 80.0, 95.0, 81.0, 30.0, 160, 120))
    assert a.cmd == b.cmd and a.error == b.error  # steering on the row's own line changes nothing
    assert c.cmd.angular < a.cmd.angular  # the tangent further right: it turns further right
    # the tracked line is the chord: a chord in place is plausible, whatever was steered on
    assert bent.plausible(line)
    # straight again: the bend's correction fades out, then the follower is the paper's again
    for _ in range(40):
        c = bent.update(line, 0.1)
    a = plain.update(line, 0.1)
    assert c.error == pytest.approx(a.error, abs=1e-4)


def _true_offsets(bend: BendConfig, seconds: float = 40.0) -> tuple[list[float], bool]:
    """The robot's true distance from its row (cm) every step of the curved preset's first row
    (seed 5: its sharpest bends), and whether the field was taken for one whose rows bend."""
    import dataclasses

    from navigator.core.messages import Mode, Start
    from navigator.runtime.session import sim_session

    s = sim_session("curved", 5, "S1")
    nav = s.navigator
    nav.config = dataclasses.replace(nav.config, navigation=dataclasses.replace(nav.config.navigation, bend=bend))
    field, world, out = s.world.field, s.world, []

    def sample(state) -> bool:
        p = world.robot.pose
        if state.t >= 8.0:  # settled in the row
            out.append(100 * abs(p.y - float(field.row_y(int(field.nearest_row(p.x, p.y)), p.x))))
        return state.mode in (Mode.DONE, Mode.FAULT, Mode.PAUSED)

    nav.submit(Start(source="test"))
    nav.run_lockstep(seconds, sample)
    return out, nav.automation.following.rows_bend


def test_a_bending_row_is_followed_on_its_tangent_not_inside_its_bends():
    tangent, bent = _true_offsets(BendConfig())
    chord, chord_bent = _true_offsets(BendConfig(enabled=False))
    assert bent and not chord_bent
    assert np.median(tangent) < 1.5 < 2.0 < np.median(chord)
    assert np.percentile(tangent, 95) < 0.6 * np.percentile(chord, 95)


def test_a_bending_rows_end_is_left_along_the_row_not_straight_on():
    """curved, seed 5, S2: the first row bends right over its last metres, which pass out of
    the camera's view while the switch leaves the row (states A and B). Driven straight on along
    the row line the robot ended 5.6 cm off its row, and a wheel came within a plant's reach of a
    plant beside it (a warning); along the remembered stretch it stays on the row."""
    from navigator.core.messages import Behaviour, Mode, RowSwitchState, Start
    from navigator.runtime.session import sim_session

    s = sim_session("curved", 5, "S2")
    nav, world, field, leaving = s.navigator, s.world, s.world.field, []

    def sample(state) -> bool:
        st = nav.automation.status
        if st.behaviour is Behaviour.ROW_SWITCHING and st.fsm_state in (RowSwitchState.A_EOR_DETECTED, RowSwitchState.B_EXIT_ROW):
            p = world.robot.pose
            if not field.in_headland(p.x):
                leaving.append(100 * abs(p.y - float(field.row_y(int(field.nearest_row(p.x, p.y)), p.x))))
        return state.mode in (Mode.DONE, Mode.FAULT, Mode.PAUSED) or state.t > 39.0

    nav.submit(Start(source="test"))
    nav.run_lockstep(40.0, sample)
    assert nav.automation.following.rows_bend
    assert len(leaving) > 30 and max(leaving) < 2.5


def test_a_bend_is_counted_while_it_is_seen_one_way_running():
    from navigator.behaviour.row_shape import BendStreak

    left = row_bend(
        row_mask(lambda x: 15.0 - np.sqrt(225.0 - np.asarray(x) ** 2)),
        K,
        MOUNT,
        chord(lambda x: 15.0 - np.sqrt(225.0 - np.asarray(x) ** 2)),
    )
    right = row_bend(
        row_mask(lambda x: np.sqrt(225.0 - np.asarray(x) ** 2) - 15.0),
        K,
        MOUNT,
        chord(lambda x: np.sqrt(225.0 - np.asarray(x) ** 2) - 15.0),
    )
    assert left.curvature > 0 > right.curvature
    streak = BendStreak()
    for _ in range(3):
        streak.add(left)
    assert streak.frames == 3
    streak.add(right)  # the other way: a new streak
    assert streak.frames == 1
    streak.add(None)  # a frame with no clear bend ends it
    assert streak.frames == 0
