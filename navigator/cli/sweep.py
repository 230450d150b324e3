"""``rownav sweep``: many trials (fields x seeds x corners) as Ray tasks, and their figures together."""

from __future__ import annotations

import argparse
import sys

from navigator.cli.common import Help, UsageError, add_look_option, check_look, output_folder


def cmd_sweep(args: argparse.Namespace) -> int:
    from navigator.offline.sweep import SweepError, parse_corners, parse_seeds, plan, run_sweep
    from navigator.robot.sim.field import FieldConfigError, load_field_config

    out = output_folder(args.out, "--out")
    fields = [f.strip() for f in args.fields.split(",") if f.strip()]
    if not fields:
        raise UsageError("--fields needs at least one field (a preset name or a FieldConfig TOML)")
    try:
        for f in fields:
            load_field_config(f)
        tasks = plan(fields, parse_seeds(args.seeds), parse_corners(args.corners), args.look)
    except (SweepError, FieldConfigError) as exc:
        raise UsageError(str(exc)) from exc
    check_look(args.look)
    if args.cpus is not None and args.cpus < 1:
        raise UsageError("--cpus must be at least 1")
    import importlib.util

    if importlib.util.find_spec("ray") is None:  # not imported here: Ray reads its settings on first import (import_ray)
        raise UsageError("rownav sweep needs Ray: pip install 'ray>=2.40'")
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), unit="trial", desc="sweep", file=sys.stderr)

    def progress(done: int, todo: int, elapsed: float) -> None:  # tqdm shows the ETA from the rate so far
        if bar is not None:
            bar.update(1)

    from navigator.offline.sweep import finished

    resumed = sum(1 for t in tasks if finished(out, t) is not None)
    if bar is not None and resumed:
        bar.update(resumed)
        bar.set_postfix_str(f"{resumed} already done")
    try:
        doc = run_sweep(
            tasks,
            out,
            address=args.address,
            num_cpus=args.cpus,
            record_failures=args.record_failures,
            dashboard=args.ray_dashboard,
            progress=progress,
        )
    except SweepError as exc:
        if bar is not None:
            bar.close()
        raise UsageError(str(exc)) from None
    if bar is not None:
        bar.close()
    print(format_summary(doc))
    print(f"\nwrote {out / 'sweep.csv'}, {out / 'sweep.json'}, {out / 'sweep.png'} and the trials under {out / 'trials'}")
    if doc["missing"]:
        n = doc["missing"]
        missing = f"{n} trial{'s' if n != 1 else ''} missing"
        print(f"rownav sweep: interrupted, {missing}; the same command again runs only those", file=sys.stderr)
        return 130
    return 0


def format_summary(doc: dict) -> str:
    def f(v, unit=" %"):
        return "-" if v is None else f"{v:.1f}{unit}"

    missing = f", {doc['missing']} missing" if doc.get("missing") else ""
    lines = [
        f"rownav sweep: {doc['trials']} trials ({doc['ran']} run now, {doc['resumed']} resumed{missing}) in {doc['wall_seconds']:.0f} s",
        "",
        f"{'field':16s}{'trials':>7s}{'mean':>9s}{'min':>9s}{'p5':>9s}{'at 100%':>9s}{'switch':>9s}{'damage':>8s}",
    ]
    for name, s in doc["fields"].items():
        lines.append(
            f"{name:16s}{s['trials']:>7d}{f(s['coverage_mean_pct']):>9s}{f(s['coverage_min_pct']):>9s}{f(s['coverage_p5_pct']):>9s}"
            f"{f(s['share_at_100_pct']):>9s}{f(s['switch_success_pct']):>9s}{s['crop_damage']:>8d}"
        )
        for fail in s["failures"]:
            shown = ", ".join(fail["trials"][:4]) + (" ..." if len(fail["trials"]) > 4 else "")
            lines.append(f"    {len(fail['trials'])} x {fail['cause']}  ({shown})")
    return "\n".join(lines)


def add_parser(sub) -> None:
    sw = sub.add_parser(
        "sweep",
        formatter_class=Help,
        help="many trials (fields x seeds x corners) on Ray: how often the field is covered",
        description="Run one trial per field, seed and corner as Ray tasks (this machine's cores, or a Ray cluster with --address), "
        "resuming where a sweep in --out stopped, and write sweep.csv (one row a trial), sweep.json (per field: coverage mean, "
        "minimum and 5th percentile, the share at 100 %%, switching, damage, failures by cause) and sweep.png.",
    )
    sw.add_argument("--fields", required=True, help="comma-separated presets or FieldConfig TOMLs, e.g. tiny,gappy")
    sw.add_argument("--seeds", default="0", help="seeds: 0-49, 3, or 0,2,5-7 (default 0)")
    sw.add_argument("--corners", default="all", help="S1,S2,S3,S4 or all (default all)")
    add_look_option(sw)
    sw.add_argument("--address", default=None, help="a Ray cluster (ray://HOST:PORT); default: a local Ray on this machine's cores")
    sw.add_argument("--cpus", type=int, default=None, help="cores for the local Ray (default: all)")
    sw.add_argument("--out", required=True, metavar="DIR", help="folder for the sweep's files; a sweep there already resumes")
    rec = sw.add_mutually_exclusive_group()
    rec.add_argument("--no-record", action="store_true", default=True, help="write no recordings (the default)")
    rec.add_argument("--record-failures", action="store_true", help="keep the .rrd of trials below 100 %% or with damage")
    sw.add_argument("--ray-dashboard", action="store_true", help="start Ray's own dashboard (off by default)")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=cmd_sweep)
