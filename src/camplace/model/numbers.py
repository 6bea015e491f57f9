"""How numbers are written in the JSON and YAML outputs: rounded, and ``None`` (null) when
not a finite number."""

from __future__ import annotations

import math


def json_number(x, digits: int = 3) -> float | None:
    """``x`` rounded to ``digits`` decimals, or None when it is not a finite number.

    >>> json_number(2.71828), json_number(float("nan")), json_number("n/a")
    (2.718, None, None)
    """
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return round(x, digits) if math.isfinite(x) else None
