"""Build small C3D files with ezc3d for tests (no third-party data in the repo)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_c3d(
    path,
    labels,
    positions,
    *,
    rate: float = 100.0,
    units: str = "mm",
    residuals=None,
    groups: dict | None = None,
    labels2=None,
) -> Path:
    """Write ``positions`` (n_frames, n_markers, 3), in ``units``, to a C3D file.

    NaN positions are written as gaps.  ``groups`` adds POINT parameters such as
    ``{"ANGLES": ["LKneeAngles"]}``.  ``residuals`` (n_frames, n_markers) overrides the
    residual written for each sample (negative = invalid).  ``labels2`` writes the labels
    past the first 255 into POINT:LABELS2.
    """
    import ezc3d

    positions = np.asarray(positions, dtype=float)
    n_frames, n_markers, _ = positions.shape
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [float(rate)]
    labels = list(labels)
    if labels2 is None and len(labels) > 255:
        labels, labels2 = labels[:255], labels[255:]
    c["parameters"]["POINT"]["LABELS"]["value"] = labels
    if labels2:
        c.add_parameter("POINT", "LABELS2", list(labels2))
    c.add_parameter("POINT", "UNITS", [units])
    for name, values in (groups or {}).items():
        c.add_parameter("POINT", name, list(values))
    pts = np.ones((4, n_markers, n_frames))
    pts[:3] = np.transpose(positions, (2, 1, 0))
    c["data"]["points"] = pts
    if residuals is not None:
        res = np.asarray(residuals, dtype=float).T[None]
        c["data"]["meta_points"] = {"residuals": res, "camera_masks": np.zeros((7, n_markers, n_frames), dtype=bool)}
    path = Path(path)
    c.write(str(path))
    return path
