"""What every subcommand shares: the one-line user error, output-folder and thread checks,
and the help formatter."""

from __future__ import annotations

import argparse
import os
from pathlib import Path


class UsageError(Exception):
    """A user mistake: reported in one line, exit code 2."""


def output_folder(path: str, flag: str) -> Path:
    """An output folder given on the command line: it may not exist yet, but may not be a file."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{flag} {out} exists and is not a folder")
    return out


def check_threads(n: int | None) -> None:
    if n is not None and n < 1:
        raise UsageError("--threads must be at least 1")


class Help(argparse.HelpFormatter):
    """Shows each option's default, unless its help already says it or there is none."""

    def _get_help_string(self, action: argparse.Action) -> str:
        h = action.help or ""
        d = action.default
        if "default" in h or d is None or d is False or d is argparse.SUPPRESS or not action.option_strings:
            return h
        return f"{h} (default: %(default)s)"


def check_weights_env() -> None:
    """A ``ROWNAV_WEIGHTS`` that names no loadable network is said once by the command, before it
    starts anything (not as a traceback from the navigator's process when it first needs it)."""
    if not os.environ.get("ROWNAV_WEIGHTS"):
        return
    from navigator.perception.segment import ModelError, check_weights, weights_from_env

    try:
        check_weights(weights_from_env())
    except ModelError as exc:
        raise UsageError(f"ROWNAV_WEIGHTS: {exc}") from exc


def version() -> str:
    from navigator import __version__

    return __version__


def add_field_options(p: argparse.ArgumentParser, seed_help: str) -> None:
    """The simulated field a command runs on, and what O_F would otherwise decide."""
    p.add_argument("--field", default="paper-sugar-beet", help="preset name or FieldConfig TOML (default: paper-sugar-beet)")
    p.add_argument("--seed", type=int, default=0, help=f"{seed_help} (default 0)")


def add_look_option(p: argparse.ArgumentParser) -> None:
    from navigator.robot.sim.render import LOOKS

    p.add_argument(
        "--look", default="stylised", choices=LOOKS, help="the simulated camera: stylised (cartoon plants), or real (photo-textured)"
    )


def check_look(look: str) -> None:
    """The real look needs its texture bank: a clear error now, not in a worker later."""
    if look == "real":
        from navigator.robot.sim.textures import TextureBankError, load_bank

        try:
            load_bank()
        except TextureBankError as exc:
            raise UsageError(str(exc)) from exc


def add_coverage_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--first-turn", "--direction", dest="direction", choices=["auto", "left", "right"], default=None,
                   help="the turn at the end of row 1 (default auto: O_F finds it in the first row)")  # fmt: skip
    p.add_argument("--rows", type=int, default=None,
                   help="rows in the field: it ends after this many, O_F checks (default: the last row is found by O_F)")  # fmt: skip


def first_turn(args: argparse.Namespace) -> str | None:
    """--first-turn as the navigator takes it: None for auto."""
    return None if args.direction in (None, "auto") else args.direction


def check_start_row(start_row: int, rows: int | None, turn: str | None) -> None:
    if start_row < 1:
        raise UsageError("--start-row must be at least 1")
    if rows is not None and start_row > rows:
        raise UsageError(f"--start-row {start_row} is beyond the field's --rows {rows}")
    if start_row > 1 and turn is None:
        raise UsageError("--start-row inside the field needs --first-turn left or right: O_F finds the first turn only at the field's edge")


def check_rows(rows: int | None) -> None:
    if rows is not None and rows < 1:
        raise UsageError("--rows must be at least 1")


def add_kind_options(p, kind) -> None:
    """A robot kind's own options (``navigator.robot.kinds``)."""
    for opt in kind.options:
        p.add_argument(opt.flag, **opt.kwargs)


def kind_options(kind, args: argparse.Namespace) -> dict:
    """The values of a kind's options in parsed arguments."""
    return {o.dest: getattr(args, o.dest) for o in kind.options if hasattr(args, o.dest)}
