"""Random cones that exercise every kind of plane section, for the rasteriser tests.

Shared by ``tests/test_raster.py``, ``tests/test_kernels.py`` and ``benchmarks/raster_agreement.py``.
"""

from __future__ import annotations

import numpy as np

from camplace.model import Box, Cones

#: A small room: floor and ceiling 40 x 60 cells, walls 40 x 40 and 40 x 60, at 5 cm.
ROOM = Box((0.0, 0.0, 0.0), (3.0, 2.0, 2.0))
CELL = 0.05

KINDS = (
    "general",
    "wide",
    "parabola",
    "hyperbola",
    "parallel_axis",
    "apex_on_wall",
    "apex_near_wall",
    "apex_outside",
    "tiny",
    "through_centre",
    "away",
    "lattice",
)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_cones(rng: np.random.Generator, n: int, kind: str, room: Box = ROOM, cell: float = CELL) -> Cones:
    """``n`` cones of one ``kind`` (see :data:`KINDS`) in or around ``room``."""
    lo, hi = room.lo, room.hi
    apex = rng.uniform(lo, hi, size=(n, 3))
    axis = _unit(rng.normal(size=(n, 3)))
    theta = np.radians(rng.uniform(0.5, 45.0, size=n))
    # A random face: its axis k and its outward normal sign.
    k = rng.integers(0, 3, size=n)
    normal = np.zeros((n, 3))
    normal[np.arange(n), k] = rng.choice([-1.0, 1.0], size=n)
    if kind == "wide":
        theta = np.radians(rng.uniform(45.0, 80.0, size=n))
    elif kind in ("parabola", "hyperbola", "parallel_axis"):
        # Axis at angle phi from the face's plane: phi == theta puts a generator parallel
        # to the plane (parabola), phi < theta cuts both ways (hyperbola).
        tangent = _unit(np.cross(normal, rng.normal(size=(n, 3))))
        if kind == "parabola":
            phi = theta
        elif kind == "hyperbola":
            phi = theta * rng.uniform(-0.99, 0.99, size=n)
        else:
            phi = np.zeros(n)
        axis = _unit(np.cos(phi)[:, None] * tangent + np.sin(phi)[:, None] * normal)
        theta = np.radians(rng.uniform(0.5, 80.0, size=n)) if kind == "parallel_axis" else theta
    elif kind in ("apex_on_wall", "apex_near_wall"):
        level = np.where(normal[np.arange(n), k] > 0, hi[k], lo[k])
        offset = 0.0 if kind == "apex_on_wall" else rng.choice([1e-12, 1e-6, 1e-3, 0.5 * cell, 2 * cell], size=n)
        apex[np.arange(n), k] = level - np.sign(normal[np.arange(n), k]) * offset * rng.choice([-1.0, 1.0], size=n)
        theta = np.radians(rng.uniform(0.5, 80.0, size=n))
    elif kind == "apex_outside":
        apex = rng.uniform(lo - 1.5, hi + 1.5, size=(n, 3))
        outside = ~room.contains(apex)
        apex = np.where(outside[:, None], apex, apex + (hi - lo + 1.0) * normal)
        # Aim at a random point of the room so that most of them cross it.
        axis = _unit(rng.uniform(lo, hi, size=(n, 3)) - apex)
        theta = np.radians(rng.uniform(0.5, 60.0, size=n))
    elif kind == "tiny":
        theta = np.radians(10.0 ** rng.uniform(-3.0, -0.5, size=n))
    elif kind == "through_centre":
        # Axis through a cell centre of a random face; a tiny cone then catches that cell.
        target = rng.uniform(lo, hi, size=(n, 3))
        level = np.where(normal[np.arange(n), k] > 0, hi[k], lo[k])
        target = lo + (np.floor((target - lo) / cell) + 0.5) * cell
        target[np.arange(n), k] = level
        axis = _unit(target - apex)
        theta = np.radians(10.0 ** rng.uniform(-4.0, -1.0, size=n))
    elif kind == "away":
        # Apex beyond a face, every direction of the nappe pointing further out (axis
        # within spread of the outward normal, spread + theta < 90 degrees): no cell of
        # the room's faces counts.
        sign = normal[np.arange(n), k]
        apex[np.arange(n), k] = np.where(sign > 0, hi[k], lo[k]) + sign * rng.uniform(0.01, 1.0, size=n)
        spread = rng.uniform(0.0, 70.0, size=n)
        theta = np.radians(rng.uniform(0.5, 1.0, size=n) * (89.0 - spread))
        tangent = _unit(np.cross(normal, rng.normal(size=(n, 3))))
        spread = np.radians(spread)
        axis = _unit(np.cos(spread)[:, None] * normal + np.sin(spread)[:, None] * tangent)
    elif kind == "lattice":
        # Apex on the half-cell lattice, axis along a lattice direction and half-angles
        # with rational tangents: many centres then lie exactly on a boundary (ties
        # decided by rounding), the hardest case for agreement with the brute force.
        apex = lo + np.round(rng.uniform(-0.2, 1.2, size=(n, 3)) * (hi - lo) / (0.5 * cell)) * (0.5 * cell)
        axis = rng.integers(-2, 3, size=(n, 3)).astype(float)
        axis[~axis.any(axis=1)] = (0.0, 0.0, 1.0)
        axis = _unit(axis)
        theta = np.arctan(rng.integers(1, 6, size=n) / rng.integers(1, 6, size=n))
    elif kind != "general":
        raise ValueError(f"unknown kind {kind!r}")
    return Cones(apex=apex, axis=axis, cos_half=np.cos(theta))


def mixed_cones(rng: np.random.Generator, n_per_kind: int, room: Box = ROOM, cell: float = CELL) -> Cones:
    """``n_per_kind`` cones of every kind, concatenated."""
    parts = [random_cones(rng, n_per_kind, kind, room, cell) for kind in KINDS]
    return Cones(
        apex=np.concatenate([p.apex for p in parts]),
        axis=np.concatenate([p.axis for p in parts]),
        cos_half=np.concatenate([p.cos_half for p in parts]),
    )
