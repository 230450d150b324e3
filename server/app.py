"""The supervisor's HTTP and WebSocket API, the camera stream and the dashboard.

Control endpoints need ``Authorization: Bearer <token>`` (compared in constant time);
read-only endpoints and streams need none. Teleop values beyond the robot's limits or not
finite are refused with 422. Recordings are served only from inside the data folder.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import time
from contextlib import asynccontextmanager
from dataclasses import dataclass
from pathlib import Path

from fastapi import Depends, FastAPI, Header, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles
from pydantic import ConfigDict

from navigator.messages import EStop, EStopReset, Motion, Pause, PerceptionMsg, Release, Resume, Start, Stop, Takeover, Teleop
from server.navproc import NavProcConfig
from server.runs import RunStore
from server.supervisor import Supervisor

WEB = Path(__file__).resolve().parent.parent / "web"


@dataclass(frozen=True)
class ServeSettings:
    token: str
    data: Path = Path("runs")
    field: str = "paper-sugar-beet"
    seed: int = 0
    direction: str | None = None  # initial turn (None: from O_F)
    rows: int | None = None  # rows to cover (None: the last row is found by O_F)
    host: str = "127.0.0.1"
    port: int = 8000
    viser_port: int | None = 8081
    rerun_web_port: int | None = 9090
    rerun_grpc_port: int | None = 9876
    camera: tuple[int, int] = (480, 360)
    fps: float = 10.0
    max_linear: float = 1.0
    max_angular: float = 1.5
    heartbeat_timeout: float = 1.0
    record: bool = True


class TeleopBody(Motion):
    """POST /api/teleop: {v, w}; nothing else."""

    model_config = ConfigDict(extra="forbid")


def state_json(sup: Supervisor, settings: ServeSettings) -> dict:
    """The state as the API and the dashboard see it (the navigator's state plus the supervisor's view)."""
    snap = sup.snap
    s = snap.state
    now = time.time()
    if s is None:
        d = {
            "mode": "fault" if snap.fault else "idle",
            "behaviour": "idle",
            "fsm_state": None,
            "row_index": 0,
            "rows_done": 0,
            "direction": None,
            "direction_source": None,
            "pose": {"x": 0.0, "y": 0.0, "yaw": 0.0},
            "pose_true": None,
            "cmd": {"v": 0.0, "w": 0.0},
            "perception": PerceptionMsg().model_dump(mode="json"),
            "timings": {},
            "event": snap.fault or "navigator starting",
            "warning": None,
            "cause": snap.fault,
            "t": 0.0,
            "frame": None,
            "manual_by": None,
        }
    else:
        d = s.model_dump(mode="json")
    p = dict(d.get("perception") or {})
    p.update(
        {"dtheta": p.get("dtheta_deg"), "dL": p.get("dl_px"), "EOR": p.get("eor_y")}  # the short names of the paper
    )
    d["perception"] = p
    alive = sup.alive
    age = now - snap.received if snap.received else None
    d.update(
        {
            "navigator_pid": sup.pid if alive else None,
            "navigator_alive": alive,
            "fps": round(snap.fps, 2),
            "recording": snap.recording,
            "latency_s": round(now - snap.sent, 4) if snap.sent else None,
            "heartbeat_age_s": round(age, 3) if age is not None else None,
            "sent": snap.sent,
            "lamps": {
                "camera": bool(alive and s is not None and s.frame is not None),
                "odometry": bool(alive and s is not None),
                "heartbeat": bool(alive and age is not None and age < settings.heartbeat_timeout),
                "frame_rate": bool(alive and snap.fps >= 0.8 * settings.fps),
            },
            "last_run": snap.last_run,
            "seq": snap.seq,
        }
    )
    return d


def create_app(settings: ServeSettings, supervisor: Supervisor | None = None, scene_factory=None) -> FastAPI:
    store = RunStore(settings.data)
    sup = supervisor or Supervisor(
        NavProcConfig(
            field=settings.field,
            seed=settings.seed,
            direction=settings.direction,
            rows=settings.rows,
            data=str(store.root),
            camera=settings.camera,
            fps=settings.fps,
            record=settings.record,
            rerun_grpc_port=settings.rerun_grpc_port,
        ),
        heartbeat_timeout=settings.heartbeat_timeout,
    )
    extras: dict = {"scene": None, "rerun_web": None}

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        store.mark_interrupted()
        await sup.start()
        if settings.viser_port is not None:
            extras["scene_task"] = asyncio.create_task(_start_scene())
        if settings.rerun_web_port is not None and settings.rerun_grpc_port is not None:
            with contextlib.suppress(Exception):
                import rerun as rr

                rr.serve_web_viewer(web_port=settings.rerun_web_port, open_browser=False)
                extras["rerun_web"] = settings.rerun_web_port
        try:
            yield
        finally:
            if extras.get("scene") is not None:
                with contextlib.suppress(Exception):
                    extras["scene"].stop()
            await sup.stop()

    async def _start_scene() -> None:
        t0 = time.monotonic()
        while sup.snap.hello is None and time.monotonic() - t0 < 60:
            await asyncio.sleep(0.1)
        if sup.snap.hello is None:
            return
        try:
            from navigator.robot.sim.field import FieldConfig, generate_field
            from server.viewer3d import FieldScene

            f = generate_field(FieldConfig(**sup.snap.hello["field"]), sup.snap.hello["seed"])
            scene = (scene_factory or FieldScene)(f, host=settings.host, port=settings.viser_port)
            extras["scene"] = scene
            sup.listeners.append(lambda snap: scene.update(snap))
        except Exception as exc:  # the 3D view is a convenience; the dashboard works without it
            extras["scene_error"] = str(exc)

    app = FastAPI(title="rownav supervisor", lifespan=lifespan)

    @app.exception_handler(RequestValidationError)
    async def invalid_request(request: Request, exc: RequestValidationError) -> JSONResponse:
        # the errors without the offending input (it may be NaN, which JSON cannot carry)
        detail = [{"loc": list(e.get("loc", ())), "msg": e.get("msg", "invalid")} for e in exc.errors()]
        return JSONResponse({"detail": detail}, status_code=422)
    app.state.supervisor = sup
    app.state.settings = settings
    app.state.store = store

    def authorised(authorization: str | None = Header(default=None)) -> None:
        given = ""
        if authorization and authorization.lower().startswith("bearer "):
            given = authorization[7:].strip()
        if not given or not hmac.compare_digest(given.encode(), settings.token.encode()):
            raise HTTPException(status_code=401, detail="missing or wrong token", headers={"WWW-Authenticate": "Bearer"})

    def operator(request: Request, x_operator: str | None = Header(default=None)) -> str:
        name = (x_operator or "").strip()[:40]
        return name or (request.client.host if request.client else "operator")

    async def run_command(cmd) -> JSONResponse:
        res = await sup.command(cmd)
        return JSONResponse(res.model_dump(mode="json"), status_code=200 if res.accepted else 409)

    @app.get("/api/health")
    async def health() -> dict:
        return {"status": "ok", "navigator_alive": sup.alive, "navigator_pid": sup.pid if sup.alive else None, "fault": sup.snap.fault}

    @app.get("/api/state")
    async def get_state() -> dict:
        return state_json(sup, settings)

    @app.get("/api/config")
    async def get_config(request: Request) -> dict:
        host = request.url.hostname or settings.host
        scene = extras.get("scene")
        rerun_url = None
        if extras.get("rerun_web") and settings.rerun_grpc_port:
            grpc = f"rerun+http://{host}:{settings.rerun_grpc_port}/proxy"
            rerun_url = f"http://{host}:{settings.rerun_web_port}/?url={grpc}"
        return {
            "field": settings.field,
            "seed": settings.seed,
            "fps": settings.fps,
            "max_linear": settings.max_linear,
            "max_angular": settings.max_angular,
            "viser_url": f"http://{host}:{scene.port}" if scene is not None else None,
            "rerun_url": rerun_url,
            "teleop_timeout_s": 0.3,
        }

    @app.get("/api/field")
    async def get_field() -> dict:
        hello = sup.snap.hello
        if hello is None:
            raise HTTPException(status_code=503, detail="navigator starting")
        from navigator.robot.sim.field import FieldConfig, generate_field

        f = generate_field(FieldConfig(**hello["field"]), hello["seed"])
        rows = []
        for i in range(f.rows):
            a, b = f.row_extent(i)
            rows.append([[round(a, 3), round(float(f.row_y(i, a)), 3)], [round(b, 3), round(float(f.row_y(i, b)), 3)]])
        c = f.config
        return {
            "rows": rows,
            "row_spacing": c.row_spacing,
            "row_length": c.row_length,
            "headland": c.headland,
            "verge": c.verge,
            "name": c.name,
        }

    @app.get("/api/track")
    async def get_track() -> dict:
        return {"points": [[round(x, 3), round(y, 3)] for _, x, y in sup.snap.history]}

    for name, cls in (("start", Start), ("stop", Stop), ("pause", Pause), ("resume", Resume), ("estop", EStop)):

        async def endpoint(op: str = Depends(operator), _: None = Depends(authorised), _cls=cls) -> JSONResponse:
            return await run_command(_cls(source=op))

        app.add_api_route(f"/api/{name}", endpoint, methods=["POST"], name=name)

    @app.post("/api/estop/reset")
    async def estop_reset(op: str = Depends(operator), _: None = Depends(authorised)) -> JSONResponse:
        return await run_command(EStopReset(source=op))

    @app.post("/api/takeover")
    async def takeover(op: str = Depends(operator), _: None = Depends(authorised)) -> JSONResponse:
        return await run_command(Takeover(source=op))

    @app.post("/api/release")
    async def release(op: str = Depends(operator), _: None = Depends(authorised)) -> JSONResponse:
        return await run_command(Release(source=op))

    @app.post("/api/teleop")
    async def teleop(body: TeleopBody, op: str = Depends(operator), _: None = Depends(authorised)) -> JSONResponse:
        if abs(body.v) > settings.max_linear or abs(body.w) > settings.max_angular:
            raise HTTPException(
                status_code=422,
                detail=f"teleop beyond the robot's limits (|v| <= {settings.max_linear} m/s, |w| <= {settings.max_angular} rad/s)",
            )
        return await run_command(Teleop(v=body.v, w=body.w, source=op))

    @app.get("/api/recordings")
    async def recordings() -> list[dict]:
        return store.list()

    @app.get("/api/recordings/{run_id}")
    async def recording(run_id: str):
        path = store.recording(run_id)
        if path is None:
            raise HTTPException(status_code=404, detail="no such recording")
        return FileResponse(path, media_type="application/octet-stream", filename=f"rownav-{run_id}.rrd")

    @app.websocket("/ws/state")
    async def ws_state(ws: WebSocket) -> None:
        await ws.accept()
        seq = -1
        try:
            while True:
                seq = await sup.wait_change(seq, timeout=0.1)  # at least 10 Hz, newest state only
                await ws.send_json(state_json(sup, settings))
        except (WebSocketDisconnect, RuntimeError, ConnectionError):
            return

    @app.get("/stream/camera.mjpg")
    async def camera_stream(request: Request) -> StreamingResponse:
        boundary = "rownavframe"

        async def frames():
            last = -1
            while True:
                if await request.is_disconnected():
                    return
                snap = sup.snap
                if snap.jpeg is not None and snap.frame_seq != last:
                    last = snap.frame_seq
                    jpg = snap.jpeg  # always the newest frame: a slow client skips frames, nothing queues
                    yield (f"--{boundary}\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpg)}\r\n\r\n").encode() + jpg + b"\r\n"
                else:
                    await asyncio.sleep(0.02)

        return StreamingResponse(frames(), media_type=f"multipart/x-mixed-replace; boundary={boundary}")

    @app.get("/stream/camera.jpg")
    async def camera_jpg() -> Response:
        if sup.snap.jpeg is None:
            raise HTTPException(status_code=503, detail="no frame yet")
        return Response(sup.snap.jpeg, media_type="image/jpeg", headers={"Cache-Control": "no-store"})

    @app.get("/")
    async def index() -> FileResponse:
        return FileResponse(WEB / "index.html", headers={"Cache-Control": "no-store"})

    app.mount("/web", StaticFiles(directory=WEB), name="web")
    return app
