"""The last pass of both raster kernels: sum the workers' difference buffers and take
each row's prefix sum into the counts.

Shared by :mod:`camplace.mapping.raster._kernel` (cones) and
:mod:`camplace.mapping.raster._shadow_kernel` (shadows), which lay out their buffers the same
way: surface ``si``'s (rows, cols + 1) int32 block starts at ``diff_offsets[si]`` in
every worker's row of ``diff``, its (rows, cols) int64 counts at ``out_offsets[si]`` in
``out``, and global row g is row ``row_index[g]`` of surface ``row_surface[g]``.
"""

from __future__ import annotations

from camplace._jit import ngjit


@ngjit
def sum_rows(diff, row_surface, row_index, n_cols, diff_offsets, out_offsets, g0, g1, out):
    """Add the prefix sums of global rows ``g0:g1``, over all workers' buffers, to
    ``out``.  Rows are disjoint in ``out``, so workers may take blocks of rows in
    parallel."""
    n_workers = diff.shape[0]
    for g in range(g0, g1):
        si = row_surface[g]
        row = row_index[g]
        cols = n_cols[si]
        src = diff_offsets[si] + row * (cols + 1)
        dst = out_offsets[si] + row * cols
        running = 0
        for col in range(cols):
            for j in range(n_workers):
                running += diff[j, src + col]
            out[dst + col] += running
