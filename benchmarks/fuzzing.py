"""Hostile-input fuzzing for camplace's command line: seeded mutators, cases and a harness.

camplace promises (README): bad input gives a one-line ``camplace: error: <message>``
naming the file, the key or the value and what was expected, and a non-zero exit code;
never a traceback, never a crash of the process (no signal death, no hang, no unbounded
memory); nothing the user had is overwritten or lost.  This module checks that promise
from the outside.

Three parts:

- **mutators**: pure functions ``mutator(rng, data) -> bytes`` of a
  :class:`numpy.random.Generator` and a file's bytes.  The same seed and the same input
  give the same output, so every case can be rebuilt from (mutator, seed, source file).
- **cases** (:class:`Case`): a command line, the files it needs (written into a folder of
  their own), and which names a clean error must mention.
- **the harness** (:func:`run_cases`): runs the cases in a *separate* driver process
  (``python fuzzing.py --driver CASES.json``) that imports :func:`camplace.cli.main` once
  and loops over the cases, with no standard input, an address-space limit
  (``RLIMIT_AS``) and a per-case timeout.  A case that kills the driver (a segfault, an
  abort) or hangs it is recorded as such and the driver is restarted with the cases left,
  so one crash neither kills pytest nor hides the cases after it.

Run as a script with ``--driver`` it is the driver; nothing else here runs on import.
Used by ``tests/test_fuzz.py`` (the default cases and the harness's self-tests) and
``benchmarks/fuzz_campaign.py`` (long campaigns).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import select
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

BLOCK = 512  #: C3D block size [bytes]
REPO = Path(__file__).resolve().parents[1]


def _camplace_root() -> Path:
    """The folder holding the camplace package this process would import (a checkout's
    ``src``, or site-packages of a plain install), found without importing it."""
    import importlib.util

    spec = importlib.util.find_spec("camplace")
    if spec is None or spec.origin is None:
        return REPO / "src"
    return Path(spec.origin).resolve().parents[1]


#: the camplace sources the drivers run: the very package the harness's caller tests (its
#: numba cache included: a driver on another copy would compile the kernels afresh), or,
#: with ``fuzz_campaign.py --src``, another checkout's
SRC = _camplace_root()
EXAMPLE_TRIALS = REPO / "examples" / "trials"
CONFIGS = REPO / "configs"

#: outcomes that keep the promise; every other outcome is a failure
ACCEPTED = ("ok", "error", "usage-error")
#: every outcome the harness can give, in table order
OUTCOMES = (
    "ok",
    "error",
    "usage-error",  # the promise kept
    "unnamed-error",
    "messy-error",
    "traceback",
    "memory",
    "signal",
    "timeout",
    "accepted-bad-input",
    "input-changed",
)

DEFAULT_TIMEOUT = 20.0  #: per case [s]
DEFAULT_MEMORY = 4 * 1024**3  #: address-space limit of the driver [bytes]
#: a case whose driver's peak resident memory passes this is a memory blow-up [bytes]
RSS_ALARM = 2 * 1024**3


# ============================================================================ C3D structure
# An independent walk of the C3D header and parameter section (C3D User Guide, ch. 2-3),
# only as much as the mutators need to find the bytes they damage.  Deliberately not
# camplace's reader: a mutator built on the code under test would miss its blind spots.


@dataclasses.dataclass(frozen=True)
class Param:
    """Where one parameter record sits in a C3D file (offsets into the file [bytes])."""

    group: str
    name: str
    start: int  #: first byte of the record (its name-length byte)
    type_at: int  #: the data-type byte
    ndims_at: int  #: the dimension-count byte
    ndims: int
    dims_at: int  #: first dimension byte


def _endian(proc: int) -> str:
    return ">" if proc == 86 else "<"  # 84 Intel, 85 DEC (little-endian words), 86 SGI/MIPS


def param_section(data: bytes) -> tuple[int, int]:
    """(start, end) of the parameter section [bytes]; end is clipped to the file."""
    if len(data) < BLOCK:
        return (0, 0)
    first = data[0]
    start = max(first - 1, 0) * BLOCK
    if start + 4 > len(data):
        return (start, start)
    nblocks = data[start + 2]
    return start, min(len(data), start + max(nblocks, 1) * BLOCK)


def walk_parameters(data: bytes) -> list[Param]:
    """The parameter records of an undamaged C3D file, in file order (groups resolved)."""
    start, end = param_section(data)
    if end - start < 8:
        return []
    e = _endian(data[start + 3])
    groups: dict[int, str] = {}
    raw: list[tuple[int, str, int, int, int, int]] = []
    pos = start + 4
    while pos + 2 <= end:
        nchars, gid = struct.unpack_from("bb", data, pos)
        if nchars == 0:
            break
        n = abs(nchars)
        name = data[pos + 2 : pos + 2 + n].decode("ascii", "replace")
        off_at = pos + 2 + n
        if off_at + 2 > end:
            break
        (offset,) = struct.unpack_from(e + "h", data, off_at)
        if gid < 0:
            groups[-gid] = name
        elif off_at + 4 <= end:
            ndims = data[off_at + 3]
            raw.append((gid, name, pos, off_at + 2, off_at + 3, ndims))
        if offset <= 0:
            break
        pos = off_at + offset
    return [Param(groups.get(gid, f"#{gid}"), name, p, t, nd_at, nd, nd_at + 1) for gid, name, p, t, nd_at, nd in raw]


# ============================================================================ C3D mutators
# Each: (rng, data) -> bytes, pure, the input left as it was.


def _b(data: bytes) -> bytearray:
    return bytearray(data)


def c3d_params_ff(rng: np.random.Generator, data: bytes) -> bytes:
    """The whole parameter section (after its 4-byte header) overwritten with 0xFF."""
    buf = _b(data)
    start, end = param_section(data)
    buf[start + 4 : end] = b"\xff" * max(0, end - start - 4)
    return bytes(buf)


def c3d_span_ff(rng: np.random.Generator, data: bytes) -> bytes:
    """A random span (1 byte to 2 blocks) anywhere in the file overwritten with 0xFF."""
    buf = _b(data)
    if not buf:
        return bytes(buf)
    at = int(rng.integers(0, len(buf)))
    n = int(rng.integers(1, 2 * BLOCK + 1))
    buf[at : at + n] = b"\xff" * len(buf[at : at + n])
    return bytes(buf)


def c3d_param_random_bytes(rng: np.random.Generator, data: bytes) -> bytes:
    """One to four random bytes at random places in one parameter block."""
    buf = _b(data)
    start, end = param_section(data)
    if end - start <= 4:
        return bytes(buf)
    block = int(rng.integers(0, max(1, (end - start) // BLOCK)))
    lo, hi = start + block * BLOCK + (4 if block == 0 else 0), min(end, start + (block + 1) * BLOCK)
    for _ in range(int(rng.integers(1, 5))):
        buf[int(rng.integers(lo, hi))] = int(rng.integers(0, 256))
    return bytes(buf)


def c3d_param_bitflips(rng: np.random.Generator, data: bytes) -> bytes:
    """One to eight bit flips in the first parameter block (its header included)."""
    buf = _b(data)
    start, end = param_section(data)
    hi = min(end, start + BLOCK)
    if hi <= start:
        return bytes(buf)
    for _ in range(int(rng.integers(1, 9))):
        buf[int(rng.integers(start, hi))] ^= 1 << int(rng.integers(0, 8))
    return bytes(buf)


def _pick_param(rng: np.random.Generator, data: bytes, prefer=("POINT", "LABELS")) -> Param | None:
    params = walk_parameters(data)
    if not params:
        return None
    wanted = [p for p in params if (p.group, p.name) == prefer]
    # POINT:LABELS half of the time (what every reader must size), any parameter else
    if wanted and rng.random() < 0.5:
        return wanted[0]
    return params[int(rng.integers(0, len(params)))]


def c3d_labels_dims_255(rng: np.random.Generator, data: bytes) -> bytes:
    """Every dimension of POINT:LABELS (or of a random parameter) set to 255."""
    buf = _b(data)
    p = _pick_param(rng, data)
    if p is not None:
        for k in range(p.ndims):
            if p.dims_at + k < len(buf):
                buf[p.dims_at + k] = 255
    return bytes(buf)


def c3d_labels_ndims_7(rng: np.random.Generator, data: bytes) -> bytes:
    """The dimension count of POINT:LABELS (or of a random parameter) set to 7 (or 3-255):
    the following data bytes are then read as dimensions."""
    buf = _b(data)
    p = _pick_param(rng, data)
    if p is not None:
        buf[p.ndims_at] = 7 if rng.random() < 0.6 else int(rng.integers(3, 256))
    return bytes(buf)


def c3d_param_dim_random(rng: np.random.Generator, data: bytes) -> bytes:
    """One dimension of a random parameter set to a random byte; or its type byte changed."""
    buf = _b(data)
    p = _pick_param(rng, data, prefer=("POINT", "USED"))
    if p is None:
        return bytes(buf)
    if p.ndims and rng.random() < 0.7:
        buf[p.dims_at + int(rng.integers(0, p.ndims))] = int(rng.integers(0, 256))
    else:
        buf[p.type_at] = int(rng.choice([0, 3, 5, 8, 0x7F, 0x80, 0xFE, 0xFF, 0xFD]))
    return bytes(buf)


def c3d_truncate(rng: np.random.Generator, data: bytes) -> bytes:
    """The file cut at a random offset (within the header, the parameters or the data)."""
    where = rng.random()
    start, end = param_section(data)
    if where < 0.2:
        n = int(rng.integers(0, min(len(data), BLOCK) + 1))
    elif where < 0.5 and end > start:
        n = int(rng.integers(start, end + 1))
    else:
        n = int(rng.integers(0, len(data) + 1))
    return bytes(data[:n])


def c3d_header(rng: np.random.Generator, data: bytes) -> bytes:
    """One header field damaged: the parameter block pointer, the point count, the first or
    last frame, the data start block, the scale factor or the frame rate."""
    buf = _b(data)
    if len(buf) < BLOCK:
        return bytes(buf)
    e = "<"
    start, _ = param_section(data)
    if start + 4 <= len(buf):
        e = _endian(buf[start + 3])
    field = int(rng.integers(0, 7))
    word = int(rng.choice([0, 1, 2, 0x7FFF, 0x8000, 0xFFFF, int(rng.integers(0, 0x10000))]))
    if field == 0:
        buf[0] = int(rng.choice([0, 1, 3, 0xFF, int(rng.integers(0, 256))]))
    elif field in (1, 2, 3, 4):
        at = {1: 2, 2: 6, 3: 8, 4: 16}[field]  # points, first frame, last frame, data start
        struct.pack_into(e + "H", buf, at, word)
    else:
        at = 12 if field == 5 else 20  # scale factor, frame rate (float32)
        value = float(rng.choice([0.0, -1.0, 1e38, -1e-38, np.inf, np.nan, 1e-30]))
        struct.pack_into(e + "f", buf, at, value)
    return bytes(buf)


def c3d_processor(rng: np.random.Generator, data: bytes) -> bytes:
    """The processor-type byte of the parameter header changed (84 Intel, 85 DEC, 86 MIPS,
    or something else)."""
    buf = _b(data)
    start, _ = param_section(data)
    if start + 4 <= len(buf):
        buf[start + 3] = int(rng.choice([84, 85, 86, 0, 83, 87, 0xFF, int(rng.integers(0, 256))]))
    return bytes(buf)


def c3d_swap_blocks(rng: np.random.Generator, data: bytes) -> bytes:
    """Two random 512-byte blocks swapped."""
    n = len(data) // BLOCK
    if n < 2:
        return bytes(data)
    i, j = (int(x) for x in rng.choice(n, size=2, replace=False))
    buf = _b(data)
    a, b = bytes(buf[i * BLOCK : (i + 1) * BLOCK]), bytes(buf[j * BLOCK : (j + 1) * BLOCK])
    buf[i * BLOCK : (i + 1) * BLOCK], buf[j * BLOCK : (j + 1) * BLOCK] = b, a
    return bytes(buf)


def c3d_data_garbage(rng: np.random.Generator, data: bytes) -> bytes:
    """Random float32 values (NaN, inf, 1e38 and noise) written over part of the 3D data."""
    buf = _b(data)
    if len(buf) < 2 * BLOCK:
        return bytes(buf)
    start = (struct.unpack_from("<H", buf, 16)[0] - 1) * BLOCK
    if not 0 < start < len(buf) - 4:
        start = len(buf) // 2
    values = np.array([np.nan, np.inf, -np.inf, 1e38, -1e38, 1e-38, 0.0], dtype="<f4")
    for _ in range(int(rng.integers(1, 200))):
        at = int(rng.integers(start, len(buf) - 4)) & ~3
        v = values[int(rng.integers(0, len(values)))] if rng.random() < 0.7 else np.float32(rng.normal(0, 1e6))
        buf[at : at + 4] = np.asarray(v, dtype="<f4").tobytes()
    return bytes(buf)


C3D_MUTATORS: dict[str, Callable[[np.random.Generator, bytes], bytes]] = {
    "c3d-params-ff": c3d_params_ff,
    "c3d-span-ff": c3d_span_ff,
    "c3d-param-random-bytes": c3d_param_random_bytes,
    "c3d-param-bitflips": c3d_param_bitflips,
    "c3d-labels-dims-255": c3d_labels_dims_255,
    "c3d-labels-ndims-7": c3d_labels_ndims_7,
    "c3d-param-dim-random": c3d_param_dim_random,
    "c3d-truncate": c3d_truncate,
    "c3d-header": c3d_header,
    "c3d-processor": c3d_processor,
    "c3d-swap-blocks": c3d_swap_blocks,
    "c3d-data-garbage": c3d_data_garbage,
}


# ============================================================================ YAML mutators
# Lab and layout files.  Structural mutators load the YAML, change one key path and dump
# it again; textual ones work on the bytes.  Each returns (bytes, key path or None) through
# :func:`yaml_mutate`, so the case knows which key an error should name.

_NUMBERS = (1e-300, 1e-6, 1e300, float("nan"), float("inf"), float("-inf"), 0.0, -1.0, 1e18, 2**63, -(2**63) - 1)
_WRONG = ("a string", [], [1, 2, 3], {"x": 1}, None, True, 3.5, -7, "", [[1, 2], [3]], "1e999")


def _paths(doc, prefix=()):
    """Every key path of a YAML document, mappings and sequences (index keys) alike."""
    out = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.append(prefix + (k,))
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.append(prefix + (i,))
            out.extend(_paths(v, prefix + (i,)))
    return out


def _set(doc, path, value):
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


def _get(doc, path):
    node = doc
    for k in path:
        node = node[k]
    return node


def _load(data: bytes):
    import yaml

    return yaml.safe_load(data.decode("utf-8"))


def _dump(doc) -> bytes:
    import yaml

    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True).encode("utf-8")


def _leaf_number_paths(doc):
    return [p for p in _paths(doc) if isinstance(_get(doc, p), (int, float)) and not isinstance(_get(doc, p), bool)]


def yaml_wrong_type(rng, data):
    """A random key path's value replaced by a value of another type."""
    doc = _load(data)
    paths = _paths(doc)
    if not paths:
        return _dump({"room": "a string"}), ("room",)
    path = paths[int(rng.integers(0, len(paths)))]
    old = _get(doc, path)
    choices = [w for w in _WRONG if type(w) is not type(old)]
    _set(doc, path, choices[int(rng.integers(0, len(choices)))])
    return _dump(doc), path


