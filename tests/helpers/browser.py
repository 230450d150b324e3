"""The browser the dashboard tests drive."""

from __future__ import annotations

import os


def chromium() -> str:
    """Debian's chromium for the browser tests: its path, or the test module skipped with the
    reason (CI must have it: .ci/run installs it)."""
    import shutil

    import pytest

    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        if os.environ.get("CI"):
            raise RuntimeError("CI needs Debian's chromium for the browser tests (.ci/run installs it)")
        pytest.skip("needs Debian's chromium (apt-get install chromium) for the browser tests", allow_module_level=True)
    return path
