"""``rownav trial``: the paper's field experiment in the simulator, printed beside the paper's figures."""

from __future__ import annotations

import argparse

from navigator.cli.common import (
    Help,
    UsageError,
    add_coverage_options,
    add_field_options,
    add_look_option,
    check_look,
    check_rows,
    check_start_row,
    first_turn,
    output_folder,
)
from navigator.evaluate.metrics import TRANSITIONS
from navigator.evaluate.trial import PAPER


def cmd_trial(args: argparse.Namespace) -> int:
    import json

    from navigator.offline.trial import CORNERS, TrialError, TrialOptions, run_trial
    from navigator.robot.sim.field import FieldConfigError

    corners = CORNERS if args.corner == "all" else (args.corner,)
    try:
        w, h = (int(v) for v in args.camera.lower().split("x"))
    except ValueError:
        raise UsageError(f"--camera must look like 320x240, not {args.camera!r}") from None
    if not (64 <= w <= 1920 and 48 <= h <= 1440):
        raise UsageError("--camera must be between 64x48 and 1920x1440")
    if args.fps <= 0 or args.fps > 60:
        raise UsageError("--fps must be in (0, 60]")
    check_rows(args.rows)
    check_start_row(args.start_row, args.rows, first_turn(args))
    if args.stop_after is not None and args.stop_after < 1:
        raise UsageError("--stop-after must be at least 1")
    check_look(args.look)
    resumes = _resumed_trial(args.resumes) if args.resumes else None
    if args.jobs is not None and args.jobs < 1:
        raise UsageError("--jobs must be at least 1")
    out = output_folder(args.out, "--out")
    if args.disturb:
        from navigator.robot.sim.disturb import DisturbSpecError, parse_disturbances

        try:
            parse_disturbances(args.disturb)
        except DisturbSpecError as exc:
            raise UsageError(str(exc)) from exc
    opts = TrialOptions(
        field=args.field,
        seed=args.seed,
        corners=corners,
        out=out,
        camera=(w, h),
        fps=args.fps,
        direction=first_turn(args),
        rows=args.rows,
        start_row=args.start_row,
        stop_after=args.stop_after,
        resumes=resumes,
        record=not args.no_record,
        jobs=args.jobs,
        look=args.look,
        disturb=tuple(args.disturb or ()),
        operator=args.operator,
    )
    try:
        result = run_trial(opts)
    except (FieldConfigError, TrialError) as exc:
        raise UsageError(str(exc)) from exc
    if args.json:
        s = {k: v for k, v in result.summary.items()}
        print(json.dumps(s))
    else:
        print(format_table(result.summary))
        print(
            f"\nwrote {out / 'trial.json'}, {out / 'trajectories.png'}"
            + (f" and {len(result.summary['recordings'])} .rrd" if result.summary["recordings"] else "")
        )
    return 0


def _resumed_trial(path: str) -> dict:
    """The trial.json of the run this one goes on from (its corners' skipped rows)."""
    import json
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        p = p / "trial.json"
    try:
        data = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"--resumes {path}: not a trial.json ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("corners_detail"), list):
        raise UsageError(f"--resumes {path}: a trial.json has corners_detail (written with --out)")
    return data


