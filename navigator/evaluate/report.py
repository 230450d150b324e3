"""Benchmark reports: one JSON object, printed and optionally saved, stamped with date and machine."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path


def new_report(**fields) -> dict:
    return {"date": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()}, {os.cpu_count()} cores", **fields}


def emit_report(report: dict, path: str | Path | None) -> int:
    text = json.dumps(report, indent=1)
    print(text)
    if path:
        Path(path).write_text(text + "\n")
    return 0
