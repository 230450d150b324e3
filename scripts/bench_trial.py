#!/usr/bin/env python
"""Field-scale navigation benchmark: ``rownav trial`` on the paper's field (all four corners)
and on the other presets and field shapes, with the targets beside each figure.

    python scripts/bench_trial.py [--only NAME ...] [--json docs/bench/trial.json] [--plots docs] [--look stylised|real]

Targets: paper-sugar-beet coverage 100 %, overlap 0 %, switching success >= 98 %, median
cross-track <= 2 cm, median heading error <= 1 deg, no crop damage, <= 8 min wall time;
every other field coverage >= 95 %. With ``--look real`` (issue 19): every field coverage >= 95 %,
no crop damage, switching >= 98 %, no corner ending "field complete" with sown rows left, and
the paper's field at 100 %.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from harness.fields import BENCH_FIELDS  # noqa: E402
from navigator.evaluate.report import new_report  # noqa: E402
from navigator.offline.trial import TrialOptions, run_trial  # noqa: E402

FIELDS = BENCH_FIELDS
KEEP = ("rows_total", "rows_traversed", "coverage_pct", "overlap_pct", "switches", "switch_success_pct", "xte_median_cm",
        "xte_mean_cm", "heading_median_deg", "heading_mean_deg", "crop_damage", "interventions", "sim_seconds", "wall_seconds",
        "outcomes", "failures", "transitions")  # fmt: skip


def targets(name: str, s: dict, look: str = "stylised") -> dict:
    if look == "real":  # issue 19's targets for the photo-textured look
        checks = {
            "coverage >= 95 %": s["coverage_pct"] >= 95.0,
            "no crop damage": s["crop_damage"] == 0,
            "switching >= 98 %": s["switch_success_pct"] >= 98.0,
            "no early field complete": not s["early_field_complete"],
        }
        if name == "paper-sugar-beet":
            checks["coverage 100 %"] = s["coverage_pct"] == 100.0
        return checks
    if name == "paper-sugar-beet":
        checks = {
            "coverage 100 %": s["coverage_pct"] == 100.0,
            "overlap 0 %": s["overlap_pct"] == 0.0,
            "switching >= 98 %": s["switch_success_pct"] >= 98.0,
            "cross-track <= 2 cm": (s["xte_median_cm"] or 99) <= 2.0,
            "heading <= 1 deg": (s["heading_median_deg"] or 99) <= 1.0,
            "no crop damage": s["crop_damage"] == 0,
            "<= 8 min wall": s["wall_seconds"] <= 480,
        }
    else:
        checks = {"coverage >= 95 %": s["coverage_pct"] >= 95.0}
    return checks


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help=f"fields to run (default all: {', '.join(FIELDS)})")
    ap.add_argument("--json", default=None, help="write the report here (merged into an existing one)")
    ap.add_argument("--plots", default=None, help="copy each field's trajectory plot to DIR/trial_<name>.png")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--look", default="stylised", choices=("stylised", "real"), help="the simulated camera's look")
    args = ap.parse_args()
    names = args.only or list(FIELDS)
    report = new_report(benchmark="trial", look=args.look, results={})
    if args.json and Path(args.json).exists():
        old = json.loads(Path(args.json).read_text())
        report["results"] = old.get("results", {})
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            res = run_trial(TrialOptions(field=FIELDS[name], seed=args.seed, out=Path(tmp), record=False, look=args.look))
            s = dict(res.summary)
            detail = json.loads((Path(tmp) / "trial.json").read_text()).get("corners_detail", [])
            # a corner that ended "field complete" with sown rows left: O_F took a row for the field's edge
            s["early_field_complete"] = [
                c["corner"]
                for c in detail
                if c.get("cause") == "field complete" and c["coverage"]["rows_traversed"] < c["coverage"]["rows_total"]
            ]
            if args.plots:
                Path(args.plots).mkdir(parents=True, exist_ok=True)
                shutil.copy(Path(tmp) / "trajectories.png", Path(args.plots) / f"trial_{name}.png")
        entry = {k: s[k] for k in KEEP} | {"early_field_complete": s["early_field_complete"], "look": args.look}
        entry["targets"] = targets(name, s, args.look)
        entry["date"] = report["date"]
        report["results"][name] = entry
        print(json.dumps({name: {k: entry[k] for k in ("coverage_pct", "overlap_pct", "switch_success_pct", "xte_median_cm",
              "heading_median_deg", "crop_damage", "wall_seconds", "failures", "targets")}}, default=str), flush=True)  # fmt: skip
        if args.json:
            Path(args.json).write_text(json.dumps(report, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
