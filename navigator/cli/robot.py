"""``rownav sim robot --ros2`` (the simulator as a ROS 2 robot, in real time) and ``rownav sim
record-bag`` (a simulator drive written as the rosbag2 a robot records)."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path

from navigator.cli.common import Help, UsageError, add_field_options
from navigator.robot.sim.world import CORNERS


def _profile(name: str):
    try:
        from navigator.robot.ros2.profile import ProfileError, load_profile
    except ImportError as exc:
        raise UsageError(f"the ROS 2 bridge needs its packages ({exc.name}): run ./scripts/setup.sh") from exc
    try:
        return load_profile(name)
    except ProfileError as exc:
        raise UsageError(str(exc)) from exc


def _field(name: str) -> None:
    from navigator.robot.sim.field import FieldConfigError, load_field_config

    try:
        load_field_config(name)
    except FieldConfigError as exc:
        raise UsageError(str(exc)) from exc


def _camera(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise UsageError(f"--camera {text!r}: give WIDTHxHEIGHT, e.g. 480x360") from None
    if not (64 <= w <= 1920 and 48 <= h <= 1080):
        raise UsageError("--camera must be between 64x48 and 1920x1080")
    return w, h


def cmd_sim_robot(args: argparse.Namespace) -> int:
    if not args.ros2:
        raise UsageError("rownav sim robot publishes over ROS 2: add --ros2")
    _field(args.field)
    profile = _profile(args.robot_config)
    if not 0 <= args.domain_id <= 232:
        raise UsageError("--domain-id must be 0-232 (ROS_DOMAIN_ID)")
    if not 1 <= args.fps <= 60:
        raise UsageError("--fps must be between 1 and 60")
    camera = _camera(args.camera)
    from navigator.robot.ros2.sim_node import SimRobotNode
    from navigator.robot.sim.field import load_field_config
    from navigator.robot.sim.render import default_intrinsics
    from navigator.robot.sim.world import SimWorld, corner_start

    world = SimWorld.create(load_field_config(args.field), seed=args.seed, intrinsics=default_intrinsics(*camera))
    world.robot.pose = corner_start(world.field, args.corner)
    node = SimRobotNode(world, profile, args.domain_id, fps=args.fps, watchdog_s=args.watchdog, interface=args.dds_interface)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    print(
        f"rownav: simulated robot on DDS domain {args.domain_id} ({profile.name} topics; field {args.field}, seed {args.seed}, "
        f"corner {args.corner}); it stops without a command for {args.watchdog:g} s",
        flush=True,
    )
    node.run(stop, seconds=args.seconds)
    summary = node.summary()
    if args.summary:
        Path(args.summary).write_text(json.dumps(summary, indent=1))
    print(f"rownav: simulated robot stopped: {summary['frames']} frames, {summary['distance_m']} m driven", file=sys.stderr)
    return 0


def cmd_record_bag(args: argparse.Namespace) -> int:
    _field(args.field)
    profile = _profile(args.robot_config)
    if not 0 < args.seconds <= 3600:
        raise UsageError("--seconds must be between 0 and 3600")
    if args.corner not in CORNERS:
        raise UsageError(f"--corner must be one of {', '.join(CORNERS)}")
    out = Path(args.out)
    if out.exists():
        raise UsageError(f"--out {out} exists: a bag is written into a new folder")
    from tqdm import tqdm

    from navigator.offline.record_bag import record_sim_bag

    steps = int(round(args.seconds * args.fps))
    with tqdm(total=steps, desc="record-bag", unit="frame", file=sys.stderr, disable=steps < 20) as bar:
        summary = record_sim_bag(
            args.field, args.seed, args.seconds, out, profile, args.corner, args.fps, progress=lambda i, n: bar.update(1)
        )
    print(f"rownav: wrote {out} ({summary['frames']} frames, {summary['messages']} messages, MCAP)")
    return 0


def add_parsers(simsub) -> None:
    r = simsub.add_parser(
        formatter_class=Help,
        name="robot",
        help="the simulator as a ROS 2 robot: publishes its camera, odometry and IMU over DDS and obeys /cmd_vel",
        description="Run the simulated field and robot in real time as a ROS 2 robot on the sim-ros2 topics "
        "(colour, aligned depth, CameraInfo, odometry, IMU, true pose). A base-style watchdog stops it when no "
        "velocity command arrives for --watchdog seconds. `rownav serve --robot ros2 --robot-config sim-ros2` drives it.",
    )
    r.add_argument("--ros2", action="store_true", help="publish over ROS 2 (DDS); the one transport there is")
    add_field_options(r, "field seed")
    r.add_argument("--corner", default="S1", choices=list(CORNERS), help="where the robot starts")
    r.add_argument("--robot-config", default="sim-ros2", metavar="FILE", help="profile whose topics it publishes")
    r.add_argument("--domain-id", type=int, default=0, help="DDS domain (ROS_DOMAIN_ID)")
    r.add_argument("--dds-interface", metavar="NAME", default=None, help="network interface (default: loopback only)")
    r.add_argument("--camera", default="480x360", help="camera image size WIDTHxHEIGHT")
    r.add_argument("--fps", type=float, default=10.0, help="camera frame rate")
    r.add_argument("--watchdog", type=float, default=0.5, help="seconds without a command before the base stops")
    r.add_argument("--seconds", type=float, default=None, help="stop after this long (default: run until Ctrl-C)")
    r.add_argument("--summary", default=None, metavar="FILE", help="write frames, distance, pose and damage as JSON when it stops")
    r.set_defaults(func=cmd_sim_robot)
    b = simsub.add_parser(
        formatter_class=Help,
        name="record-bag",
        help="a simulator drive (the navigator in the loop) written as a rosbag2 (MCAP) with the sim-ros2 topics",
    )
    add_field_options(b, "field seed")
    b.add_argument("--seconds", type=float, required=True, help="length of the drive (simulated seconds)")
    b.add_argument("--out", required=True, metavar="BAG", help="the bag folder to write (must not exist)")
    b.add_argument("--corner", default="S1", help="where the robot starts (S1-S4)")
    b.add_argument("--fps", type=float, default=10.0, help="camera frame rate")
    b.add_argument("--robot-config", default="sim-ros2", metavar="FILE", help="profile whose topics and encodings it records")
    b.set_defaults(func=cmd_record_bag)
