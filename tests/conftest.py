from __future__ import annotations

import os
from pathlib import Path

import pytest

from navigator.core.paths import shared_dataset
from navigator.offline.sweep import LOCAL_RAY_ENV
from navigator.perception.segment import DEFAULT_ONNX

# set before any test imports Ray: every Ray the tests start (local sweeps, the cluster test's
# head and its drivers) is one node on 127.0.0.1
os.environ.update(LOCAL_RAY_ENV, RAY_USAGE_STATS_ENABLED="0")


@pytest.fixture(scope="session")
def shared_data() -> Path:
    root = shared_dataset()
    if root is None:
        pytest.skip("needs the shared CRDLD dataset at ../shared/data/crdld-rgbd (or $ROWNAV_DATA)")
    return root


@pytest.fixture(scope="session")
def weights() -> Path:
    if not DEFAULT_ONNX.exists():
        pytest.fail(f"committed weights missing at {DEFAULT_ONNX}")
    return DEFAULT_ONNX
