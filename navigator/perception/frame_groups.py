"""Named groups of dataset frames, e.g. the CRDLD frames of one field condition, found by looking.

A TOML file of tables, each with ``frames = ["100-124", "130"]`` (inclusive ranges of the
numbered frames ``N.jpg``) and an optional ``about`` text; see ``scripts/crdld_conditions.toml``.
"""

from __future__ import annotations

from pathlib import Path

import tomllib


class FrameGroupError(ValueError):
    """A frame-group file that cannot be read; the message says where and why."""


def load_frame_groups(path: Path) -> dict[str, set[str]]:
    """Group name -> frame file names (``N.jpg``)."""
    try:
        data = tomllib.loads(Path(path).read_text())
    except OSError as exc:
        raise FrameGroupError(f"{path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise FrameGroupError(f"{path}: not valid TOML ({exc})") from None
    out = {}
    for name, group in data.items():
        if not isinstance(group, dict) or not isinstance(group.get("frames"), list):
            raise FrameGroupError(f'{path}: [{name}] needs frames = ["A-B", ...]')
        frames = set()
        for r in group["frames"]:
            a, _, b = str(r).partition("-")
            if not a.isdigit() or (b and not b.isdigit()):
                raise FrameGroupError(f"{path}: [{name}] frame range {r!r} is not N or A-B")
            frames.update(f"{i}.jpg" for i in range(int(a), int(b or a) + 1))
        out[name] = frames
    return out