def yaml_number(rng, data):
    """A random number replaced by a huge, tiny, NaN, infinite, zero or negative one."""
    doc = _load(data)
    paths = _leaf_number_paths(doc)
    if not paths:
        return data, None
    path = paths[int(rng.integers(0, len(paths)))]
    _set(doc, path, _NUMBERS[int(rng.integers(0, len(_NUMBERS)))])
    return _dump(doc), path


def yaml_grid_cell(rng, data):
    """``grid.cell`` set to 1e-300, 1e-6, 1e-4, 0, -0.01, NaN or 1e300."""
    doc = _load(data)
    if not isinstance(doc, dict):
        doc = {}
    grid = doc.get("grid") if isinstance(doc.get("grid"), dict) else {}
    grid["cell"] = float(rng.choice([1e-300, 1e-6, 1e-4, 0.0, -0.01, np.nan, 1e300]))
    doc["grid"] = grid
    return _dump(doc), ("grid", "cell")


def yaml_room_huge(rng, data):
    """One room bound set to +-1e300 (or 1e30, 1e9): a room no grid can cover."""
    doc = _load(data)
    if not isinstance(doc, dict) or not isinstance(doc.get("room"), dict):
        return data, None
    axis = ["x", "y", "z"][int(rng.integers(0, 3))]
    big = float(rng.choice([1e300, 1e30, 1e9, 1e5]))
    lo, hi = doc["room"][axis]
    doc["room"][axis] = [-big, hi] if rng.random() < 0.5 else [lo, big]
    return _dump(doc), ("room", axis)


def yaml_unknown_key(rng, data):
    """An unknown key added to a random mapping (or the top level)."""
    doc = _load(data)
    maps = [()] + [p for p in _paths(doc) if isinstance(_get(doc, p), dict)]
    path = maps[int(rng.integers(0, len(maps)))]
    node = _get(doc, path) if path else doc
    if not isinstance(node, dict):
        return data, None
    key = str(rng.choice(["colour", "cel", "grid_cell", "rooom", "x_max", "cameras2", "ümlaut"]))
    node[key] = 1
    return _dump(doc), path + (key,)


def yaml_duplicate_key(rng, data):
    """A top-level key given a second time (PyYAML keeps the last): the file is ambiguous."""
    doc = _load(data)
    if not isinstance(doc, dict) or not doc:
        return data, None
    keys = list(doc)
    key = keys[int(rng.integers(0, len(keys)))]
    extra = _dump({key: _WRONG[int(rng.integers(0, len(_WRONG)))]})
    return data.rstrip(b"\n") + b"\n" + extra, (key,)


def yaml_deep_nesting(rng, data):
    """A value (or the whole document) nested 5,000 deep in lists or mappings."""
    depth = int(rng.choice([5000, 5000, 20000, 100]))
    if rng.random() < 0.5:
        inner = b"[" * depth + b"1" + b"]" * depth
    else:
        inner = b"{a: " * depth + b"1" + b"}" * depth
    doc = _load(data)
    if isinstance(doc, dict) and doc and rng.random() < 0.7:
        keys = list(doc)
        key = keys[int(rng.integers(0, len(keys)))]
        doc.pop(key)
        return _dump(doc) + str(key).encode() + b": " + inner + b"\n", (key,)
    return inner + b"\n", None


def yaml_binary_garbage(rng, data):
    """Random bytes: the whole file, or a run of them inserted at a random place."""
    junk = rng.integers(0, 256, size=int(rng.integers(1, 2000)), dtype=np.uint8).tobytes()
    if rng.random() < 0.4:
        return junk, None
    at = int(rng.integers(0, len(data) + 1))
    return data[:at] + junk + data[at:], None


