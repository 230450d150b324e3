"""``rownav trial``: the paper's field experiment (Experiment 3) in the simulator.

The robot starts at each corner of the field in turn (S1: first row, start end; S2: last
row, start end; S3: last row, far end; S4: first row, far end), facing into the row, and
the field automation runs in lock-step with the simulated clock until it reports the field
complete or fails. Corners run in parallel processes. Per corner: a rerun recording; for the
trial: ``trial.json``, a plot of every trajectory over the field, and the paper's figures.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from navigator.evaluate.metrics import (
    TRANSITIONS,
    coverage_summary,
    row_traversals,
    switch_transition_errors,
    track_errors,
    transition_table,
)

CORNERS = ("S1", "S2", "S3", "S4")
PAPER = {"coverage_pct": 92.5, "overlap_pct": 2.5, "switch_success_pct": 89.5, "xte_median_cm": 3.32, "heading_median_deg": 1.24}
POSITIONS = ("A", "B", "C", "D", "E", "F", "G")


class TrialError(ValueError):
    """A trial that cannot run as asked (bad field, robot does not fit): one line for the user."""


@dataclass(frozen=True)
class TrialOptions:
    field: str = "paper-sugar-beet"
    seed: int = 0
    corners: tuple[str, ...] = CORNERS
    out: Path | None = None
    camera: tuple[int, int] = (320, 240)
    fps: float = 10.0
    direction: str | None = None  # user-given initial turn (None: O_F)
    rows: int | None = None  # user-given row count (None: O_F marks the last row)
    record: bool = True
    image_every: int = 3
    jobs: int | None = None
    max_sim_time: float | None = None


def check_fit(cfg, robot=None) -> None:
    """Raise TrialError when the robot cannot work this field."""
    from navigator.robot.sim.kinematics import RobotConfig

    r = robot or RobotConfig()
    plant_r = (0.025 + 0.11 * cfg.growth) * 1.2
    inner = r.track / 2 - r.wheel_width / 2  # wheel's inner edge from the robot centre
    outer = r.track / 2 + r.wheel_width / 2
    if inner < plant_r + 0.01:
        raise TrialError(f"field {cfg.name!r}: plants {2 * plant_r:.2f} m wide do not fit between the wheels ({2 * inner:.2f} m)")
    if cfg.row_spacing - outer < plant_r + 0.03:
        raise TrialError(
            f"field {cfg.name!r}: row spacing {cfg.row_spacing:.2f} m is too narrow for the robot's wheels "
            f"(needs at least {outer + plant_r + 0.03:.2f} m)"
        )
    need = 1.85 * r.length + 0.8  # the paper's W_H,min with this manoeuvre's clearance
    if cfg.headland < need:
        raise TrialError(f"field {cfg.name!r}: headland {cfg.headland:.2f} m is too short to turn in (needs {need:.2f} m)")
    if cfg.rows < 2:
        raise TrialError(f"field {cfg.name!r}: a field of one row has no row to switch to")
    if cfg.row_length < 2.0:
        raise TrialError(f"field {cfg.name!r}: rows of {cfg.row_length:.1f} m are too short to follow (at least 2 m)")


def corner_start(f, corner: str):
    from navigator.robot.protocols import Pose2D

    c = f.config
    last = f.rows - 1
    row, at_start = {"S1": (0, True), "S2": (last, True), "S3": (last, False), "S4": (0, False)}[corner]
    x = -0.3 if at_start else c.row_length + 0.3
    xr = 0.0 if at_start else c.row_length
    return Pose2D(x, float(f.row_y(row, xr)), 0.0 if at_start else math.pi)


def _row_polyline(f, i: int) -> np.ndarray:
    x0, x1 = f.row_extent(i)
    xs = np.linspace(x0, x1, max(2, int((x1 - x0) / 0.05) + 1))
    return np.stack([xs, f.row_y(i, xs)], axis=1)


def run_corner(opts: TrialOptions, corner: str) -> dict:
    """One corner's run; returns a JSON-ready record (trajectories included)."""
    import cv2

    cv2.setNumThreads(1)
    from navigator.behaviour.field import FieldNavigationConfig
    from navigator.events import OperatorWarning
    from navigator.messages import Mode, Start
    from navigator.robot.robot import sim_robot
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld
    from navigator.runtime import Navigator, NavigatorConfig

    cfg = load_field_config(opts.field)
    world = SimWorld.create(cfg, seed=opts.seed, intrinsics=default_intrinsics(*opts.camera))
    world.robot.pose = corner_start(world.field, corner)
    recorder = None
    rrd = None
    if opts.record and opts.out is not None:
        from navigator.record import RerunRecorder

        rrd = Path(opts.out) / f"{corner}.rrd"
        recorder = RerunRecorder(
            rrd, recording_id=f"trial-{cfg.name}-{opts.seed}-{corner}", image_every=opts.image_every, field=world.field
        )
    ncfg = NavigatorConfig(
        period=1.0 / opts.fps,
        navigation=FieldNavigationConfig(initial_turn=opts.direction or "auto", rows=opts.rows),
    )
    nav = Navigator(sim_robot(world), ncfg, recorder=recorder)
    log = {k: [] for k in ("t", "x", "y", "yaw", "ex", "ey", "eyaw", "behaviour", "fsm", "row")}
    switches: list[dict] = []
    current: dict | None = None
    prev_fsm: str | None = None
    prev_behaviour = "row_following"
    rows_done = 0
    max_t = opts.max_sim_time or cfg.rows * (cfg.row_length / 0.3 * 2.0 + 60.0) + 60.0
    wall0 = time.perf_counter()
    nav.submit(Start(source="trial"))

    def watch(s) -> bool:
        nonlocal current, prev_fsm, prev_behaviour, rows_done
        pt = s.pose_true
        for k, v in (("t", s.t), ("x", pt.x), ("y", pt.y), ("yaw", pt.yaw), ("ex", s.pose.x), ("ey", s.pose.y), ("eyaw", s.pose.yaw)):
            log[k].append(float(v))
        log["behaviour"].append(s.behaviour.value)
        log["fsm"].append(s.fsm_state or "")
        log["row"].append(s.row_index)
        pose = (pt.x, pt.y, pt.yaw)
        if s.behaviour == "row_switching" and prev_behaviour != "row_switching":
            current = {"row_index": s.row_index, "side": s.direction, "t_A": s.t, "poses": {"A": pose}, "step_A": len(log["t"]) - 1}
        if current is not None and s.fsm_state != prev_fsm and prev_fsm is not None:
            # leaving state X means the robot reached position X
            if prev_fsm in POSITIONS and prev_fsm != "A":
                current["poses"][prev_fsm] = pose
        if current is not None and s.behaviour != "row_switching":
            if prev_fsm and prev_fsm in POSITIONS and prev_fsm not in current["poses"]:
                current["poses"][prev_fsm] = pose
            current["outcome"] = "ok" if s.mode in (Mode.AUTO, Mode.DONE) else (s.cause or s.mode.value)
            current["step_end"] = len(log["t"]) - 1
            current["finish"] = s.mode is Mode.DONE
            switches.append(current)
            current = None
        if s.rows_done > rows_done:
            rows_done = s.rows_done
            print(
                f"{corner}: row {rows_done}/{cfg.rows} done at {s.t:.0f} s sim, {time.perf_counter() - wall0:.0f} s wall",
                file=sys.stderr,
                flush=True,
            )
        prev_fsm = s.fsm_state
        prev_behaviour = s.behaviour
        return s.mode in (Mode.DONE, Mode.FAULT, Mode.IDLE, Mode.ESTOP)

    final = nav.run_lockstep(max_t, watch)
    wall = time.perf_counter() - wall0
    if recorder is not None:
        recorder.close()
    outcome = final.mode.value if final.mode in (Mode.DONE, Mode.FAULT) else "timeout"
    cause = final.cause if final.mode in (Mode.DONE, Mode.FAULT) else f"not finished after {max_t:.0f} s of robot time"
    print(f"{corner}: {outcome} ({cause}) after {final.t:.0f} s sim, {wall:.0f} s wall", file=sys.stderr, flush=True)
    return {
        "corner": corner,
        "outcome": outcome,
        "cause": cause,
        "sim_seconds": float(final.t),
        "wall_seconds": wall,
        "crop_damage": len(world.damaged),
        "damaged_plants": [{"row": int(i), "x": round(float(world.field.plant_x[i, j]), 3)} for i, j in sorted(world.damaged)],
        "interventions": 0,
        "rrd": str(rrd) if rrd else None,
        "rrd_bytes": rrd.stat().st_size if rrd and rrd.exists() else None,
        "log": log,
        "switches": switches,
        "robot_length": world.robot.config.length,
        "c_distance": ncfg.navigation.switch.robot_length + ncfg.navigation.switch.clearance,
        "events": [e.text for _, e in nav.events],
        "warnings": [e.text for _, e in nav.events if isinstance(e, OperatorWarning)],
        "event_times": [float(t) for t, _ in nav.events],
    }


