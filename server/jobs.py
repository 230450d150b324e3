"""A start's job on the supervisor's side: the body of ``POST /api/start`` with the saved field's
job for the keys it does not give, checked against the robot (its speed limit) before anything
starts; an accepted start's job is remembered for its field."""

from __future__ import annotations

from pydantic import ValidationError

from navigator.core.job import FieldJob, speed_problem
from server.fields import FieldStore


class JobError(ValueError):
    """A bad value: the key it is about and why (a 422 names them)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}")
        self.key, self.message = key, message

    def detail(self) -> list[dict]:
        return [{"loc": ["body", self.key], "msg": self.message, "type": "value_error"}]


def _checked(job: FieldJob, over: dict, what: str) -> FieldJob:
    """``job`` with ``over`` for the keys it does not give, validated again (a bad pair is a JobError)."""
    try:
        return job.over(over)
    except ValidationError as exc:
        e = exc.errors()[0]
        key = str(e["loc"][0]) if e.get("loc") else "field"
        raise JobError(key, f"{e['msg'].removeprefix('Value error, ')} ({what})") from None


def resolve_job(body: FieldJob | None, fields: FieldStore, robot: dict | None, defaults: dict | None = None) -> FieldJob | None:
    """The job a start runs: None for no body or an empty one (a start as without a job). The
    saved field fills the keys not given; with the serve command's ``defaults`` it must agree."""
    if body is None or not body.given():
        return None
    job = body
    if body.field is not None:
        saved = fields.get(body.field)
        if saved is not None:
            job = _checked(body, saved.job(), f"with the saved field {body.field!r}")
    if defaults:
        _checked(job, defaults, "with the serve command's options")
    if robot is not None and (p := speed_problem(job, float(robot.get("max_linear", 1e9)))) is not None:
        raise JobError("speed", p.split(": ", 1)[1])
    return job
