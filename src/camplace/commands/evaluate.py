"""``camplace evaluate``: score a layout the user gives."""

from __future__ import annotations

import os
import time
from typing import Sequence

from ._inputs import map_inputs, view_cost
from .options import MapOptions, ScoreOptions, TrialSelection
from .solve import SolveResult, report_inputs, write_solve_outputs


def run_evaluate(
    layout,
    trials: Sequence = (),
    *,
    lab=None,
    map_file=None,
    select: TrialSelection = TrialSelection(),
    mapping: MapOptions = MapOptions(),
    score: ScoreOptions = ScoreOptions(),
    out=None,
    progress=None,
) -> SolveResult:
    """What ``camplace evaluate`` does: score ``layout`` (a layout file, a lab file whose
    cameras are the layout, or a Layout) on the map of the trials (or ``map_file``) and,
    given ``out``, write the same set of files as :func:`~camplace.commands.run_solve`.

    The result's ``layout.solver`` holds the summed score, the separations and the
    pairs closer than the minimum (``violations``).
    """
    from ..io.layout import load_layout
    from ..model import Layout
    from ..optimise import evaluate_layout

    inputs, omap = map_inputs(trials, lab, map_file, select, mapping, score, progress)
    given = layout if isinstance(layout, Layout) else load_layout(layout, inputs.lab)
    view = view_cost(score, mapping, inputs, omap)
    t0 = time.perf_counter()
    scored = evaluate_layout(given, omap, inputs.lab, **score.evaluate_kwargs(), view=view)
    elapsed = time.perf_counter() - t0
    table = report_inputs(inputs.lab, omap, select, map_file, score.fov)
    if not isinstance(layout, Layout):
        table = table | {"layout": os.fspath(layout)}
    solved = set((given.solver or {}).get("solved_on") or ())
    if solved and inputs.trials:  # the layout says what it was solved on: tell held-out trials apart
        names = [t.name for t in inputs.trials]
        table = table | {
            "solved on": ", ".join(n for n in names if n in solved) or "none of these trials",
            "checked on (held out)": ", ".join(n for n in names if n not in solved) or "none",
        }
    written = ()
    if out is not None:
        written = write_solve_outputs(
            out, omap, inputs.lab, scored, table, f"camplace: layout {scored.name}", mapping.scale, trials=inputs.trials,
            fov=score.fov,
        )
    return SolveResult(inputs.lab, inputs.trials, omap, scored, elapsed, table, inputs.notes, written)
