"""The API's answers as the OpenAPI schema documents them: every status a route can give, with
its body, so that what the schema says is what the server does (checked by schemathesis)."""

from __future__ import annotations

from pydantic import BaseModel, Field

from navigator.core.messages import NavigatorState


class ErrorDetail(BaseModel):
    detail: str


class ValidationIssue(BaseModel):
    loc: list[str | int]
    msg: str
    type: str


class ValidationErrorBody(BaseModel):
    detail: list[ValidationIssue]


class CommandAnswer(BaseModel):
    accepted: bool
    mode: str
    message: str
    lease: str | None = None  # takeover: the id teleop and release must present (X-Lease)
    lease_seq: int | None = None  # the state count at the takeover: a later state not in manual ended the lease


COMMAND_RESPONSES: dict = {
    200: {"model": CommandAnswer, "description": "the navigator's answer (accepted)"},
    400: {"model": ErrorDetail, "description": "a body that is not JSON"},
    401: {"model": ErrorDetail, "description": "missing or wrong token"},
    409: {"model": CommandAnswer, "description": "refused: the navigator's answer (e.g. e-stop latched, manual control held by another)"},
    413: {"model": ErrorDetail, "description": "request body over 64 KiB"},
    422: {"model": ValidationErrorBody, "description": "an invalid body or header"},
}


class Lamps(BaseModel):
    """The header's lamps: is each part of the loop working now."""

    camera: bool = Field(description="frames arrive and are steered on")
    odometry: bool
    heartbeat: bool = Field(description="the navigator process answers")
    frame_rate: bool = Field(description="at 80 % of the camera rate at least")


class ServerState(NavigatorState):
    """What ``/api/state`` and ``/ws/state`` serve: the navigator's state, plus what the
    supervisor knows of the process behind it."""

    navigator_pid: int | None = None
    navigator_alive: bool = False
    fps: float = Field(0.0, description="states a second from the navigator")
    recording: str | None = Field(None, description="the id of the run under way")
    latency_s: float | None = Field(None, description="navigator to supervisor, this state")
    heartbeat_age_s: float | None = None
    sent: float = Field(0.0, description="the navigator's wall time when it sent the state")
    lamps: Lamps
    last_run: dict | None = Field(None, description="the last run's summary (its lists in run.json)")
    seq: int = Field(0, description="states received so far")
    server_time: float | None = Field(None, description="the supervisor's wall time now (the page shows the state's age)")
