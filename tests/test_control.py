"""PID and row-following controller: signs, saturation, lost rows."""

from __future__ import annotations

import math

import pytest

from navigator.control.pid import Pid, PidGains
from navigator.control.row_following import RowFollower, RowFollowingConfig
from navigator.perception.triangle_scan import RowLine

W, H = 320, 240


def line(top_x: float, bottom_x: float) -> RowLine:
    return RowLine(True, top_x, bottom_x, top_x, 0.0, W, H, 1.0, 1.0, 0)


def test_pid_proportional_integral_and_saturation():
    pid = Pid(PidGains(kp=2.0, ki=1.0, limit=1.0))
    assert pid.update(0.1, 0.1) == pytest.approx(2 * 0.1 + 1.0 * 0.01)
    # a large error saturates at the limit, and the integrator stops growing (anti-windup)
    for _ in range(50):
        u = pid.update(5.0, 0.1)
    assert u == 1.0
    integral = pid.integral
    pid.update(5.0, 0.1)
    assert pid.integral == integral
    # it recovers at once when the error changes sign
    assert pid.update(-0.5, 0.1) < 0.5


def test_pid_derivative_has_no_kick_and_rejects_bad_input():
    pid = Pid(PidGains(kp=0.0, kd=1.0))
    assert pid.update(1.0, 0.1) == 0.0  # first sample: no derivative
    assert pid.update(1.5, 0.1) == pytest.approx(5.0)
    with pytest.raises(ValueError):
        pid.update(math.nan, 0.1)
    with pytest.raises(ValueError):
        pid.update(0.0, 0.0)


def test_centred_straight_row_gives_no_turn():
    f = RowFollower()
    out = f.update(line(W / 2, W / 2), 0.1)
    assert out.status == "tracking"
    assert out.cmd.angular == pytest.approx(0.0, abs=1e-9)
    assert out.cmd.linear == pytest.approx(0.3)


@pytest.mark.parametrize("top,bottom", [(160, 200), (200, 200), (184.4, 179.6)])
def test_row_to_the_right_turns_right(top, bottom):
    # robot left of the row (line leaning right), beside it, or yawed left of it (the line
    # shifted right, its far end more): turn clockwise (w < 0)
    out = RowFollower().update(line(top, bottom), 0.1)
    assert out.cmd.angular < 0


@pytest.mark.parametrize("top,bottom", [(160, 120), (120, 120)])
def test_row_to_the_left_turns_left(top, bottom):
    assert RowFollower().update(line(top, bottom), 0.1).cmd.angular > 0


def test_angular_velocity_saturates():
    cfg = RowFollowingConfig()
    out = RowFollower(cfg).update(line(200, 280), 0.1)
    assert out.cmd.angular == pytest.approx(-cfg.pid.limit)


def test_lost_row_holds_then_slows_then_stops():
    cfg = RowFollowingConfig(hold_s=0.35, slow_s=0.5, slow_speed=0.1)
    f = RowFollower(cfg)
    first = f.update(line(165, 170), 0.1)
    statuses = []
    cmds = []
    for _ in range(10):
        o = f.update(RowLine(False, width=W, height=H), 0.1)
        statuses.append(o.status)
        cmds.append(o.cmd)
    assert statuses[:3] == ["holding"] * 3
    assert cmds[0] == first.cmd  # the last command, held
    assert "slowing" in statuses and all(c.angular == 0 and c.linear <= 0.1 for c, s in zip(cmds, statuses) if s == "slowing")
    assert statuses[-1] == "lost" and cmds[-1].linear == 0 and cmds[-1].angular == 0


def test_a_jump_to_a_neighbouring_row_is_not_steered_on():
    f = RowFollower()
    for _ in range(5):
        f.update(line(160, 161), 0.1)
    before = f.update(line(160, 161), 0.1).cmd
    # TSM picks the neighbour: steep and far off
    out = f.update(line(127, 42), 0.1)
    assert out.status == "holding" and out.cmd == before
    assert f.rejected == 1
    # the row itself comes back and is tracked again
    assert f.update(line(160, 162), 0.1).status == "tracking"


def test_first_line_after_reset_must_be_plausible():
    f = RowFollower()
    assert not f.plausible(line(0, W * 3))  # 60° and far off: not a row to acquire
    assert f.plausible(line(150, 190))
