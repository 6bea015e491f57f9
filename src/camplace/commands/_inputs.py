"""Reading a command's inputs, once for every command: the lab (a file, a Lab, or the
default lab around the movement, with the note that says so), the trials, a map file
made earlier (checked against the lab) and a layout or calibration file.

:func:`load_inputs` is the one entry: the lab given (:func:`given_lab`), the map
(:func:`read_map`), the trials (:func:`read_trials`) and, when no lab was given, the
default lab around them (:func:`camplace.mapping.occlusion.lab_for`) with its note
(:func:`lab_notes`).  :func:`map_inputs` adds the map of the trials (``solve``,
``evaluate``; :func:`map_trials`, which ``view`` uses too); :func:`read_layout_input`
reads a layout.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

from camplace.commands.options import MapOptions, TrialSelection, scheduler_for, scheduler_timeout_for
from camplace.config import schema
from camplace.errors import ConfigError
from camplace.io.c3d import load_trial
from camplace.io.calibration import LayoutInput, read_layout
from camplace.io.lab import load_lab
from camplace.io.mapfile import load_map
from camplace.mapping.occlusion import frame_step_hint, kernels_cold, lab_for, map_for
from camplace.mapping.parallel import check_scheduler_answers
from camplace.mapping.room import check_up, default_up
from camplace.model import Lab, OcclusionMap, Trial

DEFAULT_LAB_WORDS = "default lab around the recorded movement"


def default_lab_note(lab: Lab, trials: Sequence[Trial] = (), *, folder: bool = True) -> str:
    """What the command line says when it made up a lab around ``trials`` (and which up
    axis, :func:`~camplace.mapping.room.default_up`); ``folder``: the command writes
    ``lab-default.yaml`` into its results folder (the note points at it)."""
    r = lab.room
    return (
        "no --lab given: using a default lab around the recorded movement, room "
        + " ".join(f"{a} [{lo:.2f}, {hi:.2f}]" for a, lo, hi in zip("xyz", r.lo, r.hi))
        + " m"
        + (f", {default_up(trials)[1]}" if trials else "")
        + (" (see lab-default.yaml in the output folder)" if folder else "")
    )


def read_lab(lab) -> Lab | None:
    """A Lab as given, read from a file, or None."""
    if lab is None or isinstance(lab, Lab):
        return lab
    return load_lab(lab)


def given_lab(lab_arg, mapping: MapOptions | None = None) -> Lab | None:
    """The lab the user gave (a file or a Lab; None when none was), ``--volume`` applied."""
    lab = read_lab(lab_arg)
    return None if lab is None else with_volume(lab, mapping or MapOptions(), lab_arg)


def with_fov(lab: Lab, fov: float | None, lens: tuple[float, float] | None = None) -> Lab:
    """``--fov DEG`` in place of the default lens: the lab without its ``camera.fov`` when
    that is :data:`~camplace.config.schema.DEFAULT_LENS` (the lens a lab has when its file
    gives none), so the cone asked for is the cameras' view; another lens the lab gives
    stays, and the cone applies on top of it.  ``--fov H,V`` (``lens``): the lab with
    ``camera.fov`` [H, V], as if its file said ``camera: {fov: [H, V]}``."""
    if lens is not None:
        lab = replace(lab, camera=replace(lab.camera, fov_deg=(float(lens[0]), float(lens[1]))))
    if fov is None or lab.camera.fov_deg is None or tuple(lab.camera.fov_deg) != schema.DEFAULT_LENS:
        return lab
    return replace(lab, camera=replace(lab.camera, fov_deg=None))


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
    return [
        p if isinstance(p, Trial) else load_trial(p, lab, frames=select.frames, include=select.include, exclude=select.exclude)
        for p in paths
    ]


def trial_words(paths: Sequence) -> list[str]:
    return [p.source or p.name if isinstance(p, Trial) else os.fspath(p) for p in paths]


@dataclass(frozen=True)
class Inputs:
    """A command's lab, trials and notes about them (the default lab), and the map
    read with ``--map`` (None: none given, or not yet made)."""

    lab: Lab
    trials: tuple[Trial, ...]
    notes: tuple[str, ...]
    omap: OcclusionMap | None = None


def lab_notes(lab_arg, lab: Lab, trials: Sequence[Trial] = (), *, folder: bool = True) -> tuple[str, ...]:
    """The note that says the lab was made up around ``trials`` (none when ``lab_arg`` gave one)."""
    return (default_lab_note(lab, trials, folder=folder),) if lab_arg is None else ()


def load_inputs(
    trials: Sequence,
    lab_arg,
    select: TrialSelection,
    mapping: MapOptions | None = None,
    *,
    map_file=None,
    folder: bool = True,
    fov: float | None = None,
    lens: tuple[float, float] | None = None,
) -> Inputs:
    """The inputs of a command, read once: the lab given (``--volume`` applied), the map
    made earlier with it (``map_file``, checked against it), the trials and, when no lab
    was given, the default lab around them with the note that says so (``folder``: the
    command writes ``lab-default.yaml``, the note points at it).  ``fov`` (``--fov DEG``)
    replaces the default lens, ``lens`` (``--fov H,V``) the lab's (:func:`with_fov`)."""
    mapping = mapping or MapOptions()
    lab = given_lab(lab_arg, mapping)
    omap = read_map(map_file, lab, mapping.layers) if map_file is not None else None
    loaded = tuple(read_trials(trials, lab, select))
    if lab is None:
        lab = with_volume(lab_for(loaded), mapping, None)
    elif loaded:
        check_up(loaded, lab)
    lab = with_fov(lab, fov, lens)
    return Inputs(lab=lab, trials=loaded, notes=lab_notes(lab_arg, lab, loaded, folder=folder), omap=omap)