def yaml_utf16(rng, data):
    """The file re-encoded as UTF-16 with a byte-order mark (little- or big-endian), or with
    a UTF-8 BOM, or as Latin-1 with a non-ASCII name."""
    text = data.decode("utf-8")
    kind = int(rng.integers(0, 4))
    if kind == 0:
        return text.encode("utf-16"), None  # native order, with BOM
    if kind == 1:
        return b"\xfe\xff" + text.encode("utf-16-be"), None
    if kind == 2:
        return b"\xef\xbb\xbf" + data, None
    return ("name: Kraftmessplatte \u00e4\u00f6\u00fc\n" + text).encode("latin-1", "replace"), None


def yaml_empty(rng, data):
    """An empty file, only whitespace, only a comment, or a bare scalar / list."""
    return [b"", b"\n\n  \n", b"# nothing here\n", b"42\n", b"- a\n- b\n", b"~\n", b"'room'\n"][int(rng.integers(0, 7))], None


def yaml_truncate(rng, data):
    """The file cut at a random byte."""
    return data[: int(rng.integers(0, len(data) + 1))], None


YAML_MUTATORS = {
    "yaml-wrong-type": yaml_wrong_type,
    "yaml-number": yaml_number,
    "yaml-grid-cell": yaml_grid_cell,
    "yaml-room-huge": yaml_room_huge,
    "yaml-unknown-key": yaml_unknown_key,
    "yaml-duplicate-key": yaml_duplicate_key,
    "yaml-deep-nesting": yaml_deep_nesting,
    "yaml-binary-garbage": yaml_binary_garbage,
    "yaml-utf16": yaml_utf16,
    "yaml-empty": yaml_empty,
    "yaml-truncate": yaml_truncate,
}


def yaml_mutate(name: str, rng: np.random.Generator, data: bytes) -> tuple[bytes, tuple | None]:
    """Apply the YAML mutator ``name``: (new bytes, the key path it changed or None)."""
    return YAML_MUTATORS[name](rng, data)


# ============================================================================ scheduler stubs
# Loopback listeners that stand where a Dask scheduler should be.  Only 127.0.0.1: the
# campaign never sends a byte to another address.

#: what each stub does with a connection
STUB_KINDS = {
    "closed": "nothing listens on the port: the connection is refused",
    "silent": "takes the connection, reads what it is sent and never answers",
    "garbage": "takes the connection and answers random bytes (seeded)",
    "hangup": "takes the connection and closes it at once",
}


class SchedulerStub:
    """A loopback listener of one :data:`STUB_KINDS` kind, serving in a daemon thread
    until :meth:`close`; ``address`` is its ``tcp://127.0.0.1:PORT``.  ``seed`` makes the
    garbage answers reproducible."""

    def __init__(self, kind: str, seed: int = 0):
        import socket
        import threading

        if kind not in STUB_KINDS:
            raise ValueError(f"unknown stub kind {kind!r}; expected one of {', '.join(STUB_KINDS)}")
        self.kind, self.seed, self._held, self._closed = kind, seed, [], False
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._sock.bind(("127.0.0.1", 0))
        self.port = self._sock.getsockname()[1]
        self.address = f"tcp://127.0.0.1:{self.port}"
        if kind == "closed":
            self._sock.close()  # bound, then let go: nothing listens there now
            return
        self._sock.listen(16)
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        rng = np.random.default_rng(self.seed)
        while not self._closed:
            try:
                conn, _ = self._sock.accept()
            except OSError:
                return
            if self.kind == "hangup":
                conn.close()
                continue
            self._held.append(conn)  # kept open: a silent server never closes either
            if self.kind == "garbage":
                n = int(rng.integers(1, 4096))
                try:
                    conn.sendall(rng.integers(0, 256, size=n, dtype=np.uint8).tobytes())
                except OSError:
                    pass

    def close(self) -> None:
        self._closed = True
        for conn in self._held:
            conn.close()
        try:
            self._sock.close()
        except OSError:
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def start_stubs(kinds, seed: int = 0) -> dict[str, SchedulerStub]:
    """One running stub per kind in ``kinds``, by kind."""
    return {kind: SchedulerStub(kind, seed) for kind in dict.fromkeys(kinds)}


# ============================================================================ view requests
# Malformed POSTs to a running ``camplace view``'s callback route, built from the app's
# own callback list (``/_dash-dependencies``), so every callback and input is reached.

#: values no input of the page sends (none is a path ending in .yaml, a small count of
#: cameras to add, or anything that would make the server do long work)
HOSTILE_VALUES = (
    None,
    float("nan"),
    float("inf"),
    -float("inf"),
    1e308,
    -1,
    -(2**63),
    2**64,
    1.5,
    True,
    False,
    "",
    "[[[[]]]]",
    "a" * 10_000,
    "\x00",
    "../",
    [],
    [[[[]]]],
    {},
    {"x": "y"},
    {"points": [{"x": "a", "y": None, "z": []}]},
    {"points": [None]},
    {"points": "x"},
    {"scene.camera": {"eye": {"x": float("nan"), "y": 1, "z": 1}}},
    {"scene.camera": []},
)

VIEW_KINDS = ("raw", "null", "scalar", "deep", "big", "output", "outputs", "inputs", "changed", "value", "value", "value")


def _deep(n: int) -> bytes:
    return b"[" * n + b"]" * n


def view_request(rng: np.random.Generator, deps: list[dict]) -> tuple[str, bytes]:
    """One malformed callback request (its kind, its body) against the callbacks
    ``deps`` (``/_dash-dependencies``): not JSON, JSON that is not a request, nested
    100,000 deep, too big, an unknown output, wrong inputs, or a well-formed request
    whose one input or state has a hostile value."""
    kind = VIEW_KINDS[int(rng.integers(0, len(VIEW_KINDS)))]
    if kind == "raw":
        return kind, rng.integers(0, 256, size=int(rng.integers(1, 500)), dtype=np.uint8).tobytes()
    if kind == "null":
        return kind, b"null"
    if kind == "scalar":
        return kind, [b"42", b'"x"', b"[]", b"true", b"NaN", b'{"output": 1}', b'{"output": null}'][int(rng.integers(0, 7))]
    if kind == "deep":
        return kind, _deep(int(rng.choice([1000, 100_000])))
    if kind == "big":
        return kind, b'{"output": "' + b"a" * 1_100_000 + b'"}'
    cb = deps[int(rng.integers(0, len(deps)))]
    inputs = [{"id": i["id"], "property": i["property"], "value": None} for i in cb["inputs"]]
    state = [{"id": i["id"], "property": i["property"], "value": None} for i in cb.get("state", [])]
    key = cb["output"]
    if key.startswith(".."):  # several outputs: a list of them, as Dash's page sends
        outputs = [dict(zip(("id", "property"), part.rsplit(".", 1))) for part in key[2:-2].split("...")]
    else:
        outputs = dict(zip(("id", "property"), key.rsplit(".", 1)))
    body = {"output": key, "outputs": outputs, "inputs": inputs, "state": state}
    body["changedPropIds"] = [f"{inputs[0]['id']}.{inputs[0]['property']}"]
    if kind == "output":
        body["output"] = str(rng.choice(["..x.y..", cb["output"] + "@0", "", "scene.figure"]))
    elif kind == "outputs":
        body["outputs"] = [] if rng.random() < 0.5 else {"id": "scene", "property": 3}
    elif kind == "inputs":
        body["inputs"] = inputs[:-1] if rng.random() < 0.5 else inputs + [{"id": "x", "property": "y"}]
    elif kind == "changed":
        body["changedPropIds"] = ["nope.value"] if rng.random() < 0.5 else "scene.clickData"
    else:
        items = inputs + state
        k = int(rng.integers(0, len(items)))
        items[k]["value"] = HOSTILE_VALUES[int(rng.integers(0, len(HOSTILE_VALUES)))]
        trigger = inputs[int(rng.integers(0, len(inputs)))]
        body["changedPropIds"] = [f"{trigger['id']}.{trigger['property']}"]
    return kind, json.dumps(body).encode()


@dataclasses.dataclass
class ViewRun:
    """What a run of malformed requests did to a ``camplace view`` process."""

    statuses: dict  #: HTTP status -> count, over the malformed requests
    served_after: bool  #: the page and a good request still answered afterwards
    rc: int | None  #: the exit status after Ctrl-C
    stderr: str

    @property
    def tracebacks(self) -> list[str]:
        return [ln for ln in self.stderr.splitlines() if "Traceback" in ln or ln.startswith("Exception")]


