from __future__ import annotations

from pathlib import Path

import pytest

from navigator.paths import shared_dataset
from navigator.perception.segment import DEFAULT_ONNX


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
