"""Commands to the navigator: token-protected; 200 with the navigator's answer, 409 when refused."""

from __future__ import annotations

from fastapi import APIRouter, Depends, HTTPException
from fastapi.responses import JSONResponse
from pydantic import ConfigDict

from navigator.messages import EStop, EStopReset, Motion, Pause, Release, Resume, Start, Stop, Takeover, Teleop
from server import deps
from server.supervisor import Supervisor

router = APIRouter(dependencies=[Depends(deps.authorised)])
SIMPLE = {
    "start": Start,
    "stop": Stop,
    "pause": Pause,
    "resume": Resume,
    "estop": EStop,
    "estop/reset": EStopReset,
    "takeover": Takeover,
    "release": Release,
}


class TeleopBody(Motion):
    """POST /api/teleop: {v, w}; nothing else."""

    model_config = ConfigDict(extra="forbid")


async def run_command(sup: Supervisor, cmd) -> JSONResponse:
    res = await sup.command(cmd)
    return JSONResponse(res.model_dump(mode="json"), status_code=200 if res.accepted else 409)


def _simple(command_type):
    async def endpoint(op: deps.OperatorDep, sup: deps.SupervisorDep) -> JSONResponse:
        return await run_command(sup, command_type(source=op))

    return endpoint


for _path, _type in SIMPLE.items():
    router.add_api_route(f"/api/{_path}", _simple(_type), methods=["POST"], name=_path.replace("/", "_"))


@router.post("/api/teleop")
async def teleop(
    body: TeleopBody,
    op: deps.OperatorDep,
    sup: deps.SupervisorDep,
    settings: deps.SettingsDep,
) -> JSONResponse:
    if abs(body.v) > settings.max_linear or abs(body.w) > settings.max_angular:
        raise HTTPException(
            status_code=422,
            detail=f"teleop beyond the robot's limits (|v| <= {settings.max_linear} m/s, |w| <= {settings.max_angular} rad/s)",
        )
    return await run_command(sup, Teleop(v=body.v, w=body.w, source=op))
