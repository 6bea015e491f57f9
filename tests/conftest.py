from __future__ import annotations

from pathlib import Path

import pytest
from support.realdata import REAL_DATA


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
