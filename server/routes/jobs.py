"""A start with its job, the saved fields, the answers to a headland's question, and setting a
simulated robot down at a row (token-protected changes; reading the fields needs none)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Depends, HTTPException, Path
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field

from navigator.core.job import FIELD_NAME_PATTERN, FieldJob, NumbersModel, check_field_name
from navigator.core.messages import Choice, Choose, Place, Start
from server import deps
from server.fields import FieldBody, SavedField
from server.jobs import JobError, resolve_job
from server.routes.control import run_command
from server.schemas import COMMAND_RESPONSES, ErrorDetail, ValidationErrorBody

router = APIRouter(dependencies=[Depends(deps.authorised)], responses=COMMAND_RESPONSES)
fields_router = APIRouter()


class ChoiceBody(BaseModel):
    model_config = ConfigDict(extra="forbid")
    choice: Choice = Field(description="continue: the field goes on; end: it ends after this row")


class PlaceBody(NumbersModel):
    model_config = ConfigDict(extra="forbid")
    row: int = Field(ge=1, le=10000, description="the row of the field run (1-based, from the start corner)")


NO_RUN = {404: {"model": ValidationErrorBody, "description": "no run of that id to resume (names resumes)"}}


@router.post(
    "/api/start",
    responses=NO_RUN,
    summary="Start a fresh field run (auto), with an optional job; a navigator that died is started afresh first",
)
async def start(
    op: deps.OperatorDep,
    sup: deps.SupervisorDep,
    fields: deps.FieldsDep,
    settings: deps.SettingsDep,
    store: deps.StoreDep,
    body: Annotated[FieldJob | None, Body()] = None,
) -> JSONResponse:
    """Start a fresh field run with an optional job (every key optional; none, or an empty body, is a
    start as the serve command set it up): the saved ``field`` fills the keys not given; a bad value
    is a 422 naming its key (a run to resume that does not exist: a 404 naming it), and nothing
    starts. An accepted job is remembered for its field."""
    nav = settings.navigator
    defaults = {"rows": nav.rows, "first_turn": nav.direction, "speed": nav.speed}
    if body is not None and body.resumes is not None and store.run(body.resumes) is None:
        return JSONResponse({"detail": JobError("resumes", f"no run {body.resumes!r} to resume").detail()}, status_code=404)
    try:
        job = resolve_job(body, fields, (sup.snap.hello or {}).get("robot"), defaults)
    except JobError as exc:
        return JSONResponse({"detail": exc.detail()}, status_code=422)
    res = await sup.command(Start(source=op, job=job))
    if res.accepted and job is not None and job.field is not None:
        fields.remember(job)
    return JSONResponse({**res.model_dump(mode="json"), "job": job.given() if job is not None else None},
                        status_code=200 if res.accepted else 409)  # fmt: skip


@router.post("/api/alerts/{alert_id}/choose")
async def choose(alert_id: int, body: ChoiceBody, op: deps.OperatorDep, sup: deps.SupervisorDep) -> JSONResponse:
    """The operator's answer to an alert that asks (the row count and O_F disagree at a headland):
    ``continue`` or ``end`` the field; the run held for it goes on (409: no such question now)."""
    return await run_command(sup, Choose(alert=alert_id, choice=body.choice, source=op))


@router.post("/api/robot/place")
async def place(body: PlaceBody, op: deps.OperatorDep, sup: deps.SupervisorDep) -> JSONResponse:
    """Set a simulated robot down at the start of a row, between runs (a resumed field's start);
    409 for a real robot (drive it there by takeover) or while a run is under way."""
    return await run_command(sup, Place(row=body.row, source=op))


def _name(name: str) -> str:
    try:
        return check_field_name(name)
    except ValueError as exc:
        raise HTTPException(status_code=422, detail=[{"loc": ["path", "name"], "msg": str(exc), "type": "value_error"}]) from None


NOT_FOUND = {404: {"model": ErrorDetail, "description": "no saved field of that name"}}
CHANGE_RESPONSES = {code: r for code, r in COMMAND_RESPONSES.items() if code not in (200, 409)}
FieldName = Annotated[str, Path(json_schema_extra={"pattern": FIELD_NAME_PATTERN}, description="the field's name")]


@fields_router.get("/api/fields")
async def list_fields(fields: deps.FieldsDep) -> list[SavedField]:
    """The saved fields, by name."""
    return fields.list()


@fields_router.get("/api/fields/{name}", responses=NOT_FOUND)
async def get_field(name: FieldName, fields: deps.FieldsDep) -> SavedField:
    """A saved field: its job and what the robot learned on its first pass."""
    saved = fields.get(_name(name))
    if saved is None:
        raise HTTPException(status_code=404, detail=f"no saved field {name!r}")
    return saved


@fields_router.put("/api/fields/{name}", dependencies=[Depends(deps.authorised)], responses=CHANGE_RESPONSES)
async def put_field(name: FieldName, body: FieldBody, fields: deps.FieldsDep) -> SavedField:
    """Save a field's job (rows, first turn, speed); what was learned stays unless given."""
    return fields.put(_name(name), body)


@fields_router.delete("/api/fields/{name}", dependencies=[Depends(deps.authorised)], responses={**CHANGE_RESPONSES, **NOT_FOUND})
async def delete_field(name: FieldName, fields: deps.FieldsDep) -> dict:
    """Forget a saved field (its runs stay)."""
    if not fields.delete(_name(name)):
        raise HTTPException(status_code=404, detail=f"no saved field {name!r}")
    return {"deleted": name}
