"""``camplace map``: occlusion maps of a lab's surfaces from trials."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from camplace.commands._inputs import load_inputs
from camplace.commands._outputs import LAB_DEFAULT, check_folder, lab_default_text, results
from camplace.commands.manifest import MANIFEST, Manifest, check_replace, manifest_for
from camplace.commands.options import MapOptions, TrialSelection, scheduler_for, scheduler_timeout_for
from camplace.io.mapfile import save_map
from camplace.mapping.occlusion import frame_step_hint, kernels_cold, occlusion_map
from camplace.model import Lab, OcclusionMap, Trial

#: What ``run_map`` writes into ``out``; ``map.png`` shows the total and, when two or
#: more layers hold events, each layer alone in a row of small panels below it.
OUTPUTS = ("occlusion.npz", "map.png", LAB_DEFAULT, MANIFEST)


@dataclass(frozen=True)
class MapResult:
    """What :func:`run_map` did.

    ``elapsed`` [s] is the mapping time; ``written`` the files put in ``out`` (empty
    without ``out``); ``notes`` what the user should be told (a default lab was used).
    """

    lab: Lab
    trials: tuple[Trial, ...]
    omap: OcclusionMap
    elapsed: float
    notes: tuple[str, ...] = ()
    written: tuple[Path, ...] = field(default_factory=tuple)


def run_map(
    trials: Sequence,
    *,
    lab=None,
    select: TrialSelection = TrialSelection(),
    mapping: MapOptions = MapOptions(),
    out=None,
    progress=None,
    force: bool = False,
) -> MapResult:
    """What ``camplace map`` does: map the trials and, given ``out``, write the folder.

    Parameters
    ----------
    trials : sequence of path or Trial
        C3D files (or trials already read).
    lab : path, Lab or None
        The lab; None for a default lab around the movement (``notes`` says so and
        ``lab-default.yaml`` is written).
    select, mapping
        Which frames and markers; weights, normalisation, volume and picture scale.
    out : path, optional
        Results folder: ``occlusion.npz``, ``map.png`` (and ``lab-default.yaml``),
        replacing the previous set as a unit.
    progress : callable(done, total, what), optional
        Called as frames are mapped.
    force : bool
        Replace the results of another command in ``out`` (refused by default).
    """
    check_folder(out)
    check_replace(out, "map", force)
    manifest = manifest_for("map", {"trial": list(trials), "lab": lab})
    inputs = load_inputs(trials, lab, select, mapping)
    cold = kernels_cold(mapping.layers)
    t0 = time.perf_counter()
    omap = occlusion_map(
        list(inputs.trials),
        inputs.lab,
        weights=mapping.weights,
        normalise=mapping.normalise,
        layers=mapping.layers,
        progress=progress,
        jobs=mapping.jobs,
        scheduler=scheduler_for(mapping, inputs.lab),
        scheduler_timeout=scheduler_timeout_for(mapping, inputs.lab),
    )
    elapsed = time.perf_counter() - t0
    hint = frame_step_hint(inputs.trials, elapsed, select.frames or inputs.lab.frames, cold=cold)
    written = ()
    if out is not None:
        written = write_map_outputs(out, omap, inputs.lab, mapping.scale, manifest=manifest, force=force)
    return MapResult(inputs.lab, inputs.trials, omap, elapsed, inputs.notes + omap.notes + ((hint,) if hint else ()), written)


def write_map_outputs(
    out, omap: OcclusionMap, lab: Lab, scale: str, *, manifest: Manifest | None = None, force: bool = False
) -> tuple[Path, ...]:
    from camplace.render.plots import plot_map

    with results(out, manifest, force=force) as s:
        save_map(omap, s.path("occlusion.npz"))
        plot_map(omap, s.path("map.png"), obstacles=lab.obstacles, scale=scale)
        if lab.is_default:
            s.write_text(LAB_DEFAULT, lab_default_text(lab))
    return tuple(s.final(n) for n in s.names)
