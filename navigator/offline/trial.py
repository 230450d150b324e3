"""``rownav trial``: the paper's field experiment (Experiment 3) in the simulator.

The robot starts at each corner of the field in turn (S1: first row, start end; S2: last
row, start end; S3: last row, far end; S4: first row, far end), facing into the row, and
the field automation runs in lock-step with the simulated clock until it reports the field
complete or fails. Corners run in parallel processes. Per corner: a rerun recording; for the
trial: ``trial.json``, a plot of every trajectory over the field, and the paper's figures
(scored by ``navigator.evaluate``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from navigator.core.events import OperatorWarning
from navigator.core.messages import SWITCH_POSITIONS, Behaviour, Mode, NavigatorState, RowSwitchState, Start, Stop
from navigator.evaluate.trial import CornerRecord, evaluate_corner, json_default, new_track_log, summarise
from navigator.offline.operator import damage_unalerted
from navigator.robot.sim.world import CORNERS, corner_start
from navigator.runtime.session import sim_session

__all__ = ["CORNERS", "TrialError", "TrialOptions", "TrialResult", "check_fit", "corner_start", "run_corner", "run_trial"]

POSITIONS = tuple(s.value for s in SWITCH_POSITIONS)  # A..G: leaving state X means position X reached
A = RowSwitchState.A_EOR_DETECTED.value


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
    start_row: int = 1  # the row the robot starts at (from the corner): rows are counted from it
    stop_after: int | None = None  # an operator's stop once this many rows are done (rain, a battery): the run is resumable
    resumes: dict | None = None  # the trial.json this one resumes: the summary gives their combined coverage
    record: bool = True
    image_every: int = 3
    jobs: int | None = None
    max_sim_time: float | None = None
    look: str = "stylised"  # the renderer's look: stylised, or real (photo-textured)
    disturb: tuple[str, ...] = ()  # --disturb specs (navigator.robot.sim.disturb)
    operator: str | None = None  # "auto": a simulated operator answers the takeover requests
    alerts_act: bool = True  # False: alerts recorded, the robot left alone (a benchmark of the monitor)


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


class CornerWatch:
    """Watches a corner's states: the true track, and each switch with the pose at which the
    robot reached each of the paper's positions (leaving state X means position X reached)."""

    def __init__(self, corner: str, rows: int, held_ends: bool = True) -> None:
        self.corner, self.rows = corner, rows
        self.held_ends = held_ends  # a takeover request with nobody to answer it ends the corner
        self.log = new_track_log("ex", "ey", "eyaw")
        self.switches: list[dict] = []
        self._current: dict | None = None
        self._prev_fsm: str | None = None
        self._prev_behaviour = Behaviour.ROW_FOLLOWING
        self._rows_done = 0
        self._wall0 = time.perf_counter()

    def __call__(self, s: NavigatorState) -> bool:
        pt = s.pose_true
        for k, v in (("t", s.t), ("x", pt.x), ("y", pt.y), ("yaw", pt.yaw), ("ex", s.pose.x), ("ey", s.pose.y), ("eyaw", s.pose.yaw)):
            self.log[k].append(float(v))
        self.log["behaviour"].append(s.behaviour.value)
        self.log["fsm"].append(s.fsm_state or "")
        self.log["row"].append(s.row_index)
        self._watch_switch(s, (pt.x, pt.y, pt.yaw))
        if s.rows_done > self._rows_done:
            self._rows_done = s.rows_done
            wall = time.perf_counter() - self._wall0
            print(f"{self.corner}: row {s.rows_done}/{self.rows} done at {s.t:.0f} s sim, {wall:.0f} s wall", file=sys.stderr, flush=True)
        self._prev_fsm, self._prev_behaviour = s.fsm_state, s.behaviour
        held = self.held_ends and s.mode is Mode.PAUSED and any(a.severity.value == "takeover_request" for a in s.alerts)
        return s.mode in (Mode.DONE, Mode.FAULT, Mode.IDLE, Mode.ESTOP) or held

    def _watch_switch(self, s: NavigatorState, pose: tuple[float, float, float]) -> None:
        switching, prev = Behaviour.ROW_SWITCHING, self._prev_fsm
        if s.behaviour is switching and self._prev_behaviour is not switching:
            step = len(self.log["t"]) - 1
            self._current = {"row_index": s.row_index, "side": s.direction, "t_A": s.t, "poses": {A: pose}, "step_A": step}
        cur = self._current
        if cur is None:
            return
        if s.fsm_state != prev and prev is not None and prev in POSITIONS and prev != A:
            cur["poses"][prev] = pose
        if s.behaviour is not switching:
            if prev and prev in POSITIONS and prev not in cur["poses"]:
                cur["poses"][prev] = pose
            cur["outcome"] = "ok" if s.mode in (Mode.AUTO, Mode.DONE) else (s.cause or s.mode.value)
            cur["step_end"] = len(self.log["t"]) - 1
            cur["finish"] = s.mode is Mode.DONE
            self.switches.append(cur)
            self._current = None


