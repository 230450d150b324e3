"""The API's answers as the OpenAPI schema documents them: every status a route can give, with
its body, so that what the schema says is what the server does (checked by schemathesis)."""

from __future__ import annotations

from pydantic import BaseModel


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
