"""The kernel of the coverage local search: weighted sums over the rows' candidate sets.

A swap's effect on the coverage rows is, for every candidate j, a weighted count of the
rows j sees, ``sum_r coef[r] * seen[r, j]``, over the rows near their threshold (one camera
from covered, or exactly at it).  The rows are dense (most candidates see most markers),
so the dense product reads rows x candidates bytes however few candidates lose a row.
Each row is stored instead by its smaller set (:func:`row_index`): the candidates that see
it, or those that lose it (``sum_r coef[r] seen[r, j] = sum_r coef[r] - sum_r coef[r]
lost[r, j]``), and only the rows asked for are read.  Its twin is the dense product
(``tests/support/twins/coverage.py``).
"""

from __future__ import annotations

import numpy as np

from camplace._jit import ngjit

#: Rows per block when the index is built (bounds the temporaries: block x candidates).
_BUILD_BLOCK = 2048


def row_index(seen: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ptr (R + 1,) int64, idx (nnz,) int32, lost (R,) bool): row r's set is
    ``idx[ptr[r]:ptr[r + 1]]``, the candidates that lose it where ``lost[r]``, else those
    that see it, whichever is smaller.  ``seen`` (R, C) bool."""
    seen = np.asarray(seen, dtype=bool)
    R, C = seen.shape
    n_see = seen.sum(axis=1)
    lost = n_see > C - n_see
    counts = np.where(lost, C - n_see, n_see)
    ptr = np.zeros(R + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    idx = np.empty(int(ptr[-1]), dtype=np.int32)
    for s in range(0, R, _BUILD_BLOCK):
        e = min(R, s + _BUILD_BLOCK)
        block = seen[s:e] ^ lost[s:e, None]
        idx[ptr[s] : ptr[e]] = np.nonzero(block)[1]  # row-major: row by row, columns ascending
    return ptr, idx, lost


@ngjit
def seen_sums(rows, coef, ptr, idx, lost, n):
    """(n,) float64: ``sum over r in rows of coef[r] * seen[r, j]`` for every candidate j,
    from the index of :func:`row_index`.

    ``rows`` (m,) int64 the rows to add (the others count zero); ``coef`` (R,) float64.
    """
    out = np.zeros(n)
    base = 0.0
    for t in range(len(rows)):
        r = rows[t]
        a = coef[r]
        if a == 0.0:
            continue
        if lost[r]:
            base += a
            for q in range(ptr[r], ptr[r + 1]):
                out[idx[q]] -= a
        else:
            for q in range(ptr[r], ptr[r + 1]):
                out[idx[q]] += a
    for j in range(n):
        out[j] += base
    return out


def packed_columns(seen: np.ndarray) -> np.ndarray:
    """(C, W) uint64: candidate j's seen rows as bits (row r is bit r % 64 of word r // 64),
    for :func:`class_sums`.  ``seen`` (R, C) bool."""
    seen = np.asarray(seen, dtype=bool)
    R, C = seen.shape
    W = max(1, (R + 63) // 64)
    out = np.zeros((C, W * 8), dtype=np.uint8)
    out[:, : (R + 7) // 8] = np.packbits(seen.T, axis=1, bitorder="little")
    return out.view(np.uint64)


def row_masks(rows_by_class: list, n_rows: int) -> np.ndarray:
    """(V, W) uint64: one bit mask over the rows per class (the same bit order as
    :func:`packed_columns`)."""
    W = max(1, (n_rows + 63) // 64)
    out = np.zeros((len(rows_by_class), W * 8), dtype=np.uint8)
    for v, rows in enumerate(rows_by_class):
        m = np.zeros(W * 64, dtype=bool)
        m[rows] = True
        out[v] = np.packbits(m, bitorder="little")
    return out.view(np.uint64)


@ngjit
def class_sums(bits, masks, values):
    """(C,) float64: ``sum over v of values[v] * |rows of mask v seen by j|`` for every
    candidate j: the same sums as :func:`seen_sums` when the coefficients take few
    distinct values (merged rows weigh whole numbers of marker-frames), by counting bits:
    the packed columns are a few megabytes however dense the rows are."""
    C, W = bits.shape
    V = masks.shape[0]
    out = np.zeros(C)
    m1 = np.uint64(0x5555555555555555)
    m2 = np.uint64(0x3333333333333333)
    m4 = np.uint64(0x0F0F0F0F0F0F0F0F)
    h01 = np.uint64(0x0101010101010101)
    one, two, four, s56 = np.uint64(1), np.uint64(2), np.uint64(4), np.uint64(56)
    for j in range(C):
        acc = 0.0
        for v in range(V):
            cnt = np.uint64(0)
            for w in range(W):
                x = bits[j, w] & masks[v, w]
                x = x - ((x >> one) & m1)
                x = (x & m2) + ((x >> two) & m2)
                x = (x + (x >> four)) & m4
                cnt += (x * h01) >> s56
            acc += values[v] * np.float64(cnt)
        out[j] = acc
    return out
