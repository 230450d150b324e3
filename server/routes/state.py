"""The state (HTTP and WebSocket) and the camera streams: read-only, no token."""

from __future__ import annotations

import asyncio
import time

from fastapi import APIRouter, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import Response, StreamingResponse

from navigator.messages import PerceptionMsg
from server import deps
from server.supervisor import Supervisor

router = APIRouter()


def idle_state(fault: str | None) -> dict:
    """The state before the navigator's first one (or after it died without one)."""
    return {
        "mode": "fault" if fault else "idle",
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
        "event": fault or "navigator starting",
        "warning": None,
        "cause": fault,
        "t": 0.0,
        "frame": None,
        "manual_by": None,
        "planned_path": None,
        "robot": "sim",
        "sensors": None,
        "latency_ms": None,
    }


def state_json(sup: Supervisor, settings: deps.ServeSettings) -> dict:
    """The state as the API and the dashboard see it (the navigator's state plus the supervisor's view)."""
    snap = sup.snap
    s = snap.state
    now = time.time()
    d = idle_state(snap.fault) if s is None else s.model_dump(mode="json")
    alive = sup.alive
    age = now - snap.received if snap.received else None
    sensors = {x.name: x.ok for x in s.sensors} if s is not None and s.sensors else None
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
                "camera": bool(alive and s is not None and s.frame is not None and (sensors is None or sensors.get("color"))),
                "odometry": bool(alive and s is not None and (sensors is None or sensors.get("odom"))),
                "heartbeat": bool(alive and age is not None and age < settings.heartbeat_timeout),
                "frame_rate": bool(alive and snap.fps >= 0.8 * settings.fps),
            },
            "last_run": snap.last_run,
            "seq": snap.seq,
        }
    )
    return d


@router.get("/api/health")
async def health(sup: deps.SupervisorDep) -> dict:
    return {"status": "ok", "navigator_alive": sup.alive, "navigator_pid": sup.pid if sup.alive else None, "fault": sup.snap.fault}


@router.get("/api/state")
async def get_state(sup: deps.SupervisorDep, settings: deps.SettingsDep) -> dict:
    return state_json(sup, settings)


@router.websocket("/ws/state")
async def ws_state(ws: WebSocket) -> None:
    sup, settings = ws.app.state.supervisor, ws.app.state.settings
    await ws.accept()
    seq = -1
    try:
        while True:
            seq = await sup.wait_change(seq, timeout=0.1)  # at least 10 Hz, newest state only
            await ws.send_json(state_json(sup, settings))
    except (WebSocketDisconnect, RuntimeError, ConnectionError):
        return


@router.get("/stream/camera.mjpg")
async def camera_stream(request: Request, sup: deps.SupervisorDep) -> StreamingResponse:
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


@router.get("/stream/camera.jpg")
async def camera_jpg(sup: deps.SupervisorDep) -> Response:
    if sup.snap.jpeg is None:
        raise HTTPException(status_code=503, detail="no frame yet")
    return Response(sup.snap.jpeg, media_type="image/jpeg", headers={"Cache-Control": "no-store"})
