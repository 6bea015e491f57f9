"""House rules of the kernels, read from the sources: one module sets the numba flags,
one module defines the visibility state flags."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import camplace
from camplace.visibility import states

SRC = Path(camplace.__file__).resolve().parent
DECORATOR_MODULE = SRC / "_jit.py"
STATES_MODULE = SRC / "visibility" / "states.py"
JIT_NAMES = {"jit", "njit", "generated_jit"}


def _sources() -> list[Path]:
    return sorted(SRC.rglob("*.py"))


def _direct_jit_uses(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, text) of every use of numba's jit decorators: ``numba.njit`` (under any
    alias of numba) and ``from numba import njit``."""
    aliases = set()
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            aliases |= {a.asname or a.name for a in node.names if a.name == "numba"}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "numba":
            found += [(node.lineno, f"from {node.module} import {a.name}") for a in node.names if a.name in JIT_NAMES]
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in JIT_NAMES:
            if isinstance(node.value, ast.Name) and node.value.id in aliases:
                found.append((node.lineno, f"{node.value.id}.{node.attr}"))
    return found


def test_the_checker_finds_direct_uses():
    code = "import numba as nb\nfrom numba import njit\n@nb.njit\ndef f(): pass\ng = nb.jit(lambda: 0)\n"
    assert sorted(_direct_jit_uses(ast.parse(code))) == [(2, "from numba import njit"), (3, "nb.njit"), (5, "nb.jit")]
    assert _direct_jit_uses(ast.parse("import numpy as nb\nx = nb.njit\n")) == []


def test_only_the_decorator_module_calls_numba_jit():
    assert _direct_jit_uses(ast.parse(DECORATOR_MODULE.read_text())), "the decorator module defines none?"
    offenders = []
    for path in _sources():
        if path == DECORATOR_MODULE:
            continue
        for line, text in _direct_jit_uses(ast.parse(path.read_text(), filename=str(path))):
            offenders.append(f"{path.relative_to(SRC.parent)}:{line}: {text}")
    assert not offenders, "use the decorators of camplace/_jit.py instead:\n" + "\n".join(offenders)


def test_kernels_use_the_shared_decorators():
    kernels = [SRC / "mapping" / "raster" / "_kernel.py", SRC / "visibility" / "_kernel.py"]
    for path in kernels:
        tree = ast.parse(path.read_text())
        imports = [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "camplace._jit"]
        assert imports, f"{path.name} does not import camplace._jit"


FLAG_NAMES = {"MERGED", "HIDDEN", "OUTSIDE", "MISSING", "LOST", "CAUSES"}


def _module_level_names(tree: ast.Module) -> set[str]:
    names = set()
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
        for t in targets:
            for n in ast.walk(t):
                if isinstance(n, ast.Name):
                    names.add(n.id)
    return names


def test_state_flags_are_defined_once():
    defined = {path: _module_level_names(ast.parse(path.read_text())) & FLAG_NAMES for path in _sources()}
    elsewhere = {str(p.relative_to(SRC.parent)): sorted(n) for p, n in defined.items() if n and p != STATES_MODULE}
    assert not elsewhere, f"state flags assigned outside visibility/states.py: {elsewhere}"
    assert defined[STATES_MODULE] == FLAG_NAMES


def test_state_flags_are_distinct_bits():
    bits = list(states.CAUSES.values()) + [states.MISSING]
    for b in bits:
        assert b > 0 and b & (b - 1) == 0, b  # a single bit
    assert len(set(bits)) == len(bits)
    assert max(bits) < 256  # states are uint8
    assert states.LOST == sum(states.CAUSES.values()) and not states.LOST & states.MISSING
    assert (states.MERGED, states.HIDDEN, states.OUTSIDE) == tuple(states.CAUSES[k] for k in ("merged", "hidden", "outside"))


@pytest.mark.parametrize("name", ["MERGED", "HIDDEN", "OUTSIDE", "MISSING", "LOST", "CAUSES"])
def test_flags_reexported_by_the_package(name):
    import camplace.visibility

    assert getattr(camplace.visibility, name) is getattr(states, name)


_PLAIN_PYTHON_RUN = """
import json, sys
import numpy as np
import numba
from camplace.model import Box, Cones
from camplace.mapping.raster import count_cones
from camplace.visibility import predict_states
assert numba.config.DISABLE_JIT
with np.load(sys.argv[1]) as z:
    cones = Cones(z["apex"], z["axis"], z["cos_half"])
    room = Box(z["lo"], z["hi"])
counts = count_cones(cones, room.surfaces(0.25))
rng = np.random.default_rng(4)
pos = rng.normal(0.0, 0.1, (2, 6, 3)) + [0, 0, 1]
pos[0, 2] = np.nan
cams = rng.normal(0.0, 2.0, (3, 3))
state = predict_states(cams, pos, 0.01, aims=-cams, fov_deg=50.0, margin_rad=0.01)
json.dump({"counts": [c.tolist() for c in counts], "state": state.tolist()}, sys.stdout)
"""


def test_kernels_run_as_plain_python_under_numba_disable_jit(tmp_path):
    # The coverage run of the twins needs every kernel to work undecorated: prange as
    # range, inline helpers as calls, no numba-only constructs.  Same answers as compiled.
    import json
    import os
    import subprocess
    import sys

    import numpy as np
    from raster_cases import ROOM, mixed_cones

    from camplace.mapping.raster import count_cones
    from camplace.visibility import predict_states

    cones = mixed_cones(np.random.default_rng(3), 2)
    np.savez(tmp_path / "cones.npz", apex=cones.apex, axis=cones.axis, cos_half=cones.cos_half, lo=ROOM.lo, hi=ROOM.hi)
    # the child imports the camplace this process tested, and nothing from tests/
    src = str(Path(camplace.__file__).resolve().parents[1])
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    run = subprocess.run(
        [sys.executable, "-W", "ignore::RuntimeWarning", "-c", _PLAIN_PYTHON_RUN, str(tmp_path / "cones.npz")],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    plain = json.loads(run.stdout)
    counts = count_cones(cones, ROOM.surfaces(0.25))
    rng = np.random.default_rng(4)
    pos = rng.normal(0.0, 0.1, (2, 6, 3)) + [0, 0, 1]
    pos[0, 2] = np.nan
    cams = rng.normal(0.0, 2.0, (3, 3))
    state = predict_states(cams, pos, 0.01, aims=-cams, fov_deg=50.0, margin_rad=0.01)
    assert plain["counts"] == [c.tolist() for c in counts]
    assert plain["state"] == state.tolist()
    assert sum(int(c.sum()) for c in counts) > 0 and state.any()


def test_fetch_add_hands_out_each_index_once():
    # The kernels' workers claim chunks with it: every claim a distinct index, none lost,
    # whichever threads run (the chunks' claimants may vary, their union may not).
    import numba
    import numpy as np
    from numba import prange

    from camplace.mapping.raster._atomic import fetch_add

    @numba.njit(parallel=True)
    def claim_all(n_workers, n_items, counter, owner):
        for k in prange(n_workers):
            while True:
                i = fetch_add(counter, 1, 1)
                if i >= n_items:
                    break
                owner[i] += k + 1
        return 0

    counter = np.zeros(2, dtype=np.int64)
    owner = np.zeros(5000, dtype=np.int64)
    claim_all(4, len(owner), counter, owner)
    assert counter[0] == 0 and counter[1] == len(owner) + 4
    assert np.all((owner >= 1) & (owner <= 4))
