"""The state (HTTP and WebSocket) and the camera streams: read-only, no token."""

from __future__ import annotations

import asyncio
import contextlib
import time

from fastapi import APIRouter, HTTPException, Query, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import Response, StreamingResponse

from navigator.core.messages import Behaviour, CmdMsg, Mode, NavigatorState, PerceptionMsg, PoseMsg, Sensor, TimingsMsg
from server import deps
from server.link import QUALITY_RANGE, CameraVariants, StateDiff, ViewerFrames
from server.schemas import ErrorDetail, Lamps, ServerState
from server.supervisor import Supervisor

router = APIRouter()


def idle_state(fault: str | None, robot: str) -> NavigatorState:
    """The state before the navigator's first one (or after it died without one)."""
    origin = PoseMsg(x=0.0, y=0.0, yaw=0.0)
    return NavigatorState(
        t=0.0,
        frame=None,
        mode=Mode.FAULT if fault else Mode.IDLE,
        behaviour=Behaviour.IDLE,
        fsm_state=None,
        row_index=0,
        rows_done=0,
        direction=None,
        direction_source=None,
        pose=origin,
        pose_odom=origin,
        cmd=CmdMsg(v=0.0, w=0.0),
        perception=PerceptionMsg(),
        timings=TimingsMsg(),
        event=fault or "navigator starting",
        cause=fault,
        robot=robot,
    )


def lamps(sup: Supervisor, s: NavigatorState | None, settings: deps.ServeSettings, age: float | None) -> Lamps:
    alive = sup.alive
    sensors = {x.name: x.ok for x in s.sensors} if s is not None and s.sensors else None
    fault = s.fault_sensor if s is not None else None
    return Lamps(
        camera=bool(
            alive
            and s is not None
            and s.frame is not None
            and (sensors is None or sensors.get("color"))
            and fault not in (Sensor.CAMERA, Sensor.DEPTH)
        ),
        odometry=bool(alive and s is not None and (sensors is None or sensors.get("odom")) and fault is not Sensor.ODOMETRY),
        heartbeat=bool(alive and age is not None and age < settings.heartbeat_timeout),
        frame_rate=bool(alive and sup.snap.fps >= 0.8 * settings.navigator.fps),
    )


def server_state(sup: Supervisor, settings: deps.ServeSettings) -> ServerState:
    """The state as the API and the dashboard see it (the navigator's state plus the supervisor's view)."""
    snap = sup.snap
    s = snap.state
    now = time.time()
    base = idle_state(snap.fault, settings.navigator.robot) if s is None else s
    age = now - snap.received if snap.received else None
    return ServerState.model_construct(
        **dict(base),
        navigator_pid=sup.pid if sup.alive else None,
        navigator_alive=sup.alive,
        fps=round(snap.fps, 2),
        recording=snap.recording,
        latency_s=round(now - snap.sent, 4) if snap.sent else None,
        heartbeat_age_s=round(age, 3) if age is not None else None,
        sent=snap.sent,
        lamps=lamps(sup, s, settings, age),
        last_run=snap.last_run,
        seq=snap.seq,
        server_time=now,
    )


def state_json(sup: Supervisor, settings: deps.ServeSettings) -> dict:
    return server_state(sup, settings).model_dump(mode="json")


@router.get("/api/health")
async def health(sup: deps.SupervisorDep) -> dict:
    """Whether the supervisor answers, and its navigator process lives."""
    return {"status": "ok", "navigator_alive": sup.alive, "navigator_pid": sup.pid if sup.alive else None, "fault": sup.snap.fault}


@router.get("/api/state", response_model=ServerState)
async def get_state(sup: deps.SupervisorDep, settings: deps.SettingsDep) -> dict:
    """The state now (``/ws/state`` streams the same at 10 Hz or more)."""
    return state_json(sup, settings)


