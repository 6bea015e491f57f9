"""The real recordings from several vendors (see SOURCES.md there), beside the repository
in ``../shared/data/c3d``; never copied into it.  Tests that use them skip when absent."""

from __future__ import annotations

from pathlib import Path

REAL_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "c3d"


def real_c3d_files() -> list[Path]:
    """Every ``.c3d`` file under :data:`REAL_DATA`, sorted; empty when the folder is absent."""
    if not REAL_DATA.is_dir():
        return []
    return sorted(p for p in REAL_DATA.rglob("*") if p.suffix.lower() == ".c3d")