def read_layout_input(
    layout_arg, lab: Lab | None, *, kept: bool = False, outside: str = "warn", axes_from: Lab | None = None
) -> LayoutInput:
    """A layout given to a command (a Layout, a layout or lab YAML file, or a calibration
    file recognised by its content) as a :class:`~camplace.io.calibration.LayoutInput`
    (the layout, its source, the calibration and its notes).  See
    :func:`camplace.io.calibration.read_layout`."""
    return read_layout(layout_arg, lab, kept=kept, outside=outside, axes_from=axes_from)


def read_map(map_arg, lab: Lab | None, layers=None) -> OcclusionMap:
    """A map made earlier (a file or an OcclusionMap), checked against ``lab``, counting
    ``layers`` (None: every layer it holds)."""
    if lab is None:
        raise ConfigError("--map: give the lab it was made with (--lab LAB.yaml); a map holds no mounting rules")
    if isinstance(map_arg, OcclusionMap):
        omap, source = map_arg, "the map"
    else:
        omap, source = load_map(map_arg), os.fspath(map_arg)
    return map_for(omap, lab, source=source, layers=layers)[1]


def check_unused_scheduler(mapping: MapOptions, lab: Lab | None) -> None:
    """``--scheduler`` given with ``--map``: there is nothing to map, but the address is
    checked as ``map`` checks it (one connection and Dask's handshake within
    ``--scheduler-timeout``), so a wrong one is refused, not silently ignored.  The lab's
    ``scheduler`` key is not: a lab file serves commands that map and commands that do not."""
    if isinstance(mapping.scheduler, str):
        check_scheduler_answers(mapping.scheduler, scheduler_timeout_for(mapping, lab))


def map_inputs(trials: Sequence, lab_arg, map_arg, select: TrialSelection, mapping: MapOptions, score, progress):
    """Lab, map and trials for ``solve`` and ``evaluate``: the map read with ``--map``
    (then the trials are read only when a field of view needs their samples), else
    computed from the trials.  The candidate spacing is checked against the lab before
    any mapping."""
    if map_arg is not None:
        lab = given_lab(lab_arg, mapping)
        omap = read_map(map_arg, lab, mapping.layers)
        check_unused_scheduler(mapping, lab)
        score.check_for(lab)
        fov, lens = getattr(score, "fov", None), getattr(score, "lens", None)
        needs = fov is not None or lens is not None or lab.camera.is_set
        inputs = load_inputs(trials if needs else (), lab, select, mapping, fov=fov, lens=lens)
        return replace(inputs, omap=omap), omap
    if not trials:
        raise ConfigError("no trials given; expected C3D files (or --map occlusion.npz)")
    inputs = load_inputs(trials, lab_arg, select, mapping, fov=getattr(score, "fov", None), lens=getattr(score, "lens", None))
    score.check_for(inputs.lab)
    return map_trials(inputs, select, mapping, progress)


def map_trials(inputs: Inputs, select: TrialSelection, mapping: MapOptions, progress, *, segments=None):
    """``(inputs, map)``: the map of the inputs' trials on their lab (with the body
    ``segments`` of each trial if given), and the inputs with it and its notes (the
    body templates; after a long mapping, the ``--frames ::N`` hint)."""
    cold = kernels_cold(mapping.layers)
    t0 = time.perf_counter()
    _, omap = map_for(
        list(inputs.trials),
        inputs.lab,
        weights=mapping.weights,
        normalise=mapping.normalise,
        layers=mapping.layers,
        segments=segments,
        progress=progress,
        jobs=mapping.jobs,
        scheduler=scheduler_for(mapping, inputs.lab),
        scheduler_timeout=scheduler_timeout_for(mapping, inputs.lab),
    )
    hint = frame_step_hint(inputs.trials, time.perf_counter() - t0, select.frames or inputs.lab.frames, cold=cold)
    return replace(inputs, notes=inputs.notes + omap.notes + ((hint,) if hint else ()), omap=omap), omap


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
    from camplace.optimise.fov import ViewCost  # scipy.sparse with the optimiser: not for map

    return ViewCost.of_lab(inputs.trials, inputs.lab, score.fov, mapping.weights, omap.normalised)
