"""The OpenAPI schema says what the server does: a bounded schemathesis run with every check
against a real server (with the token, so the commands run too)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from harness.serve import Server

pytest.importorskip("schemathesis", reason="schemathesis is not installed (it comes with the dev extras: scripts/setup.sh dev)")


def test_schema_documents_every_status():
    from server.app import create_app
    from server.deps import ServeSettings
    from server.navproc import NavProcConfig

    spec = create_app(ServeSettings(token="x", navigator=NavProcConfig(data="/tmp/rownav-openapi"))).openapi()
    teleop = spec["paths"]["/api/teleop"]["post"]["responses"]
    assert {"200", "401", "409", "413", "422"} <= set(teleop)
    assert "type" in spec["components"]["schemas"]["ValidationIssue"]["required"]
    assert "404" in spec["paths"]["/api/recordings/{run_id}"]["get"]["responses"]


def test_schemathesis_with_every_check_is_clean(tmp_path):
    """Every check but one: a start's job has rules between its keys (start_row within rows, a start
    inside the field with its first turn, a speed within the robot's limit) that a JSON schema cannot
    state, so a schema-valid job may well be a 422 naming its key (tests/test_field_jobs_api.py)."""
    st = shutil.which("st", path=str(Path(sys.executable).parent)) or shutil.which("st")
    assert st, "schemathesis's st command"
    srv = Server(tmp_path / "runs")
    try:
        p = subprocess.run(
            [st, "run", f"{srv.url}/openapi.json", "--checks", "all", "--exclude-checks", "positive_data_acceptance",
             "--max-examples", "12", "--seed", "7",
             "-H", f"Authorization: Bearer {srv.token}", "--request-timeout", "10", "--no-color"],
            capture_output=True, text=True, timeout=600,
        )  # fmt: skip
    finally:
        srv.close()
    assert p.returncode == 0, p.stdout[-6000:] + p.stderr[-2000:]
