"""What the routes share, injected with ``Depends``: the supervisor, the run store, the
settings, the optional views, and the token and operator checks of control requests."""

from __future__ import annotations

import hmac
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Request

from server.fields import FieldStore
from server.navproc import NavProcConfig
from server.runs import RunStore
from server.supervisor import Supervisor

WEB = Path(__file__).resolve().parent.parent / "web"  # the dashboard and the review page, no build step


@dataclass(frozen=True)
class ServeSettings:
    """The supervisor's settings; what the navigator process needs is ``navigator``, passed on whole."""

    token: str
    navigator: NavProcConfig = field(default_factory=NavProcConfig)
    host: str = "127.0.0.1"
    port: int = 8000
    viser_port: int | None = 8081
    rerun_web_port: int | None = 9090
    heartbeat_timeout: float = 1.0

    @property
    def data(self) -> Path:
        return Path(self.navigator.data)


@dataclass
class Views:
    """The optional views beside the dashboard (each may be off or fail to start)."""

    scene: object | None = None  # the viser scene
    scene_error: str | None = None
    rerun_web_port: int | None = None


async def supervisor(request: Request) -> Supervisor:  # async, as every dependency here: a sync one runs on
    # anyio's thread pool, and a burst of 50 viewers started 40 threads, each with its own malloc arena
    return request.app.state.supervisor


async def store(request: Request) -> RunStore:
    return request.app.state.store


async def fields(request: Request) -> FieldStore:
    return request.app.state.fields


async def settings(request: Request) -> ServeSettings:
    return request.app.state.settings


async def views(request: Request) -> Views:
    return request.app.state.views


async def authorised(request: Request, authorization: str | None = Header(default=None)) -> None:
    """Control needs ``Authorization: Bearer <token>``, compared in constant time."""
    given = ""
    if authorization and authorization.lower().startswith("bearer "):
        given = authorization[7:].strip()
    token = request.app.state.settings.token
    if not given or not hmac.compare_digest(given.encode(), token.encode()):
        raise HTTPException(status_code=401, detail="missing or wrong token", headers={"WWW-Authenticate": "Bearer"})


OPERATOR_MAX = 40


def operator_name(raw: str | None, host: str | None) -> str:
    """The name an operator gives (``X-Operator``), as people read it: HTTP carries header bytes,
    which the server hands over as Latin-1; a name sent as UTF-8 (Jörg) is decoded as such,
    and so is one percent-encoded (a browser can send only Latin-1 headers: the dashboard
    encodes). Control characters go; a blank name is the caller's address, marked as such."""
    from urllib.parse import unquote

    text = raw or ""
    try:
        text = text.encode("latin-1").decode("utf-8")
    except (UnicodeEncodeError, UnicodeDecodeError):
        pass
    if "%" in text:
        text = unquote(text, errors="replace")
    name = "".join(c for c in text if c.isprintable()).strip()[:OPERATOR_MAX]
    return name or f"anonymous ({host or 'unknown'})"


async def operator(request: Request, x_operator: str | None = Header(default=None)) -> str:
    return operator_name(x_operator, request.client.host if request.client else None)


async def lease_id(x_lease: str | None = Header(default=None)) -> str | None:
    return x_lease


SupervisorDep = Annotated[Supervisor, Depends(supervisor)]
StoreDep = Annotated[RunStore, Depends(store)]
FieldsDep = Annotated[FieldStore, Depends(fields)]
SettingsDep = Annotated[ServeSettings, Depends(settings)]
ViewsDep = Annotated[Views, Depends(views)]
OperatorDep = Annotated[str, Depends(operator)]
LeaseDep = Annotated[str | None, Depends(lease_id)]
