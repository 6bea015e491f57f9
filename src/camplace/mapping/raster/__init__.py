"""Rasterise occlusion cones onto surface grids (the counting step of the ray projection
method).

:func:`count_cones` counts, for every cell of every surface, the cones whose nappe
contains the cell's centre.  The numba kernels live in :mod:`camplace.mapping.raster._kernel`
and see only arrays and scalars; :mod:`camplace.mapping.raster.count` validates and packs the
inputs (a plain-NumPy implementation of the same scanline method, the benchmarks'
baseline, is ``benchmarks/numpy_scanline.py``).  The numba flags come from the one
decorator module, :mod:`camplace._jit`, shared with :mod:`camplace.visibility`.

The body and obstacle layers, :func:`count_segment_shadows` and
:func:`count_obstacle_shadows`, count the shadows of body segments and obstacles the same
way (:mod:`camplace.mapping.raster.shadows`, kernel :mod:`camplace.mapping.raster._shadow_kernel`).

Exactness
---------
A cell counts a cone when, with ``w = P - A`` and ``d = w . a``, ``d >= 0`` and
``d * d >= c * c * (w . w)``, evaluated in float64 in that order.  The kernel solves
each row's quadratic for a run of columns and then checks both ends of the run with
that very predicate, so its counts equal the brute-force evaluation on every cell
wherever the float predicate is convex along the row.  It is not, by a rounding, only
where a centre is a tie: in exact arithmetic on the cone's boundary.  Random cones
never produced one: over 4 x 10^5 cones of 12 kinds (ellipse, parabola and hyperbola
sections, axes parallel to a wall, apices on, next to and outside the walls, half-angles
up to 80 degrees, cones smaller than a cell, cones pointing away, ...) on a 6-surface
room of 5 cm cells, 5.1 x 10^9 cone-cell pairs, the only disagreements (11 cells, in 2
cones) came from constructed lattice cones whose row of centres lies exactly on a
generator (apex on the plane, plane tangent to the cone along that row), each with a
relative margin |d*d - c*c*w.w| / w.w below 2e-16.  ``benchmarks/raster_agreement.py``
repeats the measurement.
"""

from __future__ import annotations

from camplace.mapping.raster._cones import cone_arrays
from camplace.mapping.raster.count import count_cones
from camplace.mapping.raster.shadows import count_obstacle_shadows, count_segment_shadows, samples_inside

__all__ = ["cone_arrays", "count_cones", "count_obstacle_shadows", "count_segment_shadows", "samples_inside"]
