"""Plain data types that cross module boundaries.

Frozen dataclasses of NumPy arrays and scalars: no I/O and no heavy imports here.
Lengths are metres, angles degrees (radians only inside kernels).  Each submodule holds
one family (geometry, trial, maps, camera, lab, results); this package exposes them all,
so ``from camplace.model import Lab, Trial`` is the usual import.
"""

from __future__ import annotations

from camplace.model.arrays import frozen_array, arrays_equal, ArrayEq
from camplace.model.geometry import AXES, FLOOR, CEILING, VOLUME_PREFIX, horizontal_axes, surface_names, wall_names, SURFACE_NAMES_Z_UP, face_axis, Box, Face, Surface
from camplace.model.trial import Trial, Cones
from camplace.model.maps import LAYERS, check_layers, SurfaceMap, OcclusionMap
from camplace.model.camera import Camera, CameraModel, fov_from_lens, pan_tilt_rotation, look_rotation, rotation_angles, Layout
from camplace.model.results import (
    Neighbour, SeparationRow, Tier, TierTable, Violation, Alternative, CoverageFigures, CameraFailure, FailureFigures, SolveInfo, RobustFigures, CoverageInfo, EvaluationInfo, RecordedInfo, LayoutInfo,
)
from camplace.model.lab import Zone, SegmentSpec, Body, Segments, OBSTACLE_KINDS, Obstacle, Mounting, Lab
from camplace.model.numbers import json_number
from camplace.model.sizes import cells_along, metres_text, cells_message, count_text, memory_text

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
