"""Runs and their recordings under the data folder: one folder per run with ``run.json``
(what the dashboard lists) and ``run.rrd``. Nothing outside the data folder is reachable."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

RUN_ID = re.compile(r"^[0-9A-Za-z][0-9A-Za-z_-]{0,63}$")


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

    def recording(self, run_id: str) -> Path | None:
        folder = self.folder(run_id)
        if folder is None:
            return None
        p = folder / "run.rrd"
        return p if p.is_file() else None

    def mark_interrupted(self) -> int:
        """Runs left "running" by a supervisor that stopped without finishing them."""
        n = 0
        for meta in self.root.glob("*/run.json"):
            try:
                m = json.loads(meta.read_text())
            except (OSError, json.JSONDecodeError):
                continue
            if m.get("outcome") == "running":
                m["outcome"], m["cause"] = "interrupted", "the supervisor stopped during the run"
                self.write_meta(meta.parent.name, m)
                n += 1
        return n

    def list(self) -> list[dict]:
        out = []
        for meta in sorted(self.root.glob("*/run.json"), reverse=True):
            try:
                m = json.loads(meta.read_text())
            except (OSError, json.JSONDecodeError):
                continue
            rrd = meta.parent / "run.rrd"
            m["id"] = meta.parent.name
            m["rrd_bytes"] = rrd.stat().st_size if rrd.is_file() else 0
            out.append(m)
        return out
