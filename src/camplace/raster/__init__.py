"""Rasterise occlusion cones onto surface grids (the counting step of the ray projection
method).

:func:`count_cones` is the public entry point; the numba kernels live in
:mod:`camplace.raster._kernel` and see only arrays and scalars, and a plain-NumPy
implementation used as a benchmark baseline lives in :mod:`camplace.raster._numpy`.
This package is the only one in camplace that imports numba.
"""

from __future__ import annotations

from camplace.raster.count import count_cones

__all__ = ["count_cones"]
