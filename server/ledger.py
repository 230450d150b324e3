"""A run's place in its field's history (kept by the navigator process with the run): the job it
ran, the stopped run it resumes (both linked: ``resumes`` and ``resumed_by``), the field's
progress at its end, what it learned of the field for the saved field, and the coverage of the
field by the runs together."""

from __future__ import annotations

import contextlib

from navigator.evaluate.metrics import combined_coverage
from server.fields import FieldStore

RESUMABLE = ("stopped", "interrupted", "fault", "estop")  # run ends that leave a field undone


def resume_at(meta: dict) -> int | None:
    """The row a stopped field run would resume at (the one after its last done), or None: done,
    under way, no progress (a replay), or no first turn to count rows from."""
    p = meta.get("progress")
    if meta.get("outcome") not in RESUMABLE or not isinstance(p, dict):
        return None
    done, total = p.get("rows_done"), p.get("rows_total")
    if not isinstance(done, int) or meta.get("first_turn") is None or (isinstance(total, int) and done >= total):
        return None
    return done + 1


class FieldLedger:
    def __init__(self, store, run_id: str, job) -> None:
        self.store, self.id, self.job = store, run_id, job

    @property
    def resumes(self) -> str | None:
        return self.job.resumes if self.job is not None else None

    def meta(self) -> dict:
        """What run.json says of the job (nothing without one)."""
        if self.job is None:
            return {}
        return {"job": self.job.model_dump(mode="json", exclude_none=True), "resumes": self.resumes}

    def link_resumed(self) -> None:
        """The run resumed learns which run goes on from it."""
        if self.resumes is None:
            return
        folder = self.store.folder(self.resumes)
        if folder is None or not (folder / "run.json").is_file():
            return
        prev = self.store.read_meta(folder / "run.json")
        if prev is not None:
            self.store.write_meta(self.resumes, {**prev, "resumed_by": self.id})

    def links(self) -> dict:
        """The run that resumed this one meanwhile (written into run.json by that run's start)."""
        folder = self.store.folder(self.id)
        now = self.store.read_meta(folder / "run.json") if folder is not None and (folder / "run.json").is_file() else None
        return {"resumed_by": now["resumed_by"]} if now and now.get("resumed_by") else {}

    def progress(self, state) -> dict:
        """The field's progress now, for run.json (and what the run learned, at its end)."""
        p = state.progress
        if p is None:
            return {}
        out: dict = {"progress": p.model_dump(mode="json")}
        if p.first_turn is not None:
            out["first_turn"] = p.first_turn
        learned = {"row_length": p.row_length_m, "row_spacing": p.row_spacing_m, "headland": p.headland_m}
        out["learned"] = {k: v for k, v in learned.items() if v is not None}
        return out

    def learn(self, meta: dict) -> None:
        """The saved field keeps what its first pass measured."""
        if self.job is None or self.job.field is None or not meta.get("learned"):
            return
        with contextlib.suppress(OSError, ValueError):
            FieldStore(self.store.root).learn(self.job.field, meta["learned"])

    def combined(self, figures: dict) -> dict:
        """The coverage of the field by this run and the runs it resumes (a row is covered when any
        of them traversed it)."""
        if self.resumes is None or "skipped_rows" not in figures:
            return {}
        folder = self.store.folder(self.resumes)
        prev = self.store.read_meta(folder / "run.json") if folder is not None and (folder / "run.json").is_file() else None
        if prev is None:
            return {}
        before = prev.get("combined") or prev
        if "skipped_rows" not in before:
            return {}
        cov = combined_coverage(figures["rows_total"], [figures["skipped_rows"], before["skipped_rows"]])
        runs = [*(before.get("runs") or [self.resumes]), self.id]
        return {"combined": {**cov, "coverage_pct": round(cov["coverage_pct"], 1), "runs": runs}}
