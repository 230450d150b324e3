import math

import numpy as np
import pytest

from navigator.robot.protocols import Pose2D
from navigator.robot.sim.field import FieldConfig, generate_field, load_field_config
from navigator.robot.sim.render import CameraMount, FieldRenderer


@pytest.fixture(scope="module")
def renderer():
    return FieldRenderer(generate_field(load_field_config("tiny"), 0))


def test_projection_of_a_known_ground_point(renderer):
    m, k = renderer.mount, renderer.k
    pose = Pose2D(1.0, 0.3, 0.0)
    d = 2.0  # metres ahead of the camera, on the ground, straight ahead
    uv = renderer.project_world(pose, np.array([[1.0 + m.forward + d, 0.3, 0.0]]))[0]
    below = math.atan2(m.height, d)  # angle below the horizontal
    expected_v = k.cy + k.fy * math.tan(below - math.radians(m.pitch_deg))
    assert uv[0] == pytest.approx(k.cx, abs=1e-6)
    assert uv[1] == pytest.approx(expected_v, abs=1e-6)
    # a point to the left of the robot appears left of centre
    assert renderer.project_world(pose, np.array([[3.0, 0.8, 0.0]]))[0, 0] < k.cx


def test_projection_respects_the_robot_pose(renderer):
    p = np.array([[2.0, 1.0, 0.0]])
    a = renderer.project_world(Pose2D(0.0, 0.0, 0.0), p)
    # rotating the robot and the point together changes nothing
    c, s = math.cos(0.7), math.sin(0.7)
    q = np.array([[c * 2.0 - s * 1.0 + 5.0, s * 2.0 + c * 1.0 - 2.0, 0.0]])
    b = renderer.project_world(Pose2D(5.0, -2.0, 0.7), q)
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_ground_depth_matches_the_geometry(renderer):
    k, m = renderer.k, renderer.mount
    frame = renderer.render(Pose2D(-2.5, 0.0, 0.0), 0)  # on the headland: bare soil ahead
    for v in (300, 400, 470):
        ray_below = math.radians(m.pitch_deg) + math.atan((v - k.cy) / k.fy)
        z_expected = m.height / math.sin(ray_below) * math.cos(math.atan((v - k.cy) / k.fy))
        z = frame.depth[v, int(k.cx)]
        assert z == pytest.approx(z_expected, abs=0.001 + 4 * 0.0025 * z_expected**2)
    assert np.isnan(frame.depth[0]).all()  # sky: no return


def test_plants_are_closer_than_the_ground_behind_them(renderer):
    frame = renderer.render(Pose2D(0.2, 0.0, 0.0), 0)
    plant = frame.plants > 0
    assert plant.mean() > 0.005
    ground = renderer.ground_depth
    ok = plant & np.isfinite(frame.depth)
    assert np.median(frame.depth[ok] - ground[ok]) < 0


def test_skeleton_lies_on_the_projected_row(renderer):
    pose = Pose2D(0.2, 0.0, 0.0)
    frame = renderer.render(pose, 0)
    xs = np.linspace(1.6, 2.8, 12)
    uv = renderer.project_world(pose, np.stack([xs, np.zeros_like(xs), np.zeros_like(xs)], axis=1))
    hits = [frame.skeleton[int(round(v)), int(round(u))] for u, v in uv]
    assert all(h == 255 for h in hits)
    top, bottom, eor = renderer.ground_truth(pose)
    assert top == pytest.approx(renderer.k.cx, abs=1.0) and bottom == pytest.approx(renderer.k.cx, abs=1.0)
    assert eor is not None  # the 3 m row ends inside the view


def test_same_seed_and_frame_bit_for_bit():
    c = load_field_config("weedy")
    a = FieldRenderer(generate_field(c, 9)).render(Pose2D(1.0, 0.6, 0.05), 4)
    b = FieldRenderer(generate_field(c, 9)).render(Pose2D(1.0, 0.6, 0.05), 4)
    for x, y in ((a.rgb, b.rgb), (a.depth, b.depth), (a.skeleton, b.skeleton), (a.plants, b.plants)):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("kind", ["sunny", "cloudy", "shadows"])
def test_every_variation_renders(kind):
    c = FieldConfig(
        rows=6,
        weeds={"enabled": True, "strength": 0.8},
        gaps={"enabled": True},
        curvature={"enabled": True},
        tramlines={"enabled": True, "strength": 1.0},
        illumination={"kind": kind, "strength": 0.7},
        irregular_spacing={"enabled": True},
        growth=0.9,
    )
    r = FieldRenderer(generate_field(c, 1), mount=CameraMount(height=0.6, pitch_deg=20))
    f = r.render(Pose2D(0.5, 1.2, 0.0), 0)
    assert f.rgb.shape == (480, 640, 3) and f.rgb.dtype == np.uint8
    assert f.depth.dtype == np.float32 and f.skeleton.any() and f.plants.any()
    green = f.rgb[..., 1].astype(int) - f.rgb[..., 0]
    assert (green[f.plants > 0] > 0).mean() > 0.9  # plants look green
