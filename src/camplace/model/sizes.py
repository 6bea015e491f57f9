"""Sizes for messages: cell counts and memory of a map (``268,000,000 map cells``, ``4.3 GB``)."""

from __future__ import annotations

import math
import os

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
        f"for the map's layers at their peak)"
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
    if gb < 100_000:
        return f"{gb / 1000:.1f} TB"
    return f"{gb / 1000:,.0f} TB" if gb < 1e9 else f"{gb / 1000:.2g} TB"


def memory_budget() -> tuple[float, str]:
    """The most memory this process can have [bytes], and what sets it: the machine's
    physical memory, or less where the process's address-space limit (``ulimit -v``,
    less what is mapped already) or its control group (``memory.max``, less what it uses)
    allow less.  ``(inf, "")`` where none can be read."""
    budget, what = math.inf, ""
    try:
        budget, what = float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")), "this machine's memory"
    except (AttributeError, ValueError, OSError):
        pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            left = soft - _status_kb("VmSize") * 1024.0
            if left < budget:
                budget, what = max(left, 0.0), "what this process's address-space limit (ulimit -v) leaves"
    except (ImportError, OSError, ValueError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            limit = f.read().strip()
        if limit != "max":
            with open("/sys/fs/cgroup/memory.current") as f:
                used = float(f.read().strip())
            left = float(limit) - used
            if left < budget:
                budget, what = max(left, 0.0), "this container's memory limit"
    except (OSError, ValueError):
        pass
    return budget, what


def _status_kb(key: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return float(line.split()[1])
    raise OSError(f"no {key} in /proc/self/status")
