"""docs/API.md's reference is the OpenAPI schema's: regenerated here, it must equal the file, so
that a route, a status or a state field cannot change without its documentation."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_the_api_reference_is_the_schemas():
    from server.apidoc import BEGIN, generated

    text = (ROOT / "docs" / "API.md").read_text()
    assert BEGIN in text, "docs/API.md lost its generated part: run python -m server.apidoc docs/API.md"
    documented = BEGIN + text.split(BEGIN, 1)[1]
    assert documented == generated(), "docs/API.md is out of date: run python -m server.apidoc docs/API.md"


def test_every_state_field_and_operation_is_in_the_reference():
    from server.apidoc import generated
    from server.schemas import ServerState

    ref = generated()
    assert all(f"| `{k}` |" in ref for k in ServerState.model_fields)
    for path in ("/api/state", "/api/start", "/api/estop", "/api/teleop", "/api/runs/{run_id}", "/api/config"):
        assert f"`{path}`" in ref
