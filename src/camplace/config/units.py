"""How durations are written for people (standard library only, so that the command line
can use it without NumPy)."""

from __future__ import annotations


def clock_text(seconds: float, units: bool = True) -> str:
    """``42 s``, ``3:07 min`` or ``1:05:10 h`` (hours, minutes, seconds); with
    ``units=False`` the progress bar's ``3:07`` and ``1:05:10``.

    >>> clock_text(42.4), clock_text(187), clock_text(3910, units=False)
    ('42 s', '3:07 min', '1:05:10')
    """
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s} s"
    h, rest = divmod(s, 3600)
    text = f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"
    return text + ((" h" if h else " min") if units else "")