def evaluate_corner(record: dict, f) -> dict:
    """Coverage, in-row accuracy and switching figures of one corner against the field's truth."""
    cfg = f.config
    log = record["log"]
    traj = np.stack([log["x"], log["y"]], axis=1) if log["x"] else np.zeros((0, 2))
    per_row = []
    xte_all, head_all = [], []
    rows_detail = []
    for i in range(f.rows):
        poly = _row_polyline(f, i)
        ts = row_traversals(traj, poly, i, cfg.row_spacing / 3)
        per_row.append(ts)
        for t in ts:
            if not t.full:
                continue
            seg = traj[t.start : t.end]
            inside = (seg[:, 0] >= poly[0, 0]) & (seg[:, 0] <= poly[-1, 0])
            if inside.sum() < 5:
                continue
            x, h = track_errors(seg[inside], poly)
            xte_all.append(x)
            head_all.append(h)
            rows_detail.append(
                {
                    "row": i,
                    "xte_median_cm": 100 * float(np.median(x)),
                    "xte_mean_cm": 100 * float(np.mean(x)),
                    "heading_median_deg": math.degrees(float(np.median(h))),
                    "heading_mean_deg": math.degrees(float(np.mean(h))),
                }
            )
    cov = coverage_summary(per_row)
    # switching: errors per transition, success = the intended next row entered
    errors, outcomes = [], []
    for sw in record["switches"]:
        a = sw["poses"]["A"]
        i = int(f.nearest_row(a[0], a[1]))
        forward = math.cos(a[2]) >= 0
        x0, x1 = f.row_extent(i)
        x_end = x1 if forward else x0
        direction = 0.0 if forward else math.pi
        side = sw["side"] or "left"
        left_is_up = forward  # heading +x: left is +y
        j = i + (1 if (side == "left") == left_is_up else -1)
        spacing = abs(float(f.row_y(min(max(j, 0), f.rows - 1), x_end)) - float(f.row_y(i, x_end))) or cfg.row_spacing
        poses = {k: tuple(v) for k, v in sw["poses"].items()}
        e = switch_transition_errors(
            poses, direction, (x_end, float(f.row_y(i, x_end))), side, spacing, record["robot_length"], record["c_distance"]
        )
        if sw.get("finish"):
            outcomes.append(
                {"row": i, "kind": "exit", "ok": sw["outcome"] == "ok", "cause": None if sw["outcome"] == "ok" else sw["outcome"]}
            )
            continue
        errors.append(e)
        ok, cause = sw["outcome"] == "ok", None if sw["outcome"] == "ok" else sw["outcome"]
        entered = None
        if ok:
            k = min(sw["step_end"] + 20, len(log["x"]) - 1)
            entered = int(f.nearest_row(log["x"][k], log["y"][k]))
            if entered != j:
                ok = False
                what = "re-entered the same row" if entered == i else f"skipped to row {entered + 1}"
                cause = f"{what} instead of row {j + 1}"
        outcomes.append({"row": i, "kind": "switch", "intended": j, "entered": entered, "ok": ok, "cause": cause, "errors": e})
    return {
        "coverage": cov,
        "rows": rows_detail,
        "xte": np.concatenate(xte_all) if xte_all else np.zeros(0),
        "heading": np.concatenate(head_all) if head_all else np.zeros(0),
        "switch_errors": errors,
        "switch_outcomes": outcomes,
    }


