"""The lazy public API is visible to type checkers: ``camplace/__init__.pyi`` declares
exactly the names ``camplace._EXPORTS`` loads on first access, from the same modules.

After adding a name to ``_EXPORTS``, regenerate the stub with::

    python tests/test_public_api.py --write
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import camplace

STUB = Path(camplace.__file__).with_suffix(".pyi")

HEADER = '''"""Type stub of camplace's lazy public API (see ``__init__.py``): the names that
``camplace.__getattr__`` imports on first access, declared for type checkers and IDEs.

Generated from ``camplace._EXPORTS`` by ``python tests/test_public_api.py --write``;
tests/test_public_api.py holds the two equal.
"""

'''


def render_stub(exports: dict[str, str]) -> str:
    """The text of ``__init__.pyi`` for ``exports`` (public name -> defining module)."""
    by_module: dict[str, list[str]] = {}
    for name, module in exports.items():
        by_module.setdefault(module, []).append(name)
    parts = [HEADER]
    for module, names in by_module.items():
        # "import X as X" marks an explicit re-export for type checkers
        body = "".join(f"    {name} as {name},\n" for name in names)
        parts.append(f"from {module} import (\n{body})\n")
    parts.append("\n__version__: str\n\n__all__ = [\n")
    parts.extend(f'    "{name}",\n' for name in sorted(exports) + ["__version__"])
    parts.append("]\n")
    return "".join(parts)


def _stub_exports(tree: ast.Module) -> dict[str, str]:
    """Public name -> module of every re-export (``from M import N as N``) in a stub."""
    out = {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                assert alias.asname == alias.name, f"{alias.name} is imported but not re-exported (as {alias.name})"
                out[alias.name] = node.module
    return out


def _stub_all(tree: ast.Module) -> list[str]:
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError("the stub has no __all__")


def test_stub_declares_exactly_the_lazy_exports():
    tree = ast.parse(STUB.read_text(), filename=str(STUB))
    declared = _stub_exports(tree)
    missing = sorted(set(camplace._EXPORTS) - set(declared))
    extra = sorted(set(declared) - set(camplace._EXPORTS))
    assert not missing and not extra, (
        f"{STUB.name} and camplace._EXPORTS differ: missing {missing}, extra {extra}; run python tests/test_public_api.py --write"
    )
    moved = {n: (declared[n], m) for n, m in camplace._EXPORTS.items() if declared[n] != m}
    assert not moved, f"stub module != _EXPORTS module: {moved}"
    assert _stub_all(tree) == camplace.__all__


def test_stub_is_what_the_generator_writes():
    assert STUB.read_text() == render_stub(camplace._EXPORTS), "run python tests/test_public_api.py --write"


def test_stub_is_installed_with_the_package():
    text = (Path(__file__).resolve().parents[1] / "pyproject.toml").read_text()
    data = text.split("[tool.setuptools.package-data]", 1)[1]
    assert re.match(r'\s*camplace = \[[^\]]*"\*\.pyi"', data), "package-data must ship the .pyi stub"


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_public_api.py --write")
    STUB.write_text(render_stub(camplace._EXPORTS))
    print(f"wrote {STUB}")
