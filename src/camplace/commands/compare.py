"""``camplace compare``: layouts side by side on the same trials."""

from __future__ import annotations

import json
import os
import re
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from camplace import __version__
from camplace.assess.compare import Comparison, compare
from camplace.commands._inputs import DEFAULT_LAB_WORDS, lab_notes, lab_words, load_inputs, trial_words
from camplace.commands._outputs import LAB_DEFAULT, body_words, check_folder, lab_default_text, results
from camplace.commands.manifest import MANIFEST, Manifest, check_replace, manifest_for
from camplace.commands.options import MapOptions, ScoreOptions, TrialSelection, VisibilityOptions, lost_rules
from camplace.config import schema
from camplace.errors import CamplaceWarning, ConfigError
from camplace.model import Lab, Layout, OcclusionMap, Trial
from camplace.optimise import mounting_problems

#: What ``run_compare`` writes into ``out`` (NAME: each layout's name as a file-name part).
OUTPUTS = ("report.html", "comparison.json", "map-NAME.png", "seeing-NAME.png", "bars.png", "plan.png", LAB_DEFAULT, MANIFEST)


@dataclass(frozen=True)
class CompareResult:
    """What :func:`run_compare` did: the :class:`~camplace.assess.compare.Comparison`, its
    JSON-ready ``summary`` (as written to ``comparison.json``, with ``outputs``), the
    mapping and prediction time ``elapsed`` [s], ``notes`` (the default lab, a room grown
    to hold the cameras) and the files ``written``."""

    comparison: object
    lab: Lab
    trials: tuple[Trial, ...]
    summary: dict
    elapsed: float
    notes: tuple[str, ...] = ()
    written: tuple[Path, ...] = field(default_factory=tuple)


def run_compare(
    layouts: Sequence,
    trials: Sequence,
    *,
    lab=None,
    map_file=None,
    select: TrialSelection = TrialSelection(),
    mapping: MapOptions = MapOptions(),
    score: ScoreOptions = ScoreOptions(),
    predict: VisibilityOptions = VisibilityOptions(),
    out=None,
    progress=None,
    force: bool = False,
) -> CompareResult:
    """What ``camplace compare`` does: score every layout on one map and predict its
    drop-out; given ``out``, write ``report.html``, ``comparison.json`` and the figures
    (``map-NAME.png``, ``seeing-NAME.png``, ``bars.png``, ``plan.png``, and
    ``lab-default.yaml``) as one set.

    Parameters
    ----------
    layouts : sequence of path or Layout
        Layout files (from ``camplace solve``, or lab files whose cameras are the layout).
    trials : sequence of path or Trial
        The recordings.
    lab : path, Lab or None
        The lab; None for a default lab around the movement, grown to hold the cameras.
    map_file : path or OcclusionMap, optional
        A map made earlier with the same lab.
    select, mapping, score, predict
        Trial selection; map options; scoring options; visibility options.
    out : path, optional
        Results folder, replaced as a unit.
    progress : callable(done, total, what), optional
        Called as frames are mapped.
    force : bool
        Replace the results of another command in ``out`` (refused by default).
    """
    if not trials:
        raise ConfigError("compare: no trials given; expected C3D files")
    check_folder(out)
    check_replace(out, "compare", force)
    manifest = manifest_for("compare", {"layout": list(layouts), "trial": list(trials), "lab": lab, "map": map_file})
    inputs = load_inputs(trials, lab, select, mapping, map_file=map_file, fov=predict.fov, lens=predict.lens)
    # the spacing is checked on the lab given, or on the default room before it grows to hold the cameras
    score.check_for(inputs.lab)
    t0 = time.perf_counter()
    comparison = compare(
        layouts,
        list(inputs.trials),
        inputs.lab,
        omap=inputs.omap,
        **predict.visibility_kwargs(),
        **score.evaluate_kwargs(),
        weights=mapping.weights,
        normalise=mapping.normalise,
        layers=mapping.layers,
        progress=progress,
    )
    elapsed = time.perf_counter() - t0
    used = comparison.lab
    if not used.is_default:  # the lab's own mounting rules, not the default room's
        for layout in comparison.layouts:
            for text in mounting_problems(layout.cameras, comparison.omap, used):
                warnings.warn(f"{layout.name}: {text}", CamplaceWarning, stacklevel=2)
    notes = lab_notes(lab, used, inputs.trials) + tuple(comparison.notes)
    table = {
        "layouts": ", ".join(_layout_words(layouts)),
        "lab": lab_words(lab, used) if lab is not None else DEFAULT_LAB_WORDS,
        "trials": ", ".join(trial_words(trials)),
        **select.report(),
        "merge margin [°]": f"{comparison.visibility[0].merge_margin_deg:.4g}",
        "field of view [°]": (
            f"{predict.lens[0]:g} x {predict.lens[1]:g} (--fov: the lab's camera.fov replaced)"
            if predict.lens is not None
            else predict.fov
            if predict.fov is not None
            else "unlimited"
        ),
        "merged pairs lose": "both markers" if predict.lost == lost_rules()[0] else "the farther marker only",
        "map": _map_words(map_file) or f"computed from the trials ({comparison.omap.n_cones:,} cones)",
        "layers counted": ", ".join(comparison.omap.layers),
        "body template": body_words(comparison.omap),
        "camplace": __version__,
    }
    summary = comparison.summary()
    written = ()
    if out is not None:
        summary, written = write_compare_outputs(out, comparison, table, mapping.scale, manifest=manifest, force=force)
    return CompareResult(comparison, used, inputs.trials, summary, elapsed, notes, written)


