"""Lab YAML files: read and validated (:mod:`~camplace.io.lab.reading`), written
(:mod:`~camplace.io.lab.writing`).  The keys, their defaults, choices and checks are
declared once in :mod:`camplace.config.schema`; the format's reference is
``docs/config.md``."""

from camplace.io.lab.reading import (
    ANY_SURFACE,
    DEFAULT_UP,
    inside_room,
    load_lab,
    obstacles_around,
    parse_cameras,
    parse_lab,
)
from camplace.io.lab.writing import camera_model_entries, camera_model_yaml, dump_lab

__all__ = [
    "load_lab",
    "parse_lab",
    "dump_lab",
    "parse_cameras",
    "inside_room",
    "obstacles_around",
    "camera_model_entries",
    "camera_model_yaml",
    "ANY_SURFACE",
    "DEFAULT_UP",
]
