"""Damaged C3D files, and a runner that reads them where a crash cannot hurt.

Mutations work on the bytes of a whole file and find what they damage with their own
small scan (:func:`find_parameter`), not with camplace's parameter walker, so that a
bug in the walker cannot hide the case meant to catch it.

:class:`Runner` reads files in a worker process -- with ezc3d directly (``"ezc3d"``:
what happened before camplace's checks) or with :func:`camplace.io.c3d.load_trial`
(``"camplace"``) -- under a memory limit and a time limit per file, and tells each
outcome apart: ``ok``, ``error`` (a clean exception; for camplace a one-line
:class:`~camplace.errors.C3DError`), ``traceback`` (any other exception from camplace),
``memory`` (MemoryError or ``std::bad_alloc`` under the limit), ``crash`` (the worker
died, e.g. a segfault) and ``hang`` (no answer in time).  A crash or a hang costs one
worker, which is started again.

Run as a script for a campaign: ``python tests/support/c3dfuzz.py --cases 300 --seed 1 FILE...``
prints how many mutated cases crashed, hung or ran out of memory in ezc3d and in camplace.
"""

from __future__ import annotations

import os
import select
import struct
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BLOCK = 512

#: Bytes of address space a worker may take (ezc3d's runaway allocations stop there).
MEMORY_LIMIT = 2 << 30

BAD = ("traceback", "memory", "crash", "hang")

_WORKER = textwrap.dedent(
    """
    import resource, sys, warnings
    limit = int(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    warnings.simplefilter("ignore")
    mode = sys.argv[1]
    if mode == "ezc3d":
        import ezc3d
    else:
        from camplace.errors import C3DError
        from camplace.io.c3d import load_trial
    print("ready", flush=True)
    for line in sys.stdin:
        path = line.rstrip("\\n")
        try:
            if mode == "ezc3d":
                ezc3d.c3d(path)
            else:
                load_trial(path)
            out = "ok"
        except MemoryError:
            out = "memory"
        except Exception as e:
            text = str(e)
            if mode == "ezc3d":
                out = "memory" if "bad_alloc" in text else "error " + text.replace("\\n", " ")[:200]
            elif isinstance(e, C3DError) and "\\n" not in text and text:
                out = "error " + text
            else:
                out = "traceback " + type(e).__name__ + ": " + text.replace("\\n", " ")[:200]
        print(out, flush=True)
    """
)


@dataclass(frozen=True)
class Outcome:
    kind: str  # ok, error, traceback, memory, crash, hang
    text: str = ""

    @property
    def bad(self) -> bool:
        return self.kind in BAD


