"""``camplace layout convert``: a calibration file's cameras as a layout YAML file.

The file written is an ordinary layout file (docs/config.md, "Layout files"): per camera
its name, position [m] (full precision), the wall or surface it is nearest
(``surface``, and ``offset_m`` in front of it), its orientation as ``aim: {pan, tilt}``
and ``roll`` [degrees], its field of view ``fov: [h, v]`` [degrees] and the
calibration's ``residual_mm``; ``inputs`` names the calibration, its vendor and the
reading of its rotations.  ``compare``, ``evaluate`` and ``solve --keep-from`` read it
back to the same cameras; a lab can edit and keep it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from camplace.commands._outputs import check_parent, make_parent
from camplace.errors import ConfigError
from camplace.io.atomic import write_text
from camplace.io.calibration import sniff
from camplace.io.calibration.convert import nearest_surface
from camplace.io.layout import layout_document
from camplace.model import Lab, Layout
from camplace.optimise import installer_info

#: The first line of every layout file camplace writes (:func:`camplace.io.layout.dump_layout`).
LAYOUT_HEADER = "# camplace layout"

#: Keys of a layout file a converted layout leaves out: its cameras are not scored.
_NOT_SCORED = ("score", "percentile")


@dataclass(frozen=True)
class ConvertResult:
    """What :func:`run_layout_convert` did: the ``layout`` (the calibration's cameras),
    the ``calibration`` read, the ``lab``, the YAML ``text``, the file ``written`` (None
    without ``out``) and ``notes`` (the calibration's decisions)."""

    layout: Layout
    calibration: object
    lab: Lab
    text: str
    written: Path | None = None
    notes: tuple[str, ...] = ()


def check_layout_output(out, inputs=(), flag: str = "-o") -> Path:
    """Refuse, before any work, an output path camplace must not write: a folder, a
    folder that cannot be made (a missing one is made as the file is written), one of the
    inputs, or an existing file camplace did not write (a layout file camplace wrote is
    replaced, as results folders replace their own files)."""
    path = Path(os.fspath(out))
    if path.is_dir():
        raise ConfigError(f"{flag}: {path} is a folder; expected a file name such as {path / 'current.yaml'}")
    check_parent(path, flag, "a layout file")
    for given in inputs:
        if given is not None and not isinstance(given, (Lab, Layout)) and path.exists() and os.path.samefile(path, os.fspath(given)):
            raise ConfigError(f"{flag}: {path} is one of the inputs; expected another file name for the layout")
    if path.exists():
        try:
            with open(path, "rb") as f:
                head = f.read(len(LAYOUT_HEADER) + 3)
        except OSError as exc:
            raise ConfigError(f"{flag}: {path}: cannot be read ({exc.strerror}); expected a new file name") from None
        if not head.lstrip(b"\xef\xbb\xbf").startswith(LAYOUT_HEADER.encode()):
            raise ConfigError(
                f"{flag}: {path} exists and camplace did not write it; expected a new file name "
                "(camplace replaces only the layout files it wrote: remove or rename it first)"
            )
    return path


def converted_text(layout: Layout, lab: Lab, calibration) -> str:
    """The layout file's text: a header naming the calibration and what was decided, then
    :func:`camplace.io.layout.layout_document` with positions at full precision, each
    camera's distance to the surface it is nearest, and no scores."""
    import yaml

    doc = layout_document(layout, lab, install={c.name: installer_info(c, lab, layout.target) for c in layout.cameras})
    for entry, cam in zip(doc["cameras"], layout.cameras):
        entry["position"] = [float(x) for x in cam.position]  # the calibration's, to the last bit
        entry["offset_m"] = round(nearest_surface(cam.position, lab)[1], 4)
        for key in _NOT_SCORED:
            entry.pop(key, None)
    doc["inputs"] = {
        "calibration": calibration.source,
        "vendor": calibration.vendor,
        "convention": calibration.convention,
        "lab": lab.source or lab.name or "the lab",
        "mask cameras": "the cameras in this order (file order)",
    }
    header = [
        f"{LAYOUT_HEADER}: positions [m] in lab coordinates; angles [degrees]",
        f"# converted from {calibration.source} ({calibration.vendor}, {len(calibration.cameras)} cameras) for "
        f"{lab.source or 'the lab'} by 'camplace layout convert'",
        "# each camera: surface = the room surface it is nearest (offset_m in front of it); aim {pan, tilt} and roll",
        "# = its optical axis and its turn about it, from the calibration; fov [h, v] from focal length and sensor;",
        "# residual_mm = the calibration's 3-D residual.  Edit freely: compare, evaluate and solve --keep-from read it.",
    ]
    header += [f"# {n}" for n in calibration.notes]
    return "\n".join(header) + "\n" + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=110)


def run_layout_convert(calibration, *, lab, out=None) -> ConvertResult:
    """What ``camplace layout convert CALIB --lab LAB -o OUT`` does: read the calibration
    file (Vicon ``.xcp``, Qualisys ``.qca.txt``, OptiTrack ``.mcal``, by content) against
    the lab (its up axis, target and room; a camera outside the room is a warning) and,
    given ``out``, write its cameras as a layout YAML file, atomically
    (:func:`camplace.io.atomic.write_text`), refusing paths :func:`check_layout_output`
    refuses.

    Raises
    ------
    ConfigError
        One line: the calibration or the lab cannot be read, the file is not a
        calibration (a layout YAML file is refused: it is a layout already), ``out`` is
        refused.
    """
    from camplace.commands._inputs import read_lab, read_layout_input

    if lab is None:
        raise ConfigError("layout convert: no lab given; expected --lab LAB.yaml (its up axis, target and walls)")
    if out is not None:
        check_layout_output(out, (calibration, lab))
    labo = read_lab(lab)
    if not isinstance(calibration, (str, os.PathLike)) or sniff(calibration) != "calibration":
        given = os.fspath(calibration) if isinstance(calibration, (str, os.PathLike)) else repr(calibration)
        what = "a C3D file (a trial)" if isinstance(calibration, (str, os.PathLike)) and sniff(calibration) == "c3d" else "not XML"
        if isinstance(calibration, (str, os.PathLike)) and not Path(calibration).is_file():
            what = "not a file" if Path(calibration).exists() else "no such file"
        raise ConfigError(f"{given}: {what}; expected a calibration file (Vicon .xcp, Qualisys .qca.txt, OptiTrack .mcal)")
    got = read_layout_input(calibration, labo)
    text = converted_text(got.layout, labo, got.calibration)
    written = None
    if out is not None:
        written = make_parent(out)
        write_text(written, text)
    return ConvertResult(got.layout, got.calibration, labo, text, written, got.notes)
