"""Value equality and read-only arrays for the frozen dataclasses of :mod:`camplace.model`."""

from __future__ import annotations

import numpy as np


def frozen_array(a, dtype=np.float64, shape=None, copy: bool = True) -> np.ndarray:
    """A read-only array of ``a``: a copy, or with ``copy=False`` a read-only view of
    ``a`` itself when it is an array of ``dtype`` already (for an array the caller made
    and hands over: nothing else may write to it)."""
    if not copy and isinstance(a, np.ndarray) and a.dtype == dtype:
        arr = a.view()
    else:
        arr = np.array(a, dtype=dtype, copy=True)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"expected an array of shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


def arrays_equal(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(arrays_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(arrays_equal(a[k], b[k]) for k in a)
    if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
        return True  # NaN means "not evaluated" in both
    return bool(a == b)


class ArrayEq:
    """Value equality for dataclasses holding NumPy arrays (field by field, arrays by
    content).  Instances are not hashable: they hold arrays."""

    __hash__ = None  # type: ignore[assignment]

    def __eq__(self, other):
        if other.__class__ is not self.__class__:
            return NotImplemented
        from dataclasses import fields

        return all(arrays_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))
