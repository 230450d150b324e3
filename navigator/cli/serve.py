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
    check_robot_options(args)
    if args.fault is not None:
        if args.robot != "sim":
            raise UsageError("--fault injects sensor faults into the simulated robot (--robot sim)")
        from navigator.robot.sim.faults import FaultSpecError, parse_faults

        try:
            parse_faults(args.fault)
        except FaultSpecError as exc:
            raise UsageError(str(exc)) from exc
    for name in ("port", "viser_port", "rerun_port", "rerun_grpc_port"):
        v = getattr(args, name)
        if v is not None and not (1 <= v <= 65535):
            raise UsageError(f"--{name.replace('_', '-')} must be a port number (1-65535)")
    check_rows(args.rows)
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
    return serve(args, data, token, generated)


def check_robot_options(args: argparse.Namespace) -> None:
    """``--robot ros2`` needs a valid profile and the DDS packages; the simulated robot none."""
    if args.robot == "sim":
        for name in ("robot_config", "dds_interface"):
            if getattr(args, name) is not None:
                raise UsageError(f"--{name.replace('_', '-')} is for --robot ros2")
        return
    if args.robot_config is None:
        raise UsageError("--robot ros2 needs --robot-config FILE.toml (or a shipped profile: hexman, sim-ros2)")
    if not 0 <= args.domain_id <= 232:
        raise UsageError("--domain-id must be 0-232 (ROS_DOMAIN_ID)")
    try:
        from navigator.robot.ros2.profile import ProfileError, load_profile
    except ImportError as exc:
        raise UsageError(f"the ROS 2 bridge needs its packages ({exc.name}): run ./scripts/setup.sh") from exc
    try:
        load_profile(args.robot_config)
    except ProfileError as exc:
        raise UsageError(str(exc)) from exc


def add_robot_options(p, what: str = "robot") -> None:
    p.add_argument(
        "--robot-config", metavar="FILE", default=None, help="ROS 2 robot profile: a TOML file or a shipped name (hexman, sim-ros2)"
    )
    p.add_argument("--domain-id", type=int, default=0, help="DDS domain (ROS_DOMAIN_ID, default 0)")
    p.add_argument(
        "--dds-interface",
        metavar="NAME",
        default=None,
        help="network interface of the robot (default: loopback only; $CYCLONEDDS_URI overrides)",
    )


def add_parser(sub) -> None:
    sv = sub.add_parser(
        formatter_class=Help,
        name="serve",
        help="the supervisor and operator dashboard, driving the simulated robot or a ROS 2 robot",
        description="Start the navigator process with the simulated robot (or a ROS 2 robot over DDS: --robot ros2 --robot-config FILE), "
        "the FastAPI supervisor with the dashboard, and the viser and rerun views. For --robot ros2, --field and --seed name the "
        "simulated field behind a sim-ros2 robot (its map and figures); a robot without a ground-truth topic has no map.",
    )
    sv.add_argument(
        "--robot", default="sim", choices=["sim", "ros2"], help="robot to drive: the simulator in-process, or a ROS 2 robot over DDS"
    )
    add_robot_options(sv)
    sv.add_argument(
        "--fault",
        metavar="SPEC",
        default=None,
        help="inject sensor faults into the simulated robot: KIND@START+DURATION,... seconds after Start; kinds: no-frames, "
        "black, saturated, wrong-size, depth-nan, depth-zero, odom-frozen (e.g. black@20+2)",
    )
    add_field_options(sv, "field seed")
    add_look_option(sv)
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
