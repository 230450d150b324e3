"""Saved fields under ``DATA/fields/``: a field's job (rows, first turn, speed), remembered at
each start for that field, and what the robot learned on its first pass (row length, row
spacing, headland). One JSON file a field, written atomically; a bad file is skipped, logged."""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path
from typing import Literal

from pydantic import ConfigDict, Field, ValidationError

from navigator.core.job import FieldJob, LearnedField, NumbersModel, check_field_name

log = logging.getLogger("rownav.fields")

JOB_KEYS = ("rows", "first_turn", "speed")  # what a field keeps of a job (a start row and a resumed run are the run's)


class FieldBody(NumbersModel):
    """``PUT /api/fields/{name}``: the field's job."""

    model_config = ConfigDict(extra="forbid")

    rows: int | None = Field(None, ge=1, le=10000, description="rows in the field")
    first_turn: Literal["auto", "left", "right"] | None = Field(None, description="the turn at the end of row 1 (auto: O_F)")
    speed: float | None = Field(None, gt=0, le=10, description="m/s in the rows")
    learned: LearnedField | None = Field(None, description="what a first pass measured (kept when not given)")


class SavedField(FieldBody):
    name: str
    updated: str | None = Field(None, description="when it was last saved (local time)")

    def job(self) -> dict:
        """The job keys it fills at a start, with what was learned."""
        out = {k: getattr(self, k) for k in JOB_KEYS if getattr(self, k) is not None}
        if self.learned is not None:
            out["learned"] = self.learned
        return out


class FieldStore:
    def __init__(self, data: Path) -> None:
        self.root = Path(data) / "fields"

    def path(self, name: str) -> Path:
        return self.root / f"{check_field_name(name)}.json"

    def get(self, name: str) -> SavedField | None:
        try:
            p = self.path(name)
        except ValueError:
            return None
        if not p.is_file():
            return None
        try:
            return SavedField.model_validate_json(p.read_bytes())
        except (OSError, ValidationError) as exc:
            log.warning("skipping %s: %s", p, exc)
            return None

    def list(self) -> list[SavedField]:
        out = []
        for p in sorted(self.root.glob("*.json")) if self.root.is_dir() else []:
            f = self.get(p.stem)
            if f is not None:
                out.append(f)
        return out

    def put(self, name: str, body: FieldBody) -> SavedField:
        """Save the field's job; what was learned stays unless the body gives it."""
        old = self.get(name)
        learned = body.learned if body.learned is not None else (old.learned if old is not None else None)
        now = time.strftime("%Y-%m-%dT%H:%M:%S")
        saved = SavedField(name=name, **{**body.model_dump(exclude={"learned"}), "learned": learned}, updated=now)
        self._write(saved)
        return saved

    def remember(self, job: FieldJob) -> SavedField | None:
        """A start's job for its field: the field keeps the keys the start gave (the last job per field)."""
        if job.field is None:
            return None
        old = self.get(job.field)
        keep = old.model_dump(include=set(JOB_KEYS)) if old is not None else {}
        keep.update({k: v for k, v in job.given().items() if k in JOB_KEYS})
        return self.put(job.field, FieldBody(**keep))

    def learn(self, name: str, learned: dict) -> None:
        """What a run measured, kept where the field knew nothing yet (the first pass's)."""
        old = self.get(name)
        if old is None:
            return
        have = old.learned.model_dump() if old.learned is not None else {}
        merged = {k: have.get(k) if have.get(k) is not None else learned.get(k) for k in LearnedField.model_fields}
        if merged != have:
            body = FieldBody(**old.model_dump(include=set(JOB_KEYS)), learned=LearnedField(**merged))
            self.put(name, body)

    def delete(self, name: str) -> bool:
        try:
            p = self.path(name)
        except ValueError:
            return False
        if not p.is_file():
            return False
        p.unlink()
        return True

    def _write(self, saved: SavedField) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        p = self.path(saved.name)
        tmp = p.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(saved.model_dump(mode="json"), indent=1))
        tmp.replace(p)
