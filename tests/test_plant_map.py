"""Crop plants off the row line (a stretch sown off its line): seen in a built frame, kept on
the ground while the robot drives, checked against the wheels' tracks; and the simulator's kink
drawn where its plants are."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigator.behaviour.deviation import DeviationConfig, DeviationMonitor, DeviationSignals
from navigator.behaviour.plant_map import GroundMotion, PlantMap, PlantMapConfig, vegetation_blobs
from navigator.core.geometry import CameraIntrinsics, CameraMount
from navigator.core.messages import AlertKind, Severity
from navigator.robot.protocols import Pose2D

K = CameraIntrinsics.from_fov(320, 240, 69.0, 42.0)
MOUNT = CameraMount()


def blobs(rgb: np.ndarray) -> np.ndarray:
    return vegetation_blobs(rgb, K, MOUNT, PlantMapConfig())


def disc(rgb: np.ndarray, x: float, y: float, r: float) -> None:
    """A green plant of radius r (m) on the ground at (x forward, y left) in the robot frame."""
    ring = np.array([[x + r * math.cos(a), y + r * math.sin(a), 0.0] for a in np.linspace(0, 2 * math.pi, 24)] + [[x, y, 0.0]])
    px = K.project(MOUNT.to_optical(ring))
    import cv2

    cv2.fillPoly(rgb, [np.round(px[:-1]).astype(np.int32)], (40, 170, 40))


def frame(off_row: list[tuple[float, float, float]], shift: float = 0.0, slide: float = 0.0) -> np.ndarray:
    """Soil, a row of plants 5 cm across on the robot's centre line, and plants off it; the
    robot ``shift`` m further along than at the first frame, and ``slide`` m to its right."""
    rgb = np.full((240, 320, 3), (120, 90, 70), np.uint8)
    for x in np.arange(1.3, 2.6, 0.16):
        disc(rgb, x - shift % 0.16, slide, 0.05)
    for x, y, r in off_row:
        disc(rgb, x - shift, y, r)
    return rgb


def test_a_crop_sized_plant_off_the_row_is_remembered_and_weeds_are_not():
    pm = PlantMap()
    plants = [(1.7, -0.2, 0.05), (1.9, 0.22, 0.015), (2.1, 0.3, 0.012)]  # a crop plant right of the row, two small weeds left
    for i in range(3):
        pm.observe(blobs(frame(plants, 0.05 * i)), Pose2D(0.05 * i, 0.0, 0.0), (0.0, 0.0))
    ahead = pm.ahead(Pose2D(0.1, 0.0, 0.0))
    assert len(ahead) == 1, ahead
    ((x, y),) = ahead
    assert x == pytest.approx(1.6, abs=0.08) and y == pytest.approx(-0.2, abs=0.04)
    # driven on 1.6 m (out of view since 0.4 m ago), it is still there, now beside the front wheels
    assert pm.ahead(Pose2D(1.7, 0.0, 0.0))[0][0] == pytest.approx(0.0, abs=0.08)
    pm.observe(blobs(frame([])), Pose2D(2.4, 0.0, 0.0), (0.0, 0.0))
    assert pm.ahead(Pose2D(2.4, 0.0, 0.0)) == ()  # past the rear wheels: forgotten


def test_without_the_row_line_nothing_is_added():
    pm = PlantMap()
    for _ in range(3):
        pm.observe(blobs(frame([(1.7, -0.2, 0.05)])), Pose2D(0.0, 0.0, 0.0), None)
    assert pm.ahead(Pose2D(0.0, 0.0, 0.0)) == ()


@pytest.mark.parametrize("share, slips", [(1.0, False), (0.45, True)])
def test_the_ground_passing_slower_than_odometry_counts_is_slip(share, slips):
    """The row's plants move towards the camera by what the robot really drove (``share`` of
    the 3 cm a frame the wheels count); odometry's pose moves the full 3 cm."""
    motion, m = GroundMotion(), DeviationMonitor()
    ratios = [0.0]
    raised = []
    for i in range(20):
        t = 0.1 * i
        motion.observe(t, blobs(frame([], 0.03 * share * i)), Pose2D(0.03 * i, 0.0, 0.0))
        seen_counted = motion.speeds(t)
        if seen_counted is not None:
            ratios.append(seen_counted[0] / seen_counted[1])
        sig = DeviationSignals(t=t, in_row=True, along=2.0, commanded_v=0.3, odom_v=0.3, ground_motion=seen_counted)
        raised += [ch for ch in m.update(sig) if ch.kind is AlertKind.SLIP]
    assert ratios[-1] == pytest.approx(share, abs=0.12)
    assert bool(raised) is slips


def signals(t: float, plants) -> DeviationSignals:
    return DeviationSignals(t=t, in_row=True, along=2.0, lateral_m=0.0, heading_deg=0.0, rows_seen=((0.0, 0.0),), row_spacing=0.5,
                            support=0.9, commanded_v=0.3, odom_v=0.3, plants_ahead=plants)  # fmt: skip


