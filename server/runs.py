"""Runs and their recordings under the data folder: one folder per run with ``run.json``
(what the dashboard lists) and ``run.rrd``. Nothing outside the data folder is reachable."""

from __future__ import annotations

import json
import logging
import re
import time
from pathlib import Path

from navigator.core.job import RUN_ID_PATTERN
from server.ledger import resume_at

log = logging.getLogger("rownav.runs")

RUN_LISTS = ("events", "interventions", "warnings", "alerts")  # what a run's summary lists, left out of the runs list

RUN_ID = re.compile(RUN_ID_PATTERN)


def recording_url(run_id: str) -> str:
    return f"/api/recordings/{run_id}"


class RunStore:
    def __init__(self, root: Path) -> None:
        self.root = Path(root).resolve()
        self.root.mkdir(parents=True, exist_ok=True)

    def new_id(self) -> str:
        base = time.strftime("%Y%m%d-%H%M%S")
        rid, n = base, 1
        while (self.root / rid).exists():
            n += 1
            rid = f"{base}-{n}"
        return rid

    def folder(self, run_id: str) -> Path | None:
        """The run's folder, or None for an id that is malformed or not inside the data folder."""
        if not RUN_ID.match(run_id or ""):
            return None
        p = (self.root / run_id).resolve()
        if p.parent != self.root:
            return None
        return p

    def write_meta(self, run_id: str, meta: dict) -> None:
        folder = self.folder(run_id)
        if folder is None:
            raise ValueError(f"bad run id {run_id!r}")
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / "run.json.tmp"
        tmp.write_text(json.dumps(meta, indent=1))
        tmp.replace(folder / "run.json")

    def write_review(self, run_id: str, review: dict) -> None:
        """What the review page draws beyond run.json (track, plotted errors, field): kept apart so
        that listing the runs reads only their summaries."""
        folder = self.folder(run_id)
        if folder is None:
            raise ValueError(f"bad run id {run_id!r}")
        tmp = folder / "review.json.tmp"
        tmp.write_text(json.dumps(review, separators=(",", ":")))
        tmp.replace(folder / "review.json")

    def run(self, run_id: str) -> dict | None:
        """One run as the review page reads it: its summary and, where it was written, its review
        data; a run from before either existed still opens with what it has."""
        folder = self.folder(run_id)
        if folder is None or not (folder / "run.json").is_file():
            return None
        m = self.read_meta(folder / "run.json")
        if m is None:
            return None
        rrd = folder / "run.rrd"
        m["id"] = run_id
        m["rrd"] = recording_url(run_id) if rrd.is_file() else None
        m["rrd_bytes"] = rrd.stat().st_size if rrd.is_file() else 0
        m.setdefault("events", [])
        m.setdefault("interventions", [])
        m.setdefault("warnings", [])
        m["resume_at"] = resume_at(m)
        review = folder / "review.json"
        m["review"] = self.read_meta(review) if review.is_file() else None
        return m

    def delete(self, run_id: str) -> bool:
        """Remove a run's folder (its summary, review and recording); False if there is none."""
        import shutil

        folder = self.folder(run_id)
        if folder is None or not folder.is_dir():
            return False
        shutil.rmtree(folder)
        return True

    def recording(self, run_id: str) -> Path | None:
        folder = self.folder(run_id)
        if folder is None:
            return None
        p = folder / "run.rrd"
        return p if p.is_file() else None

    def read_meta(self, path: Path) -> dict | None:
        """One run.json, or None (logged) when it is not a UTF-8 JSON object: one bad entry
        never breaks the list or the start."""
        try:
            m = json.loads(path.read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
            log.warning("skipping %s: %s", path, exc)
            return None
        if not isinstance(m, dict):
            log.warning("skipping %s: not a JSON object", path)
            return None
        return m

    def mark_interrupted(self) -> int:
        """Runs left "running" by a supervisor that stopped without finishing them: their
        outcome says so and their recording is re-finalised. So is the recording of a run that
        ended but was cut off before its footer was written (no ``recording_final``)."""
        n = 0
        for meta in self.root.glob("*/run.json"):
            m = self.read_meta(meta)
            if m is None:
                continue
            if m.get("outcome") == "running":
                self.end_crashed(meta.parent.name, "interrupted", "the supervisor stopped during the run")
                n += 1
            elif "recording_final" not in m and "recording_repaired" not in m and (meta.parent / "run.rrd").is_file():
                m["recording_repaired"] = repair_recording(meta.parent / "run.rrd")
                self.write_meta(meta.parent.name, m)
        return n

    def end_crashed(self, run_id: str, outcome: str, cause: str) -> dict | None:
        """A run whose navigator died under it: its outcome and cause written now, and its
        recording (cut off without rerun's footer) re-finalised so that it opens and verifies."""
        folder = self.folder(run_id)
        if folder is None or not (folder / "run.json").is_file():
            return None
        m = self.read_meta(folder / "run.json") or {"id": run_id}
        if m.get("outcome") not in (None, "running"):
            return m  # the navigator finished it after all
        m.update(outcome=outcome, cause=cause)
        rrd = folder / "run.rrd"
        if rrd.is_file():
            m["recording_repaired"] = repair_recording(rrd)
        self.write_meta(run_id, m)
        return m

    def list(self) -> list[dict]:
        out = []
        for meta in sorted(self.root.glob("*/run.json"), reverse=True):
            m = self.read_meta(meta)
            if m is None or not RUN_ID.match(meta.parent.name):
                continue
            rrd = meta.parent / "run.rrd"
            m["id"] = meta.parent.name
            m["rrd"] = recording_url(m["id"]) if rrd.is_file() else None  # an API URL, never a server path
            m["rrd_bytes"] = rrd.stat().st_size if rrd.is_file() else 0
            for k in RUN_LISTS:  # the list stays light: the review page has them
                if k in m:
                    m[f"{k}_n"] = len(m.pop(k) or [])
            m["resume_at"] = resume_at(m)
            out.append(m)
        return out


def repair_recording(rrd: Path, timeout: float = 120.0) -> bool:
    """Re-write a recording whose writer was killed (no footer, perhaps a cut-off last chunk),
    keeping what it holds; the original is replaced only by a copy that verifies."""
    from navigator.presentation.record import finalise_recording

    return finalise_recording(rrd, timeout=timeout, continue_on_error=True)