def run_corner(opts: TrialOptions, corner: str) -> CornerRecord:
    """One corner's run, lock-step on the simulated clock."""
    import cv2

    cv2.setNumThreads(1)
    rrd = Path(opts.out) / f"{corner}.rrd" if opts.record and opts.out is not None else None

    def recorder(f):
        from navigator.presentation.record import RerunRecorder

        return RerunRecorder(rrd, recording_id=f"trial-{f.config.name}-{opts.seed}-{corner}", image_every=opts.image_every, field=f)

    session = sim_session(opts.field, opts.seed, corner, opts.camera, opts.fps, opts.direction, opts.rows,
                          recorder=recorder if rrd else None, look=opts.look, start_row=opts.start_row)  # fmt: skip
    nav, world, cfg = session.navigator, session.world, session.field.config
    if not opts.alerts_act:
        nav.watch.act = False
    if opts.disturb:
        from navigator.robot.sim.disturb import parse_disturbances, with_disturbances

        with_disturbances(nav.robot, world, parse_disturbances(list(opts.disturb)))
    operator = None
    if opts.operator == "auto":
        from navigator.offline.operator import SimOperator

        operator = SimOperator(nav, world)
    watch = CornerWatch(corner, len(cfg.sown()), held_ends=operator is None)
    max_t = opts.max_sim_time or cfg.rows * (cfg.row_length / 0.3 * 2.0 + 60.0) + 60.0
    wall0 = time.perf_counter()
    nav.submit(Start(source="trial"))

    def until(state) -> bool:
        if operator is not None:
            operator(state)
        if opts.stop_after is not None and state.rows_done >= opts.stop_after and state.mode is Mode.AUTO:
            nav.submit(Stop(source="trial (--stop-after)"))
        return watch(state)

    final = nav.run_lockstep(max_t, until)
    wall = time.perf_counter() - wall0
    if nav.recorder is not None:
        nav.recorder.close()
    ended = final.mode in (Mode.DONE, Mode.FAULT)
    held = final.mode is Mode.PAUSED and any(a.severity.value == "takeover_request" for a in final.alerts)
    stopped = final.mode is Mode.IDLE and opts.stop_after is not None
    outcome = final.mode.value if ended else ("held" if held else "stopped" if stopped else "timeout")
    cause = final.cause if ended or held or stopped else f"not finished after {max_t:.0f} s of robot time"
    nav.watch.board.end(final.t)
    print(f"{corner}: {outcome} ({cause}) after {final.t:.0f} s sim, {wall:.0f} s wall", file=sys.stderr, flush=True)
    switch_cfg = session.config.navigation.switch
    return CornerRecord(
        corner=corner,
        outcome=outcome,
        cause=cause,
        sim_seconds=float(final.t),
        wall_seconds=wall,
        crop_damage=len(world.damaged),
        damaged_plants=[{"row": int(i), "x": round(float(world.field.plant_x[i, j]), 3)} for i, j in sorted(world.damaged)],
        interventions=operator.interventions if operator is not None else 0,
        rrd=str(rrd) if rrd else None,
        rrd_bytes=rrd.stat().st_size if rrd and rrd.exists() else None,
        log=watch.log,
        switches=watch.switches,
        robot_length=world.robot.config.length,
        c_distance=switch_cfg.robot_length + switch_cfg.clearance,
        events=[e.text for _, e in nav.events],
        event_times=[float(t) for t, _ in nav.events],
        warnings=[e.text for _, e in nav.events if isinstance(e, OperatorWarning)],
        alerts=[r.as_json() for r in nav.watch.board.records],
        takeovers=operator.takeovers if operator is not None else 0,
        answers=operator.answers if operator is not None else {},
        last_row_by=final.progress.last_row_by if final.progress is not None else None,
        first_turn_by=final.progress.first_turn_by if final.progress is not None else None,
        damage_unalerted=damage_unalerted(world.damage_times, nav.watch.board.records, manual=operator.manual if operator else None),
    )


