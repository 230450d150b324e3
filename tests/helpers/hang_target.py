"""A navigator process that says hello, sends a few states, then hangs (for the watchdog test)."""

from __future__ import annotations

import time


def hang_main(conn, cfg) -> None:
    from navigator.robot.sim.field import load_field_config

    conn.send({"kind": "hello", "pid": 0, "field": load_field_config(cfg.field).model_dump(), "seed": cfg.seed, "camera": [320, 240]})
    time.sleep(3600)  # never answers again


def crash_main(conn, cfg) -> None:
    raise SystemExit(3)
