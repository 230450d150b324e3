"""The supervisor's application: the API routers, the dashboard, and the life of the navigator
process and the optional views (viser, rerun's web viewer).

Control endpoints need ``Authorization: Bearer <token>`` (compared in constant time);
read-only endpoints and streams need none. Teleop values beyond the robot's limits or not
finite are refused with 422. Recordings are served only from inside the data folder.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from contextlib import asynccontextmanager
from dataclasses import replace

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from navigator import __version__
from server import deps
from server.deps import ServeSettings, Views
from server.fields import FieldStore
from server.guards import Guards
from server.memory import trim_forever
from server.routes import control, field, jobs, recordings, state
from server.routes.state import state_json
from server.runs import RunStore
from server.supervisor import Supervisor

__all__ = ["ServeSettings", "create_app", "state_json"]
WEB = deps.WEB


def _supervisor(settings: ServeSettings, store: RunStore) -> Supervisor:
    """The navigator process's supervisor, with the robot kind's own zero-velocity writer."""
    nav = settings.navigator
    safety = nav.robot_kind().safety(nav.robot_options)
    return Supervisor(replace(nav, data=str(store.root)), heartbeat_timeout=settings.heartbeat_timeout, safety=safety)


async def _start_scene(sup: Supervisor, settings: ServeSettings, views: Views, scene_factory) -> None:
    """The viser 3D view, once the navigator has said which field it drives in."""
    t0 = time.monotonic()
    while sup.snap.hello is None and time.monotonic() - t0 < 60:
        await asyncio.sleep(0.1)
    if sup.snap.hello is None:
        return
    try:
        from navigator.robot.sim.field import FieldConfig, generate_field
        from server.viewer3d import FieldScene

        hello = sup.snap.hello
        if hello.get("field") is None:
            views.scene_error = "no field map: the robot is in a real field"
            return
        f = generate_field(FieldConfig(**hello["field"]), hello["seed"])
        scene = (scene_factory or FieldScene)(f, host=settings.host, port=settings.viser_port, robot=hello.get("robot"))
        views.scene = scene
        sup.listeners.append(lambda snap: scene.update(snap))
    except Exception as exc:  # noqa: BLE001 - the 3D view is a convenience; the dashboard works without it
        views.scene_error = str(exc)


def documented_methods(app: FastAPI, path: str) -> list[str]:
    """The methods the OpenAPI schema lists for a concrete path (``/api/runs/x`` matches
    ``/api/runs/{run_id}``: a ``{...}`` segment matches any one segment)."""
    parts = path.split("/")
    out: set[str] = set()
    for template, ops in app.openapi().get("paths", {}).items():
        tparts = template.split("/")
        if len(tparts) == len(parts) and all(t == p or (t.startswith("{") and t.endswith("}") and p) for t, p in zip(tparts, parts)):
            out |= {m.upper() for m in ops if m in ("get", "put", "post", "delete", "patch", "head", "options")}
    return sorted(out)


def create_app(settings: ServeSettings, supervisor: Supervisor | None = None, scene_factory=None) -> FastAPI:
    store = RunStore(settings.data)
    sup = supervisor or _supervisor(settings, store)
    views = Views()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        app.state.loop = asyncio.get_running_loop()
        store.mark_interrupted()
        await sup.start()
        trimmer = asyncio.create_task(trim_forever())
        if settings.viser_port is not None:
            app.state.scene_task = asyncio.create_task(_start_scene(sup, settings, views, scene_factory))
        if settings.rerun_web_port is not None and settings.navigator.rerun_grpc_port is not None:
            with contextlib.suppress(Exception):
                import rerun as rr

                rr.serve_web_viewer(web_port=settings.rerun_web_port, open_browser=False)
                views.rerun_web_port = settings.rerun_web_port
        try:
            yield
        finally:
            trimmer.cancel()
            if views.scene is not None:
                with contextlib.suppress(Exception):
                    views.scene.stop()
            await sup.stop()

    app = FastAPI(title="rownav supervisor", version=__version__, lifespan=lifespan)
    app.add_middleware(Guards)
    app.state.supervisor, app.state.settings, app.state.store, app.state.views = sup, settings, store, views
    app.state.fields = FieldStore(store.root)
    app.state.closing = threading.Event()  # set at shutdown: the streams end

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException):
        """A 405's ``Allow`` lists every method the schema documents for the path: Starlette names
        only those of the first route that matched it (GET of /api/runs/{id}, not its DELETE)."""
        if exc.status_code == 405:
            methods = documented_methods(app, request.url.path)
            if methods:
                headers = {**(exc.headers or {}), "Allow": ", ".join(methods)}
                return JSONResponse({"detail": exc.detail}, status_code=405, headers=headers)
        return await http_exception_handler(request, exc)

    @app.exception_handler(RequestValidationError)
    async def invalid_request(request: Request, exc: RequestValidationError) -> JSONResponse:
        # the errors without the offending input (it may be NaN, which JSON cannot carry)
        detail = [
            {
                "loc": list(e.get("loc", ())),
                "msg": str(e.get("msg", "invalid")).removeprefix("Value error, "),
                "type": e.get("type", "value_error"),
            }
            for e in exc.errors()
        ]
        return JSONResponse({"detail": detail}, status_code=422)

    for r in (state.router, control.router, jobs.router, jobs.fields_router, recordings.router, field.router):
        app.include_router(r)

    @app.get("/", include_in_schema=False)
    async def index() -> FileResponse:
        return FileResponse(WEB / "index.html", headers={"Cache-Control": "no-store"})

    app.mount("/web", StaticFiles(directory=WEB), name="web")
    return app
