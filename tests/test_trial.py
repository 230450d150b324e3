"""End to end: ``rownav trial`` on the tiny field covers every row from every corner."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from navigator.cli import main
from navigator.offline.trial import TrialError, check_fit, corner_start
from navigator.robot.sim.field import FieldConfig, generate_field

KEYS = (
    "rows_total",
    "rows_traversed",
    "coverage_pct",
    "overlap_pct",
    "switches",
    "switch_success_pct",
    "xte_median_cm",
    "heading_median_deg",
    "crop_damage",
    "interventions",
    "sim_seconds",
    "wall_seconds",
)


@pytest.fixture(scope="module")
def tiny_trial(tmp_path_factory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("trial")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["trial", "--field", "tiny", "--seed", "0", "--corner", "all", "--out", str(out), "--json"])
    assert rc == 0
    return json.loads(buf.getvalue()), out


def test_tiny_trial_covers_every_row_from_every_corner(tiny_trial):
    s, _ = tiny_trial
    for k in KEYS:
        assert k in s, k
    assert s["rows_total"] == 16  # 4 rows x 4 corners
    assert s["rows_traversed"] == 16 and s["coverage_pct"] == 100.0
    assert s["overlap_pct"] == 0.0
    assert s["switches"] == 12 and s["switch_success_pct"] == 100.0
    assert s["crop_damage"] == 0
    assert s["xte_median_cm"] < 3.0 and s["heading_median_deg"] < 1.5
    assert all(o["outcome"] == "done" for o in s["outcomes"].values())
    assert s["sim_seconds"] > s["wall_seconds"]  # faster than real time
    assert s["warnings"] == {}  # no warning for the operator on a plain field


def test_the_table_lists_each_corners_warnings(tiny_trial):
    from navigator.cli.trial import format_table

    s = dict(tiny_trial[0], warnings={"S2": ["warning: a row 0.61 m to the right was in view over part of this row"]})
    assert "  S2: warning: a row 0.61 m to the right was in view over part of this row" in format_table(s).splitlines()


def test_trial_writes_plot_json_and_readable_recordings(tiny_trial):
    s, out = tiny_trial
    assert (out / "trajectories.png").stat().st_size > 10_000
    full = json.loads((out / "trial.json").read_text())
    assert full["coverage_pct"] == s["coverage_pct"] and len(full["corners_detail"]) == 4
    # every switch checked its re-entry point against the row spacing seen in the rows (60 cm)
    import re

    for c in full["corners_detail"]:
        apart = [float(m) for e in c["events"] for m in re.findall(r"rows (\d\.\d\d) m apart", e)]
        assert len(apart) == 3 and all(abs(a - 0.6) < 0.04 for a in apart), c["events"]
    assert set(full["transitions"]) == {"A->B", "B->C", "C->D", "D->E", "E->F"}
    from rerun.chunk import RrdReader

    for c in ("S1", "S2", "S3", "S4"):
        reader = RrdReader(out / f"{c}.rrd")
        assert [r.recording_id for r in reader.recordings()] == [f"trial-tiny-0-{c}"]
        assert reader.blueprints(), "the recording carries its blueprint"
        schema = str(reader.store().schema())
        for entity in (
            "/camera/image",
            "/camera/tsm",
            "/camera/eor",
            "/camera/reentry",
            "/mask/image",
            "/fsm",
            "/errors/dtheta_deg",
            "/cmd/w",
        ):
            assert f"Entity path: {entity}\n" in schema, entity
        assert "StateChange" in schema and "/world/trajectory/" in schema


def test_corners_start_facing_into_the_field():
    f = generate_field(FieldConfig(rows=4, row_length=3.0), 0)
    s1, s2, s3, s4 = (corner_start(f, c) for c in ("S1", "S2", "S3", "S4"))
    assert s1.x < 0 and s1.yaw == 0 and s1.y == pytest.approx(0.0)
    assert s2.x < 0 and s2.y == pytest.approx(1.8)
    assert s3.x > 3 and s3.yaw == pytest.approx(math.pi) and s3.y == pytest.approx(1.8)
    assert s4.x > 3 and s4.y == pytest.approx(0.0)


@pytest.mark.parametrize(
    "cfg,msg",
    [
        (FieldConfig(row_spacing=0.30), "too narrow"),
        (FieldConfig(headland=1.0), "headland"),
        (FieldConfig(rows=1), "one row"),
        (FieldConfig(growth=1.0), "between the wheels"),
    ],
)
def test_a_field_the_robot_does_not_fit_is_refused(cfg, msg):
    with pytest.raises(TrialError, match=msg):
        check_fit(cfg)


def test_cli_reports_a_bad_field_in_one_line(tmp_path, capsys):
    bad = tmp_path / "narrow.toml"
    bad.write_text('name = "narrow"\nrow_spacing = 0.30\nrows = 4\n')
    assert main(["trial", "--field", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rownav: error:") and "too narrow" in err and "Traceback" not in err
    assert main(["trial", "--field", "no-such-preset", "--out", str(tmp_path / "o")]) == 2
    assert "unknown field preset" in capsys.readouterr().err
    assert main(["trial", "--camera", "big", "--out", str(tmp_path / "o")]) == 2