def _post(url: str, body: bytes, timeout: float = 30.0) -> int:
    import urllib.error
    import urllib.request

    req = urllib.request.Request(url, data=body, headers={"Content-Type": "application/json"}, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            r.read()
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def run_view_requests(n: int, seed: int, workdir: Path, *, timeout: float = 120.0) -> ViewRun:
    """Start ``camplace view`` on 127.0.0.1 (a free port) in ``workdir`` on the fast lab,
    send ``n`` seeded malformed requests (:func:`view_request`), check that the page and
    a good request still answer, stop it with Ctrl-C."""
    import urllib.request

    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "lab.yaml").write_bytes(FAST_LAB + FAST_LAYOUT)
    (workdir / "walk01.c3d").write_bytes((EXAMPLE_TRIALS / "walk01.c3d").read_bytes())
    cmd = [sys.executable, "-m", "camplace", "view", "--no-browser", "--port", "0", "--lab", "lab.yaml", "--frames", "::20"]
    cmd += ["--layers", "merges", "walk01.c3d"]
    err = open(workdir / ".stderr", "w+")
    proc = subprocess.Popen(cmd, cwd=workdir, stdout=subprocess.PIPE, stderr=err, text=True, env=_driver_env() | {"PYTHONUNBUFFERED": "1"})
    statuses: dict[int, int] = {}
    served = False
    try:
        deadline, line = time.monotonic() + timeout, ""
        while "http://" not in line:
            ready, _, _ = select.select([proc.stdout], [], [], max(0.1, deadline - time.monotonic()))
            line = proc.stdout.readline() if ready else ""
            if (not ready and time.monotonic() > deadline) or (not line and proc.poll() is not None):
                raise RuntimeError(f"camplace view did not start: {open(workdir / '.stderr').read()[-2000:]}")
        url = line.split()[2]
        update = url + "_dash-update-component"
        deps = json.loads(urllib.request.urlopen(url + "_dash-dependencies", timeout=30).read())
        rng = np.random.default_rng(seed)
        for _ in range(n):
            _, body = view_request(rng, deps)
            code = _post(update, body)
            statuses[code] = statuses.get(code, 0) + 1
        layer = next(d for d in deps if d["inputs"][0]["id"] == "layer")
        good = {"output": layer["output"], "outputs": {"id": "scene", "property": "figure"}, "changedPropIds": ["layer.value"]}
        good["inputs"] = [{"id": "layer", "property": "value", "value": "total"}]
        page = urllib.request.urlopen(url, timeout=30).read()
        served = b"_dash-config" in page and _post(update, json.dumps(good).encode()) == 200
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    err.seek(0)
    stderr = err.read()
    err.close()
    return ViewRun(statuses, served, proc.returncode, stderr)


# ============================================================================ cases


@dataclasses.dataclass
class Case:
    """One hostile input: a command line run in a folder of its own.

    ``argv`` names files relative to that folder; ``files`` maps a file name to its bytes,
    ``specials`` a file name to ``"fifo"``, ``"zero-link"`` (a symlink to /dev/zero) or
    ``"dir"``.  A clean error must mention one of ``names`` (the file, the key or the flag).
    ``must_fail``: exit status 0 breaks the promise too (the input cannot be valid).
    ``kill``: the harness itself kills the driver this way (its own self-tests only).
    An argument ``{stub:KIND}`` or ``{stub:KIND:SEED}`` is the address of a loopback
    :class:`SchedulerStub` that :func:`run_cases` runs for the cases' time.
    """

    mutator: str
    seed: int
    argv: list[str]
    files: dict[str, bytes] = dataclasses.field(default_factory=dict)
    specials: dict[str, str] = dataclasses.field(default_factory=dict)
    names: tuple[str, ...] = ()
    must_fail: bool = False
    source: str = ""
    timeout: float = DEFAULT_TIMEOUT

    def describe(self) -> str:
        return f"{self.mutator} seed={self.seed} source={self.source or '-'}: camplace {' '.join(self.argv)}"


@dataclasses.dataclass
class Result:
    case: Case
    outcome: str
    rc: int | None
    seconds: float
    stderr: str = ""
    detail: str = ""
    folder: str = ""

    @property
    def accepted(self) -> bool:
        return self.outcome in ACCEPTED

    def report(self, lines: int = 6) -> str:
        """What a failure message shows: enough to reproduce the case."""
        tail = "\n      ".join(self.stderr.strip().splitlines()[-lines:]) or "(no stderr)"
        return (
            f"[{self.outcome}] {self.case.describe()}\n"
            f"    rc={self.rc} after {self.seconds:.1f} s {self.detail}\n"
            f"    folder: {self.folder}\n"
            f"    rerun: python benchmarks/fuzz_campaign.py --case {self.case.mutator} {self.case.seed} '{self.case.source}'"
            + (" --real ../shared/data/c3d" if "/" in self.case.source else "")
            + "\n"
            f"    stderr: {tail}"
        )


def read_inputs() -> dict[str, bytes]:
    """The repository's own generated inputs (never third-party data): fails loudly if absent."""
    files = {}
    for name in ("walk01.c3d", "walk02.c3d", "stairs01.c3d"):
        path = EXAMPLE_TRIALS / name
        if not path.is_file():
            raise FileNotFoundError(f"{path}: the example trials are part of the repository; regenerate with examples/make_trials.py")
        files[name] = path.read_bytes()
    for name in ("minimal.yaml", "gait-lab.yaml", "sports-lab.yaml"):
        path = CONFIGS / name
        if not path.is_file():
            raise FileNotFoundError(f"{path}: the example lab files are part of the repository")
        files[name] = path.read_bytes()
    return files


#: a lab around the example trials with a coarse map: ``map`` on it takes a fraction of a second
FAST_LAB = b"""\
name: fuzz lab
room:
  x: [-1.5, 6.0]
  y: [-2.0, 3.0]
  z: [0.0, 3.0]
grid:
  cell: 0.1
mounting:
  spacing: 0.5
"""

#: a layout for that lab
FAST_LAYOUT = b"""\
cameras:
  - name: cam1
    position: [-1.4, 0.5, 2.5]
    surface: x_min
  - name: cam2
    position: [5.9, 0.5, 2.5]
    surface: x_max
  - name: cam3
    position: [2.0, -1.9, 2.5]
    surface: y_min
"""


def _seed_rng(mutator: str, seed: int, source: str) -> np.random.Generator:
    # one stream per (mutator, seed, source), independent of the order cases are built in
    key = int.from_bytes(hashlib.sha256(f"{mutator}|{source}".encode()).digest()[:8], "little")
    return np.random.default_rng([seed, key])


def c3d_case(mutator: str, seed: int, source_name: str, source: bytes, *, command: str | None = None) -> Case:
    """A mutated C3D file read by ``info`` (most often) or mapped with ``map``."""
    rng = _seed_rng(mutator, seed, source_name)
    data = C3D_MUTATORS[mutator](rng, source)
    stem = Path(source_name).stem.replace(" ", "_")
    name = f"{stem}-m.c3d"
    if command is None:
        command = str(rng.choice(["info", "info", "map", "map-default"]))
    files = {name: data}
    if command == "info":
        argv = ["info", name]
    elif command == "map":
        files["lab.yaml"] = FAST_LAB
        argv = ["map", name, "--lab", "lab.yaml", "--frames", "::10", "--out", "out", "-q"]
    else:  # the default lab is built from the data: damaged coordinates size the room
        argv = ["map", name, "--frames", "::10", "--out", "out", "-q"]
    return Case(mutator, seed, argv, files, names=(name, "--lab", "--frames"), source=source_name)


def yaml_case(mutator: str, seed: int, source_name: str, source: bytes, *, role: str = "lab") -> Case:
    """A mutated lab file (``preview``, ``map``) or layout file (``evaluate``)."""
    rng = _seed_rng(mutator, seed, f"{source_name}|{role}")
    data, path = yaml_mutate(mutator, rng, source)
    keys = tuple(str(k) for k in (path or ()) if not isinstance(k, int))
    dotted = ".".join(keys)
    trial = "walk01.c3d"
    files = {trial: (EXAMPLE_TRIALS / trial).read_bytes()}
    if role == "lab":
        name = "lab-m.yaml"
        if rng.random() < 0.5:
            argv = ["preview", "--lab", name, "--out", "preview.png", "-q"]
        else:
            argv = ["map", trial, "--lab", name, "--frames", "::20", "--out", "out", "-q"]
    else:
        name = "layout-m.yaml"
        files["lab.yaml"] = FAST_LAB
        argv = ["evaluate", name, trial, "--lab", "lab.yaml", "--frames", "::20", "--out", "out", "-q"]
    files[name] = data
    # the file, its key path, or the key itself when it is a word (not ``x`` or ``z``)
    names = (name,) + ((dotted,) if dotted else ()) + tuple(k for k in keys[-1:] if len(k) >= 3)
    return Case(mutator, seed, argv, files, names=names, source=f"{source_name} as {role}")


