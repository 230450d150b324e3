import math

import cv2
import numpy as np
import pytest

from navigator.perception.triangle_scan import ComplementaryFilter, RowLine, TsmConfig, triangle_scan
from tests.helpers.synth import perspective_rows, x_on_line


def test_vertical_row_in_the_middle():
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (256, 0), (256, 511), 255, 6)
    r = triangle_scan(m)
    assert r.found
    assert r.top_x == pytest.approx(256, abs=1.0)
    assert r.bottom_x == pytest.approx(256, abs=1.0)
    assert abs(r.angle_deg) < 0.2
    assert r.offset_px == pytest.approx(0, abs=1.0)


def test_slanted_row_angle_and_offset_signs():
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (200, 0), (300, 511), 255, 6)
    r = triangle_scan(m)
    assert r.top_x == pytest.approx(200, abs=1.5)
    assert r.bottom_x == pytest.approx(300, abs=1.5)
    assert r.angle_deg == pytest.approx(math.degrees(math.atan2(100, 512)), abs=0.3)
    assert r.offset_px == pytest.approx(300 - 256, abs=1.5)
    mirrored = triangle_scan(m[:, ::-1])
    assert mirrored.angle_deg == pytest.approx(-r.angle_deg, abs=0.3)


def test_central_row_among_converging_rows():
    vp = (256.0, -150.0)
    m = perspective_rows(vp=vp, bottoms=(-200.0, 60.0, 300.0, 540.0, 800.0))
    r = triangle_scan(m)
    assert r.found
    assert r.bottom_x == pytest.approx(300, abs=3)
    assert r.top_x == pytest.approx(x_on_line(vp, 300, 0), abs=3)


def test_row_leaving_through_the_side_edge_extends_beyond_the_image():
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (256, 0), (511, 400), 255, 6)  # exits the right edge at y=400
    r = triangle_scan(m)
    assert r.found
    expected_bottom = 256 + 255 * 511 / 400
    assert r.bottom_x > 512
    assert r.bottom_x == pytest.approx(expected_bottom, rel=0.03)


def test_empty_mask_finds_no_row():
    r = triangle_scan(np.zeros((480, 640), np.uint8))
    assert not r.found
    assert math.isnan(r.top_x) and math.isnan(r.angle_deg)


def test_noise_only_mask_finds_no_row():
    rng = np.random.default_rng(0)
    m = (rng.random((512, 512)) < 0.02).astype(np.uint8) * 255
    assert not triangle_scan(m).found


def test_no_anchor_in_first_band_moves_the_band_down():
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (256, 150), (256, 511), 255, 6)  # nothing in the top band (h = 102)
    r = triangle_scan(m)
    assert r.found and r.band == 1
    assert r.bottom_x == pytest.approx(256, abs=1.0)


def test_band_moves_at_most_twice():
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (256, 330), (256, 511), 255, 6)  # only in the fourth band
    assert not triangle_scan(m).found
    assert triangle_scan(m, TsmConfig(max_band_shifts=3)).found


def test_column_range_limits_the_anchor():
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (30, 0), (30, 511), 255, 6)
    assert not triangle_scan(m).found  # outside the default 10-90 % range
    assert triangle_scan(m, TsmConfig(column_range=(0.0, 1.0))).found


def test_float_bool_and_uint8_masks_agree():
    m = perspective_rows()
    a = triangle_scan(m)
    b = triangle_scan(m.astype(np.float32) / 255)
    c = triangle_scan(m > 127)
    assert a.bottom_x == pytest.approx(b.bottom_x, abs=1.0)
    assert a.bottom_x == pytest.approx(c.bottom_x, abs=1.5)


def test_any_resolution():
    m = perspective_rows(size=512)
    small = cv2.resize(m, (128, 128), interpolation=cv2.INTER_AREA)
    r = triangle_scan(small).scaled(4, 4, 512, 512)
    assert r.bottom_x == pytest.approx(256, abs=4)


def test_complementary_filter_smooths_and_skips_missing_rows():
    f = ComplementaryFilter(0.95)
    a = RowLine(True, 100.0, 100.0, 100.0, 10.0, 512, 512)
    b = RowLine(True, 200.0, 200.0, 200.0, 10.0, 512, 512)
    assert f(a).top_x == 100.0
    out = f(b)
    assert out.top_x == pytest.approx(0.95 * 100 + 0.05 * 200)
    assert not f(RowLine(False, width=512, height=512)).found
    with pytest.raises(ValueError):
        ComplementaryFilter(1.0)


