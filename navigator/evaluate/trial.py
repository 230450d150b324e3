"""Scoring a simulated run against the field's truth: coverage, in-row accuracy, row
switching (the paper's transition table) and the trial's summary. Records are dataclasses;
``rownav trial`` writes them as JSON, a ``rownav serve`` run keeps its figures in run.json."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from navigator.core.messages import RowSwitchState
from navigator.evaluate.metrics import (
    ROW_DONE,
    coverage_summary,
    row_traversals,
    switch_transition_errors,
    track_errors,
    transition_table,
)

PAPER = {"coverage_pct": 92.5, "overlap_pct": 2.5, "switch_success_pct": 89.5, "xte_median_cm": 3.32, "heading_median_deg": 1.24}
TRACK_KEYS = ("t", "x", "y", "yaw", "behaviour", "fsm", "row")


def new_track_log(*extra: str) -> dict[str, list]:
    """The per-step log a run is scored from (true pose, behaviour, FSM state, row)."""
    return {k: [] for k in (*TRACK_KEYS[:4], *extra, *TRACK_KEYS[4:])}


@dataclass
class CornerRecord:
    """One corner's run, as the trial keeps it (JSON-ready; ``log`` is left out of trial.json)."""

    corner: str
    outcome: str
    cause: str | None
    sim_seconds: float
    wall_seconds: float
    crop_damage: int
    damaged_plants: list[dict]
    interventions: int  # the simulated operator's takeovers (0 without one)
    rrd: str | None
    rrd_bytes: int | None
    log: dict[str, list]
    switches: list[dict]
    robot_length: float
    c_distance: float
    events: list[str]
    event_times: list[float]
    warnings: list[str] = field(default_factory=list)
    alerts: list[dict] = field(default_factory=list)  # every alert and its resolution
    takeovers: int = 0
    damage_unalerted: int = 0  # plants damaged with no warning or takeover request in the 2 s before
    answers: dict[str, int] = field(default_factory=dict)  # the simulated operator's answers at headlands (continue, end)
    last_row_by: str | None = None  # who decided the last row: count, o_f or operator (None: the run did not get there)
    first_turn_by: str | None = None  # who decided the first turn: job or o_f

    def alert_counts(self) -> dict[str, dict[str, int]]:
        out: dict[str, dict[str, int]] = {}
        for a in self.alerts:
            for sev in [a["severity"], *(h["severity"] for h in a.get("history", []) if "severity" in h)]:
                by = out.setdefault(a["kind"], {})
                by[sev] = by.get(sev, 0) + 1
        return out

    def as_json(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "log"}


@dataclass
class CornerEvaluation:
    coverage: dict
    rows: list[dict]
    xte: np.ndarray
    heading: np.ndarray
    switch_errors: list[dict]
    switch_outcomes: list[dict]


def row_polyline(f, i: int) -> np.ndarray:
    x0, x1 = f.row_extent(i)
    xs = np.linspace(x0, x1, max(2, int((x1 - x0) / 0.05) + 1))
    return np.stack([xs, f.row_y(i, xs)], axis=1)


def _in_row_errors(f, traj: np.ndarray):
    cfg = f.config
    per_row, xte_all, head_all, rows_detail = [], [], [], []
    for i in f.sown_rows:  # an unsown row (a tramline) is not a row to cover
        poly = row_polyline(f, i)
        ts = row_traversals(traj, poly, i, ROW_DONE.corridor(cfg.row_spacing))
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
    return per_row, xte_all, head_all, rows_detail


def _switch_outcomes(f, log: dict, switches: list[dict], robot_length: float, c_distance: float):
    """Errors per transition, and each switch's success: the intended next row entered."""
    cfg = f.config
    errors, outcomes = [], []
    for sw in switches:
        a = sw["poses"][RowSwitchState.A_EOR_DETECTED.value]
        i = int(f.nearest_row(a[0], a[1]))
        forward = math.cos(a[2]) >= 0
        x0, x1 = f.row_extent(i)
        x_end = x1 if forward else x0
        direction = 0.0 if forward else math.pi
        side = sw["side"] or "left"
        left_is_up = forward  # heading +x: left is +y
        step = 1 if (side == "left") == left_is_up else -1
        j = i + step
        while 0 < j < f.rows - 1 and not f.sown[j]:  # across a tramline's unsown rows
            j += step
        spacing = abs(float(f.row_y(min(max(j, 0), f.rows - 1), x_end)) - float(f.row_y(i, x_end))) or cfg.row_spacing
        poses = {k: tuple(v) for k, v in sw["poses"].items()}
        e = switch_transition_errors(poses, direction, (x_end, float(f.row_y(i, x_end))), side, spacing, robot_length, c_distance)
        if sw.get("finish"):
            ok = sw["outcome"] == "ok"
            outcomes.append({"row": i, "kind": "exit", "ok": ok, "cause": None if ok else sw["outcome"]})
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
    return errors, outcomes


