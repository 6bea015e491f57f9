"""What each ``camplace`` command does, as a function a notebook can call.

One module per command; each ``run_*`` function takes typed keyword options (small
frozen dataclasses from :mod:`camplace.commands.options`), loads its inputs (lab or
default lab, trials, a map file) through :mod:`camplace.commands._inputs`, returns a
result object (lab, trials, map, layout or comparison, elapsed time, notes, the files
written) and, given ``out=``, writes exactly the files the command line writes: a
results folder replaced as one unit (:class:`camplace.io.atomic.OutputSet`), or one
picture.  Nothing here prints; notes come back in ``result.notes``, progress goes to a
``progress(done, total, what)`` callback.

    >>> from camplace.commands import SolveOptions
    >>> SolveOptions(cameras=3).alternatives
    3
"""

from __future__ import annotations

import importlib

# public name -> module (imported on first access: the command line's parser reads
# ``camplace.commands.options`` without loading NumPy)
_EXPORTS = {
    "run_map": "map",
    "MapResult": "map",
    "run_solve": "solve",
    "SolveResult": "solve",
    "run_evaluate": "evaluate",
    "run_compare": "compare",
    "CompareResult": "compare",
    "run_masks": "masks",
    "MasksResult": "masks",
    "run_info": "info",
    "InfoResult": "info",
    "run_preview": "preview",
    "PreviewResult": "preview",
    "run_explain": "explain",
    "ExplainResult": "explain",
    "run_layout_convert": "convert",
    "ConvertResult": "convert",
    "run_layout_install": "install",
    "InstallResult": "install",
    "run_lab_init": "lab_init",
    "LabInitResult": "lab_init",
    "TrialSelection": "options",
    "MapOptions": "options",
    "ScoreOptions": "options",
    "SolveOptions": "options",
    "VisibilityOptions": "options",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'camplace.commands' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__ + ["options"]
