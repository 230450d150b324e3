"""Where the shared data lives: ``$ROWNAV_DATA`` or ``../shared/data/crdld-rgbd`` beside the checkout."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent


def shared_dataset() -> Path | None:
    env = os.environ.get("ROWNAV_DATA")
    candidates = [Path(env)] if env else []
    candidates += [REPO_ROOT.parent / "shared" / "data" / "crdld-rgbd", Path.cwd().parent / "shared" / "data" / "crdld-rgbd"]
    for c in candidates:
        if (c / "train" / "image").is_dir():
            return c
    return None
