"""The record a results folder keeps of the run that wrote it (``manifest.json``).

Every folder ``map``, ``solve``, ``evaluate`` and ``compare`` write holds a
``manifest.json``: the command, its command line (when it came from one), the camplace
version, the time, every input file with its size and SHA-256, and the files of the set.
A layout can always be traced to the run that made it, and a command refuses to replace
the results of another command (``solve``'s ``layout.yaml`` under ``evaluate``) unless
told to (``--force``, ``force=True``).  Standard library only: the command line imports
it before NumPy.
"""

from __future__ import annotations

import contextvars
import datetime
import hashlib
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from camplace import __version__
from camplace.errors import ConfigError

MANIFEST = "manifest.json"

#: The command line of the run under way (``camplace solve --cameras 3 ...`` as a tuple
#: of its words), set by :mod:`camplace.cli`; None when a notebook calls ``run_*``.
COMMAND_LINE: contextvars.ContextVar[tuple[str, ...] | None] = contextvars.ContextVar("camplace_command_line", default=None)

#: Read at most this many bytes of a manifest (a hand-edited or foreign file).
MAX_MANIFEST_BYTES = 1 << 20


@dataclass(frozen=True)
class InputFile:
    """One input of a run: its ``role`` (``trial``, ``lab``, ``layout``, ``map``,
    ``keep-from``), the path as given, its size [bytes] and SHA-256 (None for an input
    given as an object, not a file)."""

    role: str
    path: str
    size: int | None = None
    sha256: str | None = None

    def to_dict(self) -> dict:
        return {"role": self.role, "path": self.path, "size": self.size, "sha256": self.sha256}


@dataclass(frozen=True)
class Manifest:
    """What a results folder records of its run (see the module docstring)."""

    command: str
    version: str
    created: str
    command_line: tuple[str, ...] | None
    inputs: tuple[InputFile, ...] = ()
    files: tuple[str, ...] = field(default_factory=tuple)

    def to_dict(self) -> dict:
        return {
            "command": self.command,
            "camplace": self.version,
            "created": self.created,
            "command_line": None if self.command_line is None else list(self.command_line),
            "inputs": [i.to_dict() for i in self.inputs],
            "files": list(self.files),
        }

    def text(self) -> str:
        return json.dumps(self.to_dict(), indent=1) + "\n"

    def with_files(self, names: Iterable[str]) -> Manifest:
        return replace(self, files=tuple(sorted(set(names) | {MANIFEST})))


def _digest(path: Path) -> tuple[int, str]:
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
            size += len(chunk)
    return size, h.hexdigest()


def input_file(role: str, item) -> InputFile:
    """``item`` (a path, or an object such as a Trial or a Lab) as an input record: a
    regular file is measured and hashed; anything else is named."""
    if isinstance(item, (str, os.PathLike)):
        path = Path(os.fspath(item))
        try:
            if path.is_file():
                size, sha = _digest(path)
                return InputFile(role, os.fspath(item), size, sha)
        except OSError:
            pass
        return InputFile(role, os.fspath(item))
    name = getattr(item, "source", None) or getattr(item, "name", None) or type(item).__name__
    return InputFile(role, f"<{type(item).__name__} {name}>")


def manifest_for(command: str, inputs: Mapping[str, Sequence | object | None]) -> Manifest:
    """The manifest of a ``command`` run now on ``inputs`` (role -> one item or a sequence
    of them; None for an input not given)."""
    rows = []
    for role, items in inputs.items():
        if items is None:
            continue
        many = isinstance(items, Sequence) and not isinstance(items, (str, bytes))
        for item in items if many else (items,):
            rows.append(input_file(role, item))
    now = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0).isoformat()
    return Manifest(command, __version__, now, COMMAND_LINE.get(), tuple(rows))


def read_manifest(folder) -> dict | None:
    """The manifest of ``folder`` as a mapping, or None when it has none (or one that is
    not a camplace manifest)."""
    path = Path(os.fspath(folder)) / MANIFEST
    try:
        with open(path, "rb") as f:
            data = json.loads(f.read(MAX_MANIFEST_BYTES).decode("utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("command"), str) else None


def _layout_writer(path: Path) -> str | None:
    """Which command wrote a layout file without a manifest beside it (an older camplace):
    ``evaluate`` writes ``evaluated: true`` in its ``solver:`` block, ``solve`` does not."""
    try:
        with open(path, "rb") as f:
            head = f.read(MAX_MANIFEST_BYTES).decode("utf-8", "replace")
    except OSError:
        return None
    return "evaluate" if "evaluated: true" in head else "solve"


def written_by(folder) -> str | None:
    """The command whose results ``folder`` holds: its manifest's, else (an older folder)
    the one its ``layout.yaml`` says; None for a folder of no camplace run."""
    folder = Path(os.fspath(folder))
    m = read_manifest(folder)
    if m is not None:
        return m["command"]
    layout = folder / "layout.yaml"
    return _layout_writer(layout) if layout.is_file() else None


def check_replace(out, command: str, force: bool = False) -> None:
    """Refuse, before any work, to replace in ``out`` the results of another command (a
    ``solve``'s ``layout.yaml`` under ``evaluate``), unless ``force``.  A rerun of the
    same command replaces its own results, as before."""
    if out is None or force:
        return
    folder = Path(os.fspath(out))
    if not folder.is_dir():
        return
    other = written_by(folder)
    if other is None or other == command:
        return
    what = folder / "layout.yaml" if (folder / "layout.yaml").is_file() else folder
    raise ConfigError(
        f"--out: {what} holds the results of 'camplace {other}'; 'camplace {command}' would replace them; "
        f"expected another --out folder (or --force to replace them)"
    )
