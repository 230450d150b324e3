"""The mode machine on its own: every transition it allows and refuses, with its stated cause."""

from __future__ import annotations

from navigator.core.messages import EStop, EStopReset, Mode, Pause, Release, Resume, Start, Stop, Takeover, Teleop
from navigator.runtime.modes import ModeMachine


def test_a_run_begins_pauses_resumes_and_stops_with_who():
    m = ModeMachine(1.0, 1.5)
    t = m.apply(Start(source="ann"), running=False, now=0.0)
    assert t.accepted and t.begin and m.mode is Mode.AUTO and m.cause is None
    assert not m.apply(Start(), running=True, now=0.0).accepted  # already running
    assert m.apply(Pause(), True, 0.0).accepted and m.mode is Mode.PAUSED
    assert not m.apply(Pause(), True, 0.0).accepted
    assert m.apply(Resume(), True, 0.0).accepted and m.resume_pending
    t = m.apply(Stop(source="bob"), True, 0.0)
    assert t.end and m.mode is Mode.IDLE and m.cause == "stopped by bob"
    assert not m.apply(Stop(), False, 0.0).accepted  # nothing to stop


def test_the_e_stop_latches_until_reset_whatever_else_is_asked():
    m = ModeMachine(1.0, 1.5)
    m.apply(Start(), False, 0.0)
    t = m.apply(EStop(source="ann"), True, 0.0)
    assert t.end and m.mode is Mode.ESTOP and m.cause == "emergency stop by ann"
    for cmd in (Start(), Resume(), Takeover(), Teleop(v=0.1, w=0.0)):
        assert not m.apply(cmd, False, 0.0).accepted and m.mode is Mode.ESTOP
    assert m.apply(EStop(), False, 0.0).accepted  # again: still latched, accepted
    assert m.apply(EStopReset(), False, 0.0).accepted and m.mode is Mode.IDLE
    assert not m.apply(EStopReset(), False, 0.0).accepted


def test_manual_control_belongs_to_one_operator_and_dies_without_teleop():
    m = ModeMachine(1.0, 1.5)
    m.apply(Start(), False, 0.0)
    assert m.apply(Takeover(source="ann"), True, 0.0).accepted and m.manual_by == "ann"
    assert not m.apply(Takeover(source="bob"), True, 0.0).accepted
    assert not m.apply(Teleop(v=0.2, w=0.0, source="bob"), True, 1.0).accepted
    assert m.apply(Teleop(v=5.0, w=-9.0, source="ann"), True, 1.0).accepted
    assert (m.teleop.linear, m.teleop.angular) == (1.0, -1.5)  # clamped to the robot's limits
    assert m.teleop_command(1.2, timeout=0.3).linear == 1.0
    assert m.teleop_command(1.4, timeout=0.3).linear == 0.0  # the dead-man
    t = m.apply(Release(source="ann"), True, 2.0)
    assert t.accepted and m.mode is Mode.AUTO and m.resume_pending and m.manual_by is None
