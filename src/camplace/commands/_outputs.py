"""Where a command's outputs go: a results folder written as one set, or one picture."""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path

from camplace.commands.manifest import MANIFEST, Manifest, check_replace
from camplace.errors import ConfigError
from camplace.io.atomic import output_set
from camplace.io.lab import dump_lab

#: The file names camplace writes into a results folder (any command): in an existing
#: folder these belong to the previous run's set and are replaced as a unit; every other
#: entry (a user's notes.txt) is carried over untouched.
OWNED_NAMES = (
    "map.png",
    "occlusion.npz",
    "lab-default.yaml",
    "layout.yaml",
    "report.html",
    "plan.png",
    "comparison.json",
    "bars.png",
    "map-*.png",
    "seeing-*.png",
    MANIFEST,
)

LAB_DEFAULT = "lab-default.yaml"


def body_words(omap) -> str:
    """The body templates of a map's trials, as a report's inputs table says them."""
    if "body" not in omap.layers:
        return "not counted"
    names = sorted({b for b in omap.body if b})
    if not names:
        return "none (no body segments)"
    return ", ".join(names)


@contextlib.contextmanager
def results(out, manifest: Manifest | None = None, *, force: bool = False):
    """``with results(out, manifest) as s:``: a results folder replaced as a unit on
    success, its ``manifest.json`` written last (naming every file of the set).  The
    results of another command in ``out`` are refused unless ``force``
    (:func:`~camplace.commands.manifest.check_replace`)."""
    if manifest is not None:
        check_replace(out, manifest.command, force)
    with output_set(out, OWNED_NAMES) as s:
        yield s
        if manifest is not None:
            s.write_text(MANIFEST, manifest.with_files(s.names).text())


def lab_default_text(lab) -> str:
    return "# camplace default lab, derived from the recorded movement: edit and pass with --lab\n" + dump_lab(lab)


def check_parent(path: Path, flag: str, what: str = "a file") -> None:
    """Refuse, before any work, a one-file output camplace cannot write: an existing path
    that is not a regular file (a FIFO, a device, a socket: opening one could block or
    write to hardware), or a folder that cannot be made or written (the nearest part of
    its path that exists is a file, or a folder this user cannot write in).  A missing
    folder is fine: :func:`make_parent` makes it when the run writes."""
    if os.path.lexists(path) and not path.is_dir() and not path.is_file():
        raise ConfigError(f"{flag}: {path} is {file_kind(path)}, not a regular file; expected {what}")
    parent = path.parent if str(path.parent) else Path(".")
    _check_writable(path, _nearest_folder(path, parent, flag, what), flag)


def check_folder(out, flag: str = "--out") -> None:
    """Refuse, before any loading or mapping, a results folder camplace cannot write: an
    existing path that is not a folder (a file, a FIFO, a device), or a folder (or the
    nearest existing folder above a missing one) this user cannot write in."""
    if out is None:
        return
    path = Path(os.fspath(out))
    if os.path.lexists(path) and not path.is_dir():
        raise ConfigError(f"{flag}: {path} is {file_kind(path)}, not a folder; expected a folder for the results")
    _check_writable(path, path if path.is_dir() else _nearest_folder(path, path.parent, flag, "a results folder"), flag)


def file_kind(path: Path) -> str:
    """What a path is, for messages: ``a file``, ``a folder``, ``a FIFO (named pipe)``,
    ``a device``, ``a socket``, ``a broken link``."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return "a broken link" if os.path.islink(path) else "missing"
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISREG(mode):
        return "a file"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a file"  # pragma: no cover - no other kind on the systems camplace runs on


def _nearest_folder(path: Path, parent: Path, flag: str, what: str) -> Path:
    for folder in (parent, *parent.parents):
        if os.path.lexists(folder):
            if not folder.is_dir():
                raise ConfigError(f"{flag}: {path}: {folder} is {file_kind(folder)}, not a folder; expected {what} in a folder")
            return folder
    return Path(".")  # pragma: no cover - the root exists


def _check_writable(path: Path, folder: Path, flag: str) -> None:
    # a probe file, not os.access: root, read-only mounts and ACLs all answer truly
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".camplace-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ConfigError(f"{flag}: {path}: cannot write in {folder} ({reason.lower()}); expected a place this user can write") from None


def make_parent(path) -> Path:
    """The folder of a one-file output, made (with its parents) if missing, as the run is
    about to write the file."""
    path = Path(os.fspath(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def check_picture_path(out, flag: str = "--out") -> Path:
    """Refuse, before any work, a picture path the figures cannot be written to: a
    folder, a folder that cannot be made, an unknown suffix (a missing folder is made
    when the picture is written: :func:`make_parent`)."""
    from camplace.render.plots import picture_types

    path = Path(os.fspath(out))
    kinds = picture_types()
    suffix = path.suffix[1:].lower()
    if path.is_dir():
        raise ConfigError(f"{flag}: {path} is a folder; expected a picture file name such as {path / 'picture.png'}")
    check_parent(path, flag, "a picture file")
    if suffix not in kinds:
        raise ConfigError(
            f"{flag}: {path}: {'no suffix' if not suffix else repr('.' + suffix)} is not a picture type matplotlib writes; "
            f"expected one of {', '.join('.' + k for k in ('png', 'pdf', 'svg') if k in kinds)} (or {', '.join('.' + k for k in sorted(kinds) if k not in ('png', 'pdf', 'svg'))})"
        )
    return path
