"""Tramlines: rows left unsown for the sprayer's wheels, in the simulated field, in the votes and
in the switch, and a trial over a field with one."""

from __future__ import annotations

import json

import numpy as np
import pytest

from navigator.behaviour.switch.machine import RowSwitcher
from navigator.behaviour.votes import RowsBeside, TurnVote
from navigator.core.messages import RowSwitchState
from navigator.robot.protocols import Pose2D
from navigator.robot.sim.field import FieldConfig, FieldConfigError, generate_field, load_field_config
from tests.helpers.built import lateral_histogram
from tests.helpers.switching import IdealRobot, good_script, plan, run


def test_tramline_every_n_leaves_rows_unsown_inside_the_field():
    c = FieldConfig(rows=20, tramline_every=7)
    assert c.unsown() == [6, 13]
    assert c.sown() == [i for i in range(20) if i not in (6, 13)]
    two = FieldConfig(rows=20, tramline_every=7, tramline_unsown=2, unsown_rows=[3])
    assert two.unsown() == [3, 6, 7, 13, 14]
    assert load_field_config("tramlines").unsown() == [6, 13]


@pytest.mark.parametrize(
    "kw, msg",
    [
        (dict(rows=6, unsown_rows=[0]), "only rows inside the field"),
        (dict(rows=6, unsown_rows=[5]), "only rows inside the field"),
        (dict(rows=3, unsown_rows=[1, 1], tramline_every=None), None),
        (dict(rows=6, tramline_every=2), "greater than or equal to 3"),
    ],
)
def test_unsown_rows_are_checked(kw, msg, tmp_path):
    if msg is None:
        assert FieldConfig(**kw).sown() == [0, 2]
        return
    toml = tmp_path / "f.toml"
    toml.write_text("\n".join(f"{k} = {json.dumps(v)}" for k, v in kw.items()) + "\n")
    with pytest.raises(FieldConfigError, match=msg):
        load_field_config(str(toml))


def test_an_unsown_row_has_no_plants_no_label_and_does_not_move_the_others():
    plain = generate_field(FieldConfig(rows=8), 3)
    tram = generate_field(FieldConfig(rows=8, unsown_rows=[4]), 3)
    assert not tram.present[4].any() and not tram.row_coverage[4].any()
    assert tram.sown_rows == [0, 1, 2, 3, 5, 6, 7]
    others = [0, 1, 2, 3, 5, 6, 7]
    assert np.array_equal(plain.present[others], tram.present[others])  # same draws: only the row is gone
    assert np.array_equal(plain.plant_x, tram.plant_x)


