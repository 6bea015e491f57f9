from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

#: Real recordings from several vendors (see SOURCES.md there); never copied into the repo.
REAL_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "c3d"


def real_c3d_files() -> list[Path]:
    if not REAL_DATA.is_dir():
        return []
    return sorted(p for p in REAL_DATA.rglob("*") if p.suffix.lower() == ".c3d")


@pytest.fixture
def real_data() -> Path:
    if not REAL_DATA.is_dir():
        pytest.skip(f"real recordings not found at {REAL_DATA}")
    return REAL_DATA
