"""Where a command's outputs go: a results folder written as one set, or one picture."""

from __future__ import annotations

import contextlib
import os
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
    """Refuse, before any work, a one-file output whose folder cannot be made: the nearest
    part of its path that exists is a file, not a folder.  A missing folder is fine:
    :func:`make_parent` makes it when the run writes."""
    parent = path.parent if str(path.parent) else Path(".")
    for folder in (parent, *parent.parents):
        if folder.exists():
            if not folder.is_dir():
                raise ConfigError(f"{flag}: {path}: {folder} is a file, not a folder; expected {what} in a folder")
            return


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