def test_the_tyre_track_is_drawn_where_the_row_would_be():
    from navigator.robot.sim.render import FieldRenderer

    f = generate_field(FieldConfig(rows=8, unsown_rows=[4]), 0)
    r = FieldRenderer(f)
    fr = r.render(Pose2D(3.0, float(f.row_y(4, 3.0)), 0.0))  # standing in the tramline
    h, w = fr.rgb.shape[:2]
    centre = fr.rgb[int(0.8 * h) :, w // 2 - 10 : w // 2 + 10].astype(float).mean()
    beside = fr.rgb[int(0.8 * h) :, w // 2 + 60 : w // 2 + 80].astype(float).mean()
    assert centre < 0.85 * beside  # compacted, darker soil along the track
    assert fr.skeleton[:, w // 2 - 4 : w // 2 + 4].max() == 0  # and no row in the label there


def test_a_row_beyond_an_empty_line_is_two_spacings_across():
    beside = RowsBeside()
    beside.add(lateral_histogram({0.0: 200.0, -0.6: 220.0, -1.2: 110.0, 0.6: 15.0, 1.2: 120.0}))  # unsown on the left
    assert beside.spacing == pytest.approx(0.6, abs=0.03)
    assert beside.next_row_across("left") == 2 and beside.rows_to_next("left") == 2
    assert beside.next_row_across("right") == 1 and beside.rows_to_next("right") == 1
    beside.new_row()
    beside.add(lateral_histogram({0.0: 200.0, -0.6: 220.0, 0.6: 90.0, 1.2: 120.0}))  # a neighbour with gaps: still the next row
    assert beside.rows_to_next("left") == 1
    beside.new_row()
    beside.add(lateral_histogram({0.0: 200.0, -0.6: 220.0, -1.2: 110.0}))  # nothing on the left: the field's edge
    assert beside.next_row_across("left") is None and beside.rows_to_next("left") == 1


def test_the_last_row_vote_ignores_a_run_of_five_wrong_frames():
    vote = TurnVote(min_frames=5, first_share=0.02, last_share=0.25)
    for i in range(80):
        vote.add("left" if 40 <= i < 45 else "none")  # five frames in a row see an edge on the right
    assert not vote.edge_on("right")


def test_a_switch_across_an_unsown_row_takes_the_row_two_spacings_away():
    sw = RowSwitcher(plan(spacing=0.6, rows_across=2))
    states, events = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), good_script(next_row_y=1.2))
    assert states[-1] is RowSwitchState.DONE and sw.d_r == pytest.approx(1.2)
    assert any("re-entry point found: d_r 1.20 m" in e for e in events)
    # the row beside it (one spacing) is then not the next row: it is not sown
    sw = RowSwitcher(plan(spacing=0.6, rows_across=2))
    states, events = run(sw, IdealRobot(Pose2D(3.2, 0.0, 0.0)), good_script(next_row_y=0.6))
    assert any("the next sown row 2 rows across" in e for e in events)
    assert sw.d_r == pytest.approx(1.2)  # no re-entry point two spacings away: the spacing says where


def test_a_trial_crosses_the_tramline_without_ending_the_field_early(tmp_path):
    from navigator.offline.trial import TrialOptions, run_trial

    toml = tmp_path / "tiny-tramline.toml"
    toml.write_text('name = "tiny-tramline"\nrows = 5\nrow_length = 3.0\nheadland = 3.0\nunsown_rows = [2]\n')
    res = run_trial(TrialOptions(field=str(toml), seed=0, corners=("S1", "S2"), out=tmp_path / "out", record=False, jobs=2))
    s = res.summary
    assert s["rows_total"] == 8 and s["coverage_pct"] == 100.0, s["failures"]
    assert all(o["outcome"] == "done" and o["cause"] == "field complete" for o in s["outcomes"].values())
    assert s["switch_success_pct"] == 100.0 and s["crop_damage"] == 0
    events = json.loads((tmp_path / "out" / "trial.json").read_text())
    text = json.dumps(events)
    assert text.count("an unsown row (tramline) to cross") == 2  # once from each side


def test_the_field_edge_is_not_believed_where_rows_go_on_beside_the_row():
    from navigator.behaviour.votes import not_the_edge

    vote = TurnVote(5, 0.02, 0.25)
    for _ in range(20):
        vote.add("left")  # the edge on the right on every frame
    beside = RowsBeside()
    beside.add(lateral_histogram({0.0: 200.0, 0.6: 220.0, 1.2: 110.0}))  # nothing on the right: the true edge
    assert not_the_edge("right", vote, beside, gappy_share=0.2) is None
    beside.new_row()
    beside.add(lateral_histogram({0.0: 200.0, 0.6: 220.0, -0.6: 57.0}))  # a quarter of a row on the right: a row with gaps
    e = not_the_edge("right", vote, beside, gappy_share=0.2)
    assert e is not None and "a row with gaps, not the field's edge" in e.text and "26%" in e.text
    beside.new_row()
    beside.add(lateral_histogram({0.0: 200.0, 0.6: 220.0, -0.6: 10.0, -1.2: 100.0}))  # an unsown row, then rows
    e = not_the_edge("right", vote, beside, gappy_share=0.2)
    assert e is not None and "2 spacings across beyond a bare strip" in e.text