class Runner:
    """Read files one after the other in a worker process (see the module docstring)."""

    def __init__(self, mode: str, timeout: float = 20.0, memory: int = MEMORY_LIMIT):
        self.mode, self.timeout, self.memory = mode, timeout, memory
        self.proc: subprocess.Popen | None = None

    def _start(self) -> None:
        env = dict(os.environ)
        src = str(Path(__file__).resolve().parents[2] / "src")
        env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
        self.proc = subprocess.Popen(
            [sys.executable, "-c", _WORKER, self.mode, str(self.memory)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            env=env,
        )
        line = self._line(60.0)
        if line != "ready":
            raise RuntimeError(f"the {self.mode} worker did not start ({line!r})")

    def _line(self, timeout: float) -> str | None:
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            return None
        return self.proc.stdout.readline().rstrip("\n")

    def _stop(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None

    def read(self, path) -> Outcome:
        if self.proc is None:
            self._start()
        try:
            self.proc.stdin.write(f"{path}\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            self._stop()
            return Outcome("crash", "worker gone")
        line = self._line(self.timeout)
        if line is None:
            self._stop()
            return Outcome("hang", f"no answer in {self.timeout:g} s")
        if line == "":
            rc = self.proc.wait()
            self.proc = None
            return Outcome("crash", f"exit code {rc}")
        kind, _, text = line.partition(" ")
        return Outcome(kind, text)

    def close(self) -> None:
        if self.proc is not None:
            self.proc.stdin.close()
            self.proc.wait(timeout=10)
            self.proc = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._stop()


# ============================================================================ mutations


def _int8(b: int) -> int:
    return b - 256 if b > 127 else b


def parameter_section(buf: bytes) -> tuple[int, int]:
    """(first byte, end byte) of the parameter section as the header's pointers say."""
    start = (buf[0] - 1) * BLOCK
    n_blocks = buf[start + 2] or 1
    data_start = int.from_bytes(buf[16:18], "big" if buf[start + 3] == 86 else "little")
    end = min(len(buf), max(start + n_blocks * BLOCK, (data_start - 1) * BLOCK if data_start > 1 else 0))
    return start, max(end, start + 4)


def find_parameter(buf: bytes, group: str, name: str) -> int:
    """Byte offset of the record of ``group:name`` (-1 when absent), by pattern."""
    start, end = parameter_section(buf)
    g = group.encode()
    gid = None
    for i in range(start + 4, end - len(g)):
        if buf[i + 2 : i + 2 + len(g)] == g and abs(_int8(buf[i])) == len(g) and _int8(buf[i + 1]) < 0:
            gid = -_int8(buf[i + 1])
            break
    if gid is None:
        return -1
    n = name.encode()
    for i in range(start + 4, end - len(n)):
        if buf[i + 2 : i + 2 + len(n)] == n and abs(_int8(buf[i])) == len(n) and buf[i + 1] == gid:
            return i
    return -1


def _dims_at(buf: bytes, record: int) -> int:
    """Offset of the dimension count of the parameter record at ``record``."""
    return record + 2 + abs(_int8(buf[record])) + 2 + 1


def fill_parameters(buf: bytes, value: int = 0xFF) -> bytes:
    """The whole parameter section after its 4-byte preamble overwritten with ``value``."""
    start, end = parameter_section(buf)
    out = bytearray(buf)
    out[start + 4 : end] = bytes([value]) * (end - start - 4)
    return bytes(out)


def random_bytes(buf: bytes, rng: np.random.Generator, n: int = 2, block: int | None = None) -> bytes:
    """``n`` random bytes at random places of one parameter block (a random one, or ``block``)."""
    start, end = parameter_section(buf)
    n_blocks = max(1, (end - start) // BLOCK)
    b = int(rng.integers(n_blocks)) if block is None else block
    lo, hi = start + 4 if b == 0 else start + b * BLOCK, min(end, start + (b + 1) * BLOCK)
    out = bytearray(buf)
    for at in rng.integers(lo, hi, size=n):
        out[at] = int(rng.integers(256))
    return bytes(out)


def bit_flips(buf: bytes, rng: np.random.Generator, n: int = 4, block: int = 0) -> bytes:
    """``n`` single-bit flips in one parameter block (the first by default)."""
    start, end = parameter_section(buf)
    lo, hi = start + 4 + block * BLOCK, min(end, start + (block + 1) * BLOCK)
    out = bytearray(buf)
    for at in rng.integers(lo, hi, size=n):
        out[at] ^= 1 << int(rng.integers(8))
    return bytes(out)


def set_dimensions(buf: bytes, group: str, name: str, value: int = 255) -> bytes:
    """Every dimension of ``group:name`` set to ``value``."""
    at = find_parameter(buf, group, name)
    assert at >= 0, f"{group}:{name} not found"
    d = _dims_at(buf, at)
    out = bytearray(buf)
    out[d + 1 : d + 1 + buf[d]] = bytes([value]) * buf[d]
    return bytes(out)


def set_dimension_count(buf: bytes, group: str, name: str, count: int = 7) -> bytes:
    """The dimension count of ``group:name`` set to ``count`` (the bytes after it become
    dimensions)."""
    at = find_parameter(buf, group, name)
    assert at >= 0, f"{group}:{name} not found"
    out = bytearray(buf)
    out[_dims_at(buf, at)] = count & 0xFF
    return bytes(out)


#: Parameters whose first values ezc3d trusts, and values to put there.
_TRUSTED = [
    ("POINT", "USED"),
    ("POINT", "SCALE"),
    ("POINT", "RATE"),
    ("POINT", "FRAMES"),
    ("POINT", "DATA_START"),
    ("ANALOG", "USED"),
    ("ANALOG", "RATE"),
    ("ANALOG", "GEN_SCALE"),
    ("ROTATION", "USED"),
    ("ROTATION", "DATA_START"),
    ("ROTATION", "RATIO"),
]
_EXTREMES = [0, -1, 1, 2, 255, 32767, -32768, 1e9, -1e9, 1e-30, float("nan"), float("inf")]


def _no_number(buf: bytes, group: str, name: str) -> bool:
    """``group:name`` is a character parameter or holds no value."""
    d = _dims_at(buf, find_parameter(buf, group, name))
    return _int8(buf[d - 1]) == -1 or (buf[d] and not all(buf[d + 1 : d + 1 + buf[d]]))


def set_value(buf: bytes, group: str, name: str, value: float) -> bytes:
    """The first value of the numeric parameter ``group:name`` set to ``value`` (stored
    in the parameter's own type, integers clipped to its range).  DEC floats are written
    as IEEE: a different value, still a damaged one."""
    at = find_parameter(buf, group, name)
    assert at >= 0, f"{group}:{name} not found"
    d = _dims_at(buf, at)
    kind, data = _int8(buf[d - 1]), d + 1 + buf[d]
    out = bytearray(buf)
    order = ">" if buf[(buf[0] - 1) * BLOCK + 3] == 86 else "<"
    if kind == 4:
        struct.pack_into(order + "f", out, data, value)
    else:
        bits = {1: 8, 2: 16}[kind]
        v = int(value) if np.isfinite(value) else -1
        v = max(-(1 << (bits - 1)), min((1 << (bits - 1)) - 1, v))
        struct.pack_into(order + {1: "b", 2: "h"}[kind], out, data, v)
    return bytes(out)


def set_byte(buf: bytes, group: str, name: str, field: str, value: int) -> bytes:
    """One byte of the record of ``group:name`` set to ``value``: ``field`` is 'type',
    'dims' (the dimension count), 'dim0' (the first dimension) or 'description' (the
    description length of a parameter with no data)."""
    at = find_parameter(buf, group, name)
    assert at >= 0, f"{group}:{name} not found"
    d = _dims_at(buf, at)
    where = {"type": d - 1, "dims": d, "dim0": d + 1}.get(field)
    if field == "description":
        assert buf[d] and buf[d + 1] == 0, "needs a parameter whose first dimension is 0"
        where = d + 1 + buf[d]
    out = bytearray(buf)
    out[where] = value & 0xFF
    return bytes(out)


def truncate(buf: bytes, rng: np.random.Generator) -> bytes:
    return buf[: int(rng.integers(1, len(buf)))]


def random_mutation(buf: bytes, rng: np.random.Generator) -> tuple[str, bytes]:
    """One seeded mutation of the parameter section or header: (description, bytes)."""
    kind = int(rng.integers(9))
    if kind == 7:
        # a value ezc3d reads unchecked, set to an extreme
        for _ in range(10):
            group, name = _TRUSTED[int(rng.integers(len(_TRUSTED)))]
            if find_parameter(buf, group, name) >= 0 and not _no_number(buf, group, name):
                value = _EXTREMES[int(rng.integers(len(_EXTREMES)))]
                return f"{group}:{name} set to {value:g}", set_value(buf, group, name, value)
        kind = 1
    if kind == 8:
        # a header word (points, analog values, frames, data start, analog per frame)
        at = int(rng.choice([2, 4, 6, 8, 16, 18]))
        value = int(rng.choice([0, 1, 2, 255, 32767, 65535, int(rng.integers(65536))]))
        out = bytearray(buf)
        out[at : at + 2] = value.to_bytes(2, "big" if buf[(buf[0] - 1) * BLOCK + 3] == 86 else "little")
        return f"header word at byte {at} set to {value}", bytes(out)
    if kind == 0:
        return "parameters filled with 0xFF", fill_parameters(buf)
    if kind == 1:
        return "2 random bytes in a parameter block", random_bytes(buf, rng, 2)
    if kind == 2:
        return "4 bit flips in the first parameter block", bit_flips(buf, rng, 4)
    if kind == 3:
        return "8 random bytes in the first parameter block", random_bytes(buf, rng, 8, block=0)
    if kind == 4:
        out = bytearray(buf)
        for at in rng.integers(2, BLOCK, size=2):
            out[at] = int(rng.integers(256))
        return "2 random bytes in the header", bytes(out)
    if kind == 5:
        return "truncated", truncate(buf, rng)
    return "16 bit flips in the first parameter block", bit_flips(buf, rng, 16)


def campaign(files, n_cases: int, seed: int, folder: Path, modes=("ezc3d", "camplace"), timeout: float = 20.0):
    """Run ``n_cases`` seeded mutations of ``files`` through each mode: a list of
    ``(file name, mutation, {mode: Outcome})``."""
    rng = np.random.default_rng(seed)
    sources = [Path(f).read_bytes() for f in files]
    names = [Path(f).name for f in files]
    folder.mkdir(parents=True, exist_ok=True)
    runners = {m: Runner(m, timeout) for m in modes}
    results = []
    try:
        for k in range(n_cases):
            i = int(rng.integers(len(sources)))
            what, data = random_mutation(sources[i], rng)
            path = folder / f"case{k:05d}.c3d"
            path.write_bytes(data)
            results.append((names[i], what, {m: r.read(path) for m, r in runners.items()}))
            path.unlink()
    finally:
        for r in runners.values():
            r._stop()
    return results


def _main(argv=None) -> int:
    import argparse
    import tempfile

    parser = argparse.ArgumentParser(description="Mutate C3D files and count crashes in ezc3d and in camplace.")
    parser.add_argument("files", nargs="+", type=Path)
    parser.add_argument("--cases", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--timeout", type=float, default=20.0)
    parser.add_argument("--modes", default="ezc3d,camplace")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        results = campaign(args.files, args.cases, args.seed, Path(tmp), args.modes.split(","), args.timeout)
    modes = args.modes.split(",")
    print(f"{len(results)} mutated cases of {len(args.files)} files (seed {args.seed})")
    for m in modes:
        counts: dict[str, int] = {}
        for _, _, out in results:
            counts[out[m].kind] = counts.get(out[m].kind, 0) + 1
        print(f"  {m:9s} " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    for name, what, out in results:
        bad = [f"{m}: {o.kind} {o.text}" for m, o in out.items() if m == "camplace" and o.bad]
        if bad:
            print(f"  {name} ({what}): {'; '.join(bad)}")
    return 0


if __name__ == "__main__":
    sys.exit(_main())