def layout_cases() -> list[Case]:
    """Layout files a careful user could write: a surface of a z-up lab that a y-up lab
    has (``z_max``), a named target (``centre``), unknown surfaces and bad positions."""
    trial = (EXAMPLE_TRIALS / "walk01.c3d").read_bytes()
    bodies = {
        "layout-surface-z_max": b"cameras:\n  - name: cam1\n    position: [2.0, 0.5, 2.9]\n    surface: z_max\n",
        "layout-target-centre": b"target: centre\ncameras:\n  - name: cam1\n    position: [2.0, -1.9, 2.5]\n",
        "layout-surface-unknown": b"cameras:\n  - name: cam1\n    position: [2.0, -1.9, 2.5]\n    surface: wall\n",
        "layout-position-short": b"cameras:\n  - name: cam1\n    position: [2.0, -1.9]\n",
        "layout-position-nan": b"cameras:\n  - name: cam1\n    position: [.nan, 0, 2]\n",
        "layout-position-outside": b"cameras:\n  - name: cam1\n    position: [1e300, 0, 2]\n",
        "layout-no-cameras": b"cameras: []\n",
        "layout-cameras-mapping": b"cameras: {name: cam1}\n",
        "layout-duplicate-names": b"cameras:\n  - {name: a, position: [-1.4, 0.5, 2.5]}\n  - {name: a, position: [5.9, 0.5, 2.5]}\n",
        "layout-target-outside": b"target: [1e9, 0, 0]\ncameras:\n  - {name: a, position: [-1.4, 0.5, 2.5]}\n",
        "layout-name-huge": b"cameras:\n  - name: " + b"c" * 100_000 + b"\n    position: [-1.4, 0.5, 2.5]\n",
        "layout-layout-name-huge": b"layout: " + b"L" * 2_000_000 + b"\ncameras:\n  - {name: a, position: [-1.4, 0.5, 2.5]}\n",
        "layout-roll-huge": b"cameras:\n  - {name: a, position: [-1.4, 0.5, 2.5], roll: 1e300}\n",
        "layout-pan-huge": b"cameras:\n  - {name: a, position: [-1.4, 0.5, 2.5], aim: {pan: 1e300, tilt: 0}}\n",
        "layout-fov-tiny": b"cameras:\n  - {name: a, position: [-1.4, 0.5, 2.5], fov: [1e-300, 1e-300]}\n",
        "layout-focal-huge": b"cameras:\n  - {name: a, position: [-1.4, 0.5, 2.5], focal_px: [1e300, 1e300], sensor_px: [1000, 1000]}\n",
        "layout-aliases-5000": b"c: &c {name: a, position: [-1.4, 0.5, 2.5]}\ncameras: [" + b", ".join([b"*c"] * 5000) + b"]\n",
        "layout-cameras-300": b"cameras:\n" + b"".join(b"  - {name: c%d, position: [-1.4, 0.5, 2.5]}\n" % i for i in range(300)),
    }
    cases = []
    for mutator, body in bodies.items():
        files = {"walk01.c3d": trial, "lab.yaml": FAST_LAB, "layout.yaml": body}
        argv = ["evaluate", "layout.yaml", "walk01.c3d", "--lab", "lab.yaml", "--frames", "::20", "--out", "out", "-q"]
        key = {"layout-target-centre": "target", "layout-target-outside": "target"}.get(mutator, "cameras")
        cases.append(Case(mutator, 0, argv, files, names=("layout.yaml", key), source="layout"))
    # the same layout file named as the README writes it: evaluate LAYOUT --lab LAB TRIALS
    files = {"walk01.c3d": trial, "lab.yaml": FAST_LAB, "current.yaml": FAST_LAYOUT}
    cases.append(
        Case(
            "layout-readme-form",
            0,
            ["evaluate", "current.yaml", "--lab", "lab.yaml", "walk01.c3d", "--frames", "::20", "--out", "out", "-q"],
            files,
            names=("current.yaml",),
            source="README",
        )
    )
    return cases


def special_file_cases() -> list[Case]:
    """A FIFO, a symlink to /dev/zero and a directory, each named .c3d and .yaml."""
    trial = (EXAMPLE_TRIALS / "walk01.c3d").read_bytes()
    cases = []
    for kind in ("fifo", "zero-link", "dir"):
        cases.append(
            Case(
                f"special-{kind}-c3d",
                0,
                ["info", "trial.c3d"],
                specials={"trial.c3d": kind},
                names=("trial.c3d",),
                must_fail=True,
                source=kind,
                timeout=10.0,
            )
        )
        cases.append(
            Case(
                f"special-{kind}-map-c3d",
                0,
                ["map", "trial.c3d", "--out", "out", "-q"],
                specials={"trial.c3d": kind},
                names=("trial.c3d",),
                must_fail=True,
                source=kind,
                timeout=10.0,
            )
        )
        cases.append(
            Case(
                f"special-{kind}-lab-yaml",
                0,
                ["preview", "--lab", "lab.yaml", "--out", "p.png", "-q"],
                specials={"lab.yaml": kind},
                names=("lab.yaml",),
                must_fail=True,
                source=kind,
                timeout=10.0,
            )
        )
        cases.append(
            Case(
                f"special-{kind}-layout-yaml",
                0,
                ["evaluate", "layout.yaml", "walk01.c3d", "--lab", "lab.yaml", "--frames", "::20", "--out", "out", "-q"],
                files={"walk01.c3d": trial, "lab.yaml": FAST_LAB},
                specials={"layout.yaml": kind},
                names=("layout.yaml",),
                must_fail=True,
                source=kind,
                timeout=10.0,
            )
        )
    return cases


def flag_cases() -> list[Case]:
    """Bad option values: each must give a clean error naming the option (or, where the
    value is legal but costly, finish within the time and memory limits)."""
    trial = (EXAMPLE_TRIALS / "walk01.c3d").read_bytes()
    base = {"walk01.c3d": trial, "lab.yaml": FAST_LAB, "notadir.txt": b"a file, not a folder\n"}
    solve = ["solve", "walk01.c3d", "--lab", "lab.yaml", "--frames", "::20", "--out", "out", "-q"]
    rows = [
        # (name, argv, names, must_fail)
        ("flag-alternatives-huge", solve + ["--cameras", "2", "--alternatives", "1000000000"], ("--alternatives",), False),
        ("flag-spacing-tiny", solve + ["--cameras", "2", "--spacing", "1e-9"], ("--spacing",), False),
        ("flag-spacing-zero", solve + ["--cameras", "2", "--spacing", "0"], ("--spacing",), True),
        ("flag-spacing-nan", solve + ["--cameras", "2", "--spacing", "nan"], ("--spacing",), True),
        ("flag-frames-step0", solve + ["--cameras", "2", "--frames", "::0"], ("--frames",), True),
        ("flag-frames-text", ["map", "walk01.c3d", "--lab", "lab.yaml", "--frames", "a:b", "--out", "out", "-q"], ("--frames",), True),
        (
            "flag-frames-empty-range",
            ["map", "walk01.c3d", "--lab", "lab.yaml", "--frames", "5:5", "--out", "out", "-q"],
            ("--frames", "walk01.c3d"),
            False,
        ),
        ("flag-cameras-negative", solve + ["--cameras", "-1"], ("--cameras",), True),
        ("flag-cameras-zero", solve + ["--cameras", "0"], ("--cameras",), True),
        ("flag-cameras-huge", solve + ["--cameras", "100000"], ("--cameras", "camera"), True),
        ("flag-min-separation-nan", solve + ["--cameras", "2", "--min-separation", "nan"], ("--min-separation",), True),
        ("flag-min-separation-huge", solve + ["--cameras", "2", "--min-separation", "1e300"], ("--min-separation",), True),
        ("flag-time-limit-negative", solve + ["--cameras", "2", "--time-limit", "-5"], ("--time-limit",), True),
        ("flag-solver-unknown", solve + ["--cameras", "2", "--solver", "NOPE"], ("--solver", "NOPE"), True),
        (
            "flag-trial-weights-nan",
            ["map", "walk01.c3d", "--lab", "lab.yaml", "--frames", "::20", "--trial-weights", "nan", "--out", "out", "-q"],
            ("--trial-weights",),
            True,
        ),
        (
            "flag-trial-weights-negative",
            ["map", "walk01.c3d", "--lab", "lab.yaml", "--frames", "::20", "--trial-weights", "-1", "--out", "out", "-q"],
            ("--trial-weights",),
            True,
        ),
        (
            "flag-out-under-file-map",
            ["map", "walk01.c3d", "--lab", "lab.yaml", "--frames", "::20", "--out", "notadir.txt/out", "-q"],
            ("notadir.txt",),
            True,
        ),
        ("flag-out-under-file-solve", solve[:-3] + ["--cameras", "2", "--out", "notadir.txt/out", "-q"], ("notadir.txt",), True),
        ("flag-out-preview-unsupported", ["preview", "--lab", "lab.yaml", "--out", "preview.xyz", "-q"], ("preview.xyz", "--out"), True),
        ("flag-out-preview-dir", ["preview", "--lab", "lab.yaml", "--out", ".", "-q"], ("--out", "."), True),
        ("flag-out-preview-under-file", ["preview", "--lab", "lab.yaml", "--out", "notadir.txt/p.png", "-q"], ("notadir.txt",), True),
        ("flag-out-preview-no-suffix", ["preview", "--lab", "lab.yaml", "--out", "preview", "-q"], ("preview", "--out"), False),
        ("flag-out-masks-unsupported", ["masks", "walk01.c3d", "--out", "masks.xyz", "-q"], ("masks.xyz", "--out", "walk01.c3d"), True),
        ("flag-out-masks-dir", ["masks", "walk01.c3d", "--out", ".", "-q"], ("--out", ".", "walk01.c3d"), True),
        ("flag-out-masks-under-file", ["masks", "walk01.c3d", "--out", "notadir.txt/m.png", "-q"], ("notadir.txt", "walk01.c3d"), True),
        (
            "flag-out-is-file-map",
            ["map", "walk01.c3d", "--lab", "lab.yaml", "--frames", "::20", "--out", "notadir.txt", "-q"],
            ("notadir.txt",),
            True,
        ),
        ("flag-preview-spacing-tiny", ["preview", "--lab", "lab.yaml", "--spacing", "1e-9", "--out", "p.png", "-q"], ("--spacing",), False),
        ("flag-missing-trial", ["info", "nope.c3d"], ("nope.c3d",), True),
        ("flag-missing-lab", ["preview", "--lab", "nope.yaml", "--out", "p.png"], ("nope.yaml",), True),
        ("flag-map-missing", solve[:-3] + ["--cameras", "2", "--map", "nope.npz", "--out", "out", "-q"], ("nope.npz",), True),
        ("flag-map-not-npz", solve[:-3] + ["--cameras", "2", "--map", "walk01.c3d", "--out", "out", "-q"], ("walk01.c3d",), True),
    ]

    def spelled(names):
        # a flag may be named as the option or as the key it sets (``--min-separation`` or
        # ``min_separation``, ``--trial-weights`` or ``trial weights``)
        out = list(names)
        for n in names:
            if n.startswith("--"):
                out += [n[2:], n[2:].replace("-", "_"), n[2:].replace("-", " ")]
        return tuple(dict.fromkeys(out))

    return [Case(name, 0, argv, dict(base), names=spelled(names), must_fail=must, source="flags") for name, argv, names, must in rows]


