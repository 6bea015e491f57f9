"""Plain data types that cross module boundaries.

Frozen dataclasses of NumPy arrays and scalars: no I/O and no heavy imports here.
Lengths are metres, angles degrees (radians only inside kernels).  Each submodule holds
one family (geometry, trial, maps, camera, lab, results); this package exposes them all,
so ``from camplace.model import Lab, Trial`` is the usual import.
"""

from __future__ import annotations

from camplace.model.arrays import ArrayEq, arrays_equal, frozen_array
from camplace.model.camera import Camera, CameraModel, Layout, fov_from_lens, look_rotation, pan_tilt_rotation, rotation_angles
from camplace.model.geometry import (
    AXES,
    CEILING,
    FLOOR,
    SURFACE_NAMES_Z_UP,
    VOLUME_PREFIX,
    Box,
    Face,
    Surface,
    face_axis,
    horizontal_axes,
    surface_names,
    wall_names,
)
from camplace.model.lab import OBSTACLE_KINDS, Body, Lab, Mounting, Obstacle, Segments, SegmentSpec, Zone
from camplace.model.maps import LAYERS, OcclusionMap, SurfaceMap, check_layers
from camplace.model.numbers import json_number
from camplace.model.results import (
    Alternative,
    CameraFailure,
    CoverageFigures,
    CoverageInfo,
    EvaluationInfo,
    FailureFigures,
    JumpFigures,
    LayoutInfo,
    MarkerJumps,
    Neighbour,
    RecordedInfo,
    RobustFigures,
    SeparationRow,
    SolveInfo,
    Tier,
    TierTable,
    Violation,
)
from camplace.model.sizes import cells_along, cells_message, count_text, memory_text, metres_text
from camplace.model.trial import Cones, Trial

__all__ = [
    "frozen_array",
    "arrays_equal",
    "ArrayEq",
    "AXES",
    "FLOOR",
    "CEILING",
    "VOLUME_PREFIX",
    "horizontal_axes",
    "surface_names",
    "wall_names",
    "SURFACE_NAMES_Z_UP",
    "face_axis",
    "Box",
    "Face",
    "Surface",
    "Trial",
    "Cones",
    "LAYERS",
    "check_layers",
    "SurfaceMap",
    "OcclusionMap",
    "Camera",
    "CameraModel",
    "fov_from_lens",
    "pan_tilt_rotation",
    "look_rotation",
    "rotation_angles",
    "Layout",
    "Neighbour",
    "SeparationRow",
    "Tier",
    "TierTable",
    "Violation",
    "Alternative",
    "CoverageFigures",
    "CameraFailure",
    "FailureFigures",
    "JumpFigures",
    "MarkerJumps",
    "SolveInfo",
    "RobustFigures",
    "CoverageInfo",
    "EvaluationInfo",
    "RecordedInfo",
    "LayoutInfo",
    "Zone",
    "SegmentSpec",
    "Body",
    "Segments",
    "OBSTACLE_KINDS",
    "Obstacle",
    "Mounting",
    "Lab",
    "json_number",
    "cells_along",
    "metres_text",
    "cells_message",
    "count_text",
    "memory_text",
]