@dataclass
class TrialResult:
    summary: dict
    records: list[CornerRecord] = field(default_factory=list)


def _run_corners(opts: TrialOptions) -> list[CornerRecord]:
    jobs = opts.jobs or min(len(opts.corners), os.cpu_count() or 1)
    if jobs <= 1 or len(opts.corners) == 1:
        return [run_corner(opts, c) for c in opts.corners]
    import multiprocessing as mp

    with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as ex:
        return list(ex.map(run_corner, [opts] * len(opts.corners), opts.corners))


def combined_with(earlier: dict, corners_detail: list[dict]) -> dict:
    """Per corner and over all, the coverage of an earlier trial and this one (which resumes it)."""
    from navigator.evaluate.metrics import combined_coverage

    before = {c["corner"]: c["coverage"] for c in earlier.get("corners_detail", []) if isinstance(c, dict) and "coverage" in c}
    per, total, done = {}, 0, 0
    for c in corners_detail:
        cov = c["coverage"]
        runs = [cov["skipped_rows"]] + ([before[c["corner"]]["skipped_rows"]] if c["corner"] in before else [])
        per[c["corner"]] = combined_coverage(cov["rows_total"], runs)
        total, done = total + cov["rows_total"], done + per[c["corner"]]["rows_traversed"]
    return {"coverage_pct": 100.0 * done / total if total else 0.0, "rows_traversed": done, "rows_total": total, "corners": per}


def run_trial(opts: TrialOptions) -> TrialResult:
    from navigator.evaluate.plot import plot_trial
    from navigator.robot.sim.field import generate_field, load_field_config

    cfg = load_field_config(opts.field)
    check_fit(cfg)
    wall0 = time.perf_counter()
    if opts.out is not None:
        Path(opts.out).mkdir(parents=True, exist_ok=True)
    records = _run_corners(opts)
    wall = time.perf_counter() - wall0
    f = generate_field(cfg, opts.seed)
    evals = [evaluate_corner(r, f) for r in records]
    summary = summarise(cfg, opts, records, evals, wall)
    if opts.out is not None:
        out = Path(opts.out)
        title = f"rownav trial: {cfg.name}, seed {opts.seed}, {summary['coverage_pct']:.1f} % coverage"
        plot_trial(f, records, out / "trajectories.png", title)
        summary["plot"] = str(out / "trajectories.png")
        full = dict(summary)
        full["corners_detail"] = [
            r.as_json() | {"rows": e.rows, "switch_outcomes": e.switch_outcomes, "coverage": e.coverage} for r, e in zip(records, evals)
        ]
        if opts.resumes is not None:
            summary["combined"] = full["combined"] = combined_with(opts.resumes, full["corners_detail"])
        (out / "trial.json").write_text(json.dumps(full, indent=1, default=json_default) + "\n")
    return TrialResult(summary, records)