# ============================================================================ calibration files
# Text mutators of the three vendors' calibration files (the repository's generated
# examples: Vicon .xcp, Qualisys .qca.txt, OptiTrack .mcal in UTF-16), read by
# ``layout convert`` and ``evaluate``.

CALIBRATIONS = REPO / "examples" / "calibration"
CALIBRATION_FILES = ("gait-lab.xcp", "gait-lab.qca.txt", "gait-lab.mcal")
#: numbers no calibration holds, and numbers at the edge of what one may
_CAL_NUMBERS = ("1e308", "-1e308", "1e309", "nan", "inf", "0", "-0", "1e-300", "1e9", "1000000001", "-2e9", "", "x", "1 2 3", "1e8", "0.5")
#: attributes that name a camera
_CAL_NAMES = ("NAME", "USERID", "DEVICEID", "serial", "Serial", "CameraID")
_ATTR = re.compile(r'([A-Za-z_][\w.-]*)="([^"]*)"')


def _cal_text(data: bytes) -> tuple[str, str]:
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return data.decode("utf-16"), "utf-16"
    return data.decode("utf-8"), "utf-8"


def _cal_bytes(text: str, encoding: str) -> bytes:
    return text.encode(encoding)


_NUMBER = r"-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_NUMBERS_TEXT = re.compile(rf"\s*{_NUMBER}(?:\s+{_NUMBER})*\s*")


def _numeric_attrs(text: str) -> list[re.Match]:
    return [m for m in _ATTR.finditer(text) if _NUMBERS_TEXT.fullmatch(m.group(2))]


def cal_number(rng: np.random.Generator, data: bytes) -> bytes:
    """One number of one numeric attribute replaced by an extreme or a broken value."""
    text, enc = _cal_text(data)
    spots = _numeric_attrs(text)
    m = spots[int(rng.integers(len(spots)))]
    parts = m.group(2).split()
    parts[int(rng.integers(len(parts)))] = str(rng.choice(_CAL_NUMBERS))
    return _cal_bytes(text[: m.start(2)] + " ".join(parts) + text[m.end(2) :], enc)


def cal_scale(rng: np.random.Generator, data: bytes) -> bytes:
    """Every number of one attribute kind scaled by a power of ten (a unit slip, a wild lens)."""
    text, enc = _cal_text(data)
    spots = _numeric_attrs(text)
    attr = spots[int(rng.integers(len(spots)))].group(1)
    factor = float(10.0 ** rng.choice([-12, -6, -3, 3, 6, 12, 300]))

    def scaled(m):
        if m.group(1) != attr or not _NUMBERS_TEXT.fullmatch(m.group(2)):
            return m.group(0)
        return f'{attr}="' + " ".join(repr(float(x) * factor) for x in m.group(2).split()) + '"'

    return _cal_bytes(_ATTR.sub(scaled, text), enc)


def cal_name(rng: np.random.Generator, data: bytes) -> bytes:
    """A camera's name or id made huge, empty, a duplicate, or full of control and path characters."""
    text, enc = _cal_text(data)
    spots = [m for m in _ATTR.finditer(text) if m.group(1) in _CAL_NAMES]
    m = spots[int(rng.integers(len(spots)))]
    value = str(
        rng.choice(["x" * int(rng.choice([300, 100_000, 2_000_000])), "", "cam1", "../../etc/passwd", "a\tb&#10;c", "&#0;", "é" * 50])
    )
    return _cal_bytes(text[: m.start(2)] + value + text[m.end(2) :], enc)


def cal_cameras(rng: np.random.Generator, data: bytes) -> bytes:
    """The first camera element copied many times (fresh ids), or every camera removed."""
    text, enc = _cal_text(data)
    tag = re.search(r"<(Camera|camera)\b", text).group(1)
    start = text.index(f"<{tag} ")
    end = text.index(f"</{tag}>", start) + len(f"</{tag}>")
    last = text.rindex(f"</{tag}>") + len(f"</{tag}>")
    n = int(rng.choice([0, 2, 257, 400, 5000]))
    one = text[start:end]
    copies = "".join(re.sub(r'(DEVICEID|serial|Serial)="[^"]*"', lambda m, i=i: f'{m.group(1)}="{900000 + i}"', one) for i in range(n))
    return _cal_bytes(text[:start] + copies + text[last:], enc)


def cal_drop(rng: np.random.Generator, data: bytes) -> bytes:
    """One element (with what it holds) or one attribute removed."""
    text, enc = _cal_text(data)
    if rng.random() < 0.5:
        m = list(_ATTR.finditer(text))[int(rng.integers(len(list(_ATTR.finditer(text)))))]
        return _cal_bytes(text[: m.start()] + text[m.end() :], enc)
    elems = list(re.finditer(r"<([A-Za-z]+)\b[^>]*?/>", text))
    m = elems[int(rng.integers(len(elems)))]
    return _cal_bytes(text[: m.start()] + text[m.end() :], enc)


def cal_truncate(rng: np.random.Generator, data: bytes) -> bytes:
    """The file cut anywhere (in the middle of a UTF-16 character too)."""
    return data[: int(rng.integers(0, len(data)))]


def cal_garbage(rng: np.random.Generator, data: bytes) -> bytes:
    """A run of random bytes written over the file."""
    b = bytearray(data)
    at = int(rng.integers(0, len(b)))
    n = int(rng.integers(1, 64))
    b[at : at + n] = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
    return bytes(b)


CAL_MUTATORS: dict[str, Callable[[np.random.Generator, bytes], bytes]] = {
    "cal-number": cal_number,
    "cal-scale": cal_scale,
    "cal-name": cal_name,
    "cal-cameras": cal_cameras,
    "cal-drop": cal_drop,
    "cal-truncate": cal_truncate,
    "cal-garbage": cal_garbage,
}


def read_calibrations() -> dict[str, bytes]:
    """The example calibration files of the three vendors and their lab."""
    files = {}
    for name in (*CALIBRATION_FILES, "lab.yaml"):
        path = CALIBRATIONS / name
        if not path.is_file():
            raise FileNotFoundError(
                f"{path}: the example calibrations are part of the repository; regenerate with examples/make_calibration.py"
            )
        files[name] = path.read_bytes()
    return files


def cal_case(mutator: str, seed: int, source_name: str, source: bytes, lab: bytes | None = None) -> Case:
    """A mutated calibration file converted (``layout convert``) or scored (``evaluate``)."""
    rng = _seed_rng(mutator, seed, source_name)
    data = CAL_MUTATORS[mutator](rng, source)
    name = "m-" + source_name
    lab = lab if lab is not None else (CALIBRATIONS / "lab.yaml").read_bytes()
    files = {name: data, "lab.yaml": lab}
    if rng.random() < 0.5:
        argv = ["layout", "convert", name, "--lab", "lab.yaml", "-o", "converted.yaml", "-q"]
    else:
        files["walk01.c3d"] = (EXAMPLE_TRIALS / "walk01.c3d").read_bytes()
        argv = ["evaluate", name, "--lab", "lab.yaml", "walk01.c3d", "--frames", "::20", "--out", "out", "-q"]
    return Case(mutator, seed, argv, files, names=(name, "lab.yaml"), source=source_name)


# ============================================================================ outputs in odd places


def output_cases() -> list[Case]:
    """Outputs that are a FIFO, a link to a device, a folder, one of the inputs, or under
    a place nobody can write (``/proc``): each refused in one line before any work, no
    hang (a FIFO opened for writing blocks until a reader comes)."""
    trial = (EXAMPLE_TRIALS / "walk01.c3d").read_bytes()
    cal = read_calibrations()
    base = {"walk01.c3d": trial, "lab.yaml": FAST_LAB, "cal.xcp": cal["gait-lab.xcp"], "cal-lab.yaml": cal["lab.yaml"]}
    convert = ["layout", "convert", "cal.xcp", "--lab", "cal-lab.yaml", "-o"]
    install = ["layout", "install", "cal.xcp", "--lab", "cal-lab.yaml", "-o"]
    rows = [
        # (name, argv, specials)
        ("out-fifo-convert", convert + ["out.yaml"], {"out.yaml": "fifo"}),
        ("out-device-convert", convert + ["out.yaml"], {"out.yaml": "zero-link"}),
        ("out-dir-convert", convert + ["out.yaml"], {"out.yaml": "dir"}),
        ("out-input-convert", convert + ["cal.xcp"], {}),
        ("out-proc-convert", convert + ["/proc/camplace-fuzz/out.yaml"], {}),
        ("out-fifo-install", install + ["sheet.csv"], {"sheet.csv": "fifo"}),
        ("out-device-install", install + ["sheet.csv"], {"sheet.csv": "zero-link"}),
        ("out-fifo-lab-init", ["lab", "init", "walk01.c3d", "-o", "new.yaml"], {"new.yaml": "fifo"}),
        ("out-device-lab-init", ["lab", "init", "walk01.c3d", "-o", "new.yaml"], {"new.yaml": "zero-link"}),
        ("out-fifo-preview", ["preview", "--lab", "lab.yaml", "-o", "p.png", "-q"], {"p.png": "fifo"}),
        ("out-fifo-map", ["map", "walk01.c3d", "--lab", "lab.yaml", "--out", "out", "-q"], {"out": "fifo"}),
        ("out-device-map", ["map", "walk01.c3d", "--lab", "lab.yaml", "--out", "out", "-q"], {"out": "zero-link"}),
        ("out-proc-map", ["map", "walk01.c3d", "--lab", "lab.yaml", "--out", "/proc/camplace-fuzz", "-q"], {}),
        ("out-fifo-solve", ["solve", "-k", "2", "walk01.c3d", "--lab", "lab.yaml", "--out", "out", "-q"], {"out": "fifo"}),
        ("out-proc-solve", ["solve", "-k", "2", "walk01.c3d", "--lab", "lab.yaml", "--out", "/proc/camplace-fuzz", "-q"], {}),
        (
            "out-fifo-evaluate",
            ["evaluate", "cal.xcp", "--lab", "cal-lab.yaml", "walk01.c3d", "--frames", "::20", "--out", "out", "-q"],
            {"out": "fifo"},
        ),
    ]
    return [
        Case(
            name,
            0,
            argv,
            dict(base),
            specials=specials,
            names=("out", "-o", "--out", "/proc"),
            must_fail=True,
            source="outputs",
            timeout=15.0,
        )
        for name, argv, specials in rows
    ]


