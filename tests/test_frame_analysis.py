"""The per-frame analysis: the mask is prepared once per frame, behaviour's questions about a
frame are answered from it (and kept), and the navigator publishes the switch's own plan."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigator.core.messages import Behaviour, Start
from navigator.perception import linescan
from navigator.runtime.session import sim_session
from tests.helpers.navsynth import masked_detection


def test_the_mask_is_prepared_once_per_frame_in_a_closed_loop(monkeypatch):
    """Row following and the start of a switch on the simulator with the network: every scan of
    a frame (TSM, EOR, O_F, the row near a line, the rows beside it, the rows beyond the EOR,
    the re-entry point) shares one preparation of that frame's mask."""
    session = sim_session("tiny", seed=0, corner="S1")
    nav = session.navigator
    _ = nav.detector
    prepared = []
    real = linescan.prepare_array
    monkeypatch.setattr(linescan, "prepare_array", lambda mask: prepared.append(mask.shape) or real(mask))
    nav.submit(Start())
    frames, fsm = 0, set()
    for _ in range(80):
        state = nav.step()
        frames += state.frame is not None
        fsm.add(state.fsm_state)
        nav.robot.link.advance(nav.config.period)
    assert frames > 60 and {None, "B"} <= fsm  # followed the row, found R (A) and left it (B)
    assert len(prepared) == frames


def test_a_detection_answers_each_question_once():
    det = masked_detection([-0.6, 0.0, 0.6], tsm=0.0)
    assert det.prepared is det.prepared  # prepared lazily, once
    ml = det.mask_line
    first = det.row_near(ml.top_x, ml.bottom_x)
    assert first is not None and det.row_near(ml.top_x, ml.bottom_x) is first
    assert first.line.bottom_x == pytest.approx(det.line.bottom_x, abs=3)
    assert det.rows_beyond(100.0) is det.rows_beyond(100.0)
    from navigator.perception.orientation import OrientationConfig

    turn = det.turn_around(ml, OrientationConfig(), None)
    assert turn.turn == "none" and det.turn_around(ml, OrientationConfig(), None) is turn  # rows on both sides


def test_the_state_carries_the_switchers_plan_in_the_true_frame():
    session = sim_session("tiny", seed=0, corner="S1", direction="left")
    nav, world = session.navigator, session.world
    nav.submit(Start())
    state = nav.run_lockstep(60.0, lambda s: s.behaviour is Behaviour.ROW_SWITCHING)
    assert state.behaviour is Behaviour.ROW_SWITCHING and state.planned_path is not None
    path = np.array(state.planned_path)
    assert path[0] == pytest.approx((state.pose_true.x, state.pose_true.y), abs=1e-6)
    row_end = world.field.row_extent(0)[1]
    # out past the row's end into the headland, across to the next row, back into it
    assert path[1, 0] > row_end + 0.5
    next_row_y = float(world.field.row_y(1, row_end))
    assert path[-1, 1] == pytest.approx(next_row_y, abs=0.15) and path[-1, 0] < row_end
    assert math.hypot(*(path[2] - path[1])) == pytest.approx(world.field.config.row_spacing, abs=0.15)
    following = nav.run_lockstep(60.0, lambda s: s.behaviour is Behaviour.ROW_FOLLOWING)
    assert following.planned_path is None and following.rows_done == 1
