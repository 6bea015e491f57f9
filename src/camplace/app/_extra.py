"""The optional packages of ``camplace view`` (Dash, Plotly), and the check that they are there."""

from __future__ import annotations

import importlib.util

from camplace.errors import CamplaceError

#: The packages of the ``view`` extra (import name, pip name).
EXTRA = (("dash", "dash"), ("plotly", "plotly"))


class MissingExtra(CamplaceError):
    """The optional packages of ``camplace view`` are not installed."""


def require() -> None:
    """Raise :class:`MissingExtra` (one line, naming the extra) when Dash or Plotly is
    not installed."""
    missing = [pip for mod, pip in EXTRA if importlib.util.find_spec(mod) is None]
    if missing:
        raise MissingExtra(
            f"camplace view needs the optional 'view' extra ({', '.join(missing)} not installed); "
            'expected it installed: pip install "camplace[view]"'
        )
