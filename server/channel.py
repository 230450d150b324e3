"""The channel between the supervisor and the navigator process.

One duplex pipe; every message is a small dict with a ``kind``. Commands and states are the
navigator's own pydantic types (``navigator.core.messages``), sent as JSON so that either side can
be replaced (a ROS bridge, a remote robot) without pickled Python objects crossing over.

    supervisor -> navigator   {"kind": "command", "id": n, "command": <Command JSON>}
                              {"kind": "shutdown"}
    navigator -> supervisor   {"kind": "hello", "pid": ..., "field": {...}, "seed": ..., "camera": [w, h],
                               "robot": {length, width, limits, camera mount}, "teleop_timeout_s": ...}
                              {"kind": "state", "state": <NavigatorState JSON>, "sent": wall time, "fps": ...,
                               "recording": path or None, "jpeg": annotated camera frame or None}
                              {"kind": "result", "id": n, "result": <CommandResult JSON>}
                              {"kind": "run", "run": <run summary>}   (a run ended)

The state message doubles as the heartbeat: the navigator sends one every step.
"""

from __future__ import annotations

import json
from typing import Any

from navigator.core.messages import Command, CommandResult, NavigatorState, parse_command
from server.runs import RUN_LISTS


def command_msg(msg_id: int, cmd: Command) -> dict[str, Any]:
    return {"kind": "command", "id": msg_id, "command": cmd.model_dump_json()}


def read_command(msg: dict[str, Any]) -> tuple[int, Command]:
    return int(msg["id"]), parse_command(msg["command"])


def result_msg(msg_id: int, result: CommandResult) -> dict[str, Any]:
    return {"kind": "result", "id": msg_id, "result": result.model_dump_json()}


def read_result(msg: dict[str, Any]) -> CommandResult:
    return CommandResult.model_validate_json(msg["result"])


def state_msg(state: NavigatorState, sent: float, fps: float, recording: str | None, jpeg: bytes | None) -> dict[str, Any]:
    return {"kind": "state", "state": state.model_dump_json(), "sent": sent, "fps": fps, "recording": recording, "jpeg": jpeg}


def read_state(msg: dict[str, Any]) -> NavigatorState:
    return NavigatorState.model_validate_json(msg["state"])


def run_msg(summary: dict[str, Any]) -> dict[str, Any]:
    """A finished run's summary for the supervisor's ``last_run`` (sent with every state): its
    lists are left to run.json, their lengths kept."""
    light = {k: v for k, v in summary.items() if k not in RUN_LISTS}
    light.update({f"{k}_n": len(summary.get(k) or []) for k in RUN_LISTS if k in summary})
    return {"kind": "run", "run": json.dumps(light)}
