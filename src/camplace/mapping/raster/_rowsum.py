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
from camplace.mapping.raster._atomic import fetch_add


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


# Rows of the final sum claimed at a time.
ROWS_PER_CLAIM = 8


@ngjit
def sum_claimed_rows(diff, row_surface, row_index, n_cols, diff_offsets, out_offsets, counter, out):
    """One worker of the final pass: claim blocks of ``ROWS_PER_CLAIM`` global rows from
    ``counter[1]`` and :func:`sum_rows` them until none is left."""
    n_all = row_surface.shape[0]
    n_blocks = (n_all + ROWS_PER_CLAIM - 1) // ROWS_PER_CLAIM
    while True:
        claim = fetch_add(counter, 1, 1)
        if claim >= n_blocks:
            break
        sum_rows(
            diff,
            row_surface,
            row_index,
            n_cols,
            diff_offsets,
            out_offsets,
            claim * ROWS_PER_CLAIM,
            min((claim + 1) * ROWS_PER_CLAIM, n_all),
            out,
        )
    return 0
