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


@pytest.fixture(autouse=True, scope="session")
def _interrupts_as_at_a_terminal():
    """A suite started in the background of a non-interactive shell inherits SIGINT
    ignored, and so would every camplace process it starts; the interrupt tests need it
    as at a terminal (Python's KeyboardInterrupt here, the default in children)."""
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