SEND_TIMEOUT_S = 5.0  # a client that takes no state for this long is closed
PONG_TIMEOUT_S = 10.0  # nor answers the ping sent after its last state
SOCKET_BUFFER = 32 * 1024  # bytes the kernel may hold for one client


def _ws_protocol(ws: WebSocket):
    """uvicorn's websockets protocol behind this connection (its ping and transport), found among
    the server's connections by the client's address; None where the server is not ours."""
    state = getattr(ws.app.state, "server_state", None)
    if state is None:
        return None
    client = ws.scope.get("client")
    for proto in list(getattr(state, "connections", ())):
        scope = getattr(proto, "scope", None)
        if isinstance(scope, dict) and scope.get("client") == client and hasattr(proto, "ping") and getattr(proto, "transport", None):
            return proto
    return None


class _Acks:
    """The client's own pacing: a client that connects with ``?ack=1`` and sends ``{"ack": seq}``
    after drawing each state is sent the next one only then. A ping's pong proves only that the
    client's network stack read the bytes, and a client library (or a browser) may hold several
    states behind a slow reader; the ack says the state was taken."""

    def __init__(self, used: bool) -> None:
        self.used = used
        self.event = asyncio.Event()

    async def read(self, ws: WebSocket) -> None:
        while True:
            msg = await ws.receive()
            if msg.get("type") == "websocket.disconnect":
                return
            text = msg.get("text")
            if text and '"ack"' in text[:64]:
                self.event.set()


@router.websocket("/ws/state")
async def ws_state(ws: WebSocket) -> None:
    """The newest state, at most 10 Hz, to each client at the pace it reads. A client that acks
    each state (``?ack=1``, as the dashboard does) gets the next one after its ack; for others a ping follows
    each state, and until its pong is back newer states replace each other instead of piling up
    in buffers. Either way a slow client gets fewer, fresh states, never a backlog, and a client
    that stops reading is closed. Each message carries ``server_time`` for the age the page shows.
    With ``?delta=1`` (the dashboard) only the first state is whole; each later one is what
    changed since the last one sent (``server.link.StateDiff``)."""
    import socket

    sup, settings = ws.app.state.supervisor, ws.app.state.settings
    await ws.accept()
    proto = _ws_protocol(ws)
    if proto is not None:
        sock = proto.transport.get_extra_info("socket")
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SOCKET_BUFFER)
    acks = _Acks(used=ws.query_params.get("ack") in ("1", "true"))
    diff = StateDiff() if ws.query_params.get("delta") in ("1", "true") else None
    reader = asyncio.create_task(acks.read(ws))
    seq, pong, sent_t = -1, None, 0.0
    closing = ws.app.state.closing
    try:
        while not closing.is_set() and not reader.done():
            seq = await sup.wait_change(seq, timeout=0.1)  # at least 10 Hz, newest state only
            waiting = (not acks.event.is_set()) if acks.used else (pong is not None and not pong.done())
            if waiting and sent_t:
                if time.monotonic() - sent_t > PONG_TIMEOUT_S:
                    await ws.close(code=1008, reason="not reading: closed")
                    return
                continue  # the last state is not taken yet: this one is dropped, the newest goes next
            msg = state_json(sup, settings)
            if diff is not None:
                msg = diff.message(msg)
            acks.event.clear()
            await asyncio.wait_for(ws.send_json(msg), SEND_TIMEOUT_S)
            sent_t = time.monotonic()
            if proto is not None and not acks.used:
                pong = await proto.ping()
    except asyncio.TimeoutError:
        with contextlib.suppress(Exception):
            await ws.close(code=1008, reason="not reading: closed")
    except (WebSocketDisconnect, RuntimeError, ConnectionError):
        return
    except Exception as exc:  # noqa: BLE001  websockets' own ConnectionClosed and the like: the client is gone
        if type(exc).__name__.startswith("ConnectionClosed"):
            return
        raise
    finally:
        reader.cancel()
        with contextlib.suppress(BaseException):
            await reader


BOUNDARY = "rownavframe"