def cal_default_cases(per_mutator: int = 2, seed0: int = 0) -> list[Case]:
    """Every calibration mutator on each vendor's file, ``per_mutator`` seeds each."""
    cal = read_calibrations()
    return [
        cal_case(mutator, seed0 + k, src, cal[src], cal["lab.yaml"])
        for mutator in CAL_MUTATORS
        for src in CALIBRATION_FILES
        for k in range(per_mutator)
    ]


_STUB_ARG = re.compile(r"\{stub:([a-z]+)(?::(\d+))?\}")


def scheduler_cases(seeds=(0,)) -> list[Case]:
    """Bad Dask schedulers: the address's form (flag and lab key), the timeout's value,
    and the loopback stubs (a closed port, a silent server, garbage answers, a hang-up)
    for ``map`` and ``solve``; the garbage stub once per seed."""
    trial = (EXAMPLE_TRIALS / "walk01.c3d").read_bytes()
    base = {"walk01.c3d": trial, "lab.yaml": FAST_LAB}
    run = ["map", "walk01.c3d", "--lab", "lab.yaml", "--frames", "::20", "--out", "out", "-q"]
    solve = ["solve", "walk01.c3d", "--lab", "lab.yaml", "--frames", "::20", "--cameras", "2", "--out", "out", "-q"]
    names = ("--scheduler", "scheduler", "--scheduler-timeout")
    rows = [
        ("sched-form-garbage", run + ["--scheduler", "!!!garbage!!!"]),
        ("sched-form-scheme", run + ["--scheduler", "foo://127.0.0.1:1"]),
        ("sched-form-no-port", run + ["--scheduler", "tcp://127.0.0.1"]),
        ("sched-form-long-host", run + ["--scheduler", "tcp://" + "h" * 5000 + ":1"]),
        ("sched-tls-unset", run + ["--scheduler", "tls://127.0.0.1:1"]),
        ("sched-timeout-nan", run + ["--scheduler", "{stub:silent}", "--scheduler-timeout", "nan"]),
        ("sched-timeout-zero", run + ["--scheduler", "{stub:silent}", "--scheduler-timeout", "0"]),
        ("sched-closed", run + ["--scheduler", "{stub:closed}"]),
        ("sched-silent", run + ["--scheduler", "{stub:silent}", "--scheduler-timeout", "2"]),
        ("sched-hangup", run + ["--scheduler", "{stub:hangup}"]),
        ("sched-solve-silent", solve + ["--scheduler", "{stub:silent}", "--scheduler-timeout", "2"]),
    ]
    rows += [(f"sched-garbage-{seed}", run + ["--scheduler", f"{{stub:garbage:{seed}}}"]) for seed in seeds]
    cases = [Case(name, 0, argv, dict(base), names=names, must_fail=True, source="scheduler") for name, argv in rows]
    lab = FAST_LAB + b"scheduler: garbage\n"
    cases.append(
        Case("sched-lab-key", 0, run, {"walk01.c3d": trial, "lab.yaml": lab}, names=("lab.yaml",), must_fail=True, source="scheduler")
    )
    return cases


def default_cases(per_mutator: int = 2, seed0: int = 0) -> list[Case]:
    """The seeded set of the default test run: every mutator a few times on the repo's
    generated files, plus the layout, special-file and flag cases."""
    inputs = read_inputs()
    cases = []
    trials = ["walk01.c3d", "walk02.c3d", "stairs01.c3d"]
    for i, mutator in enumerate(C3D_MUTATORS):
        for k in range(per_mutator):
            src = trials[(i + k) % len(trials)]
            cases.append(c3d_case(mutator, seed0 + k, src, inputs[src]))
    labs = ["minimal.yaml", "gait-lab.yaml", "sports-lab.yaml"]
    for i, mutator in enumerate(YAML_MUTATORS):
        for k in range(per_mutator):
            src = labs[(i + k) % len(labs)]
            cases.append(yaml_case(mutator, seed0 + k, src, inputs[src], role="lab"))
        cases.append(yaml_case(mutator, seed0, "layout", FAST_LAYOUT, role="layout"))
    return cases + layout_cases() + special_file_cases() + flag_cases() + cal_default_cases(1, seed0) + output_cases() + scheduler_cases()


# ============================================================================ harness


def _materialise(case: Case, folder: Path) -> dict[str, str]:
    """Write the case's files into ``folder``; the digests of the regular ones."""
    folder.mkdir(parents=True, exist_ok=True)
    digests = {}
    for name, data in case.files.items():
        (folder / name).write_bytes(data)
        digests[name] = hashlib.sha256(data).hexdigest()
    for name, kind in case.specials.items():
        path = folder / name
        if kind == "fifo":
            os.mkfifo(path)
        elif kind == "zero-link":
            os.symlink("/dev/zero", path)
        elif kind == "dir":
            path.mkdir()
        else:
            raise ValueError(f"unknown special file kind {kind!r}")
    return digests


_ERROR_RE = re.compile(r"^camplace: error: ")
_USAGE_RE = re.compile(r"^camplace [a-z]+: error: ")


def classify(case: Case, rc: int | None, stderr: str, *, timed_out=False, signal_no=None, exc=None, maxrss=0) -> tuple[str, str]:
    """(outcome, detail) of one run, from its exit status and standard error.

    ``rc`` is the exit status (None if the process died or hung); ``signal_no`` the signal
    that killed it; ``exc`` the name of an exception that escaped ``main`` (the driver
    catches it where Python would print a traceback); ``maxrss`` its peak resident memory
    [bytes].
    """
    memory_words = ("MemoryError", "bad_alloc", "Cannot allocate memory", "Unable to allocate")
    if timed_out:
        return "timeout", f"no result within {case.timeout:.0f} s"
    if signal_no is not None:
        if any(w in stderr for w in memory_words):
            return "memory", f"killed by {signal.Signals(signal_no).name} after running out of memory"
        return "signal", f"killed by {signal.Signals(signal_no).name}"
    if maxrss > RSS_ALARM:
        return "memory", f"peak resident memory {maxrss / 1024**3:.1f} GiB"
    if exc is not None or "Traceback (most recent call last)" in stderr:
        if exc == "MemoryError" or any(w in stderr for w in memory_words):
            return "memory", f"{exc or 'MemoryError'} escaped"
        return "traceback", f"{exc or 'an exception'} escaped"
    if any(w in stderr for w in ("RuntimeWarning", " encountered in ")):
        return "messy-error", "a numpy warning reached the user"
    if rc == 0:
        return ("accepted-bad-input", "exit status 0 for an input that cannot be valid") if case.must_fail else ("ok", "")
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if _ERROR_RE.match(ln)]
    usage = [ln for ln in lines if _USAGE_RE.match(ln)]
    if any(w in stderr for w in memory_words):
        return "memory", "an allocation failed (reported as an error)"
    if len(errors) == 1 and all(ln.startswith("camplace: ") for ln in lines):
        msg = errors[0]
        if case.names and not any(n in msg for n in case.names):
            return "unnamed-error", f"the message names none of {list(case.names)}"
        return "error", ""
    if not errors and len(usage) == 1 and lines[-1] == usage[0] and lines[0].startswith("usage: "):
        return "usage-error", ""  # argparse: the usage synopsis, then one error line
    return "messy-error", f"{len(errors)} error line(s) and {len(lines) - len(errors)} other line(s) on stderr"


def _driver_env() -> dict[str, str]:
    env = dict(os.environ)
    # one thread each: the campaign must not take over a shared machine
    env.update(NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", MPLBACKEND="Agg")
    env.pop("PYTHONSTARTUP", None)
    # the camplace the caller imports (SRC), whatever another checkout installed, and
    # whatever a relative PYTHONPATH meant in the folder the harness was started from
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), *(p for p in env.get("PYTHONPATH", "").split(os.pathsep) if os.path.isabs(p))])
    return env


def _limit(memory: int):
    def preexec():
        import resource

        os.setsid()  # its own process group: a hung driver is killed with all it started
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # no core dumps from crashes

    return preexec


