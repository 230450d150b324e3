"""What the dashboard draws and how: the field, the driven track, and the constants it draws
with (robot footprint, palette, the row-done rule, the teleop dead-man time), all from the
navigator: nothing is defined twice."""

from __future__ import annotations

from dataclasses import asdict

from fastapi import APIRouter, HTTPException, Request

from navigator import __version__
from navigator.behaviour.deviation import DeviationConfig
from navigator.control.row_following import RowFollowingConfig
from navigator.evaluate.metrics import ROW_DONE
from navigator.presentation.palette import field_map, palette
from navigator.robot.body import HEXMAN
from navigator.robot.robot import MAX_ANGULAR, MAX_LINEAR
from navigator.runtime.navigator import NavigatorConfig
from server import deps
from server.schemas import ErrorDetail

router = APIRouter()


@router.get("/api/config")
async def get_config(
    request: Request,
    sup: deps.SupervisorDep,
    settings: deps.SettingsDep,
    views: deps.ViewsDep,
) -> dict:
    """What the dashboard draws with: the robot's footprint, the palette, the row-done rule, the
    teleop limits and dead-man time, the version, and links to viser and rerun."""
    host = request.url.hostname or settings.host
    nav = settings.navigator
    rerun_url = None
    if views.rerun_web_port and nav.rerun_grpc_port:
        grpc = f"rerun+http://{host}:{nav.rerun_grpc_port}/proxy"
        rerun_url = f"http://{host}:{views.rerun_web_port}/?url={grpc}"
    hello = sup.snap.hello or {}
    robot = hello.get("robot") or {"length": HEXMAN.length, "width": HEXMAN.width}
    return {
        "field": nav.field if hello.get("field", True) is not None else None,
        "robot_kind": nav.robot,
        "seed": nav.seed,
        "look": nav.look if nav.robot_kind().simulated_camera else None,  # the simulated camera's look
        "fps": nav.fps,
        "max_linear": MAX_LINEAR,  # the teleop limits (the navigator clamps to its robot's own)
        "max_angular": MAX_ANGULAR,
        "viser_url": f"http://{host}:{views.scene.port}" if views.scene is not None else None,
        "rerun_url": rerun_url,
        "rerun_viewer_url": f"http://{host}:{views.rerun_web_port}/" if views.rerun_web_port else None,  # for a past run's .rrd
        "teleop_timeout_s": hello.get("teleop_timeout_s", NavigatorConfig().teleop_timeout),
        "robot": {"length": robot["length"], "width": robot["width"]},
        "colours": palette(),
        "version": __version__,
        "alerts": hello.get("alerts") or asdict(DeviationConfig()),  # the deviation monitor's thresholds, the navigator's own
        "row_done": {"full_share": ROW_DONE.full_share, "corridor_share": 1 / ROW_DONE.corridor_divisor, "bin_m": ROW_DONE.bin_m},
        "job": {  # the Start form's defaults (the serve command's), and the robot's speed limit
            "rows": nav.rows,
            "first_turn": nav.direction or "auto",
            "speed": nav.speed if nav.speed is not None else RowFollowingConfig().speed,
            "max_speed": (hello.get("robot") or {}).get("max_linear", MAX_LINEAR),
            "can_place": nav.robot_kind().simulated_camera,  # a simulated robot can be set down at a row
        },
    }


@router.get(
    "/api/field",
    responses={
        404: {"model": ErrorDetail, "description": "no field map (a real field)"},
        503: {"model": ErrorDetail, "description": "navigator starting"},
    },
)
async def get_field(sup: deps.SupervisorDep) -> dict:
    """The field's rows (a simulated field, or one a robot's true pose comes from)."""
    hello = sup.snap.hello
    if hello is None:
        raise HTTPException(status_code=503, detail="navigator starting")
    if hello.get("field") is None:
        raise HTTPException(status_code=404, detail="no field map: the robot is in a real field")
    from navigator.robot.sim.field import FieldConfig, generate_field

    return field_map(generate_field(FieldConfig(**hello["field"]), hello["seed"]))


@router.get("/api/track")
async def get_track(sup: deps.SupervisorDep) -> dict:
    """The run's driven track so far (metres)."""
    return {"points": [[round(x, 3), round(y, 3)] for _, x, y in sup.snap.history]}
