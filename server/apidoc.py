"""The API reference in ``docs/API.md``, generated from the supervisor's OpenAPI schema so that
the two cannot drift (a test compares them): every operation with its summary, whether it
needs the token, its statuses, and every field of the state it serves.

    python -m server.apidoc docs/API.md     rewrite the generated part of the file
"""

from __future__ import annotations

import sys
from pathlib import Path

BEGIN = "<!-- generated from the OpenAPI schema by `python -m server.apidoc docs/API.md`: do not edit below -->"
END = "<!-- end of the generated part -->"


def _schema() -> dict:
    from server.app import create_app
    from server.deps import ServeSettings
    from server.navproc import NavProcConfig

    return create_app(ServeSettings(token="-", navigator=NavProcConfig(data="/tmp/rownav-apidoc"))).openapi()


def _type(prop: dict, schemas: dict) -> str:
    if "$ref" in prop:
        return prop["$ref"].rsplit("/", 1)[-1]
    if "anyOf" in prop:
        return " or ".join(_type(p, schemas) for p in prop["anyOf"])
    if prop.get("type") == "array":
        return f"list of {_type(prop.get('items', {}), schemas)}"
    if "enum" in prop:
        return " / ".join(str(v) for v in prop["enum"])
    return prop.get("type", "any")


def _operations(spec: dict) -> list[str]:
    rows = ["| method | path | what | token | statuses |", "|---|---|---|---|---|"]
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            desc = (op.get("description") or "").strip().split("\n\n")[0].replace("\n", " ")
            what = desc or (op.get("summary") or "").strip()  # the docstring's first paragraph, else the summary given
            token = "yes" if "401" in op.get("responses", {}) else "no"
            statuses = ", ".join(sorted(op.get("responses", {})))
            rows.append(f"| {method.upper()} | `{path}` | {what} | {token} | {statuses} |")
    return rows


def _fields(spec: dict, name: str) -> list[str]:
    schemas = spec["components"]["schemas"]
    s = schemas[name]
    about = f": {' '.join(s['description'].split())}" if s.get("description") else ""
    rows = [f"**{name}**{about}", "", "| key | type | meaning |", "|---|---|---|"]
    for key, prop in s["properties"].items():
        rows.append(f"| `{key}` | {_type(prop, schemas)} | {prop.get('description', '').replace('|', '/')} |")
    return rows + [""]


def generated() -> str:
    """The generated part of ``docs/API.md``."""
    spec = _schema()
    lines = [BEGIN, "", f"## Operations ({spec['info']['title']}, version {spec['info']['version']})", ""]
    lines += _operations(spec)
    lines += ["", "## The state (`GET /api/state`, `WS /ws/state`)", ""]
    for name in ("ServerState", "Lamps", "PerceptionMsg", "SensorMsg", "OperatorNotice"):
        lines += _fields(spec, name)
    return "\n".join(lines + [END]) + "\n"


def rewrite(path: Path) -> None:
    text = path.read_text() if path.exists() else ""
    head = text.split(BEGIN)[0] if BEGIN in text else text + "\n"
    path.write_text(head.rstrip("\n") + "\n\n" + generated())


if __name__ == "__main__":
    rewrite(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/API.md"))
