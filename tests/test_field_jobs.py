"""Field jobs on the navigator, from built evidence: the row count against O_F (an edge before
the count, none at it), a tramline-beside row without a count, a first turn given against O_F,
the operator's answers, the job's checks, and in the simulator a wrong job answered by the
simulated operator."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from navigator.behaviour.field import FieldNavigationConfig
from navigator.behaviour.field_end import FieldEnds
from navigator.behaviour.votes import RowsBeside, TurnVote
from navigator.core.events import JobNotice
from navigator.core.job import FieldJob
from navigator.core.messages import Choice
from navigator.perception.spacing import BIN_M, EXTENT_M
from navigator.runtime.jobs import automation_config, job_problem

X = -EXTENT_M + BIN_M * (np.arange(int(round(2 * EXTENT_M / BIN_M))) + 0.5)


def hist(rows: dict[float, float]) -> np.ndarray:
    """A lateral histogram with a row of the given mass at each offset (m, left positive)."""
    h = np.zeros_like(X)
    for at, mass in rows.items():
        h[np.abs(X - at) <= 0.03] += mass / 3
    return h


def vote(edge_on: str | None, frames: int = 60, share: float = 0.5) -> TurnVote:
    """O_F over a row: the field edge on ``edge_on`` (it says: turn the other way) on a share of the frames."""
    v = TurnVote(5, 0.02, 0.25)
    n_edge = int(frames * share) if edge_on else 0
    for i in range(frames):
        v.add({"left": "right", "right": "left"}[edge_on] if i < n_edge else "none")
    return v


def beside(frames: list[np.ndarray]) -> RowsBeside:
    b = RowsBeside()
    for h in frames:
        b.add(h)
    return b


NEIGHBOURS = hist({0.0: 100, 0.6: 60, -0.6: 60})  # rows both sides, one spacing across
EDGE_LEFT = hist({0.0: 100, -0.6: 60})  # nothing to the left: the field's edge


def ends(**cfg) -> FieldEnds:
    return FieldEnds(FieldNavigationConfig(**cfg))


def test_the_count_ends_the_field_and_o_f_agreeing_asks_nothing():
    e = ends(rows=20, initial_turn="right")
    call = e.call(19, "left", vote("left"), beside([EDGE_LEFT] * 30))
    assert call.finish and call.question is None and e.last_row_by == "count"


def test_o_f_seeing_an_edge_before_the_count_is_a_question_at_that_headland():
    e = ends(rows=20, initial_turn="right")
    call = e.call(6, "left", vote("left"), beside([EDGE_LEFT] * 30))
    assert call.question is not None and call.question.cause == "O_F sees a field edge after 7 of 20 rows"
    assert e.last_row_by is None  # not decided until the operator answers
    went_on = e.answer(call.question, Choice.CONTINUE, 6, beside([EDGE_LEFT] * 30))
    assert not went_on.finish and e.rows == 20
    ended = e.answer(call.question, Choice.END, 6, beside([EDGE_LEFT] * 30))
    assert ended.finish and e.last_row_by == "operator"


def test_no_edge_at_the_count_is_a_question_and_continuing_grows_the_count():
    e = ends(rows=5, initial_turn="right")
    call = e.call(4, "left", vote(None), beside([NEIGHBOURS] * 30))
    assert call.question is not None and call.question.cause == "O_F sees no field edge after 5 of 5 rows"
    went_on = e.answer(call.question, Choice.CONTINUE, 4, beside([NEIGHBOURS] * 30))
    assert not went_on.finish and e.rows == 6  # asked again at the next row's end


def test_middle_rows_with_a_count_ask_nothing():
    e = ends(rows=20, initial_turn="right")
    for idx in range(1, 19):
        call = e.call(idx, "left" if idx % 2 else "right", vote(None), beside([NEIGHBOURS] * 30))
        assert not call.finish and call.question is None


def test_without_a_count_o_f_ends_the_field_at_a_clean_edge():
    e = ends()
    e.first_side = "right"
    call = e.call(9, "left", vote("left"), beside([EDGE_LEFT] * 30))
    assert call.finish and call.question is None and e.last_row_by == "o_f"


def test_an_edge_beside_rows_beyond_a_bare_strip_is_a_question_not_the_end():
    # a real tramline: the rows beyond it marked faintly (12 % of the central row's mass), in a run of
    # frames only: summed over the row they stay under the share that would veto O_F's edge
    faint = hist({0.0: 100, -0.6: 60, 1.2: 12})
    frames = [EDGE_LEFT] * 50 + [faint] * 6
    b = beside(frames)
    assert b.next_row_across("left") is None  # the summed histogram alone sees no row beyond
    e = ends()
    e.first_side = "right"
    call = e.call(9, "left", vote("left"), b)
    assert call.question is not None and call.question.kind == "strip" and "bare strip" in call.question.cause
    went_on = e.answer(call.question, Choice.CONTINUE, 9, b)
    assert not went_on.finish and went_on.rows_across == 2  # across the strip to the row beyond


def test_a_lone_frame_beyond_a_strip_does_not_hold_a_clean_edge():
    e = ends()
    e.first_side = "right"
    b = beside([EDGE_LEFT] * 50 + [hist({0.0: 100, -0.6: 60, 1.2: 12})] * 2)
    assert e.call(9, "left", vote("left"), b).finish


def test_a_first_turn_given_against_o_f_is_followed_and_noticed():
    e = ends(initial_turn="left")
    v = vote("left")  # O_F: the edge on the left, so it would turn right
    told, failure = e.first_turn(0, v)
    assert failure is None and e.first_side == "left" and e.first_turn_by == "job"
    assert len(told) == 1 and isinstance(told[0], JobNotice) and "O_F would turn right" in told[0].text
    agreeing, _ = ends(initial_turn="right").first_turn(0, v)
    assert agreeing == []


def test_without_a_first_turn_o_f_decides_or_the_run_says_why_not():
    e = ends()
    told, failure = e.first_turn(0, vote("left"))
    assert failure is None and e.first_side == "right" and e.first_turn_by == "o_f"
    _, failure = ends().first_turn(0, vote(None))
    assert failure is not None and "turn direction unknown" in failure


def test_a_start_row_counts_rows_from_it_and_keeps_the_turns_alternating():
    e = ends(start_row=9, initial_turn="left")
    assert e.first_index == 8
    assert e.side_for_row(8) == "left" and e.side_for_row(9) == "right"  # row 9 turns as row 1 does


@pytest.mark.parametrize(
    ("body", "key"),
    [({"rows": 0}, "rows"), ({"speed": 0}, "speed"), ({"first_turn": "up"}, "first_turn"), ({"start_row": 3}, "start_row"),
     ({"rows": 4, "start_row": 5, "first_turn": "left"}, "start_row"), ({"field": "../x"}, "field"), ({"colour": 1}, "colour")],
)  # fmt: skip
def test_a_bad_job_names_its_key(body, key):
    with pytest.raises(ValidationError) as exc:
        FieldJob(**body)
    assert exc.value.errors()[0]["loc"][0] == key


def test_the_job_over_the_configuration():
    base = FieldNavigationConfig()
    job = FieldJob(rows=12, first_turn="left", start_row=3, speed=0.5)
    cfg = automation_config(base, job, 1.2)
    assert (cfg.rows, cfg.initial_turn, cfg.start_row, cfg.follow.speed, cfg.switch.robot_length) == (12, "left", 3, 0.5, 1.2)
    assert automation_config(base, None, base.switch.robot_length) == base  # no job: as configured
    assert job_problem(FieldJob(speed=0.9), 0.5, base) == "speed: 0.9 m/s is above the robot's limit of 0.5 m/s"
    assert job_problem(None, 0.2, base) is not None  # the configured 0.3 m/s is too fast for this robot
    assert job_problem(FieldJob(start_row=21, first_turn="left"), 1.0, FieldNavigationConfig(rows=20)) is not None


def test_the_robot_is_set_down_at_the_start_of_row_k_from_its_corner():
    import math

    from navigator.robot.link import NullLink
    from navigator.robot.sim.field import generate_field, load_field_config
    from navigator.robot.sim.world import corner_start, row_start

    f = generate_field(load_field_config("tramlines"), 0)
    sown = f.sown_rows
    assert row_start(f, "S1", 1) == corner_start(f, "S1")
    second = row_start(f, "S1", 2)  # row 2 is driven back from the far end, one sown row over
    assert int(f.nearest_row(second.x, second.y)) == sown[1] and math.cos(second.yaw) < 0
    k = 7  # beyond the first tramline: the sown rows are counted, not the unsown ones
    p = row_start(f, "S2", k)
    assert int(f.nearest_row(p.x, p.y)) == sown[len(sown) - k] and math.cos(p.yaw) > 0
    with pytest.raises(ValueError, match="rows to drive"):
        row_start(f, "S1", len(sown) + 1)
    assert "take over and drive it there" in NullLink().place(3)  # a real robot is driven there


def test_a_wrong_row_count_answered_from_the_alert_ends_the_field_whole(tmp_path):
    """`tiny` has 4 rows: a job of 3 is asked about at row 3's end and continued, a job of 5 at row
    4's and ended; every corner covers the field without touching a plant. (The question's hold
    once reset the row follower: on S4 it then steered 30 degrees off a short row and ran over 9
    plants.)"""
    from navigator.offline.trial import TrialOptions, run_trial

    for rows, row, answer in [(3, 3, "chose_continue"), (5, 4, "chose_end")]:
        res = run_trial(TrialOptions(field="tiny", rows=rows, operator="auto", record=False, jobs=2, out=tmp_path / f"rows{rows}"))
        assert res.summary["coverage_pct"] == 100.0 and res.summary["crop_damage"] == 0, (rows, res.summary["outcomes"])
        for r in res.records:
            asked = [(a["row"], a["resolution"]) for a in r.alerts if a["kind"] == "field_end"]
            assert asked == [(row, answer)], (rows, r.corner, asked)


def test_a_wrong_first_turn_out_of_the_field_holds_and_asks(tmp_path):
    """S1's field edge is on its right: told to turn right, the robot does, with a notice, and finds
    no row in the row it drove outside the field; it holds and asks instead of switching on
    imaginary rows by odometry (it once drove on until the trial's time ran out)."""
    from navigator.offline.trial import TrialOptions, run_trial

    res = run_trial(TrialOptions(field="tiny", direction="right", corners=("S1",), record=False, jobs=1, out=tmp_path))
    (r,) = res.records
    kinds = {(a["kind"], a["severity"]) for a in r.alerts}
    assert ("first_turn", "notice") in kinds and ("row_lost", "takeover_request") in kinds, r.alerts
    assert r.crop_damage == 0 and r.switches[0]["side"] == "right"
    assert any("outside the field" in a["cause"] for a in r.alerts if a["kind"] == "row_lost")
