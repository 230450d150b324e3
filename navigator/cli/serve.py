"""``rownav serve``: the options and their checks; the supervisor itself lives in ``server``
and is imported only when the command runs (the core never imports the web layer)."""

from __future__ import annotations

import argparse

from navigator.cli.common import Help, UsageError, add_coverage_options, add_field_options, check_rows, output_folder


def cmd_serve(args: argparse.Namespace) -> int:
    import os
    import secrets

    from navigator.robot.sim.field import FieldConfigError, load_field_config

    if args.robot != "sim":
        raise UsageError("only the simulated robot (--robot sim) is available in this version")
    try:
        load_field_config(args.field)
    except FieldConfigError as exc:
        raise UsageError(str(exc)) from exc
    for name in ("port", "viser_port", "rerun_port", "rerun_grpc_port"):
        v = getattr(args, name)
        if v is not None and not (1 <= v <= 65535):
            raise UsageError(f"--{name.replace('_', '-')} must be a port number (1-65535)")
    check_rows(args.rows)
    data = output_folder(args.data, "--data")
    token = args.token or os.environ.get("ROWNAV_TOKEN")
    generated = token is None
    if generated:
        token = secrets.token_urlsafe(16)
    try:
        from server.cli import serve
    except ImportError as exc:
        raise UsageError(f"the supervisor needs its packages ({exc.name}): run ./scripts/setup.sh") from exc
    return serve(args, data, token, generated)


def add_parser(sub) -> None:
    sv = sub.add_parser(
        formatter_class=Help,
        name="serve",
        help="the supervisor and operator dashboard with the simulated robot",
        description="Start the navigator process with the simulated robot, the FastAPI supervisor with the dashboard, "
        "and the viser and rerun views.",
    )
    sv.add_argument("--robot", default="sim", choices=["sim"], help="robot to drive (default: sim)")
    add_field_options(sv, "field seed")
    add_coverage_options(sv)
    sv.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    sv.add_argument("--port", type=int, default=8000, help="dashboard and API port (default 8000)")
    sv.add_argument("--token", default=None, help="control token (default: $ROWNAV_TOKEN, else a random one, printed once)")
    sv.add_argument("--data", default="runs", help="folder for runs and recordings (default ./runs)")
    sv.add_argument("--viser-port", type=int, default=8081, help="viser 3D view port (default 8081)")
    sv.add_argument("--rerun-port", type=int, default=9090, help="rerun web viewer port (default 9090)")
    sv.add_argument("--rerun-grpc-port", type=int, default=9876, help="rerun live data port (default 9876)")
    sv.add_argument("--no-viser", action="store_true", help="no viser 3D view")
    sv.add_argument("--no-rerun", action="store_true", help="no live rerun viewer (recordings are still written)")
    sv.set_defaults(func=cmd_serve)

