"""A field job: what the operator tells the robot about the field at a start. Every key is
optional; a job with none behaves as a start without one (the last row and the first turn
from O_F, the in-row speed of the configuration)."""

from __future__ import annotations

import re
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

FIELD_NAME_PATTERN = r"^[0-9A-Za-z]([0-9A-Za-z _.-]{0,61}[0-9A-Za-z_.-])?$"
FIELD_NAME = re.compile(FIELD_NAME_PATTERN.removesuffix("$") + r"\Z")
FIELD_NAME_RULE = "1-63 letters, digits, spaces, '_', '-' or '.', beginning with a letter or digit and not ending in a space"
RUN_ID_PATTERN = r"^[0-9A-Za-z][0-9A-Za-z_-]{0,63}$"


def check_field_name(name: str) -> str:
    if not FIELD_NAME.match(name):
        raise ValueError(f"a field's name is {FIELD_NAME_RULE}")
    return name


class NumbersModel(BaseModel):
    """A body whose numbers are numbers: JSON's true and false are refused where a number is asked
    (pydantic would read them as 1 and 0)."""

    @field_validator("*", mode="before")
    @classmethod
    def _not_a_boolean(cls, value, info: ValidationInfo):
        if isinstance(value, bool) and cls.model_fields[info.field_name].annotation not in (bool, bool | None):
            raise ValueError("a number or text is asked here, not true or false")
        return value


class LearnedField(NumbersModel):
    """What the robot measured of a field on its first pass (saved with the field)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    row_length: float | None = Field(None, gt=0, le=10000, description="m, a row's length")
    row_spacing: float | None = Field(None, gt=0, le=100, description="m between rows")
    headland: float | None = Field(None, ge=0, le=1000, description="m beyond the rows' ends the turns used")


class FieldJob(NumbersModel):
    """The body of ``POST /api/start``: a bad value names its key (a 422), and nothing starts."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    field: str | None = Field(
        None,
        json_schema_extra={"pattern": FIELD_NAME_PATTERN},
        description="the saved field this job is for (its job fills the keys not given)",
    )
    rows: int | None = Field(None, ge=1, le=10000, description="rows in the field: the field ends after the row count (O_F checks)")
    first_turn: Literal["auto", "left", "right"] | None = Field(
        None, description="the turn at the end of row 1 (auto: O_F finds it in the first row, at the field's edge)"
    )
    start_row: int | None = Field(None, ge=1, le=10000, description="the row the robot stands at: rows are counted from it")
    speed: float | None = Field(None, gt=0, le=10, description="m/s in the rows (at most the robot's limit)")
    resumes: str | None = Field(None, pattern=RUN_ID_PATTERN, description="the stopped run this one goes on from (links the two)")
    learned: LearnedField | None = Field(None, description="what a first pass measured (filled from the saved field)")

    @field_validator("field")
    @classmethod
    def _name(cls, name: str | None) -> str | None:
        return None if name is None else check_field_name(name)

    @field_validator("start_row")
    @classmethod
    def _start_inside(cls, row: int | None, info: ValidationInfo) -> int | None:
        rows = info.data.get("rows")
        if row is not None and rows is not None and row > rows:
            raise ValueError(f"row {row} is beyond the field's {rows} rows")
        if (row or 1) > 1 and (info.data.get("first_turn") or "auto") == "auto":
            raise ValueError("a start inside the field needs first_turn (left or right): O_F finds the first turn only at the field's edge")
        return row

    def given(self) -> dict:
        """The keys set (a saved field's job fills the others)."""
        return self.model_dump(exclude_none=True)

    def over(self, defaults: dict) -> FieldJob:
        """This job with ``defaults`` (a saved field, the serve command's) for the keys not given."""
        keep = {k: v for k, v in defaults.items() if k in FieldJob.model_fields and v is not None}
        return FieldJob(**{**keep, **self.given()})

    @property
    def first_row(self) -> int:
        return self.start_row or 1

    def turn_at(self, row: int) -> str | None:
        """The turn at the end of ``row`` (1-based): rows alternate from the first turn."""
        if self.first_turn in (None, "auto"):
            return None
        other = {"left": "right", "right": "left"}[self.first_turn]
        return self.first_turn if row % 2 == 1 else other


def speed_problem(job: FieldJob, max_linear: float, default: float | None = None) -> str | None:
    """Why the job's speed (or, without one, the default it runs at) is beyond the robot's limit, or None."""
    speed = job.speed if job.speed is not None else default
    if speed is not None and speed > max_linear + 1e-9:
        return f"speed: {speed:g} m/s is above the robot's limit of {max_linear:g} m/s"
    return None
