"""Vendor camera-calibration files: Vicon ``.xcp``, Qualisys ``.qca.txt`` / XML, OptiTrack ``.mcal``.

:func:`load_calibration` recognises the format by its content, reads each camera's
position, orientation, lens and residual, converts them to the lab's units (metres) and up
axis, and settles on the data which way the file's rotations go (the cameras must look
into the capture volume).  One module per vendor pulls out the raw numbers; the common
part (:mod:`.common`, :mod:`.loading`) interprets them.  The formats, the fields used and
the conventions are described in ``docs/calibration.md``.  :func:`to_layout` (also
``camplace.calibration_layout``) turns a calibration into a :class:`~camplace.model.Layout`;
:func:`read_layout` reads a layout input by its content (a calibration, else layout YAML).
"""

from camplace.io.calibration.common import CONVENTIONS, CalibratedCamera, Calibration, CalibrationError
from camplace.io.calibration.convert import LayoutInput, calibration_layout, read_layout, sniff, to_layout
from camplace.io.calibration.loading import LOOK_LIMIT_DEG, decide_convention, load_calibration, parse_calibration

__all__ = [
    "load_calibration",
    "parse_calibration",
    "decide_convention",
    "CalibratedCamera",
    "Calibration",
    "CalibrationError",
    "CONVENTIONS",
    "LOOK_LIMIT_DEG",
    "to_layout",
    "calibration_layout",
    "read_layout",
    "LayoutInput",
    "sniff",
]
