"""The import graph reads top-down: cli -> server / offline -> runtime -> behaviour ->
control / perception / robot -> core, and never upwards (the core never
imports the web layer)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAYERS = [  # lowest first; a module may import its own layer and those below
    r"core",
    r"robot|perception|control|evaluate\.metrics|evaluate\.labels|evaluate\.report",
    r"behaviour",
    r"runtime\.(navigator|modes|reporting|sensor_guard|estimation|alerts|jobs|pacing|progress)|runtime$|presentation",
    r"runtime\.session|evaluate|offline\.replay",
    r"offline",
]


def layer(module: str) -> int | None:
    if module.startswith("server"):
        return len(LAYERS)
    if module.startswith("navigator.cli"):
        return len(LAYERS) + 1
    name = module.removeprefix("navigator.")
    for n, pattern in enumerate(LAYERS):
        if re.match(rf"^({pattern})(\.|$)", name):
            return n
    return None


def test_no_module_imports_a_higher_layer():
    upward, unplaced = [], []
    for path in sorted([*ROOT.glob("navigator/**/*.py"), *ROOT.glob("server/**/*.py")]):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        mine = layer(module)
        if mine is None and module != "navigator":
            unplaced.append(module)
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in ("navigator", "server"):
                theirs = layer(node.module)
                if theirs is not None and mine is not None and theirs > mine:
                    upward.append(f"{module} imports {node.module}")
    assert not unplaced, f"modules in no layer (add them to LAYERS): {unplaced}"
    assert not upward, upward


def test_the_core_never_imports_the_server():
    for path in ROOT.glob("navigator/**/*.py"):
        if "cli" in path.parts:
            continue  # the serve command loads the server lazily
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert not node.module.startswith("server"), f"{path} imports {node.module}"
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("server") for a in node.names), path
