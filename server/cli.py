"""``rownav serve`` once its options are checked (``navigator.cli.serve``): the supervisor with
the dashboard and the robot, on uvicorn.

Shutdown (SIGTERM, Ctrl-C) stops the robot first, then closes the streams: uvicorn on its own
waits for every open connection, and the dashboard always holds one (the camera stream)."""

from __future__ import annotations

import argparse
import asyncio
import ipaddress
import os
import sys
from pathlib import Path

import uvicorn

from server.app import create_app
from server.deps import ServeSettings
from server.navproc import NavProcConfig

GRACEFUL_S = 2.0  # what open streams get to finish after the robot has stopped


class RownavServer(uvicorn.Server):
    """uvicorn whose exit begins with the robot: the supervisor stops it (and a ROS 2 robot hears
    zero velocity) and the streams end, before uvicorn waits for connections."""

    def __init__(self, config: uvicorn.Config, app) -> None:
        super().__init__(config)
        self.rownav_app = app
        app.state.server_state = self.server_state  # its connections: the state socket paces each client by its pongs

    def handle_exit(self, sig, frame) -> None:
        app = self.rownav_app
        app.state.closing.set()  # the MJPEG and WebSocket loops end at their next turn
        loop = getattr(app.state, "loop", None)
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(lambda: asyncio.ensure_future(app.state.supervisor.stop()))
        super().handle_exit(sig, frame)


def beyond_loopback(host: str) -> bool:
    if host in ("localhost", ""):
        return host == ""
    try:
        return not ipaddress.ip_address(host).is_loopback
    except ValueError:
        return True  # a host name: whatever it resolves to is not known to be loopback


def show_token(token: str, data: Path) -> str:
    """The generated token goes to the terminal once, never into a log: with the output not a
    terminal, it is written to ``DATA/token`` (readable by this user only) and the log says where."""
    if sys.stdout.isatty():
        return f"rownav: control token (shown once; set --token or ROWNAV_TOKEN to choose one): {token}"
    path = data / "token"
    data.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(token + "\n")
    return f"rownav: control token written to {path} (this user only; the output is not a terminal, so it is not shown)"


def settings_from(args: argparse.Namespace, data: Path, token: str, kind, options: dict) -> ServeSettings:
    """The one settings object of a served run, from the checked options (``navigator.cli.serve``)."""
    from navigator.robot.kinds import kind_module

    navigator = NavProcConfig(
        field=args.field,
        seed=args.seed,
        direction=None if args.direction in (None, "auto") else args.direction,
        rows=args.rows,
        speed=args.speed,
        data=str(data),
        rerun_grpc_port=None if args.no_rerun else args.rerun_grpc_port,
        look=args.look,
        robot=kind.name,
        robot_module=kind_module(kind),
        robot_options=options,
    )
    return ServeSettings(
        token=token,
        navigator=navigator,
        host=args.host,
        port=args.port,
        viser_port=None if args.no_viser else args.viser_port,
        rerun_web_port=None if args.no_rerun else args.rerun_port,
    )


def serve(args: argparse.Namespace, data: Path, token: str, generated: bool, kind, options: dict) -> int:
    settings = settings_from(args, data, token, kind, options)
    app = create_app(settings)
    url = f"http://{args.host}:{args.port}/"
    print(f"rownav: dashboard at {url}  ({kind.describe(options)}, field {args.field}, seed {args.seed})", flush=True)
    if beyond_loopback(args.host):
        print(
            f"rownav: warning: listening on {args.host}, beyond this machine: anyone who can reach it sees the state, the camera and "
            "the recordings; control needs the token" + ("" if not generated else " (a generated one: keep it private)"),
            file=sys.stderr,
            flush=True,
        )
    if generated:
        print(show_token(token, data), flush=True)
    # ws="websockets": the implementation with ping/pong, which the state socket paces clients by that
    # do not ack; no per-message deflate: each connection's zlib state is ~300 KB, and 50 viewers'
    # compression cost CPU and left the server's heap 16 MB larger after they left
    config = uvicorn.Config(
        app,
        host=args.host,
        port=args.port,
        log_level="warning",
        timeout_graceful_shutdown=GRACEFUL_S,
        ws="websockets",
        ws_per_message_deflate=False,
    )
    RownavServer(config, app).run()
    return 0