def add_parser(sub) -> None:
    tr = sub.add_parser(
        formatter_class=Help,
        name="trial",
        help="the paper's field experiment in the simulator: cover the field from each corner",
        description="Run the field-scale navigation from corners S1-S4 of a simulated field and report coverage, "
        "overlap, switching success and in-row accuracy beside the paper's figures.",
    )
    add_field_options(tr, "field and robot noise seed")
    add_look_option(tr)
    tr.add_argument("--corner", default="all", choices=["S1", "S2", "S3", "S4", "all"], help="start corner (default: all)")
    tr.add_argument("--out", required=True, metavar="DIR", help="folder for trial.json, trajectories.png and the .rrd recordings")
    tr.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of the table")
    add_coverage_options(tr)
    tr.add_argument("--start-row", type=int, default=1, metavar="K",
                    help="start at the field run's row K (from the corner; needs --first-turn): rows are counted from it")  # fmt: skip
    tr.add_argument("--stop-after", type=int, default=None, metavar="K",
                    help="stop each corner's run once K rows are done (an operator's stop), to resume with --start-row K+1")  # fmt: skip
    tr.add_argument("--resumes", metavar="TRIAL", default=None,
                    help="the trial (its folder or trial.json) this one resumes: the combined coverage of both")  # fmt: skip
    tr.add_argument("--camera", default="320x240", help="camera resolution WxH (default 320x240)")
    tr.add_argument("--fps", type=float, default=10.0, help="camera frames (navigator steps) per second (default 10)")
    tr.add_argument("--jobs", type=int, default=None, help="parallel processes (default: one per core)")
    tr.add_argument("--no-record", action="store_true", help="write no rerun recordings")
    tr.add_argument(
        "--disturb",
        action="append",
        metavar="SPEC",
        default=None,
        help="disturb the robot or its field: KIND@START+DURATION[:MAGNITUDE] seconds after the start, repeatable; kinds: push (cm), "
        "slip (share), yaw (deg), occlude (%%), weeds (m), gap (m), kink (cm)",
    )
    tr.add_argument("--operator", choices=["auto"], default=None, help="auto: a simulated operator answers the takeover requests")
    tr.set_defaults(func=cmd_trial)


def format_table(s: dict) -> str:
    def f(v, unit="", nd=1):
        return "-" if v is None else f"{v:.{nd}f}{unit}"

    lines = [
        f"rownav trial: field {s['field']}, seed {s['seed']}, corners {' '.join(s['corners'])}",
        "",
        f"{'':26s}{'rownav':>12s}{'paper':>12s}",
        f"{'field coverage':26s}{f(s['coverage_pct'], ' %'):>12s}{f(PAPER['coverage_pct'], ' %'):>12s}",
        f"{'overlap':26s}{f(s['overlap_pct'], ' %'):>12s}{f(PAPER['overlap_pct'], ' %'):>12s}",
        f"{'switching success':26s}{f(s['switch_success_pct'], ' %'):>12s}{f(PAPER['switch_success_pct'], ' %'):>12s}",
        f"{'median cross-track':26s}{f(s['xte_median_cm'], ' cm', 2):>12s}{f(PAPER['xte_median_cm'], ' cm', 2):>12s}",
        f"{'median heading error':26s}{f(s['heading_median_deg'], '°', 2):>12s}{f(PAPER['heading_median_deg'], '°', 2):>12s}",
        f"{'rows traversed':26s}{s['rows_traversed']:>8d}/{s['rows_total']:<3d}",
        f"{'switches':26s}{s['switches']:>12d}",
        f"{'crop damage (plants)':26s}{s['crop_damage']:>12d}",
        f"{'interventions':26s}{s['interventions']:>12d}",
        f"{'robot time / wall time':26s}{s['sim_seconds']:>10.0f} s / {s['wall_seconds']:.0f} s",
        "",
        "row switching, per transition (median error, median absolute error, alpha):",
    ]
    for t in TRANSITIONS:
        r = s["transitions"][t]
        if r["n"]:
            lines.append(
                f"  {t:6s} {r['median']:+8.2f} {r['unit']:3s} {r['median_abs']:8.2f} {r['unit']:3s} {r['alpha_pct']:+8.2f} %   (n={r['n']})"
            )
    lines.append("")
    for c, o in s["outcomes"].items():
        lines.append(f"  {c}: {o['outcome']} - {o['cause']}")
    for c, warnings in s.get("warnings", {}).items():
        for w in warnings:
            lines.append(f"  {c}: {w}")
    if s["failures"]:
        lines.append("failures:")
        for fl in s["failures"]:
            where = f"row {fl['row']}" if fl["row"] else "run"
            lines.append(f"  {fl['corner']} {where}: {fl['cause']}")
    return "\n".join(lines)