def run_cases(
    cases: list[Case],
    workdir: Path | None = None,
    *,
    memory: int = DEFAULT_MEMORY,
    progress: Callable[[int, int, Result], None] | None = None,
    driver_main: str = "camplace.cli:main",
) -> list[Result]:
    """Run every case through driver processes; one :class:`Result` per case, in order.

    Each case gets a folder ``workdir/NNNN``; a case that kills or hangs its driver is
    recorded as such and a new driver carries on with the next case.
    """
    workdir = Path(workdir or tempfile.mkdtemp(prefix="camplace-fuzz-"))
    workdir.mkdir(parents=True, exist_ok=True)
    wanted = {(m[1], int(m[2] or 0)) for case in cases for a in case.argv for m in _STUB_ARG.finditer(a)}
    stubs = {key: SchedulerStub(*key) for key in sorted(wanted)}

    def address(m) -> str:
        return stubs[(m[1], int(m[2] or 0))].address

    specs, digests = [], []
    for i, case in enumerate(cases):
        folder = workdir / f"{i:04d}"
        digests.append(_materialise(case, folder))
        specs.append({"id": i, "cwd": str(folder), "argv": [_STUB_ARG.sub(address, a) for a in case.argv]})
    spec_file = workdir / "cases.json"
    spec_file.write_text(json.dumps(specs))
    results: list[Result | None] = [None] * len(cases)

    def finish(i: int, outcome: str, rc, seconds: float, detail: str = ""):
        folder = Path(specs[i]["cwd"])
        err_file = folder / ".stderr"
        stderr = err_file.read_text(errors="replace") if err_file.exists() else ""
        if outcome is None:
            outcome, detail = classify(cases[i], rc, stderr, **detail)
            detail = detail or ""
        if outcome in ACCEPTED:
            changed = [
                n for n, d in digests[i].items() if not (folder / n).is_file() or hashlib.sha256((folder / n).read_bytes()).hexdigest() != d
            ]
            if changed:
                outcome, detail = "input-changed", f"input file(s) changed or gone: {changed}"
        results[i] = Result(cases[i], outcome, rc, seconds, stderr, detail, str(folder))
        if progress:
            progress(sum(r is not None for r in results), len(cases), results[i])

    nxt = 0
    while nxt < len(cases):
        proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--driver", str(spec_file), str(nxt), driver_main],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=_driver_env(),
            preexec_fn=_limit(memory),
            cwd=str(workdir),
        )
        current, started, buf = None, time.monotonic(), b""
        restart = False
        try:
            while True:
                limit = cases[current].timeout if current is not None else 120.0  # the import
                wait = max(0.05, started + limit - time.monotonic())
                ready, _, _ = select.select([proc.stdout], [], [], wait)
                if not ready:
                    if current is None:
                        raise RuntimeError("the fuzz driver did not start within 120 s")
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
                    finish(current, "timeout", None, time.monotonic() - started, f"no result within {cases[current].timeout:.0f} s")
                    nxt = current + 1
                    restart = True
                    break
                chunk = os.read(proc.stdout.fileno(), 65536)
                if not chunk:  # the driver died
                    rc = proc.wait()
                    if current is None:
                        if nxt >= len(cases):
                            break
                        raise RuntimeError(f"the fuzz driver exited ({rc}) before running a case")
                    sig = -rc if rc < 0 else None
                    finish(
                        current,
                        None,
                        None if sig else rc,
                        time.monotonic() - started,
                        {"signal_no": sig} if sig else {"exc": "the driver exited"},
                    )
                    nxt = current + 1
                    restart = True
                    break
                buf += chunk
                while b"\n" in buf:
                    line, buf = buf.split(b"\n", 1)
                    msg = json.loads(line)
                    if msg["event"] == "start":
                        current, started = msg["id"], time.monotonic()
                    elif msg["event"] == "done":
                        i = msg["id"]
                        finish(i, None, msg["rc"], msg["seconds"], {"exc": msg.get("exc"), "maxrss": msg["maxrss"]})
                        current, started = None, time.monotonic()
                        nxt = i + 1
                        if results[i].outcome == "memory":  # peak memory is per process: start afresh
                            os.killpg(proc.pid, signal.SIGKILL)
                            proc.wait()
                            restart = True
                    elif msg["event"] == "end":
                        nxt = len(cases)
                if restart:
                    break
            if not restart:
                proc.wait()
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            proc.stdout.close()
    for stub in stubs.values():
        stub.close()
    return [r for r in results if r is not None]


def summarise(results: list[Result]) -> dict[str, dict[str, int]]:
    """{mutator: {outcome: count}}."""
    table: dict[str, dict[str, int]] = {}
    for r in results:
        row = table.setdefault(r.case.mutator, {})
        row[r.outcome] = row.get(r.outcome, 0) + 1
    return table


def format_table(results: list[Result], seconds: float | None = None) -> str:
    """The mutator x outcome counts as a Markdown table."""
    table = summarise(results)
    used = [o for o in OUTCOMES if any(o in row for row in table.values())]
    lines = ["| mutator | cases | " + " | ".join(used) + " |", "|---|---:|" + "---:|" * len(used)]
    for mutator, row in table.items():
        lines.append(f"| {mutator} | {sum(row.values())} | " + " | ".join(str(row.get(o, "")) for o in used) + " |")
    totals = {o: sum(row.get(o, 0) for row in table.values()) for o in used}
    lines.append(f"| **total** | {len(results)} | " + " | ".join(str(totals[o]) for o in used) + " |")
    bad = sum(not r.accepted for r in results)
    tail = f"{len(results)} cases, {bad} breaking the promise"
    if seconds is not None:
        tail += f", {seconds:.0f} s wall time"
    return "\n".join(lines) + "\n\n" + tail


# ============================================================================ driver


def _driver(spec_file: str, first: str, target: str) -> int:
    """Run cases ``first..`` of ``spec_file`` one after the other in this process.

    Each case's stdout and stderr go to ``.stdout`` / ``.stderr`` in its folder (at the
    file-descriptor level, so C++ output from ezc3d lands there too); progress goes to the
    harness as JSON lines on the original stdout, flushed after each.
    """
    import importlib
    import io
    import resource
    import traceback

    module, _, func = target.partition(":")
    main = getattr(importlib.import_module(module), func)
    channel = os.fdopen(os.dup(1), "w", buffering=1)
    specs = json.load(open(spec_file))
    prev_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    for spec in specs[int(first) :]:
        channel.write(json.dumps({"event": "start", "id": spec["id"]}) + "\n")
        channel.flush()
        os.chdir(spec["cwd"])
        out = os.open(".stdout", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        err = os.open(".stderr", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(out, 1)
        os.dup2(err, 2)
        os.close(out)
        os.close(err)
        sys.stdout = io.TextIOWrapper(os.fdopen(1, "wb", closefd=False), write_through=True)
        sys.stderr = io.TextIOWrapper(os.fdopen(2, "wb", closefd=False), write_through=True)
        t0 = time.perf_counter()
        exc_name = None
        try:
            rc = main(spec["argv"])
        except SystemExit as exc:  # argparse, --help
            rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException as exc:  # what Python would print as a traceback
            traceback.print_exc()
            exc_name, rc = type(exc).__name__, 1
        sys.stdout.flush()
        sys.stderr.flush()
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        channel.write(
            json.dumps(
                {
                    "event": "done",
                    "id": spec["id"],
                    "rc": rc,
                    "exc": exc_name,
                    "seconds": time.perf_counter() - t0,
                    # the peak is per process: only the case that first passes the alarm is blamed
                    "maxrss": rss if rss > RSS_ALARM >= prev_rss else 0,
                }
            )
            + "\n"
        )
        prev_rss = rss
        channel.flush()
        # figures left open by an escaped exception would pile up over thousands of cases
        if "matplotlib.pyplot" in sys.modules:
            sys.modules["matplotlib.pyplot"].close("all")
    channel.write(json.dumps({"event": "end"}) + "\n")
    channel.flush()
    return 0


# A stand-in for camplace's main used by the harness's own tests: each argv is a
# misbehaviour the harness must survive and name correctly.
def misbehave(argv):
    """``segv``, ``abort``, ``hang``, ``alloc``, ``raise``, ``clean``, ``ok``, ``two-errors``,
    ``unnamed``, ``stdin``, ``write-input``: crash, hang, exhaust memory or answer in the
    way the name says."""
    what = argv[0]
    if what == "segv":
        import ctypes

        ctypes.string_at(0)
    elif what == "abort":
        os.abort()
    elif what == "hang":
        time.sleep(3600)
    elif what == "alloc":
        x = bytearray(8 * 1024**3)  # past the address-space limit
        return len(x)
    elif what == "raise":
        raise RuntimeError("boom")
    elif what == "clean":
        print("camplace: warning: just so you know", file=sys.stderr)
        print(f"camplace: error: {argv[1]}: not a C3D file", file=sys.stderr)
        return 1
    elif what == "two-errors":
        print("camplace: error: one", file=sys.stderr)
        print("camplace: error: two", file=sys.stderr)
        return 1
    elif what == "unnamed":
        print("camplace: error: something went wrong", file=sys.stderr)
        return 1
    elif what == "stdin":
        data = sys.stdin.buffer.read()
        print(f"camplace: error: {argv[1]}: stdin gave {len(data)} bytes", file=sys.stderr)
        return 1
    elif what == "write-input":
        Path(argv[1]).write_bytes(b"overwritten")
        return 0
    return 0


if __name__ == "__main__" and len(sys.argv) >= 2 and sys.argv[1] == "--driver":
    # run as a script: its folder is first on sys.path, so "fuzzing:misbehave" imports
    sys.exit(_driver(*sys.argv[2:5]))
