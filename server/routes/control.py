"""Commands to the navigator: token-protected; 200 with the navigator's answer, 409 when refused."""

from __future__ import annotations

from fastapi import APIRouter, Depends
from fastapi.responses import JSONResponse
from pydantic import ConfigDict, Field

from navigator.core.messages import Acknowledge, EStop, EStopReset, Motion, Pause, Release, Resume, Stop, Takeover, Teleop
from navigator.robot.robot import MAX_ANGULAR, MAX_LINEAR
from server import deps
from server.schemas import COMMAND_RESPONSES
from server.supervisor import Supervisor

router = APIRouter(dependencies=[Depends(deps.authorised)], responses=COMMAND_RESPONSES)
SIMPLE = {
    "stop": Stop,
    "pause": Pause,
    "resume": Resume,
    "estop": EStop,
    "estop/reset": EStopReset,
}


TELEOP_V, TELEOP_W = MAX_LINEAR, MAX_ANGULAR  # the supervisor's teleop limits (the navigator clamps to its robot's)


class TeleopBody(Motion):
    """POST /api/teleop: {v, w} as JSON numbers within the teleop limits (in the schema, so that it
    says what is accepted); nothing else (``true`` or ``"0.2"`` is refused, never coerced)."""

    model_config = ConfigDict(extra="forbid", strict=True)
    v: float = Field(ge=-TELEOP_V, le=TELEOP_V)  # m/s
    w: float = Field(ge=-TELEOP_W, le=TELEOP_W)  # rad/s


async def run_command(sup: Supervisor, cmd, **extra) -> JSONResponse:
    res = await sup.command(cmd)
    return JSONResponse({**res.model_dump(mode="json"), **extra}, status_code=200 if res.accepted else 409)


def _refused(sup: Supervisor, message: str) -> JSONResponse:
    mode = sup.snap.state.mode.value if sup.snap.state is not None else "idle"
    return JSONResponse({"accepted": False, "mode": mode, "message": message}, status_code=409)


def _lease_of(sup: Supervisor):
    """The lease, while the navigator is in manual mode (a stop, e-stop or fault ends it)."""
    from navigator.core.messages import Mode

    st, lease = sup.snap.state, sup.lease.current
    if lease is not None and (not sup.alive or (sup.snap.seq > lease.issued_seq and (st is None or st.mode is not Mode.MANUAL))):
        sup.lease.clear()  # a state after the takeover says manual mode ended (stop, e-stop, fault)
    return sup.lease.current


@router.post("/api/takeover")
async def takeover(op: deps.OperatorDep, lease: deps.LeaseDep, sup: deps.SupervisorDep) -> JSONResponse:
    """Manual control for the caller: the answer's ``lease`` must come with its teleop and release."""
    held = _lease_of(sup)
    if held is not None:
        if sup.lease.held_by(lease):
            return JSONResponse(
                {"accepted": True, "mode": "manual", "message": f"{held.holder} already has manual control", "lease": held.id}
            )
        return _refused(sup, f"manual control is held by {held.holder}")
    res = await sup.command(Takeover(source=op))
    if not res.accepted:
        return JSONResponse(res.model_dump(mode="json"), status_code=409)
    issued = sup.lease.issue(op, sup.snap.seq)
    return JSONResponse({**res.model_dump(mode="json"), "lease": issued.id, "lease_seq": issued.issued_seq})


@router.post("/api/release")
async def release(op: deps.OperatorDep, lease: deps.LeaseDep, sup: deps.SupervisorDep) -> JSONResponse:
    """Hand manual control back (only the lease's holder, ``X-Lease``): a run under way resumes."""
    held = _lease_of(sup)
    if held is not None and not sup.lease.held_by(lease):
        return _refused(sup, f"manual control is held by {held.holder}: only its holder releases it")
    res = await sup.command(Release(source=held.holder if held is not None else op))
    if res.accepted:
        sup.lease.clear()
    return JSONResponse(res.model_dump(mode="json"), status_code=200 if res.accepted else 409)


def _simple(command_type):
    async def endpoint(op: deps.OperatorDep, sup: deps.SupervisorDep) -> JSONResponse:
        return await run_command(sup, command_type(source=op))

    return endpoint


SUMMARIES = {
    "stop": "Stop the run: the robot stops, the run ends with who stopped it as its cause",
    "pause": "Pause the run in its state (the robot holds)",
    "resume": "Resume a paused run from where it is",
    "estop": "Emergency stop: zero velocity at once, latched until reset",
    "estop/reset": "Clear a latched emergency stop",
}

for _path, _type in SIMPLE.items():
    router.add_api_route(f"/api/{_path}", _simple(_type), methods=["POST"], name=_path.replace("/", "_"), summary=SUMMARIES[_path])


@router.post("/api/alerts/{alert_id}/ack")
async def acknowledge(alert_id: int, op: deps.OperatorDep, sup: deps.SupervisorDep) -> JSONResponse:
    """The operator has seen a warning or a notice: it stops calling (it stays listed until its cause
    clears). A takeover request is not acknowledged away: it waits for a takeover or a resume (409)."""
    return await run_command(sup, Acknowledge(alert=alert_id, source=op))


@router.post("/api/teleop")
async def teleop(
    body: TeleopBody,
    op: deps.OperatorDep,
    lease: deps.LeaseDep,
    sup: deps.SupervisorDep,
    settings: deps.SettingsDep,
) -> JSONResponse:
    """Drive by hand (the lease's holder, ``X-Lease``): ``{v, w}`` within the limits; silence for the
    dead-man time stops the robot."""
    held = _lease_of(sup)
    if held is None:
        return _refused(sup, "teleop ignored: not in manual mode (take over first)")
    if not sup.lease.held_by(lease):
        return _refused(sup, f"teleop ignored: manual control is held by {held.holder}")
    return await run_command(sup, Teleop(v=body.v, w=body.w, source=held.holder))
