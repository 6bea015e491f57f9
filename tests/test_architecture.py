"""The package's shape, checked by a machine: the layers' contracts (import-linter, read
from pyproject.toml), no import cycle between modules (function-level imports included),
no import of another module's private name, and function-level imports of camplace's own
modules only where pyproject.toml's ``[tool.camplace.lazy-imports]`` says why."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    tomllib = pytest.importorskip("tomli")

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PKG = SRC / "camplace"


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        name = ".".join(parts[:-1] if is_pkg else parts)
        out[name] = (path, is_pkg)
    return out


MODULES = _modules()


def _absolute(module: str, is_pkg: bool, level: int, target: str | None) -> str:
    if not level:
        return target or ""
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def _owner(name: str) -> str | None:
    """The camplace module that ``name`` (a module or a name in one) belongs to."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


class _Imports(ast.NodeVisitor):
    """Every import of a camplace module in one file: (target module, name or None,
    line, inside a function?)."""

    def __init__(self, module: str, is_pkg: bool):
        self.module, self.is_pkg, self.found, self.depth = module, is_pkg, [], 0

    def visit_If(self, node):  # ``if TYPE_CHECKING:`` blocks are for type checkers only
        test = node.test
        if (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
            isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
        ):
            for child in node.orelse:
                self.visit(child)
            return
        self.generic_visit(node)

    def _function(self, node):
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = _function

    def visit_Import(self, node):
        for alias in node.names:
            if alias.name.split(".")[0] == "camplace":
                self.found.append((_owner(alias.name), None, node.lineno, self.depth > 0))

    def visit_ImportFrom(self, node):
        target = _absolute(self.module, self.is_pkg, node.level, node.module)
        if target.split(".")[0] != "camplace":
            return
        for alias in node.names:
            sub = f"{target}.{alias.name}"
            if sub in MODULES:
                self.found.append((sub, None, node.lineno, self.depth > 0))
            else:
                self.found.append((_owner(target), alias.name, node.lineno, self.depth > 0))


def _imports() -> dict[str, list]:
    out = {}
    for name, (path, is_pkg) in MODULES.items():
        visitor = _Imports(name, is_pkg)
        visitor.visit(ast.parse(path.read_text(encoding="utf-8"), str(path)))
        out[name] = [(t, n, line, lazy) for t, n, line, lazy in visitor.found if t and t != name]
    return out


IMPORTS = _imports()


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected groups of more than one module (Tarjan)."""
    index, low, on_stack, stack, groups = {}, {}, set(), [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in graph:
        if v not in index:
            visit(v)
    return groups


def test_no_import_cycle():
    graph = {m: {t for t, _, _, _ in found} for m, found in IMPORTS.items()}
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_module_imports_another_modules_private_name():
    offenders = [
        f"{m}:{line} takes {name} from {target}"
        for m, found in IMPORTS.items()
        for target, name, line, _ in found
        if name and name.startswith("_") and not name.startswith("__")
    ]
    assert offenders == []


def _lazy_allowed() -> tuple[dict[str, str], dict[str, str]]:
    """The heavy modules that may be imported inside functions, and the modules that may
    import anything inside functions, each with its reason (pyproject.toml)."""
    with open(ROOT / "pyproject.toml", "rb") as f:
        table = tomllib.load(f)["tool"]["camplace"]
    return table["lazy-imports"], table["lazy-importers"]


def test_function_level_imports_only_of_the_heavy_modules_named_in_pyproject():
    allowed, importers = _lazy_allowed()
    assert all(reason.strip() for reason in (*allowed.values(), *importers.values()))
    assert set(importers) <= set(MODULES)

    def heavy(target: str) -> bool:
        return any(target == a or target.startswith(a + ".") for a in allowed)

    offenders = [
        f"{m}:{line} imports {target} inside a function"
        for m, found in IMPORTS.items()
        for target, _, line, lazy in found
        if lazy and not heavy(target) and m not in importers
    ]
    assert offenders == []


def test_every_module_sits_in_a_layer_of_the_contract():
    with open(ROOT / "pyproject.toml", "rb") as f:
        contracts = tomllib.load(f)["tool"]["importlinter"]["contracts"]
    layers = next(c for c in contracts if c["type"] == "layers")
    named = {part.strip() for layer in layers["layers"] for part in layer.split("|")}
    top = {m.split(".")[1] for m in MODULES if m.count(".") >= 1}
    assert top - named - {"__main__"} == set()


def test_the_import_contracts_hold():
    pytest.importorskip("importlinter")
    run = subprocess.run(
        [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "PYTHONPATH": str(SRC)},
        timeout=300,
    )
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
