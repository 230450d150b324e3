"""``rownav serve``: the options and their checks; the supervisor itself lives in ``server``
and is imported only when the command runs (the core never imports the web layer)."""

from __future__ import annotations

import argparse

from navigator.cli.common import (
    Help,
    UsageError,
    add_coverage_options,
    add_field_options,
    add_look_option,
    check_look,
    check_rows,
    kind_options,
    output_folder,
)


def cmd_serve(args: argparse.Namespace) -> int:
    import os
    import secrets

    from navigator.robot.sim.field import FieldConfigError, load_field_config

    try:
        load_field_config(args.field)
    except FieldConfigError as exc:
        raise UsageError(str(exc)) from exc
    kind, options = robot_options(args)
    for name in ("port", "viser_port", "rerun_port", "rerun_grpc_port"):
        v = getattr(args, name)
        if v is not None and not (1 <= v <= 65535):
            raise UsageError(f"--{name.replace('_', '-')} must be a port number (1-65535)")
    check_rows(args.rows)
    if args.speed is not None and not (0 < args.speed <= 10):
        raise UsageError("--speed must be in (0, 10] m/s (and within the robot's limit, checked at the start)")
    check_look(args.look)
    data = output_folder(args.data, "--data")
    token = args.token or os.environ.get("ROWNAV_TOKEN")
    generated = token is None
    if generated:
        token = secrets.token_urlsafe(16)
    try:
        from server.cli import serve
    except ImportError as exc:
        raise UsageError(f"the supervisor needs its packages ({exc.name}): run ./scripts/setup.sh") from exc
    return serve(args, data, token, generated, kind, options)


def robot_options(args: argparse.Namespace):
    """The robot kind asked for and its own options, checked; another kind's option is refused."""
    from navigator.robot.kinds import KindOptionError, kind_names, robot_kind

    kind = robot_kind(args.robot)
    mine = {o.flag for o in kind.options}
    for name in kind_names(servable=True):
        for opt in robot_kind(name).options:
            if opt.flag not in mine and getattr(args, opt.dest, opt.default) != opt.default:
                raise UsageError(f"{opt.flag} is for --robot {name}")
    options = kind_options(kind, args)
    try:
        kind.check(options)
    except KindOptionError as exc:
        raise UsageError(str(exc)) from exc
    return kind, options


def add_robot_options(p) -> None:
    """``--robot`` and the options of every kind ``serve`` drives, a group each."""
    from navigator.robot.kinds import kind_names, robot_kind

    names = kind_names(servable=True)
    helps = "; ".join(f"{n}: {robot_kind(n).help}" for n in names)
    p.add_argument("--robot", default="sim", choices=names, help=f"robot to drive ({helps})")
    taken: set[str] = set()
    for name in names:
        kind = robot_kind(name)
        group = p.add_argument_group(f"--robot {name}")
        for opt in kind.options:
            if opt.flag not in taken:
                group.add_argument(opt.flag, **opt.kwargs)
                taken.add(opt.flag)


def add_parser(sub) -> None:
    sv = sub.add_parser(
        formatter_class=Help,
        name="serve",
        help="the supervisor and operator dashboard, driving the simulated robot or a ROS 2 robot",
        description="Start the navigator process with the simulated robot (or a ROS 2 robot over DDS: --robot ros2 --robot-config FILE), "
        "the FastAPI supervisor with the dashboard, and the viser and rerun views. For --robot ros2, --field and --seed name the "
        "simulated field behind a sim-ros2 robot (its map and figures); a robot without a ground-truth topic has no map.",
    )
    add_robot_options(sv)
    add_field_options(sv, "field seed")
    add_look_option(sv)
    add_coverage_options(sv)
    sv.add_argument("--speed", type=float, default=None, help="m/s in the rows (default 0.3, as the paper; at most the robot's limit)")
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
