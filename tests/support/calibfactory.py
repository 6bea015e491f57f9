"""Small calibration files of each vendor's kind, written from known cameras.

The writers, the :class:`Known` camera record and the formulas (look-at frames, matrix ->
quaternion, Z up -> Motive's Y up) are those of ``examples/calibration_writers.py``,
which writes the example lab's files too (pytest puts ``examples/`` on the import path);
this module adds the tests' own cameras (:func:`ring`) and file helpers.  The formulas
are written out there on purpose rather than taken from camplace.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from calibration_writers import (
    READINGS,
    SUFFIXES,
    WRITERS,
    Known,
    encode,
    file_matrix,
    look_at,
    motive_from_lab,
    optitrack_mcal,
    qualisys_qca,
    quaternion_xyzw,
    vicon_xcp,
)


def ring(
    n: int = 8,
    *,
    radius: float = 4.0,
    height: float = 2.6,
    target=(0.3, -0.2, 0.9),
    hfov: float = 60.0,
    sensor=(2048.0, 1088.0),
    outward: bool = False,
    sideways: bool = False,
    seed: int = 1,
) -> list[Known]:
    """``n`` cameras on an ellipse around the room, aimed near ``target`` with ``hfov`` [°].

    Each camera's aim point and roll vary a little so that no two frames are alike.
    ``outward``: aim them away from the volume instead; ``sideways``: level, along the
    ellipse (the traps).
    """
    rng = np.random.default_rng(seed)
    focal = sensor[0] / (2 * math.tan(math.radians(hfov) / 2))
    cams = []
    for i in range(n):
        a = 2 * math.pi * i / n + 0.1
        pos = np.array([radius * math.cos(a), 0.7 * radius * math.sin(a), height + 0.3 * math.sin(3 * a)])
        aim = np.asarray(target, float) + rng.uniform(-0.6, 0.6, 3)
        if outward:
            aim = 2 * pos - aim
            aim[2] = pos[2] - 0.8
        if sideways:
            aim = pos + np.array([-math.sin(a), 0.7 * math.cos(a), 0.0])
        cams.append(
            Known(
                name=f"cam{i + 1}",
                id=str(2100 + i),
                position=pos,
                rotation=look_at(pos, aim, roll_deg=float(rng.uniform(-8, 8))),
                sensor=tuple(sensor),
                focal=(focal, focal),
                principal=(sensor[0] / 2 + 3.5, sensor[1] / 2 - 2.25),
                residual_mm=round(0.2 + 0.01 * i, 4),
                residual_px=round(0.1 + 0.01 * i, 4),
                number=i + 1,
            )
        )
    return cams


def write(folder, name: str, text: str, encoding: str = "utf-8", bom: bytes | None = None):
    """Write ``text`` to ``folder/name``; returns the path."""
    path = folder / name
    path.write_bytes(encode(text, encoding, bom))
    return path


def with_kind(cam: Known, **changes) -> Known:
    """A copy of ``cam`` with fields changed (e.g. ``kind="video"``, ``active=False``)."""
    return replace(cam, **changes)


__all__ = [
    "Known",
    "READINGS",
    "ring",
    "look_at",
    "quaternion_xyzw",
    "file_matrix",
    "motive_from_lab",
    "vicon_xcp",
    "qualisys_qca",
    "optitrack_mcal",
    "WRITERS",
    "SUFFIXES",
    "encode",
    "write",
    "with_kind",
]
