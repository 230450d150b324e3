"""A start's job on the navigator: what it may ask of the robot (its speed within the robot's
limits), and the field automation's configuration with the job's keys over the defaults."""

from __future__ import annotations

from dataclasses import replace

from navigator.behaviour.field import FieldNavigationConfig
from navigator.core.job import FieldJob, speed_problem


def job_problem(job: FieldJob | None, max_linear: float, base: FieldNavigationConfig) -> str | None:
    """Why this job cannot start on this robot, or None."""
    if (p := speed_problem(job or FieldJob(), max_linear, base.follow.speed)) is not None:
        return p
    if job is None:
        return None
    turn = job.first_turn or base.initial_turn
    if job.first_row > 1 and turn == "auto":
        return "first_turn: starting at a row inside the field needs the first turn (left or right)"
    rows = job.rows if job.rows is not None else base.rows
    if rows is not None and job.first_row > rows:
        return f"start_row: row {job.first_row} is beyond the field's {rows} rows"
    return None


def automation_config(base: FieldNavigationConfig, job: FieldJob | None, robot_length: float) -> FieldNavigationConfig:
    """The field automation's configuration for a start: the robot's length in the switch, and the
    job's rows, first turn, start row and in-row speed where it gives them."""
    cfg = base
    if abs(cfg.switch.robot_length - robot_length) > 1e-9:
        cfg = replace(cfg, switch=replace(cfg.switch, robot_length=robot_length))
    if job is None:
        return cfg
    changes: dict = {}
    if job.rows is not None:
        changes["rows"] = job.rows
    if job.first_turn is not None:
        changes["initial_turn"] = job.first_turn
    if job.start_row is not None:
        changes["start_row"] = job.start_row
    if job.speed is not None:
        changes["follow"] = replace(cfg.follow, speed=job.speed)
        changes["doubt_speed"] = min(cfg.doubt_speed, job.speed)  # never faster where in doubt than in the row
    return replace(cfg, **changes)