class _MjpegPart:
    """The newest frame as one multipart part, built once and sent to every viewer (50 viewers
    once meant 50 copies of each frame)."""

    jpg, part = None, b""

    @classmethod
    def of(cls, jpg: bytes) -> bytes:
        if jpg is not cls.jpg:  # by identity: each frame is a new bytes object, whichever app it came from
            head = f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpg)}\r\n\r\n".encode()
            cls.jpg, cls.part = jpg, b"".join((head, jpg, b"\r\n"))
        return cls.part


@router.get("/stream/camera.mjpg", include_in_schema=False)  # an endless multipart stream: not an API operation
async def camera_stream(request: Request, sup: deps.SupervisorDep) -> StreamingResponse:
    async def frames():
        last = -1
        closing = request.app.state.closing
        while not closing.is_set():
            if await request.is_disconnected():
                return
            snap = sup.snap
            if snap.jpeg is not None and snap.frame_seq != last:
                last = snap.frame_seq  # always the newest frame: a slow client skips frames, nothing queues
                yield _MjpegPart.of(snap.jpeg)
            else:
                await asyncio.sleep(0.02)

    return StreamingResponse(frames(), media_type=f"multipart/x-mixed-replace; boundary={BOUNDARY}")


class _CameraLink:
    """The frames' variants and which frame each pulling viewer had, one per app."""

    def __init__(self) -> None:
        self.variants, self.viewers = CameraVariants(), ViewerFrames()

    @staticmethod
    def of(app) -> _CameraLink:
        link = getattr(app.state, "camera_link", None)
        if link is None:
            link = app.state.camera_link = _CameraLink()
        return link


PULL_WAIT_S = 1.0  # a pull for a newer frame waits this long at most (then the newest, if older)


@router.get(
    "/stream/camera.jpg",
    response_class=Response,
    responses={
        200: {"content": {"image/jpeg": {}}, "description": "the newest annotated frame (``X-Frame-Seq``: its number)"},
        503: {"model": ErrorDetail, "description": "no frame yet"},
    },
)
async def camera_jpg(
    request: Request,
    sup: deps.SupervisorDep,
    q: int | None = Query(None, ge=QUALITY_RANGE[0], le=QUALITY_RANGE[1], description="JPEG quality (default: as the navigator sent it)"),
    w: int | None = Query(None, ge=80, le=4096, description="width in px (default: the navigator's)"),
    after: int = Query(-1, ge=-1, description="wait (up to 1 s) for a frame newer than this one"),
    viewer: str | None = Query(None, max_length=64, pattern=r"^[A-Za-z0-9_-]+$", description="a page's id: its pulls get different frames"),
) -> Response:
    """The newest annotated camera frame (mask, row line, EOR line, re-entry point). The
    dashboard pulls frames one after the other with ``after``, ``viewer``, and the quality and
    width that fit what its link drains: a slow link gets smaller frames, never a queue."""
    link = _CameraLink.of(request.app)
    t0 = time.monotonic()

    def waiting() -> bool:  # asked again each time: the page's other pull may have taken the frame this one waited for
        newer = link.viewers.after(viewer, after)
        return newer >= 0 and sup.snap.frame_seq <= newer

    while waiting() and time.monotonic() - t0 < PULL_WAIT_S:
        if await request.is_disconnected():
            return Response(status_code=204)
        await asyncio.sleep(0.02)
    snap = sup.snap
    if snap.jpeg is None:
        raise HTTPException(status_code=503, detail="no frame yet")
    body = link.variants.get(snap.frame_seq, snap.jpeg, q, w)
    link.viewers.gave(viewer, snap.frame_seq)
    waited = f"{1000 * (time.monotonic() - t0):.0f}"  # the page takes it off the frame's time on the wire
    headers = {"Cache-Control": "no-store", "X-Frame-Seq": str(snap.frame_seq), "X-Wait-Ms": waited}
    return Response(body, media_type="image/jpeg", headers=headers)
