"""``camplace layout install``: the installer's sheet of a layout (where each camera goes
and how it is aimed, in tape-measure terms).

The rows are :func:`camplace.optimise.installer_info` of each camera (the lines ``solve``
prints and the report's camera table): wall, distance from the named corner, height above
the floor, pan from straight out and tilt.  Written as CSV (``.csv``, for a
spreadsheet) or as a Markdown table (``.md``); printed as one line per camera.
"""

from __future__ import annotations

import csv
import io
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

from camplace.commands._inputs import read_lab, read_layout_input
from camplace.commands._outputs import check_parent, make_parent
from camplace.commands.preview import blank_map
from camplace.errors import CamplaceWarning, ConfigError
from camplace.io.atomic import write_text
from camplace.model import Lab, Layout
from camplace.optimise import installer_info, mounting_problems

#: The sheet's columns: (key of installer_info, heading).
COLUMNS = (
    ("name", "camera"),
    ("surface", "surface"),
    ("corner", "from corner"),
    ("from_corner_m", "along the wall [m]"),
    ("height_m", "height [m]"),
    ("offset_m", "in front of the surface [m]"),
    ("pan_from_wall_deg", "pan from straight out [°, + left]"),
    ("pan_deg", "pan, lab frame [°]"),
    ("tilt_deg", "tilt [°, - down]"),
    ("distance_to_target_m", "to the target [m]"),
    ("text", "installer's line"),
)

#: The sheet's formats, by the output's suffix.
FORMATS = {".csv": "csv", ".md": "markdown"}


@dataclass(frozen=True)
class InstallResult:
    """What :func:`run_layout_install` did: the ``layout`` and ``lab``, one ``rows`` entry
    per camera (:func:`~camplace.optimise.installer_info`), the mounting ``problems`` the
    lab's rules find, and the file ``written`` (None without ``out``)."""

    layout: Layout
    lab: Lab
    rows: tuple[dict, ...]
    problems: tuple[str, ...] = ()
    written: Path | None = None


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.2f}"
    return str(value)


def sheet_text(rows, kind: str) -> str:
    """The rows as a CSV file or a Markdown table (``kind``: one of :data:`FORMATS`'s)."""
    heads = [h for _, h in COLUMNS]
    cells = [[_cell(r.get(k)) for k, _ in COLUMNS] for r in rows]
    if kind == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(heads)
        w.writerows(cells)
        return buf.getvalue()
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in cells]
    return "\n".join(lines) + "\n"


def check_sheet_output(out, flag: str = "-o") -> tuple[Path, str]:
    """Refuse, before any work, a sheet path camplace cannot write: a folder, a folder
    that cannot be made, a suffix that is no sheet format."""
    path = Path(os.fspath(out))
    if path.is_dir():
        raise ConfigError(f"{flag}: {path} is a folder; expected a file name such as {path / 'install.csv'}")
    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise ConfigError(
            f"{flag}: {path}: {repr(path.suffix) if path.suffix else 'no suffix'} is not a sheet format; expected {' or '.join(FORMATS)}"
        )
    check_parent(path, flag, "a sheet")
    return path, kind


def run_layout_install(layout, *, lab, out=None) -> InstallResult:
    """What ``camplace layout install LAYOUT --lab LAB [-o FILE]`` does: read the layout
    (a layout file, a lab file's cameras, a calibration file) against the lab, make the
    installer's row of each camera and, given ``out``, write them as CSV or Markdown (by
    the suffix), atomically.  A camera that breaks the lab's mounting rules is a
    :class:`~camplace.errors.CamplaceWarning` (and in ``problems``)."""
    if lab is None:
        raise ConfigError("layout install: no lab given; expected --lab LAB.yaml (its walls, floor and target)")
    target = check_sheet_output(out) if out is not None else None
    labo = read_lab(lab)
    given = read_layout_input(layout, labo)
    cams = given.layout.cameras
    rows = tuple(installer_info(c, labo, given.layout.target) for c in cams)
    problems = tuple(mounting_problems(cams, blank_map(labo)[1], labo))
    for text in problems:
        warnings.warn(f"{given.source}: {text}", CamplaceWarning, stacklevel=2)
    written = None
    if target is not None:
        path, kind = target
        written = make_parent(path)
        write_text(written, sheet_text(rows, kind))
    return InstallResult(given.layout, labo, rows, problems, written)