def _layout_words(layouts) -> list[str]:
    return [l.name if isinstance(l, Layout) else os.fspath(l) for l in layouts]


def _map_words(map_file) -> str | None:
    if map_file is None:
        return None
    return "given" if isinstance(map_file, OcclusionMap) else os.fspath(map_file)


def write_compare_outputs(
    out, comparison, inputs: dict, scale: str, *, manifest: Manifest | None = None, force: bool = False
) -> tuple[dict, tuple[Path, ...]]:
    """The results folder of ``compare``, written as one set; returns the summary (with
    the final paths under ``outputs``) and the files written."""
    from camplace.render.report import compare_report

    figs = comparison_figures(comparison, scale=scale)
    html = compare_report(comparison, figures=figs, inputs=inputs)
    with results(out, manifest, force=force) as s:
        written = {"report": str(s.final("report.html")), "summary": str(s.final("comparison.json"))}
        for key, png in figs.items():
            kind, _, name = key.partition(":")
            written[key] = str(s.write_bytes(f"{kind}-{file_stem(name)}.png" if name else f"{kind}.png", png))
        s.write_text("report.html", html)
        summary = comparison.summary() | {"outputs": written}
        s.write_text("comparison.json", json.dumps(summary, indent=1) + "\n")
        if comparison.lab.is_default:
            s.write_text(LAB_DEFAULT, lab_default_text(comparison.lab))
    return summary, tuple(s.final(n) for n in s.names)


def file_stem(name: str) -> str:
    """A layout name as a file-name part (``results/recommended`` -> ``results_recommended``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "layout"


def comparison_figures(comparison: Comparison, *, scale: str = schema.default("--scale")) -> dict[str, bytes]:
    """PNG bytes of the report's figures: ``plan``, ``bars`` (the chosen marker, every
    layout), and per layout ``map:NAME`` (its cameras on the occlusion map, computed once
    for all) and ``seeing:NAME`` (cameras seeing each marker, frame by frame)."""
    from camplace.render.plots import plot_cameras_seeing, plot_map, plot_top_view, plot_visibility_bars
    from camplace.render.report import png_bytes

    c = comparison
    figs = {}
    for layout, vis in zip(c.layouts, c.visibility):
        figs[f"map:{layout.name}"] = png_bytes(
            plot_map(
                c.omap,
                cameras=layout.cameras,
                zones=c.lab.mounting.exclude,
                obstacles=c.lab.obstacles,
                scale=scale,
                title=f"{layout.name}: its cameras on the occlusion map (solid = kept cameras, open = the others)",
            )
        )
        figs[f"seeing:{layout.name}"] = png_bytes(plot_cameras_seeing(vis))
    figs["bars"] = png_bytes(plot_visibility_bars(list(c.visibility), c.marker))
    figs["plan"] = png_bytes(plot_top_view(c.lab, list(c.layouts)))
    return figs
