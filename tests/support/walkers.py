"""A small walking body in Z-up and in Motive's Y-up frame, as arrays and as C3D files
(the up-axis and starter-lab tests)."""

from __future__ import annotations

import numpy as np

from support.c3dfactory import write_c3d

# A person walking 1 m along +x in 1 s, Z up [m]: head, shoulders, pelvis, knees, ankles.
BODY = np.array(
    [
        [0.0, 0.0, 1.70],
        [0.0, 0.2, 1.45],
        [0.0, -0.2, 1.45],
        [0.05, 0.12, 1.0],
        [0.05, -0.12, 1.0],
        [0.05, 0.1, 0.5],
        [0.05, -0.1, 0.5],
        [0.0, 0.1, 0.08],
        [0.0, -0.1, 0.08],
    ]
)
LABELS = ["HEAD", "LSHO", "RSHO", "LASI", "RASI", "LKNE", "RKNE", "LANK", "RANK"]


def walk_z_up(n: int = 50) -> np.ndarray:
    """(n, 9, 3) [m], Z up, walking along +x from x = 0.5."""
    t = np.linspace(0.0, 1.0, n)[:, None, None]
    return BODY[None] + t * np.array([1.0, 0.0, 0.0]) + np.array([0.5, 0.3, 0.0])


def to_y_up(p: np.ndarray) -> np.ndarray:
    """The same points in Motive's frame: Y up, right-handed (x, y, z) -> (x, z, -y)."""
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)


def write(path, positions_m):
    """A C3D file of ``positions_m`` (frames, 9, 3) [m], in mm."""
    return write_c3d(path, LABELS, positions_m * 1000.0, units="mm")