@pytest.mark.parametrize(
    "plant, severity",
    [
        ((0.9, -0.2), Severity.WARNING),
        ((0.35, 0.21), Severity.TAKEOVER_REQUEST),
        ((0.9, -0.4), None),
        ((0.9, -0.05), None),
        ((1.6, 0.2), None),
    ],
)
def test_a_plant_in_a_wheels_track_is_warned_of_by_when_it_is_reached(plant, severity):
    m = DeviationMonitor()
    changes = [ch for t in np.arange(0, 0.5, 0.1) for ch in m.update(signals(float(t), (plant,)))]
    wheel = [ch for ch in changes if ch.kind is AlertKind.WHEEL_ON_ROW]
    if severity is None:
        assert wheel == []
    else:
        assert wheel and wheel[0].severity is severity and "crop plant off its row" in wheel[0].cause
        assert ("right wheels" if plant[1] < 0 else "left wheels") in wheel[0].cause


def test_the_plant_check_reaches_as_far_as_its_warning_time():
    c = DeviationConfig()
    x = c.wheel_front_m + c.plant_warn_s * 0.3
    for dx, raised in ((-0.05, True), (0.05, False)):
        m = DeviationMonitor(c)
        changes = [ch for t in np.arange(0, 0.5, 0.1) for ch in m.update(signals(float(t), ((x + dx, 0.2),)))]
        assert any(ch.kind is AlertKind.WHEEL_ON_ROW for ch in changes) is raised


def test_a_kinked_stretch_is_drawn_where_its_plants_are():
    """The kink moves plants 18 cm off their row; the renderer draws them there (it looked for
    plants only a canopy's radius from the row line, so a kink was in the crop but not in view)."""
    from navigator.core.messages import Start
    from navigator.robot.sim.disturb import parse_disturbances, with_disturbances
    from navigator.runtime.session import sim_session

    s = sim_session("paper-sugar-beet", 0, "S1", camera=(320, 240))
    nav, world = s.navigator, s.world
    with_disturbances(nav.robot, world, parse_disturbances("kink@0.5+1:18"))
    nav.submit(Start())
    nav.run_lockstep(1.0)
    f, pose = world.field, world.robot.pose
    row = int(f.nearest_row(pose.x, pose.y))
    moved = np.flatnonzero(f.present[row] & (f.plant_dy[row] > 0.12))
    assert moved.size >= 2
    render = world.render()
    k = world.renderer.k
    drawn = 0
    for j in moved:
        px, py = f.plant_x[row, j], f.row_y(row, f.plant_x[row, j]) + f.plant_dy[row, j]
        c, sn = math.cos(pose.yaw), math.sin(pose.yaw)
        x, y = c * (px - pose.x) + sn * (py - pose.y), -sn * (px - pose.x) + c * (py - pose.y)
        u, v = k.project(world.renderer.mount.to_optical(np.array([[x, y, 0.02]])))[0]
        if 0 <= u < render.plants.shape[1] and 0 <= v < render.plants.shape[0]:
            drawn += int(render.plants[int(v), int(u)] > 0)
    assert drawn >= 2


def test_the_plants_sliding_across_are_a_sideslip_the_wheels_are_warned_of():
    """The robot slides 2 cm a frame to its right (a slope), odometry counts none of it: the
    plants in view move left at 0.2 m/s, and the row it straddles will reach the left wheels."""
    motion, m, raised = GroundMotion(), DeviationMonitor(), []
    for i in range(10):
        t = 0.1 * i
        motion.observe(t, blobs(frame([], 0.03 * i, 0.02 * i)), Pose2D(0.03 * i, 0.0, 0.0))
        sideways = motion.sideways(t)
        sig = DeviationSignals(t=t, in_row=True, along=2.0, lateral_m=-0.02 * i, heading_deg=0.0, rows_seen=((-0.02 * i, 0.0),),
                               row_spacing=0.5, commanded_v=0.3, odom_v=0.3, ground_sideways=sideways)  # fmt: skip
        raised += [(t, ch) for ch in m.update(sig) if ch.kind is AlertKind.WHEEL_ON_ROW]
    assert sideways == pytest.approx(0.2, abs=0.04)
    assert raised and "left wheels" in raised[0][1].cause and raised[0][0] <= 0.65  # the row 12 cm from the band: warned before 0.65 s
    still = GroundMotion()
    for i in range(10):
        still.observe(0.1 * i, blobs(frame([], 0.03 * i)), Pose2D(0.03 * i, 0.0, 0.0))
    assert abs(still.sideways(0.9)) < 0.02


def test_plants_placed_before_the_operator_drove_are_forgotten():
    """A sideslip that odometry never counted moved the robot off its row; the operator drove it
    back: what was placed in the odometry frame before is no longer where odometry puts it."""
    from navigator.behaviour.plant_map import _Plant
    from navigator.core.messages import Release, Start, Takeover, Teleop
    from navigator.runtime.session import sim_session

    s = sim_session("paper-sugar-beet", 0, "S1", camera=(160, 120))
    nav = s.navigator
    nav.submit(Start())
    nav.run_lockstep(3.0)
    nav.watch.plants.plants.append(_Plant(5.0, 0.2, 5))
    nav.submit(Takeover(source="ann"))
    nav.submit(Teleop(v=0.1, w=0.0, source="ann"))
    nav.run_lockstep(0.5)
    assert nav.watch.plants.plants  # kept while the operator drives (the watch is not stepped)
    nav.submit(Release(source="ann"))
    nav.run_lockstep(0.3)
    assert all(p.x != 5.0 for p in nav.watch.plants.plants)