def evaluate_track(log: dict, switches: list[dict], f, robot_length: float, c_distance: float) -> CornerEvaluation:
    """Coverage, in-row accuracy and switching figures of one run against the field's truth."""
    traj = np.stack([log["x"], log["y"]], axis=1) if log["x"] else np.zeros((0, 2))
    per_row, xte_all, head_all, rows_detail = _in_row_errors(f, traj)
    errors, outcomes = _switch_outcomes(f, log, switches, robot_length, c_distance)
    return CornerEvaluation(
        coverage=coverage_summary(per_row, f.sown_rows),
        rows=rows_detail,
        xte=np.concatenate(xte_all) if xte_all else np.zeros(0),
        heading=np.concatenate(head_all) if head_all else np.zeros(0),
        switch_errors=errors,
        switch_outcomes=outcomes,
    )


def evaluate_corner(record: CornerRecord, f) -> CornerEvaluation:
    return evaluate_track(record.log, record.switches, f, record.robot_length, record.c_distance)


def _failures(records: list[CornerRecord], evals: list[CornerEvaluation]) -> list[dict]:
    failures = [
        {"corner": r.corner, "row": o["row"] + 1, "cause": o["cause"]}
        for r, e in zip(records, evals)
        for o in e.switch_outcomes
        if not o["ok"]
    ]
    for r in records:
        if r.outcome != "done" and not any(f["corner"] == r.corner and f["cause"] == r.cause for f in failures):
            failures.append({"corner": r.corner, "row": None, "cause": r.cause})
    return failures


def summarise(cfg, opts, records: list[CornerRecord], evals: list[CornerEvaluation], wall: float) -> dict:
    """The trial's figures over all corners (the keys of ``rownav trial --json``)."""
    rows_total = sum(e.coverage["rows_total"] for e in evals)
    traversed = sum(e.coverage["rows_traversed"] for e in evals)
    overlap_rows = sum(len(e.coverage["overlapped_rows"]) for e in evals)
    extra = sum(e.coverage["overlap_pct"] * e.coverage["rows_total"] / 100 for e in evals)
    outcomes = [o for e in evals for o in e.switch_outcomes if o["kind"] == "switch"]
    ok = sum(1 for o in outcomes if o["ok"])
    xte = np.concatenate([e.xte for e in evals]) if evals else np.zeros(0)
    head = np.concatenate([e.heading for e in evals]) if evals else np.zeros(0)
    table = transition_table([e2 for e in evals for e2 in e.switch_errors])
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
        "crop_damage": sum(r.crop_damage for r in records),
        "interventions": sum(r.interventions for r in records),
        "sim_seconds": sum(r.sim_seconds for r in records),
        "wall_seconds": wall,
        "outcomes": {r.corner: {"outcome": r.outcome, "cause": r.cause} for r in records},
        "warnings": {r.corner: r.warnings for r in records if r.warnings},
        "alerts": _alert_counts(records),
        "takeovers": sum(r.takeovers for r in records),
        "damage_unalerted": sum(r.damage_unalerted for r in records),
        "transitions": table,
        "failures": _failures(records, evals),
        "recordings": [r.rrd for r in records if r.rrd],
        "paper": PAPER,
        "options": _options(opts),
    }


def _options(opts) -> dict:
    """The trial's options as JSON (the resumed trial left out: its figures are in ``combined``)."""
    out = {}
    for k, v in asdict(opts).items():
        if k != "resumes":
            out[k] = list(v) if isinstance(v, tuple) else (str(v) if isinstance(v, Path) else v)
    return out


def _alert_counts(records: list[CornerRecord]) -> dict[str, dict[str, int]]:
    """Alerts of every corner by kind and severity (an escalation counts at each severity it reached)."""
    out: dict[str, dict[str, int]] = {}
    for r in records:
        for kind, by in r.alert_counts().items():
            for sev, n in by.items():
                out.setdefault(kind, {})[sev] = out.get(kind, {}).get(sev, 0) + n
    return out


def json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not serialisable: {type(o)}")
