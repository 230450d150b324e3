"""The house rules that code review would otherwise have to remember: no class over 250 lines and
no function over 80 (argument parsers aside), no import cycle between modules, and serving
never imports training (nor PyTorch)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("navigator", "server", "training", "harness", "scripts")
MAX_CLASS, MAX_FUNCTION = 250, 80


def _sources():
    for pkg in PACKAGES:
        yield from sorted((ROOT / pkg).rglob("*.py"))


def _logic_lines(node: ast.FunctionDef) -> int:
    """A function's lines less its ``add_argument`` calls: an argument parser's length is its
    options' help, not logic."""
    n = node.end_lineno - node.lineno + 1
    for sub in ast.walk(node):
        if isinstance(sub, ast.Expr) and isinstance(sub.value, ast.Call) and getattr(sub.value.func, "attr", "") == "add_argument":
            n -= sub.end_lineno - sub.lineno + 1
    return n


def test_no_class_or_function_is_too_long():
    long = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            n = (node.end_lineno or node.lineno) - node.lineno + 1 if hasattr(node, "lineno") else 0
            where = f"{path.relative_to(ROOT)}:{getattr(node, 'lineno', 0)}"
            if isinstance(node, ast.ClassDef) and n > MAX_CLASS:
                long.append(f"class {node.name} ({where}): {n} lines")
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _logic_lines(node) > MAX_FUNCTION:
                long.append(f"function {node.name} ({where}): {_logic_lines(node)} lines")
    assert not long, long


def _module(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The project modules ``path`` imports, at its top or lazily in a function (a cycle either
    way); imports for type checking only are not imports at run time."""
    tree = ast.parse(path.read_text())
    typing_only = {id(n) for b in tree.body if isinstance(b, ast.If) and "TYPE_CHECKING" in ast.unparse(b.test) for n in ast.walk(b)}
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        names = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        out |= {n for n in names if n in modules}
    return out


def test_no_import_cycle():
    paths = [p for pkg in ("navigator", "server", "training") for p in (ROOT / pkg).rglob("*.py")]
    modules = {_module(p) for p in paths}
    graph = {_module(p): _imports(p, modules) - {_module(p)} for p in paths}
    seen, stack, cycles = set(), [], []

    def visit(m: str) -> None:
        if m in stack:
            cycles.append(stack[stack.index(m) :] + [m])
            return
        if m in seen:
            return
        seen.add(m)
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            visit(n)
        stack.pop()

    for m in sorted(graph):
        visit(m)
    assert not cycles, cycles[:5]


def test_serving_never_imports_training():
    """The supervisor, the navigator process's modules and a simulated session: no training code,
    no PyTorch."""
    code = (
        "import sys; import server.cli, server.app, server.navproc, navigator.cli; "
        "from navigator.runtime.session import sim_session; s = sim_session('tiny'); s.navigator.step(); "
        "bad = sorted(m for m in sys.modules if m == 'torch' or m.split('.')[0] == 'training'); print(bad); sys.exit(1 if bad else 0)"
    )
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr


def test_the_readme_stays_a_front_page():
    """At most 120 lines, and a headline table of at most ten rows (the rest is docs/BENCHMARKS.md)."""
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 120, len(lines)
    table = [ln for ln in lines if ln.startswith("| ") and not ln.startswith("| |")]
    assert 0 < len(table) <= 10, len(table)
