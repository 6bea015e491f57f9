"""Read C3D marker trajectories into :class:`camplace.model.Trial`.

The only package that imports ezc3d (lazily, inside ``reading._read_ezc3d``, so that
``import camplace`` stays fast).  One module per step of the data path:

- :mod:`.header`: the 512-byte header and the data section, bytes -> numbers
  (:func:`parse_header`, :func:`read_point_block`, :func:`decode_fourth_word`);
- :mod:`.parameters`: camplace's own walk of the parameter section and the checks that
  refuse what would make ezc3d crash, hang or allocate without bound
  (:func:`parse_parameters`, :func:`check_data_section`);
- :mod:`.reading`: file -> bytes -> :class:`RawC3D` of plain arrays in file units
  (:func:`read_raw` opens regular files only, ``parse_raw`` parses bytes);
- :mod:`.parsing`: :class:`RawC3D` -> trial (units, gaps, label filtering, frame
  selection, camera mask): :func:`parse_trial`, :func:`load_trial`;
- :mod:`.info`: :func:`trial_info` and :func:`format_info` for ``camplace info``.

Movement analysis (:func:`~camplace.body.movement.walking_direction`, ...) is science on a
trial: it lives in :mod:`camplace.body.movement`.

What comes from where
---------------------
- Parameters (labels, units, rate, model-output groups, manufacturer) and positions: ezc3d.
- The file header (processor type, point count, first frame, data start) and the fourth
  word of every point sample: our own byte-level reader (:func:`parse_header`,
  :func:`read_point_block`), because ezc3d 1.7.2 swaps the residual and camera-mask bytes
  of that word.  The words are only trusted when the coordinates our reader finds next to
  them equal ezc3d's: the same layout, read twice.
- When the header's point count disagrees with ``POINT:USED`` (which ezc3d follows), the
  header's layout is the one the data fit (kyowadengyo.c3d: 11 points, not 12, or every
  frame after the first is shifted): points and words are then read by our reader, with a
  :class:`~camplace.errors.CamplaceWarning`.
- SGI/MIPS files (processor type 86, big-endian IEEE floats and integers), which ezc3d
  refuses, are read whole by camplace: parameters from :func:`parse_parameters`, points
  and fourth words from :func:`read_point_block`, gaps where the fourth word is negative
  (as ezc3d flags them).  The fourth word decodes the same way for every processor.
- Before ezc3d sees a file, :func:`parse_parameters` walks the parameter section and
  :func:`check_data_section` checks what ezc3d will allocate against the file's size;
  what would crash, hang or exhaust ezc3d is refused in one line.

The fourth word (C3D spec, "Integer 3D data")
---------------------------------------------
Read as a signed 16-bit integer (REAL files: the float converted to an integer), it is
negative for an invalid sample.  Otherwise its high byte holds the cameras that saw the
marker (bit 0 = camera 1 ... bit 6 = camera 7) and its low byte the residual in units of
``|POINT:SCALE|``.  See :func:`decode_fourth_word`.

Gaps
----
A sample is a gap (NaN) when ezc3d gives NaN, when its fourth word is negative (a REAL
word of 32768.0 to 65535.0 counts as the unsigned form of a negative one: Qualisys 2004
files store their gaps as (0, 0, 0) with word 65535.0, which ezc3d does not flag), or --
with ``Lab.zero_is_gap`` (the default) -- when it sits at exactly (0, 0, 0).

Which labels are markers
------------------------
``POINT`` holds model outputs next to markers.  A label is left out, with its reason kept
in ``Trial.excluded``, when

1. it is empty or blank ("empty label");
2. it is listed in a model-output parameter of ``POINT``: ``ANGLES``, ``FORCES``,
   ``MOMENTS``, ``POWERS``, ``SCALARS``, ``REACTIONS``, ``MODELED_MARKERS`` (Vicon Nexus,
   pyCGM2 joint centres and centre of mass), and any other parameter that Vicon's
   ``POINT:TYPE_GROUPS`` declares as a point type ("model output (POINT:ANGLES)");
3. it is one of four bone-axis points ``<stem>O``, ``<stem>A``, ``<stem>L``, ``<stem>P``
   (origin, anterior, lateral, proximal: Plug-in Gait ``PELO``/``PELA``/``PELL``/``PELP``,
   pyCGM2 ``PELVIS_CGM_2.4O``..., Nexus 2.5 ``PEL_MO``...), all four labels present, in a
   file that declares model outputs (rule 2 found a non-empty group, or ``TYPE_GROUPS``
   is non-empty) ("bone axis of PEL (model output)").  Raw captures, which have
   no such declaration, keep every label;
4. it has no valid sample in the file ("no valid sample"), or none in the selected frames
   ("no valid sample in the selected frames").

Remaining duplicate labels are made unique (``RKNE``, ``RKNE`` -> ``RKNE``, ``RKNE_2``)
with a :class:`~camplace.errors.CamplaceWarning`; this comes after rules 1-4 (on the whole
file, not the frame selection), so the empty duplicates that Cortex and EVa write are
dropped without renaming the label that carries the data, and names do not depend on the
frames chosen.  Then the user's globs apply
(``Lab.include``/``Lab.exclude`` plus the ``include``/``exclude`` arguments, matched with
:func:`fnmatch.fnmatchcase`): a glob matches a label or the part after its last ``':'``,
so ``RKNE`` matches ``A22:RKNE``.  An include pattern without wildcards names a label
explicitly and brings it back even if rules 2-3 left it out.

Camera mask
-----------
``Trial.camera_mask`` is the decoded mask byte when the file carries a per-sample mask,
and None when the valid samples of its markers all have mask 0 (Vicon Nexus, Cortex,
Codamotion), one constant non-zero value (0x7F: QTM, EVa 3.3, some Qualisys 2004 files),
or words that are not fourth words at all (Biogesta's 1.7e38).

Errors
------
Every unreadable file raises :class:`~camplace.errors.C3DError` with one line that names
the file and says why; no ezc3d exception escapes.
"""

from camplace.io.c3d.header import BLOCK, Header, decode_fourth_word, frames_in_file, parse_header, read_point_block
from camplace.io.c3d.info import MarkerInfo, TrialInfo, format_info, trial_and_info, trial_info
from camplace.io.c3d.parameters import MAX_DIMENSIONS, Parameter, ParameterSection, check_data_section, parse_parameters
from camplace.io.c3d.parsing import (
    MASK_NOT_READ,
    MASK_NOT_WORDS,
    MASK_PER_SAMPLE,
    MASK_ZERO,
    UNIT_SCALE,
    load_trial,
    load_trials,
    parse_trial,
    unit_scale,
)
from camplace.io.c3d.reading import MODEL_OUTPUT_GROUPS, RawC3D, read_raw

__all__ = [
    "load_trial",
    "load_trials",
    "trial_info",
    "trial_and_info",
    "format_info",
    "decode_fourth_word",
    "TrialInfo",
    "MarkerInfo",
    "RawC3D",
    "Header",
    "Parameter",
    "ParameterSection",
    "parse_header",
    "parse_parameters",
    "check_data_section",
    "read_point_block",
    "frames_in_file",
    "read_raw",
    "parse_trial",
    "unit_scale",
    "UNIT_SCALE",
    "MODEL_OUTPUT_GROUPS",
    "MASK_PER_SAMPLE",
    "MASK_ZERO",
    "MASK_NOT_WORDS",
    "MASK_NOT_READ",
    "BLOCK",
    "MAX_DIMENSIONS",
]
