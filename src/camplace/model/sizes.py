"""Sizes for messages: cell counts and memory of a map (``268,000,000 map cells``, ``4.3 GB``)."""

from __future__ import annotations

import math

from camplace.config import schema


def cells_along(length: float, cell: float):
    """Cells along one side: :func:`_n_cells` without overflow (``inf`` when huge)."""
    q = length / cell if math.isfinite(length) else math.inf
    if not math.isfinite(q):
        return math.inf
    return max(1, math.ceil(q - 1e-6))


def metres_text(cell: float) -> str:
    text = repr(float(cell))
    return f"{text} m"


def cells_message(n: float, shown_cell: str, with_volume: bool) -> str:
    """``<cell> makes <n> map cells on <surfaces> (about <memory>)``, for errors and warnings."""
    where = "the room's and the capture volume's surfaces" if with_volume else "the room's surfaces"
    if math.isinf(n):
        return f"{shown_cell} makes more than 1e308 map cells on {where} (more memory than any machine has)"
    return (
        f"{shown_cell} makes {count_text(n)} map cells on {where} (about {memory_text(n * schema.BYTES_PER_CELL)} "
        f"for the counts and the occlusion map alone)"
    )


def count_text(n: float) -> str:
    """A count for a message: ``268,000,000``; beyond 1e15, ``2.2e+305``."""
    return f"{int(n):,}" if n < 1e15 else f"{n:.3g}"


def memory_text(n_bytes: float) -> str:
    """Bytes for a message: ``0.1 MB``, ``4.3 GB``, ``4,288 TB``; beyond a million TB, ``3.5e+303 TB``."""
    gb = n_bytes / 1e9
    if gb < 0.1:
        return f"{n_bytes / 1e6:.1f} MB"
    if gb < 1000:
        return f"{gb:.1f} GB"
    return f"{gb / 1000:,.0f} TB" if gb < 1e9 else f"{gb / 1000:.2g} TB"
