"""Recorded field data through the navigator in shadow mode (``rownav replay``).

A replay steps the navigator once per recorded colour frame, on the recording's own clock,
as fast as the CPU allows; nothing is driven. Odometry (and IMU) come from the bag when it
has them; a video or a folder of images has none, and the navigator is told that the robot's
motion is unknown (its commands were never carried out: nothing moves on them). Every frame's row, EOR, turn vote and the
command the navigator would have sent go to ``replay.csv``; the run's recording to
``replay.rrd``; the figures to ``summary.json``.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from navigator.core.messages import Mode, Start
from navigator.robot.replay.recordings import RecordedFrame, Recording, ReplayError
from navigator.robot.replay.shadow import shadow_robot
from navigator.runtime.navigator import Navigator, NavigatorConfig

CSV_COLUMNS = ["stamp", "top_x", "bottom_x", "angle_deg", "offset_px", "eor_y", "turn", "v", "w", "fsm_state"]


@dataclass
class ReplayResult:
    summary: dict
    rows: list[dict] = field(default_factory=list)
    error: str | None = None


def _csv_row(state) -> dict:
    p = state.perception
    row = p.row_found and p.top_x is not None and p.P_r is not None
    return {
        "stamp": f"{state.t:.6f}",
        "top_x": f"{p.top_x:.2f}" if row else "",
        "bottom_x": f"{p.P_r[0]:.2f}" if row else "",
        "angle_deg": f"{p.dtheta_deg:.3f}" if row and p.dtheta_deg is not None else "",
        "offset_px": f"{p.dl_px:.2f}" if row and p.dl_px is not None else "",
        "eor_y": f"{p.eor_y:.1f}" if p.eor_y is not None else "",
        "turn": p.turn or "",
        "v": f"{state.cmd.v:.6f}",
        "w": f"{state.cmd.w:.6f}",
        "fsm_state": state.fsm_state or state.behaviour.value,
    }


def summarise(rows: list[dict], seconds: float, perceived: list[bool] | None = None, accepted: list[bool] | None = None) -> dict:
    """The replay's figures: ``row_found_pct``, the frames where perception found a row (TSM on
    the network's mask), and ``row_accepted_pct``, those where the navigator, following the row,
    steered on it (``rows``: replay.csv's, the row it trusted)."""
    n = len(rows)
    has_row = [r["angle_deg"] != "" for r in rows]
    perceived = perceived if perceived is not None else has_row
    accepted = accepted if accepted is not None else has_row
    jumps = [
        abs(float(b["angle_deg"]) - float(a["angle_deg"])) for a, b in zip(rows, rows[1:]) if a["angle_deg"] != "" and b["angle_deg"] != ""
    ]
    eor_events = sum(1 for a, b in zip([{"eor_y": ""}, *rows], rows) if a["eor_y"] == "" and b["eor_y"] != "")
    votes = {"left": 0, "right": 0, "none": 0}
    for r in rows:
        if r["turn"] in votes:
            votes[r["turn"]] += 1
    return {
        "frames": n,
        "row_found_pct": round(100.0 * sum(perceived) / n, 2) if n else 0.0,
        "row_accepted_pct": round(100.0 * sum(accepted) / n, 2) if n else 0.0,
        "jitter_deg": round(float(np.median(jumps)), 3) if jumps else None,
        "eor_events": eor_events,
        "turn_votes": votes,
        "fps": round(n / seconds, 2) if seconds > 0 else None,
    }


def _play(nav: Navigator, f: RecordedFrame, n: int):
    """The navigator's step on the ``n``-th recorded frame, at its stamp (the first one starts the run)."""
    robot = nav.robot
    robot.clock.advance(max(0.0, f.stamp - (robot.clock.now() if n else 0.0)))
    robot.camera.frame, robot.camera.index = f, n
    if n == 0:
        nav.submit(Start(source="replay"))
    return nav.step()


def _jpeg(nav: Navigator, f: RecordedFrame, state) -> bytes | None:
    from navigator.presentation.record import encode_frame

    return encode_frame(f.rgb, nav.last_detection, state, 75) if nav.last_frame is not None else None


def replay(
    recording: Recording,
    out: Path,
    profile=None,
    direction: str | None = None,
    rows: int | None = None,
    detector: Callable | None = None,
    progress: Callable[[int, int | None], None] | None = None,
    record: bool = True,
    on_step: Callable[[object, RecordedFrame], None] | None = None,
) -> ReplayResult:
    """Run the navigator in shadow mode over ``recording``; write replay.csv, replay.rrd and
    summary.json in ``out``. A read error keeps the frames read so far (``result.error``)."""
    from navigator.behaviour.field import FieldNavigationConfig
    from navigator.presentation.record import RerunRecorder

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    robot = shadow_robot(profile)
    config = NavigatorConfig(
        period=1.0 / recording.fps, always_capture=True, navigation=FieldNavigationConfig(initial_turn=direction or "auto", rows=rows)
    )
    recorder = RerunRecorder(out / "replay.rrd", recording_id=f"replay-{out.name}", body=robot.body) if record else None
    nav = Navigator(robot, config, detector=detector)
    result = ReplayResult({})
    perceived: list[bool] = []  # perception found a row on the frame (whether or not the navigator took it)
    accepted: list[bool] = []  # the navigator, running, steered on a row
    t0 = time.perf_counter()
    with open(out / "replay.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, CSV_COLUMNS)
        w.writeheader()
        try:
            for n, f in enumerate(recording.frames):
                state = _play(nav, f, n)
                perceived.append(nav.last_detection is not None and bool(nav.last_detection.line.found))
                accepted.append(state.mode is Mode.AUTO and state.perception.row_found)
                row = _csv_row(state)
                w.writerow(row)
                result.rows.append(row)
                if recorder is not None:
                    recorder.log(state, nav.last_frame, nav.last_detection, _jpeg(nav, f, state))
                if on_step is not None:
                    on_step(state, f)
                if progress is not None:
                    progress(n + 1, recording.total)
        except ReplayError as exc:
            recording.error = str(exc)
        finally:
            if recorder is not None:
                recorder.close()
    seconds = time.perf_counter() - t0
    result.error = recording.error
    result.summary = {**summarise(result.rows, seconds, perceived, accepted), "source": str(recording.path), "kind": recording.kind}
    if result.error:
        result.summary["error"] = result.error
    (out / "summary.json").write_text(json.dumps(result.summary, indent=1))
    return result
