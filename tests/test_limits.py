"""Inputs that cannot exhaust the machine: grid and candidate sizes refused before
anything is allocated, lab and layout files read bounded (size, nesting, regular files
only), every refusal a one-line error naming the file and the key."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import tracemalloc
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camplace.config import schema
from camplace.errors import CamplaceWarning, ConfigError
from camplace.io.lab import load_lab, parse_lab
from camplace.io.layout import load_layout
from camplace.model import Box, Lab, Mounting, OcclusionMap, SurfaceMap
from camplace.optimise import build_candidates

ROOM = "room: {x: [0, 10], y: [0, 8], z: [0, 3]}\n"
LIMIT = "expected at most 500,000,000 cells (grid.max_cells): use a larger grid.cell, or raise grid.max_cells on a machine with the memory"


@pytest.fixture(autouse=True)
def plenty_of_memory(monkeypatch):
    """The grid limits tested on their own, whatever memory the machine running the tests
    has (the memory check has tests of its own below)."""
    monkeypatch.setattr("camplace.model.lab.memory_budget", lambda: (float("inf"), ""))


def error(text: str, source: str = "lab.yaml") -> str:
    with pytest.raises(ConfigError) as info:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CamplaceWarning)
            parse_lab(text, source)
    message = str(info.value)
    assert "\n" not in message
    return message


# ----------------------------------------------------------------------------- the grid


@pytest.mark.parametrize(
    "text, message",
    [
        (
            ROOM + "grid: {cell: 1e-6}",
            "lab.yaml: grid.cell: 1.0e-06 m makes 268,000,000,000,000 map cells on the room's surfaces (about 25,728 TB "
            f"for the map's layers at their peak); {LIMIT}",
        ),
        (
            ROOM + "grid: {cell: 1e-300}",
            "lab.yaml: grid.cell: 1.0e-300 m makes more than 1e308 map cells on the room's surfaces (more memory than "
            f"any machine has); {LIMIT}",
        ),
        (
            "room: {x: [0, 1e300], y: [0, 8], z: [0, 3]}",
            "lab.yaml: room.x[1]: 1.0e+300 is out of range; expected a number [m], from -1e+06 to 1e+06",
        ),
        (
            "room: {x: [-1e308, 1e308], y: [0, 8], z: [0, 3]}",
            "lab.yaml: room.x[0]: -1.0e+308 is out of range; expected a number [m], from -1e+06 to 1e+06",
        ),
        (
            ROOM + "grid: {cell: 0.0001, max_cells: 1000}",
            "lab.yaml: grid.cell: 0.0001 m makes 26,800,000,000 map cells on the room's surfaces (about 2.6 TB for the "
            "map's layers at their peak); expected at most 1,000 cells (grid.max_cells): use a larger grid.cell, "
            "or raise grid.max_cells on a machine with the memory",
        ),
        (
            "units: mm\nroom: {x: [0, 10000], y: [0, 8000], z: [0, 3000]}\ngrid: {cell: 0.001}",
            "lab.yaml: grid.cell: 0.001 mm makes 268,000,000,000,000 map cells on the room's surfaces (about 25,728 TB "
            f"for the map's layers at their peak); {LIMIT}",
        ),
        (
            ROOM + "volume: {x: [1, 9], y: [1, 7], z: [0, 2], map: true}\ngrid: {cell: 1e-5}",
            "lab.yaml: grid.cell: 1.0e-05 m makes 4,200,000,000,000 map cells on the room's and the capture volume's "
            f"surfaces (about 403 TB for the map's layers at their peak); {LIMIT}",
        ),
        (ROOM + "grid: {max_cells: 0}", "lab.yaml: grid.max_cells: 0 is not positive; expected a positive whole number"),
        (
            ROOM + "grid: {max_cells: 1.5e9}",
            "lab.yaml: grid.max_cells: 1500000000.0 is not a whole number; expected a positive whole number",
        ),
        (ROOM + "grid: {max_cells: lots}", "lab.yaml: grid.max_cells: 'lots' is a string; expected a positive whole number"),
        (ROOM + "grid: {cell: " + "1" * 400 + "}", "lab.yaml: grid.cell: ~1e399 is too large; expected a positive number [m]"),
        (
            ROOM + "grid: {cell: " + "1" * 5000 + "}",
            "lab.yaml: line 2: a whole number of 5,000 digits; expected numbers of at most 1,000 digits",
        ),
    ],
    ids=[
        "1e-6",
        "1e-300",
        "huge room",
        "infinite room",
        "own limit",
        "mm",
        "with volume",
        "max 0",
        "max float",
        "max text",
        "400 digits",
        "5000 digits",
    ],
)
def test_a_grid_too_large_is_refused_with_its_size_and_how_to_change_it(text, message):
    assert error(text) == message


def test_the_grid_is_refused_before_anything_is_allocated():
    tracemalloc.start()
    try:
        error(ROOM + "grid: {cell: 1e-9}")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 5_000_000


def test_raising_max_cells_lets_a_large_grid_through_with_the_memory_warning():
    with pytest.warns(CamplaceWarning, match="may not fit in memory"):
        lab = parse_lab(ROOM + "grid: {cell: 0.0005, max_cells: 2000000000}", "lab.yaml")
    assert lab.max_cells == 2_000_000_000 and lab.n_cells() == 1_072_000_000


def test_just_under_and_just_over_the_limit():
    # 10 x 8 x 3 m: 268 m2; 268e6 cells at 1 mm.  A limit of 268e6 passes, one less refuses.
    with pytest.warns(CamplaceWarning):
        parse_lab(ROOM + "grid: {cell: 0.001, max_cells: 268000000}")
    assert "makes 268,000,000 map cells" in error(ROOM + "grid: {cell: 0.001, max_cells: 267999999}")


def test_a_lab_built_in_python_is_guarded_too():
    lab = Lab(room=Box([0, 0, 0], [10, 8, 3]), cell=1e-6)  # building it is fine: nothing is allocated
    with pytest.raises(ConfigError) as info:
        lab.surfaces()
    assert str(info.value) == (
        "the lab: grid.cell: 1e-06 m makes 268,000,000,000,000 map cells on the room's surfaces (about 25,728 TB "
        f"for the map's layers at their peak); {LIMIT}"
    )
    named = dataclasses.replace(lab, cell=1e-300, source="my lab")
    with pytest.raises(ConfigError, match=r"^my lab: grid.cell: 1e-300 m makes more than 1e308 map cells"):
        named.surfaces()
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ConfigError, match=r"^the lab: grid.cell: .* is not a positive length; expected a positive number \[m\]$"):
            dataclasses.replace(lab, cell=bad).surfaces()
    assert len(dataclasses.replace(lab, cell=0.5, max_cells=1072).surfaces()) == 6  # 1,072 cells: just fits
    with pytest.raises(ConfigError, match=r"makes 1,072 map cells .* expected at most 1,071 cells"):
        dataclasses.replace(lab, cell=0.5, max_cells=1071).surfaces()


def test_make_map_refuses_before_counting():
    import camplace

    lab = Lab(room=Box([0, 0, 0], [10, 8, 3]), cell=1e-6)
    trial = camplace.Trial("t", ("A", "B"), np.zeros((1, 2, 3)) + [[1.0, 1, 1], [1.1, 1, 1]], 100.0, [0], 0.007)
    with pytest.raises(ConfigError, match=r"^the lab: grid.cell: 1e-06 m makes 268,000,000,000,000 map cells"):
        camplace.occlusion_map([trial], lab)


@st.composite
def boxes_and_cells(draw):
    lo = np.array([draw(st.floats(-20, 20)) for _ in range(3)])
    size = np.array([draw(st.floats(0.05, 12)) for _ in range(3)])
    cell = draw(st.floats(0.02, 2.0))
    up = draw(st.sampled_from("xyz"))
    volume = None
    if draw(st.booleans()):
        volume = Box(lo + 0.1 * size, lo + 0.9 * size)
    return Lab(room=Box(lo, lo + size), volume=volume, map_volume=volume is not None and draw(st.booleans()), cell=cell, up=up)


@settings(max_examples=200, deadline=None)
@given(boxes_and_cells())
def test_the_cell_count_equals_the_cells_of_the_surfaces_made(lab):
    # The count is computed without making the surfaces; the surfaces' own shapes are the truth.
    assert lab.n_cells() == sum(s.shape[0] * s.shape[1] for s in lab.surfaces())


# ----------------------------------------------------------------------------- candidates


def _blank_map(lab: Lab) -> OcclusionMap:
    surfaces = {s.name: SurfaceMap(s, np.zeros(s.shape, np.int64), np.zeros(s.shape)) for s in lab.surfaces()}
    return OcclusionMap(surfaces=surfaces, trials=(), marker_radius=0.007, n_cones=0, up=lab.up, room=lab.room)


def test_a_spacing_that_makes_too_many_candidates_is_refused_before_they_are_built():
    lab = Lab(room=Box([0, 0, 0], [10, 8, 3]), cell=0.5, mounting=Mounting(spacing=1e-6), source="lab.yaml")
    omap = _blank_map(lab)
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError) as info:
            build_candidates(omap, lab)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 5_000_000
    assert str(info.value) == (
        "lab.yaml: mounting.spacing: 1e-06 m makes 108,000,000,000,000 candidate positions on x_min, x_max, y_min, "
        "y_max (about 17,280 TB to build them); expected at most 1,000,000 candidates: use a larger mounting.spacing"
    )
    with pytest.raises(ConfigError) as info:
        build_candidates(omap, dataclasses.replace(lab, source=""), 1e-300)
    assert str(info.value) == (
        "the lab: spacing: 1e-300 m makes more than 1e308 candidate positions on x_min, x_max, y_min, y_max; "
        "expected at most 1,000,000 candidates: use a larger spacing"
    )


def test_the_candidate_limit_is_exact(monkeypatch):
    # walls of 10 x 8 x 3 m at spacing 0.35: 2 * (28 * 8 + 22 * 8) = 800 candidates
    lab = Lab(room=Box([0, 0, 0], [10, 8, 3]), cell=0.05, mounting=Mounting(spacing=0.35))
    omap = _blank_map(lab)
    monkeypatch.setattr(schema, "MAX_CANDIDATES", 800)
    assert len(build_candidates(omap, lab)) == 800
    monkeypatch.setattr(schema, "MAX_CANDIDATES", 799)
    assert _message(lambda: build_candidates(omap, lab)) == (
        "the lab: mounting.spacing: 0.35 m makes 800 candidate positions on x_min, x_max, y_min, y_max (about 0.1 MB "
        "to build them); expected at most 799 candidates: use a larger mounting.spacing"
    )


def test_no_candidate_left_names_the_lab_file_and_mounting_exclude(tmp_path):
    path = tmp_path / "lab.yaml"
    path.write_text(
        ROOM + "grid: {cell: 0.5}\nmounting:\n  spacing: 0.5\n  exclude:\n    - {name: everything, x: [null, null], y: [-1, 9]}\n"
    )
    lab = load_lab(path)
    with pytest.raises(Exception) as info:
        build_candidates(_blank_map(lab), lab)
    assert str(info.value) == (
        f"{path}: mounting.exclude: no candidate left: every candidate position on x_min, x_max, y_min, y_max is "
        "inside the exclusion zones everything; expected zones that leave some of mounting.surfaces free "
        "(shrink or remove a zone, or mount cameras on more surfaces)"
    )


# ----------------------------------------------------------------------------- files


def _message(call) -> str:
    with pytest.raises(ConfigError) as info:
        call()
    assert "\n" not in str(info.value)
    return str(info.value)


@pytest.mark.parametrize("read, what", [(load_lab, "a lab YAML file"), (load_layout, "a layout YAML file (or a lab file with cameras)")])
def test_a_file_too_large_is_refused_unread(tmp_path, read, what):
    path = tmp_path / "lab.yaml"
    with open(path, "wb") as fh:  # sparse: 20 MB that take no room on the disk
        fh.truncate(20_000_000)
    assert _message(lambda: read(path)) == f"{path}: is 20,000,000 bytes; expected {what} of at most 10,000,000 bytes"


@pytest.mark.parametrize("read, what", [(load_lab, "a lab YAML file"), (load_layout, "a layout YAML file (or a lab file with cameras)")])
def test_a_folder_a_device_or_a_link_to_one_is_refused(tmp_path, read, what):
    assert _message(lambda: read(tmp_path)) == f"{tmp_path}: is a folder; expected the path of {what}"
    if os.path.exists("/dev/zero"):
        link = tmp_path / "lab.yaml"
        link.symlink_to("/dev/zero")
        assert _message(lambda: read(link)) == f"{link}: is a character device, not a file; expected the path of {what}"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
@pytest.mark.parametrize("read", ["load_lab", "load_layout"])
def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path, read):
    fifo = tmp_path / "lab.yaml"
    os.mkfifo(fifo)
    module = "camplace.io.lab" if read == "load_lab" else "camplace.io.layout"
    code = f"import sys; from {module} import {read}\ntry:\n    {read}(sys.argv[1])\nexcept Exception as e:\n    print(e)"
    # A separate process: should this regress, the FIFO blocks it, not the test run.
    out = subprocess.run([sys.executable, "-c", code, str(fifo)], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip().startswith(f"{fifo}: is a FIFO (named pipe), not a file; expected the path of a ")


def test_a_file_of_exactly_the_limit_is_read(tmp_path, monkeypatch):
    monkeypatch.setattr(schema, "MAX_FILE_BYTES", len(ROOM.encode()))
    path = tmp_path / "lab.yaml"
    path.write_text(ROOM)
    assert load_lab(path).room.size[0] == 10.0
    path.write_text(ROOM + "#")
    assert (
        _message(lambda: load_lab(path)) == f"{path}: is {len(ROOM) + 1:,} bytes; expected a lab YAML file of at most {len(ROOM):,} bytes"
    )


@pytest.mark.parametrize(
    "text",
    [
        "room: " + "[" * 5000 + "]" * 5000,
        "room: " + "{a: " * 5000 + "1" + "}" * 5000,
        "".join("  " * i + "a:\n" for i in range(1000)),  # 1 MB; 1,000 levels overflowed the stack
        "".join("  " * i + "-\n" for i in range(1000)),
    ],
    ids=["flow lists", "flow mappings", "block mappings", "block lists"],
)
def test_deep_nesting_is_refused_in_one_line(tmp_path, text):
    path = tmp_path / "lab.yaml"
    path.write_text(text)
    message = _message(lambda: load_lab(path))
    assert message.startswith(f"{path}: line ") and message.endswith(
        f"nested more than {schema.MAX_DEPTH} levels deep; expected a YAML mapping of lab settings, a few levels deep"
    )
    layout = tmp_path / "layout.yaml"
    layout.write_text(text.replace("room", "cameras"))
    assert "nested more than 64 levels deep; expected a YAML mapping with a cameras: list" in _message(lambda: load_layout(layout))


def test_nesting_up_to_the_limit_is_read():
    deep = "[" * (schema.MAX_DEPTH - 1) + "]" * (schema.MAX_DEPTH - 1)  # plus the top-level mapping
    assert error(ROOM + f"name: {deep}").startswith("lab.yaml: name: [[[[")
    deeper = "[" * schema.MAX_DEPTH + "]" * schema.MAX_DEPTH
    assert error(ROOM + f"name: {deeper}") == (
        "lab.yaml: line 2: nested more than 64 levels deep; expected a YAML mapping of lab settings, a few levels deep"
    )


def test_an_alias_bomb_is_shown_in_a_bounded_time():
    # Nine levels of nine aliases: 9**9 leaves if walked in full.
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 10):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    text = ROOM + "name: {" + ", ".join(line.replace(": ", ": ", 1) for line in lines) + "}\n"
    assert error(text).startswith("lab.yaml: name: {'a0': ['x', 'x', ")


def test_too_many_obstacles_or_segments_are_refused_in_one_line():
    from camplace.io.lab import parse_lab

    room = "room: {x: [0, 10], y: [0, 8], z: [0, 3]}\n"
    box = "{name: b%d, box: {x: [1, 2], y: [1, 2], z: [0, 1]}}"
    n = schema.MAX_OBSTACLES
    assert len(parse_lab(room + "obstacles: [" + ", ".join(box % i for i in range(n)) + "]").obstacles) == n
    with pytest.raises(ConfigError) as e:
        parse_lab(room + "obstacles: [" + ", ".join(box % i for i in range(n + 1)) + "]", "lab.yaml")
    assert str(e.value) == f"lab.yaml: obstacles: {n + 1:,} obstacles; expected at most {n:,} obstacles"
    seg = "{name: s%d, from: [A], to: [B], radius: 0.05}"
    n = schema.MAX_SEGMENTS
    assert len(parse_lab(room + "body: {segments: [" + ", ".join(seg % i for i in range(n)) + "]}").body.segments) == n
    with pytest.raises(ConfigError) as e:
        parse_lab(room + "body: {segments: [" + ", ".join(seg % i for i in range(n + 1)) + "]}", "lab.yaml")
    assert str(e.value) == f"lab.yaml: body.segments: {n + 1:,} segments; expected at most {n:,} segments"


@pytest.mark.parametrize(
    "cell, unit, expected",
    [
        (
            "1.0e+300",
            "m",
            "lab.yaml: grid.cell: 1.0e+300 is out of range; expected a positive number [m], at most 1e+06",
        ),
        (
            "5000",
            "mm",
            "lab.yaml: grid.cell: 5000 mm is wider than the room's shortest side (3000.0 mm); expected a cell side of at most 3000.0 mm (the default is 0.01 m)",
        ),
    ],
)
def test_a_cell_wider_than_the_room_is_refused(cell, unit, expected):
    scale = 1000 if unit == "mm" else 1
    room = f"units: {unit}\nroom: {{x: [0, {10 * scale}], y: [0, {8 * scale}], z: [0, {3 * scale}]}}\n"
    assert error(room + f"grid: {{cell: {cell}}}\n") == expected
    parse_lab(room + f"grid: {{cell: {3 * scale}}}\nmounting: {{spacing: {3 * scale}}}\n")  # one cell as wide as the room is allowed


# ----------------------------------------------------------------------------- the machine's memory


def test_a_grid_beyond_the_memory_left_is_refused_with_what_limits_it(monkeypatch):
    monkeypatch.setattr("camplace.model.lab.memory_budget", lambda: (2e9, "this machine's memory"))
    # 10 x 8 x 3 m at 5 mm: 10.72 M cells, about 1 GB: fits; at 2 mm 67 M cells, 6.4 GB: does not
    parse_lab(ROOM + "grid: {cell: 0.005}")
    assert error(ROOM + "grid: {cell: 0.002}") == (
        "lab.yaml: grid.cell: 0.002 m makes 67,000,000 map cells on the room's surfaces (about 6.4 GB for the map's "
        "layers at their peak); expected at most 2.0 GB, this machine's memory: use a larger grid.cell"
    )


def test_the_memory_budget_is_the_machine_and_the_address_space_limit():
    # in a child process of its own: the limit set there must not bind this one
    code = (
        "import resource; from camplace.model.sizes import memory_budget, _status_kb\n"
        "free, what = memory_budget(); print(what)\n"
        "used = _status_kb('VmSize') * 1024\n"
        "resource.setrlimit(resource.RLIMIT_AS, (int(used + 3e9), resource.RLIM_INFINITY))\n"
        "left, what = memory_budget(); print(what); print(2.5e9 < left <= 3e9)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] in ("this machine's memory", "this container's memory limit"), lines
    assert lines[1:] == ["what this process's address-space limit (ulimit -v) leaves", "True"], lines
