"""Reading a command's inputs, once for every command: the lab (a file, a Lab, or the
default lab around the movement, with the note that says so), the trials, and a map
file made earlier (checked against the lab)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, replace
from typing import Sequence

from camplace.errors import ConfigError
from camplace.model import Lab, OcclusionMap, Trial
from camplace.commands.options import MapOptions, TrialSelection, scheduler_for

DEFAULT_LAB_WORDS = "default lab around the recorded movement"


def default_lab_note(lab: Lab) -> str:
    """What the command line says when it made up a lab."""
    r = lab.room
    return (
        "no --lab given: using a default lab around the recorded movement, room "
        + " ".join(f"{a} [{lo:.2f}, {hi:.2f}]" for a, lo, hi in zip("xyz", r.lo, r.hi))
        + " m (see lab-default.yaml in the output folder)"
    )


def read_lab(lab) -> Lab | None:
    """A Lab as given, read from a file, or None."""
    if lab is None or isinstance(lab, Lab):
        return lab
    from camplace.io.lab import load_lab

    return load_lab(lab)


def lab_words(lab_arg, lab: Lab) -> str:
    """The lab as the report's inputs name it."""
    if lab_arg is not None and not isinstance(lab_arg, Lab):
        return os.fspath(lab_arg)
    return lab.source or DEFAULT_LAB_WORDS


def with_volume(lab: Lab, mapping: MapOptions, lab_arg) -> Lab:
    """``--volume``: the lab with its capture volume mapped too."""
    if not mapping.volume:
        return lab
    if lab.volume is None:
        raise ConfigError(f"--volume: {lab_words(lab_arg, lab)} has no capture volume; add a 'volume:' box to map its surfaces")
    return replace(lab, map_volume=True)


def read_trials(paths: Sequence, lab: Lab | None, select: TrialSelection) -> list[Trial]:
    """Trials read from C3D files (Trial objects pass through as they are)."""
    from camplace.io.c3d import load_trial

    return [
        p if isinstance(p, Trial) else load_trial(p, lab, frames=select.frames, include=select.include, exclude=select.exclude)
        for p in paths
    ]


def trial_words(paths: Sequence) -> list[str]:
    return [p.source or p.name if isinstance(p, Trial) else os.fspath(p) for p in paths]


@dataclass(frozen=True)
class Inputs:
    """A command's lab, trials and map, and the notes about them."""

    lab: Lab
    trials: tuple[Trial, ...]
    notes: tuple[str, ...]


def load_inputs(trials: Sequence, lab_arg, select: TrialSelection, mapping: MapOptions | None = None) -> Inputs:
    """The lab (given or default, ``--volume`` applied) and the trials."""
    mapping = mapping or MapOptions()
    lab = read_lab(lab_arg)
    if lab is not None:
        lab = with_volume(lab, mapping, lab_arg)
    loaded = read_trials(trials, lab, select)
    notes = ()
    if lab is None:
        from camplace.mapping.room import default_lab

        lab = with_volume(default_lab(loaded), mapping, None)
        notes = (default_lab_note(lab),)
    return Inputs(lab=lab, trials=tuple(loaded), notes=notes)


def read_layout_input(layout_arg, lab: Lab | None, *, kept: bool = False, outside: str = "warn", axes_from: Lab | None = None):
    """A layout given to a command (a Layout, a layout or lab YAML file, or a calibration
    file recognised by its content) as a :class:`~camplace.io.calibration.LayoutInput`
    (the layout, its source, the calibration and its notes).  See
    :func:`camplace.io.calibration.read_layout`."""
    from camplace.io.calibration import read_layout

    return read_layout(layout_arg, lab, kept=kept, outside=outside, axes_from=axes_from)


def read_map(map_arg, lab: Lab | None, layers=None) -> OcclusionMap:
    """A map made earlier (a file or an OcclusionMap), checked against ``lab``, counting
    ``layers`` (None: every layer it holds)."""
    from camplace.mapping.occlusion import map_for

    if lab is None:
        raise ConfigError("--map: give the lab it was made with (--lab LAB.yaml); a map holds no mounting rules")
    if isinstance(map_arg, OcclusionMap):
        omap, source = map_arg, "the map"
    else:
        from camplace.io.mapfile import load_map

        omap, source = load_map(map_arg), os.fspath(map_arg)
    return map_for(omap, lab, source=source, layers=layers)[1]


def map_inputs(trials: Sequence, lab_arg, map_arg, select: TrialSelection, mapping: MapOptions, score, progress):
    """Lab, map and trials for ``solve`` and ``evaluate``: the map read with ``--map``
    (then no trials are read), else computed from the trials.  The candidate spacing is
    checked against the lab before any mapping."""
    from camplace.mapping.occlusion import frame_step_hint, kernels_cold, map_for

    if map_arg is not None:
        lab = read_lab(lab_arg)
        omap = read_map(map_arg, lab, mapping.layers)
        score.check_for(lab)
        # the trials are read only when something needs their samples (a field of view)
        needs = getattr(score, "fov", None) is not None or lab.camera.is_set
        loaded = tuple(read_trials(trials, lab, select)) if (trials and needs) else ()
        return Inputs(lab=lab, trials=loaded, notes=()), omap
    if not trials:
        raise ConfigError("no trials given; expected C3D files (or --map occlusion.npz)")
    inputs = load_inputs(trials, lab_arg, select, mapping)
    score.check_for(inputs.lab)
    cold = kernels_cold(mapping.layers)
    t0 = time.perf_counter()
    _, omap = map_for(
        list(inputs.trials), inputs.lab, weights=mapping.weights, normalise=mapping.normalise, layers=mapping.layers,
        progress=progress, jobs=mapping.jobs, scheduler=scheduler_for(mapping, inputs.lab),
    )
    hint = frame_step_hint(inputs.trials, time.perf_counter() - t0, select.frames or inputs.lab.frames, cold=cold)
    return replace(inputs, notes=inputs.notes + omap.notes + ((hint,) if hint else ())), omap


def view_cost(score, mapping: MapOptions, inputs: Inputs, omap: OcclusionMap):
    """``--fov`` and the lab's default camera model (``camera:``): the marker samples
    each candidate pays for outside its view, weighted as the map weighs its events;
    None without a field of view or range.  The lab's model needs the trials' samples:
    with ``--map`` and no trials, candidates pay nothing for it."""
    if score.fov is None and not inputs.lab.camera.is_set:
        return None
    if not inputs.trials:
        if score.fov is None:
            return None
        raise ConfigError("--fov: needs the trials (a map file holds no marker positions); give the C3D files as well as --map")
    from camplace.optimise.fov import ViewCost
    from camplace.mapping.occlusion import trial_weights

    weights = trial_weights(list(inputs.trials), inputs.lab, mapping.weights)
    return ViewCost.from_trials(list(inputs.trials), score.fov, weights, omap.normalised, camera=inputs.lab.camera, up=inputs.lab.up)
