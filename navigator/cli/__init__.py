"""The ``rownav`` command line: one entry point, one module per subcommand with its option checks."""

from __future__ import annotations

import argparse
import sys

from navigator.cli import detect, replay, serve, sim, sweep, train, trial
from navigator.cli.common import Help, UsageError, check_weights_env, version

__all__ = ["UsageError", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rownav", description="Vision-based navigation for arable fields", formatter_class=Help)
    p.add_argument("--version", action="version", version=f"rownav {version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=argparse.ArgumentParser)
    for module in (detect, sim, trial, sweep, serve, replay, train):
        module.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    if args.command == "sim" and args.sim_command is None:
        print("rownav sim: choose what to simulate: `rownav sim render ...` (drive along a row, write frames and ground truth)"
              ", `rownav sim dataset ...` (a randomised training set), `rownav sim textures ...` (the real look's texture bank)"
              ", `rownav sim robot --ros2` (the simulator as a ROS 2 robot)"
              " or `rownav sim record-bag ...` (a drive as a rosbag2); see `rownav sim --help`", file=sys.stderr)  # fmt: skip
        return 2
    try:
        check_weights_env()
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(f"rownav: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rownav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
