#!/usr/bin/env python
"""The deviation monitor, measured (issue 34): disturbances caught, false alarms on undisturbed
runs, and the whole loop with a simulated operator.

    python scripts/bench_alerts.py caught [--cases 20] [--kinds all] [--jobs 2] --json docs/bench/alerts.json
    python scripts/bench_alerts.py clean  [--seeds 1] [--fields all] [--jobs 2] --json docs/bench/alerts.json
    python scripts/bench_alerts.py loop   [--jobs 2] --json docs/bench/alerts.json

caught: per kind, cases over presets, seeds and times; each run with the monitor observing only
(alerts raised, the robot left alone), so that the damage it would do is seen; a case is caught
when a warning or a takeover request comes before its first damaged plant, its lead is the time
between them. Cases that damage nothing are counted apart (harmless). Targets: >= 95 % caught,
median lead >= 1 s.
clean: undisturbed runs with the monitor acting: takeover requests (target 0) and warnings per
10 km driven (target <= 1), and the fastest the plants in view slid across in a row (the
sideslip check's margin).
loop: each field with disturbances and the simulated operator (--operator auto): coverage 100 %
and damage_unalerted 0.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from harness.fields import BENCH_FIELDS  # noqa: E402

FIELDS = BENCH_FIELDS
CASE_FIELDS = ("paper-sugar-beet", "weedy", "gappy", "curved")
# per kind: (start s, duration s, magnitude) ranges the cases are spread over (in the first row, or its headland for slip)
SPREAD = {
    "push": ((6, 10), (1.0, 3.0), (18, 30)),
    "slip": ((26, 30), (10, 14), (0.3, 0.6)),
    "yaw": ((6, 10), (0.5, 1.0), (15, 30)),
    "occlude": ((6, 10), (3.0, 6.0), (45, 75)),
    "weeds": ((5, 9), (1.0, 1.0), (2.0, 3.5)),
    "gap": ((5, 9), (1.0, 1.0), (2.0, 3.5)),
    "kink": ((5, 9), (1.0, 1.0), (12, 22)),
}


def case_specs(n: int) -> list[dict]:
    out = []
    for kind, (start, dur, mag) in SPREAD.items():
        for i in range(n):
            u = (i + 0.5) / n  # spread evenly: none of them chosen to pass
            lerp = lambda r, k=u: r[0] + (r[1] - r[0]) * ((k * 7.0) % 1.0)  # noqa: E731
            spec = f"{kind}@{lerp(start):.1f}+{lerp(dur):.1f}:{mag[0] + (mag[1] - mag[0]) * u:.2f}"
            out.append(
                {
                    "kind": kind,
                    "field": CASE_FIELDS[i % len(CASE_FIELDS)],
                    "seed": 1 + i // len(CASE_FIELDS),
                    "corner": "S1" if i % 2 else "S4",
                    "spec": spec,
                }
            )
    return out


def run_case(case: dict) -> dict:
    """One disturbed run, the monitor observing only, up to 15 s after the disturbance ends."""
    import cv2

    from navigator.core.messages import Mode, Severity, Start
    from navigator.robot.sim.disturb import parse_disturbances, with_disturbances
    from navigator.runtime.session import sim_session

    cv2.setNumThreads(1)
    (d,) = parse_disturbances(case["spec"])
    s = sim_session(FIELDS[case["field"]], case["seed"], case["corner"])
    nav, world = s.navigator, s.world
    nav.watch.act = False
    with_disturbances(nav.robot, world, [d])
    nav.submit(Start(source="bench"))
    t0 = nav.robot.clock.now()
    nav.run_lockstep(d.start + d.duration + 15.0, lambda st: st.mode in (Mode.DONE, Mode.FAULT))
    start = t0 + d.start
    damage = sorted(t for t in world.damage_times.values() if t >= start - 0.5)
    alerts = sorted(
        (r.alert.t, r.alert.kind.value, r.alert.severity.value, r.alert.cause)
        for r in nav.watch.board.records
        if r.alert.t >= start - 0.5 and r.alert.severity is not Severity.NOTICE
    )
    first_alert = alerts[0][0] if alerts else None
    res = {
        **case,
        "damage": len(damage),
        "alerts": alerts[:4],
        "notices": sum(1 for r in nav.watch.board.records if r.alert.severity is Severity.NOTICE),
    }
    if damage:
        res["caught"] = first_alert is not None and first_alert <= damage[0]
        res["lead_s"] = round(damage[0] - first_alert, 2) if first_alert is not None else None
    else:
        res["caught"], res["lead_s"] = None, None  # harmless: nothing to catch
    res["alerted"] = first_alert is not None
    res["alert_after_start_s"] = round(first_alert - start, 2) if first_alert is not None else None
    return res


def summarise_caught(rows: list[dict]) -> dict:
    out = {}
    for kind in sorted({r["kind"] for r in rows}, key=list(SPREAD).index):
        rs = [r for r in rows if r["kind"] == kind]
        harmful = [r for r in rs if r["caught"] is not None]
        leads = [r["lead_s"] for r in harmful if r["caught"]]
        out[kind] = {
            "cases": len(rs),
            "harmful": len(harmful),
            "caught": sum(1 for r in harmful if r["caught"]),
            "caught_pct": round(100 * sum(1 for r in harmful if r["caught"]) / len(harmful), 1) if harmful else None,
            "median_lead_s": round(statistics.median(leads), 2) if leads else None,
            "harmless_alerted": sum(1 for r in rs if r["caught"] is None and r["alerted"]),
            "harmless": len(rs) - len(harmful),
        }
    harmful = [r for r in rows if r["caught"] is not None]
    leads = [r["lead_s"] for r in harmful if r["caught"]]
    out["all"] = {
        "cases": len(rows),
        "harmful": len(harmful),
        "caught_pct": round(100 * sum(1 for r in harmful if r["caught"]) / len(harmful), 1) if harmful else None,
        "median_lead_s": round(statistics.median(leads), 2) if leads else None,
    }
    return out


def run_clean(case: dict) -> dict:
    """An undisturbed corner with the monitor acting: what it raised, per km driven."""
    import cv2

    from navigator.core.messages import Mode, Start
    from navigator.runtime.session import sim_session

    cv2.setNumThreads(1)
    s = sim_session(FIELDS[case["field"]], case["seed"], case["corner"])
    nav, world = s.navigator, s.world
    peak = watch_sideslip(nav.watch.board.monitor)
    nav.submit(Start(source="bench"))
    cfg = world.field.config
    final = nav.run_lockstep(
        cfg.rows * (cfg.row_length / 0.3 * 2.0 + 60.0) + 60.0, lambda st: st.mode in (Mode.DONE, Mode.FAULT, Mode.PAUSED)
    )
    recs = nav.watch.board.records
    return {
        **case,
        "outcome": final.mode.value,
        "cause": final.cause,
        "km": round(world.robot.distance / 1000, 4),
        "rows_done": final.rows_done,
        "crop_damage": len(world.damaged),
        "warnings": sum(1 for r in recs if r.alert.severity.value == "warning" or any(h.get("severity") == "warning" for h in r.history)),
        "takeover_requests": sum(
            1
            for r in recs
            if r.alert.severity.value == "takeover_request" or any(h.get("severity") == "takeover_request" for h in r.history)
        ),
        "notices": sum(1 for r in recs if r.alert.severity.value == "notice"),
        "sideslip_peak_m_s": round(peak[0], 3),
        "alerts": [(round(r.alert.t, 1), r.alert.kind.value, r.alert.severity.value, r.alert.cause) for r in listed_alerts(recs)],
    }


def watch_sideslip(monitor) -> list[float]:
    """The fastest the plants in view slid across while the robot followed a row past its first
    ``settle_m`` (where the sideslip check watches), kept in the returned one-item list."""
    peak, update = [0.0], monitor.update

    def watched(s, extra=None):
        if s.in_row and s.along is not None and s.along >= monitor.config.settle_m and s.ground_sideways is not None:
            peak[0] = max(peak[0], abs(s.ground_sideways))
        return update(s, extra)

    monitor.update = watched
    return peak


def listed_alerts(recs: list) -> list:
    """What a row lists: every alert that was a warning or a takeover request, and the first ten notices."""
    notices = [r for r in recs if r.alert.severity.value == "notice" and not r.history][:10]
    return [r for r in recs if r in notices or r.alert.severity.value != "notice" or r.history]


def run_loop(case: dict) -> dict:
    from navigator.offline.trial import TrialOptions, run_trial

    opts = TrialOptions(
        field=FIELDS[case["field"]],
        seed=case["seed"],
        corners=(case["corner"],),
        out=None,
        record=False,
        disturb=tuple(case["disturb"]),
        operator="auto",
        jobs=1,
    )
    s = run_trial(opts).summary
    keep = ("coverage_pct", "crop_damage", "damage_unalerted", "takeovers", "alerts", "outcomes", "switch_success_pct")
    return {**case, **{k: s[k] for k in keep}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=("caught", "clean", "loop"))
    ap.add_argument("--cases", type=int, default=20, help="caught: cases per kind")
    ap.add_argument("--kinds", default="all", help="caught: the kinds to run, e.g. push,kink")
    ap.add_argument("--seeds", default="1", help="clean: seeds, e.g. 1-4")
    ap.add_argument("--fields", default="all")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    import multiprocessing as mp

    from navigator.evaluate.report import emit_report, new_report

    report = json.loads(Path(a.json).read_text()) if a.json and Path(a.json).exists() else new_report(benchmark="alerts")
    fields = list(FIELDS) if a.fields == "all" else a.fields.split(",")
    lo, _, hi = a.seeds.partition("-")
    seeds = list(range(int(lo), int(hi or lo) + 1))
    t0 = time.perf_counter()
    if a.part == "caught":
        work, fn = [c for c in case_specs(a.cases) if a.kinds == "all" or c["kind"] in a.kinds.split(",")], run_case
    elif a.part == "clean":
        work, fn = [{"field": f, "seed": s, "corner": c} for f in fields for s in seeds for c in ("S1", "S2", "S3", "S4")], run_clean
    else:
        disturb = ["push@8+2:22", "yaw@40+0.8:20", "occlude@70+4:60"]
        work, fn = [{"field": f, "seed": seeds[0], "corner": "S1", "disturb": disturb} for f in fields], run_loop
    rows = []
    with ProcessPoolExecutor(max_workers=a.jobs, mp_context=mp.get_context("spawn")) as ex:
        for r in ex.map(fn, work):
            rows.append(r)
            print(json.dumps(r), flush=True)
    part = {"rows": rows, "wall_s": round(time.perf_counter() - t0, 1), "date": time.strftime("%Y-%m-%d")}
    if a.part == "caught":
        part["summary"] = summarise_caught(rows)
    elif a.part == "clean":
        km = sum(r["km"] for r in rows)
        warnings = sum(r["warnings"] for r in rows)
        part["summary"] = {
            "runs": len(rows),
            "km": round(km, 2),
            "warnings": warnings,
            "warnings_per_10km": round(10 * warnings / km, 2) if km else None,
            "takeover_requests": sum(r["takeover_requests"] for r in rows),
            "notices": sum(r["notices"] for r in rows),
            "all_done": all(r["outcome"] == "done" for r in rows),
            "crop_damage": sum(r["crop_damage"] for r in rows),
            "sideslip_peak_m_s": max((r["sideslip_peak_m_s"] for r in rows), default=None),
            "seeds": seeds,
            "fields": fields,
        }
    else:
        part["summary"] = {
            "fields": len(rows),
            "all_at_100": all(r["coverage_pct"] == 100.0 for r in rows),
            "damage_unalerted": sum(r["damage_unalerted"] for r in rows),
            "takeovers": sum(r["takeovers"] for r in rows),
        }
    print(json.dumps(part["summary"], indent=1))
    report[a.part] = part
    emit_report(report, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