def test_paper_profile_finds_a_centred_row():
    from tests.helpers.synth import perspective_rows

    m = perspective_rows(vp=(256.0, -100.0), bottoms=(-44.0, 256.0, 556.0))
    ln = triangle_scan(m, TsmConfig.paper())
    assert ln.found and abs(ln.bottom_x - 256) <= 4  # integer search, first maximum across the 6 px line


def test_only_the_narrow_paper_triangle_rejects_a_slanted_neighbour_through_the_anchor():
    import cv2

    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (256, 0), (256, 511), 255, 6)  # the central row
    # a slanted row crossing it in the anchor band (y = 51), 200 px off at the bottom: longer, so its line sum is larger
    cv2.line(m, (234, 0), (456, 511), 255, 8)
    wide = triangle_scan(m, TsmConfig(vertical_prior=0.0, centre_prior=0.0, anchor_candidates=1))  # P a full width either side
    assert abs(wide.bottom_x - 456) < 10
    paper = triangle_scan(m, TsmConfig.paper())  # P only within A -/+ 100 px
    assert abs(paper.bottom_x - 256) <= 4


def _sparse_row_beside_a_strong_neighbour() -> np.ndarray:
    """The row under the camera sparse (50 px of plants every 100 px) and ending at the bottom
    centre, its neighbour solid and slanted, both from near the vanishing point (like the real
    field-edge frame 138, where the network marks the edge row only in part)."""
    m = np.zeros((512, 512), np.uint8)
    for y in range(0, 512, 100):
        cv2.line(m, (int(268 + (256 - 268) * y / 511), y), (int(268 + (256 - 268) * (y + 50) / 511), y + 50), 255, 6)
    cv2.line(m, (262, 0), (100, 511), 255, 8)
    return m


def test_the_centre_prior_prefers_the_row_ending_under_the_camera():
    m = _sparse_row_beside_a_strong_neighbour()
    without = triangle_scan(m, TsmConfig(centre_prior=0.0))
    assert abs(without.bottom_x - 100) < 6  # the denser slanted neighbour wins on its line sum
    ln = triangle_scan(m)
    assert ln.found and abs(ln.bottom_x - 256) < 6 and abs(ln.top_x - 268) < 6


def test_the_centre_prior_does_not_join_two_rows_into_one():
    """Entering a row: the own row's first plants lie near the camera, the anchor band finds a
    neighbour where the rows begin. A line from that anchor to the bottom centre crosses both
    (partly full): the prior must not pick it over the neighbour itself."""
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (200, 100), (40, 511), 255, 20)  # the neighbour, from where the rows begin
    cv2.line(m, (250, 260), (256, 511), 255, 20)  # the own row, its first plants near the camera
    joined = triangle_scan(m, TsmConfig(centre_prior_fill=0.0))
    assert abs(joined.bottom_x - 267) < 6 and joined.fill < 0.4  # what an ungated prior picks
    ln = triangle_scan(m)
    assert ln.found and ln.fill > 0.9 and abs(ln.bottom_x - 47) < 6  # the neighbour, which the row gates then refuse


def test_the_centre_prior_still_follows_a_row_off_centre_when_it_is_the_only_one():
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (300, 0), (420, 511), 255, 6)  # the robot 160 px beside its row, turned towards it
    ln = triangle_scan(m)
    assert ln.found and abs(ln.bottom_x - 420) < 3 and abs(ln.top_x - 300) < 3


def test_paper_profile_falls_back_to_the_published_anchor_and_clamps_the_base():
    import cv2

    from navigator.perception.triangle_scan import PAPER_TSM

    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (300, 400), (300, 511), 255, 6)  # too short to reach any anchor band
    cv2.line(m, (440, 420), (440, 511), 255, 6)  # beyond the triangle's base
    ln = triangle_scan(m, TsmConfig.paper())
    assert ln.found and ln.anchor_x == PAPER_TSM["fallback_x"] and ln.anchor_y == 0
    assert abs(ln.bottom_x - 300) <= 4  # within B..C = clamp(277 -/+ 100, 200, 450); 440 is not
    with pytest.raises(ValueError):
        TsmConfig.profile("nope")


def test_paper_profile_scales_to_other_mask_sizes():
    from tests.helpers.synth import perspective_rows

    m = perspective_rows(vp=(256.0, -100.0), bottoms=(-44.0, 300.0, 556.0))
    small = cv2_resize(m, 256)
    a = triangle_scan(m, TsmConfig.paper())
    b = triangle_scan(small, TsmConfig.paper())
    assert abs(a.bottom_x / 2 - b.bottom_x) <= 2


def cv2_resize(m, size):
    import cv2

    return cv2.resize(m, (size, size), interpolation=cv2.INTER_AREA)