def plot_trial(f, records: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfg = f.config
    width = cfg.row_length + 2 * cfg.headland
    height = (f.rows - 1) * cfg.row_spacing + 2 * (cfg.verge + cfg.row_spacing)
    scale = 8.0 / max(width, height)
    fig, ax = plt.subplots(figsize=(width * scale + 1.6, max(2.5, height * scale + 1.0)), dpi=130)
    plants = f.plant_positions()
    ax.scatter(plants[:, 0], plants[:, 1], s=3, c="#3c8c3c", alpha=0.6, linewidths=0, label="plants")
    for i in range(f.rows):
        p = _row_polyline(f, i)
        ax.plot(p[:, 0], p[:, 1], color="#9fd49f", lw=0.6, zorder=1)
    ax.axvline(0.0, color="#b08c60", lw=0.8, ls="--")
    ax.axvline(cfg.row_length, color="#b08c60", lw=0.8, ls="--")
    colours = {"S1": "#d62728", "S2": "#1f77b4", "S3": "#9467bd", "S4": "#ff7f0e"}
    for r in records:
        x, y = np.array(r["log"]["x"]), np.array(r["log"]["y"])
        if x.size == 0:
            continue
        ax.plot(x, y, color=colours.get(r["corner"], "k"), lw=0.9, label=f"{r['corner']}: {r['outcome']}", zorder=3)
        ax.plot(x[0], y[0], "o", color=colours.get(r["corner"], "k"), ms=6, zorder=4)
        ax.annotate(r["corner"], (x[0], y[0]), textcoords="offset points", xytext=(-14, 6), fontsize=8, weight="bold")
        if r["outcome"] != "done":
            ax.plot(x[-1], y[-1], "x", color="k", ms=7, zorder=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x along the rows (m)")
    ax.set_ylabel("y across the rows (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.85)
    ax.set_xlim(-cfg.headland, cfg.row_length + cfg.headland)
    y_lo = float(f.row_y(0, 0.0)) - cfg.verge - cfg.row_spacing
    y_hi = float(f.row_y(f.rows - 1, 0.0)) + cfg.verge + cfg.row_spacing
    ax.set_ylim(y_lo, y_hi)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


@dataclass
class TrialResult:
    summary: dict
    records: list[dict] = field(default_factory=list)


def run_trial(opts: TrialOptions) -> TrialResult:
    from navigator.robot.sim.field import generate_field, load_field_config

    cfg = load_field_config(opts.field)
    check_fit(cfg)
    wall0 = time.perf_counter()
    jobs = opts.jobs or min(len(opts.corners), os.cpu_count() or 1)
    if opts.out is not None:
        Path(opts.out).mkdir(parents=True, exist_ok=True)
    if jobs <= 1 or len(opts.corners) == 1:
        records = [run_corner(opts, c) for c in opts.corners]
    else:
        import multiprocessing as mp

        with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as ex:
            records = list(ex.map(run_corner, [opts] * len(opts.corners), opts.corners))
    wall = time.perf_counter() - wall0
    f = generate_field(cfg, opts.seed)
    evals = [evaluate_corner(r, f) for r in records]
    summary = summarise(cfg, opts, records, evals, wall)
    if opts.out is not None:
        out = Path(opts.out)
        plot_trial(
            f, records, out / "trajectories.png", f"rownav trial: {cfg.name}, seed {opts.seed}, {summary['coverage_pct']:.1f} % coverage"
        )
        summary["plot"] = str(out / "trajectories.png")
        full = dict(summary)
        full["corners_detail"] = [
            {k: v for k, v in r.items() if k not in ("log",)}
            | {"rows": e["rows"], "switch_outcomes": e["switch_outcomes"], "coverage": e["coverage"]}
            for r, e in zip(records, evals)
        ]
        (out / "trial.json").write_text(json.dumps(full, indent=1, default=_json_default) + "\n")
    return TrialResult(summary, records)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not serialisable: {type(o)}")


def summarise(cfg, opts: TrialOptions, records: list[dict], evals: list[dict], wall: float) -> dict:
    rows_total = sum(e["coverage"]["rows_total"] for e in evals)
    traversed = sum(e["coverage"]["rows_traversed"] for e in evals)
    overlap_rows = sum(len(e["coverage"]["overlapped_rows"]) for e in evals)
    extra = sum(e["coverage"]["overlap_pct"] * e["coverage"]["rows_total"] / 100 for e in evals)
    outcomes = [o for e in evals for o in e["switch_outcomes"] if o["kind"] == "switch"]
    ok = sum(1 for o in outcomes if o["ok"])
    xte = np.concatenate([e["xte"] for e in evals]) if evals else np.zeros(0)
    head = np.concatenate([e["heading"] for e in evals]) if evals else np.zeros(0)
    failures = [
        {"corner": r["corner"], "row": o["row"] + 1, "cause": o["cause"]}
        for r, e in zip(records, evals)
        for o in e["switch_outcomes"]
        if not o["ok"]
    ]
    for r in records:
        if r["outcome"] != "done" and not any(f["corner"] == r["corner"] and f["cause"] == r["cause"] for f in failures):
            failures.append({"corner": r["corner"], "row": None, "cause": r["cause"]})
    table = transition_table([e2 for e in evals for e2 in e["switch_errors"]])
    return {
        "field": cfg.name,
        "seed": opts.seed,
        "corners": list(opts.corners),
        "rows_total": rows_total,
        "rows_traversed": traversed,
        "coverage_pct": 100.0 * traversed / rows_total if rows_total else 0.0,
        "overlap_pct": 100.0 * extra / rows_total if rows_total else 0.0,
        "overlapped_rows": overlap_rows,
        "switches": len(outcomes),
        "switch_success_pct": 100.0 * ok / len(outcomes) if outcomes else 0.0,
        "xte_median_cm": 100 * float(np.median(xte)) if xte.size else None,
        "xte_mean_cm": 100 * float(np.mean(xte)) if xte.size else None,
        "heading_median_deg": math.degrees(float(np.median(head))) if head.size else None,
        "heading_mean_deg": math.degrees(float(np.mean(head))) if head.size else None,
        "crop_damage": sum(r["crop_damage"] for r in records),
        "interventions": sum(r["interventions"] for r in records),
        "sim_seconds": sum(r["sim_seconds"] for r in records),
        "wall_seconds": wall,
        "outcomes": {r["corner"]: {"outcome": r["outcome"], "cause": r["cause"]} for r in records},
        "warnings": {r["corner"]: r["warnings"] for r in records if r["warnings"]},
        "transitions": table,
        "failures": failures,
        "recordings": [r["rrd"] for r in records if r["rrd"]],
        "paper": PAPER,
        "options": {k: (list(v) if isinstance(v, tuple) else (str(v) if isinstance(v, Path) else v)) for k, v in asdict(opts).items()},
    }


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
