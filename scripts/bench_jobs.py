#!/usr/bin/env python
"""Field jobs, measured (issue 35): the row count deciding with O_F checking, a wrong job, and a
field stopped and resumed.

    python scripts/bench_jobs.py targets [--seed 0] [--jobs 2] --json docs/bench/jobs.json
    python scripts/bench_jobs.py wrong   [--seed 0] [--jobs 2] [--field paper-sugar-beet] --json docs/bench/jobs.json
    python scripts/bench_jobs.py resume  [--seed 0] --json docs/bench/jobs.json
    python scripts/bench_jobs.py api     --json docs/bench/jobs.json

targets: `tramlines` and the paper field, both looks, 4 corners, with the row count given and
without it. Targets: with rows, 100 % coverage, no early end, no alert asking anything; without,
100 % or a takeover request, never a silent early end (a corner done short of 100 % with no
question asked). Every alert is counted too (a clean run should raise none that asks).
wrong: the paper field with one row more and one fewer than it has (the simulated operator answers
the question), and with a first turn that is wrong for two corners: an alert at the right headland,
no damage; a wrong first turn is followed and noticed.
resume: the paper field's S1 stopped after row 8 (--stop-after) and resumed at row 9 (--start-row):
their combined coverage.
api: the same through a served simulated robot in real time: start, stop after row 8, the robot set
down at row 9, a start that resumes the stopped run; the combined coverage from run.json.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

FIELDS = ("tramlines", "paper-sugar-beet")
LOOKS = ("stylised", "real")
TRUE_FIRST_TURN = {"S1": "left", "S2": "right", "S3": "left", "S4": "right"}  # away from each corner's edge


def sown_rows(field: str) -> int:
    from navigator.robot.sim.field import load_field_config

    return len(load_field_config(field).sown())


def reached(alert: dict, severity: str) -> bool:
    """The alert was at ``severity`` at some time (raised so, or escalated to it)."""
    return alert["severity"] == severity or any(h.get("severity") == severity for h in alert["history"])


def corner_rows(result) -> list[dict]:
    """Per corner: outcome, coverage, who decided, what was asked and raised, km driven."""
    out = []
    from navigator.evaluate.trial import evaluate_corner
    from navigator.robot.sim.field import generate_field, load_field_config

    f = generate_field(load_field_config(result.summary["field"]), result.summary["seed"])
    for r in result.records:
        ev = evaluate_corner(r, f)
        xs, ys = r.log["x"], r.log["y"]
        km = sum(math.hypot(x1 - x0, y1 - y0) for x0, y0, x1, y1 in zip(xs, ys, xs[1:], ys[1:])) / 1000
        asked = [a for a in r.alerts if a["kind"] == "field_end"]
        requests = [
            a for a in r.alerts if a["severity"] == "takeover_request" or any(h.get("severity") == "takeover_request" for h in a["history"])
        ]
        warnings = [a for a in r.alerts if a["severity"] == "warning" or any(h.get("severity") == "warning" for h in a["history"])]
        cov = ev.coverage["coverage_pct"]
        out.append(
            {
                "corner": r.corner,
                "outcome": r.outcome,
                "cause": r.cause,
                "coverage_pct": round(cov, 1),
                "crop_damage": r.crop_damage,
                "last_row_by": r.last_row_by,
                "first_turn_by": r.first_turn_by,
                "asked": [(a["row"], a["cause"], a["resolution"]) for a in asked],
                "notices": [a["cause"] for a in r.alerts if a["severity"] == "notice" and a["kind"] == "first_turn"],
                "takeover_requests": [(round(a["t"], 1), a["kind"], a["cause"]) for a in requests],
                "warnings": len(warnings),
                "answers": r.answers,
                "km": round(km, 4),
                "silent_early_end": r.outcome == "done" and cov < 100.0 and not asked,
                "first_switch_side": r.switches[0]["side"] if r.switches else None,
            }
        )
    return out


def trial(field: str, seed: int, look: str = "stylised", jobs: int = 2, **options):
    from navigator.offline.trial import TrialOptions, run_trial

    opts = TrialOptions(
        field=field, seed=seed, look=look, record=False, jobs=jobs, out=Path(tempfile.mkdtemp(prefix="bench-jobs-")), **options
    )
    return run_trial(opts)


def part_targets(seed: int, jobs: int) -> dict:
    rows_out = []
    for field in FIELDS:
        for look in LOOKS:
            for given in (True, False):
                t0 = time.perf_counter()
                res = trial(field, seed, look, jobs, rows=sown_rows(field) if given else None)
                corners = corner_rows(res)
                row = {"field": field, "look": look, "rows_given": given, "coverage_pct": round(res.summary["coverage_pct"], 1),
                       "corners": corners, "wall_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
                if given:
                    row["meets"] = all(c["coverage_pct"] == 100.0 and not c["asked"] and not c["takeover_requests"] for c in corners)
                else:
                    row["meets"] = all(c["coverage_pct"] == 100.0 or c["takeover_requests"] for c in corners) and not any(
                        c["silent_early_end"] for c in corners
                    )
                print(json.dumps({k: v for k, v in row.items() if k != "corners"}), flush=True)
                rows_out.append(row)
    km = sum(c["km"] for r in rows_out for c in r["corners"])
    warnings = sum(c["warnings"] for r in rows_out for c in r["corners"])
    return {
        "rows": rows_out,
        "summary": {
            "trials": len(rows_out),
            "all_meet": all(r["meets"] for r in rows_out),
            "silent_early_ends": sum(c["silent_early_end"] for r in rows_out for c in r["corners"]),
            "takeover_requests": sum(len(c["takeover_requests"]) for r in rows_out for c in r["corners"]),
            "warnings_per_10km": round(10 * warnings / km, 2) if km else None,
            "km": round(km, 2),
        },
    }


def part_wrong(seed: int, jobs: int, field: str = "paper-sugar-beet") -> dict:
    n = sown_rows(field)
    out = []
    for rows in (n - 1, n + 1):
        res = trial(field, seed, jobs=jobs, rows=rows, operator="auto")
        corners = corner_rows(res)
        # the question comes at the end of the job's last row (n - 1: O_F sees no edge there) or at the
        # field's real last row (n + 1: O_F sees its edge before the count)
        where = n - 1 if rows < n else n
        ok = all(c["asked"] and c["asked"][0][0] == where and c["crop_damage"] == 0 and c["coverage_pct"] == 100.0 for c in corners)
        out.append({"job": f"rows {rows} (the field has {n})", "question_at_row": where, "meets": ok, "corners": corners})
        print(json.dumps({"job": out[-1]["job"], "meets": ok}), flush=True)
    res = trial(field, seed, jobs=jobs, direction="right")
    corners = corner_rows(res)
    for c in corners:
        c["job_first_turn_wrong"] = TRUE_FIRST_TURN[c["corner"]] != "right"
    ok = all(
        c["first_switch_side"] == "right" and c["crop_damage"] == 0 and (bool(c["notices"]) == c["job_first_turn_wrong"]) for c in corners
    )
    out.append({"job": "first turn right (wrong for S1 and S3)", "meets": ok, "corners": corners})
    print(json.dumps({"job": out[-1]["job"], "meets": ok}), flush=True)
    return {"rows": out, "summary": {"all_meet": all(r["meets"] for r in out)}}


def part_resume(seed: int) -> dict:
    field = "paper-sugar-beet"
    first = trial(field, seed, jobs=1, corners=("S1",), stop_after=8)
    earlier = json.loads((Path(first.summary["plot"]).parent / "trial.json").read_text())
    second = trial(field, seed, jobs=1, corners=("S1",), start_row=9, direction=TRUE_FIRST_TURN["S1"], resumes=earlier)
    comb = second.summary["combined"]
    out = {
        "first": {"outcome": first.summary["outcomes"], "coverage_pct": round(first.summary["coverage_pct"], 1)},
        "second": {
            "outcome": second.summary["outcomes"],
            "coverage_pct": round(second.summary["coverage_pct"], 1),
            "crop_damage": second.summary["crop_damage"],
        },  # fmt: skip
        "combined_coverage_pct": round(comb["coverage_pct"], 1),
    }
    print(json.dumps(out), flush=True)
    return {"rows": [out], "summary": {"combined_coverage_pct": out["combined_coverage_pct"]}}


def part_api() -> dict:
    from harness.serve import Server, wait_for

    data = Path(tempfile.mkdtemp(prefix="bench-jobs-api-"))
    srv = Server(data / "runs", field="paper-sugar-beet", token="t")
    t0 = time.perf_counter()
    try:
        assert srv.post("/api/start", json={"field": "bench", "rows": 20}).status_code == 200
        wait_for(lambda: srv.state()["rows_done"] >= 8, timeout=1800, interval=1.0)
        srv.post("/api/stop")

        def runs() -> list[dict]:
            return srv.client.get("/api/recordings").json()

        first = wait_for(lambda: (r := runs()) and r[0].get("coverage_pct") is not None and r[0], timeout=60)
        assert srv.post("/api/robot/place", json={"row": first["resume_at"]}).status_code == 200
        body = {"field": "bench", "start_row": first["resume_at"], "first_turn": first["first_turn"], "resumes": first["id"]}
        assert srv.post("/api/start", json=body).status_code == 200
        wait_for(lambda: srv.state()["mode"] in ("done", "fault", "paused"), timeout=2400, interval=1.0)
        second = wait_for(lambda: (r := runs()) and r[0].get("combined") and r[0], timeout=60)
    finally:
        srv.close()
    out = {
        "first": {
            "outcome": first["outcome"],
            "rows_done": first["progress"]["rows_done"],
            "coverage_pct": first["coverage_pct"],
            "resume_at": first["resume_at"],
        },  # fmt: skip
        "second": {
            "outcome": second["outcome"],
            "coverage_pct": second["coverage_pct"],
            "crop_damage": second.get("crop_damage"),
            "progress": second["progress"],
        },  # fmt: skip
        "combined_coverage_pct": second["combined"]["coverage_pct"],
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(out), flush=True)
    return {"rows": [out], "summary": {"combined_coverage_pct": out["combined_coverage_pct"]}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=("targets", "wrong", "resume", "api"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--field", default="paper-sugar-beet", help="wrong: the field (default the paper's)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    from navigator.evaluate.report import emit_report, new_report

    report = json.loads(Path(a.json).read_text()) if a.json and Path(a.json).exists() else new_report(benchmark="jobs")
    t0 = time.perf_counter()
    if a.part == "targets":
        part = part_targets(a.seed, a.jobs)
    elif a.part == "wrong":
        part = part_wrong(a.seed, a.jobs, a.field)
    elif a.part == "resume":
        part = part_resume(a.seed)
    else:
        part = part_api()
    part.update(wall_s=round(time.perf_counter() - t0, 1), date=time.strftime("%Y-%m-%d"), seed=a.seed)
    print(json.dumps(part["summary"], indent=1))
    report[a.part] = part
    emit_report(report, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
