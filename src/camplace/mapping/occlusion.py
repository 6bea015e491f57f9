"""The ray projection method end to end: trials -> occlusion map of a lab's surfaces, one layer per occluder."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from fnmatch import fnmatchcase

import numpy as np

from camplace.config.units import clock_text
from camplace.errors import CamplaceWarning, ConfigError
from camplace.mapping.counts import body_notes, given_segments, plan_segments
from camplace.mapping.parallel import map_trials
from camplace.mapping.room import centroid_path, default_lab, default_up
from camplace.model import LAYERS, Lab, OcclusionMap, Segments, SurfaceMap, Trial, check_layers

#: progress(done, total, what): called as long work advances (frames done of total).
Progress = Callable[[int, int, str], None]


def trial_weights(trials: Sequence[Trial], lab: Lab | None = None, weights=None) -> np.ndarray:
    """Weight of each trial in a composite map.

    ``weights`` is a sequence (one per trial), a mapping of trial-name globs to weights,
    or None for the lab's ``trials.weights`` (default 1 each).  Globs match trial names
    whatever their case (``stairs*`` matches ``Stairs01``), the first that matches wins.
    A glob given here that matches none of the trials is a
    :class:`~camplace.errors.CamplaceWarning`, and so is a lab's set of globs none of
    which matches any trial (every trial then weighs 1).
    """
    from_lab = weights is None
    if from_lab:
        weights = dict(lab.trial_weights) if lab is not None else {}
    if isinstance(weights, Mapping):
        out = []
        used = set()
        for t in trials:
            name = t.name.casefold()
            pat = next((p for p in weights if fnmatchcase(name, str(p).casefold())), None)
            used.add(pat)
            out.append(1.0 if pat is None else float(weights[pat]))
        w = np.array(out, dtype=float)
        unused = [p for p in weights if p not in used]
        if unused and trials and (not from_lab or len(unused) == len(weights)):
            where = "trials.weights" + (f" of {lab.source}" if from_lab and lab is not None and lab.source else "")
            warnings.warn(
                f"{where if from_lab else '--trial-weights'}: {', '.join(repr(str(p)) for p in unused)} "
                f"match{'es' if len(unused) == 1 else ''} none of the trials "
                f"({', '.join(t.name for t in trials[:6])}{', ...' if len(trials) > 6 else ''}); "
                "the trials no glob matches weigh 1",
                CamplaceWarning,
                stacklevel=3,
            )
    else:
        w = np.asarray(list(weights), dtype=float)
        if w.shape != (len(trials),):
            raise ConfigError(f"trial weights: got {w.size} weights for {len(trials)} trials; expected one per trial")
    bad = ~np.isfinite(w) | (w < 0)
    if bad.any():
        raise ConfigError(f"trial weights: {float(w[bad][0])!r} is not allowed; expected a finite number >= 0")
    return w


def lab_for(trials: Sequence[Trial], lab: Lab | None = None) -> Lab:
    """``lab``, or when it is None the default lab around the movement of ``trials``
    (:func:`~camplace.mapping.room.default_lab`, its ``is_default`` set), upright along the
    markers' clear vertical axis, else z (:func:`~camplace.mapping.room.default_up`): the
    one place a missing lab is decided."""
    return lab if lab is not None else default_lab(trials, up=default_up(trials)[0])


def occlusion_map(
    trials: Sequence[Trial] | Trial,
    lab: Lab | None = None,
    *,
    weights=None,
    normalise: bool | None = None,
    layers=None,
    segments: Sequence[Segments] | Segments | None = None,
    progress: Progress | None = None,
    jobs: int | None = 1,
    scheduler=None,
    scheduler_timeout: float | None = None,
) -> OcclusionMap:
    """The ray projection method: occlusion maps of the lab's surfaces from trials,
    one layer per kind of occluder.

    Parameters
    ----------
    trials : Trial or sequence of Trial
        Recordings to combine (a composite map, as in the paper's Discussion).
    lab : Lab, optional
        The lab; by default the one around the movement (:func:`lab_for`).  Its ``body`` says
        which body segments each trial gets, its ``obstacles`` the static obstacles.
    weights : sequence of float or mapping of str to float, optional
        Weight of each trial (or of trial-name globs); default the lab's, else 1.
    normalise : bool, optional
        Divide each trial's counts by its frame count so a long trial does not dominate;
        default the lab's setting (off).
    layers : str or sequence of str, optional
        The layers to count, some of :data:`camplace.model.LAYERS` (``merges``,
        ``body``, ``facing``, ``obstacles``; a comma-separated string works too); default
        all four.  ``"merges"`` alone is the paper's map.
    segments : Segments or sequence of Segments, optional
        Body segments of each trial, instead of those of ``lab.body``
        (:func:`camplace.body.segments_for`).
    progress : callable(done, total, what), optional
        Called as frames are processed (each layer's frames count once).
    jobs : int or None
        Trials mapped at once, each in its own process (:mod:`camplace.mapping.parallel`);
        None = every core when the trials are big enough to gain from it
        (:data:`camplace.mapping.parallel.MIN_CONES_PER_PROCESS`), else 1; 1 (default) maps
        them one after the other here.
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler's address (``tcp://host:8786``) or client: the trials are
        mapped on that cluster instead (needs ``pip install "camplace[dask]"``).
    scheduler_timeout : float, optional
        Seconds that scheduler has to take the connection and answer [s]; default the
        lab's ``scheduler_timeout``.

    Returns
    -------
    OcclusionMap
        Each surface's ``layers`` hold the events of each counted kind summed over
        trials; ``counts`` their sum; ``occlusion`` the weighted composite (equal to
        ``counts`` with unit weights and no normalisation).  ``notes`` say which body
        template each trial got and which of its segments could not be formed.  The
        per-trial counts are added up in the order of the trials wherever they were
        made, so the map is the same, cell for cell, whatever ``jobs`` and
        ``scheduler`` are.
    """
    if isinstance(trials, Trial):
        trials = [trials]
    trials = list(trials)
    if not trials:
        raise ConfigError("no trials given; expected at least one C3D file")
    layers = LAYERS if layers is None else check_layers(layers, "layers")
    lab = lab_for(trials, lab)
    normalise = lab.normalise if normalise is None else bool(normalise)
    w = trial_weights(trials, lab, weights)
    given = given_segments(trials, segments) if {"body", "facing"} & set(layers) else None
    surfaces = lab.surfaces()

    # per layer and surface: the counts and the weighted composite, summed over the trials
    # in their order (the first trial's arrays are taken as they come: no zeros to add to)
    counts: dict[str, list] = {k: [None] * len(surfaces) for k in layers}
    occlusion: dict[str, list] = {k: [None] * len(surfaces) for k in layers}
    notes: list[str] = []
    body: list[str] = []
    for i, trial in enumerate(trials):
        if not {"body", "facing"} & set(layers):
            body.append("")
            continue
        # the template and what it cannot form depend on the labels only: one frame tells
        plan = given[i] if given is not None else plan_segments(trial, lab)
        notes.extend(body_notes(trial.name, plan, lab.body.template if given is None else "given"))
        body.append(plan.template if plan.n_segments else "")
    n_cones = 0
    for trial, weight, result in zip(
        trials,
        w,
        map_trials(
            trials,
            lab,
            layers,
            given,
            jobs=jobs,
            scheduler=scheduler,
            scheduler_timeout=lab.scheduler_timeout if scheduler_timeout is None else scheduler_timeout,
            progress=progress,
        ),
    ):
        # + 0.0: a weight of -0.0 adds +0.0, as a sum started from zeros did
        scale = (weight / trial.n_frames if (normalise and trial.n_frames) else weight) + 0.0
        n_cones += result.n_cones
        for kind in layers:
            acc, occ = counts[kind], occlusion[kind]
            for k, c in enumerate(result.counts[kind]):
                if acc[k] is None:  # the trial's own arrays, made for this map (read-only ones from Dask: a copy)
                    acc[k] = c if c.flags.writeable else c.copy()
                    occ[k] = c.astype(np.float64) if scale == 1.0 else scale * c
                else:
                    acc[k] += c
                    occ[k] += scale * c
    for kind in layers:  # no trial (cannot happen: at least one is given) leaves zeros
        for k, s in enumerate(surfaces):
            if counts[kind][k] is None:
                counts[kind][k] = np.zeros(s.shape, dtype=np.int64)
                occlusion[kind][k] = np.zeros(s.shape, dtype=np.float64)
    path = np.concatenate([np.vstack([centroid_path(t), np.full((1, 3), np.nan)]) for t in trials])[:-1]
    radii = np.concatenate([t.radius for t in trials])
    return OcclusionMap(
        surfaces={
            # the arrays were made here and are handed over: read-only views, no copies
            s.name: SurfaceMap.from_layers(s, {k: counts[k][i] for k in layers}, {k: occlusion[k][i] for k in layers}, copy=False)
            for i, s in enumerate(surfaces)
        },
        trials=tuple((t.name, t.source, t.n_frames, float(wt)) for t, wt in zip(trials, w)),
        marker_radius=float(np.median(radii)) if len(radii) else lab.marker_radius,
        n_cones=n_cones,
        normalised=normalise,
        up=lab.up,
        room=lab.room,
        volume=lab.volume,
        path=path,
        layers=layers,
        body=tuple(body),
        notes=tuple(notes),
    )


#: A mapping longer than this [s] ends with a note suggesting ``--frames ::N``.
LONG_MAP_SECONDS = 60.0


#: The lowest frame rate [Hz] ``--frames ::N`` is suggested down to: 50 Hz still samples
#: a walking stride about 50 times.
MIN_SUGGESTED_RATE = 50.0


def frame_step_hint(trials: Sequence[Trial], elapsed: float, frames=None, *, cold: bool = False) -> str | None:
    """The note that suggests ``--frames ::N`` after a long mapping, with what it would
    save, or None.

    The work is linear in the frames mapped, so every N-th frame takes about
    ``elapsed / N``.  N keeps every trial at :data:`MIN_SUGGESTED_RATE` or more; nothing
    is suggested below ``LONG_MAP_SECONDS``, when a step is already given, or when the
    slowest trial is below twice that rate.  ``cold``: the kernels were compiled during
    the mapping, whose time then is mostly the compile (a step would not save it), so
    nothing is suggested.
    """
    if cold or elapsed < LONG_MAP_SECONDS or not trials or (frames is not None and frames[2] not in (None, 1)):
        return None
    rate = min(t.rate for t in trials)
    step = int(rate // MIN_SUGGESTED_RATE)
    if step < 2:
        return None
    n_frames = sum(t.n_frames for t in trials)
    after = elapsed / step
    return (
        f"mapping {n_frames:,} frames took {clock_text(elapsed)}; --frames ::{step} would map every {ordinal(step)} frame "
        f"({rate / step:g} Hz for the {rate:g} Hz trials) in about {clock_text(after)}, saving about {clock_text(elapsed - after)}"
    )


def ordinal(n: int) -> str:
    """``2nd``, ``3rd``, ``4th``, ``11th``, ``21st``."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def kernels_cold(layers=None) -> bool:
    """True when the kernels that mapping ``layers`` runs will be compiled on their first
    call (a fresh install).  ``layers``: the layers asked for, None = every layer; the
    shadow kernel counts only for the body and obstacle layers (``--layers merges``
    never compiles it, so its empty cache must not hide the ``--frames`` note)."""
    from camplace._jit import is_cold

    if is_cold("camplace.mapping.raster._kernel") or is_cold("camplace.mapping.raster._cones"):
        return True
    shadows = layers is None or bool({"body", "obstacles"} & set(layer_names(layers)))
    return shadows and is_cold("camplace.mapping.raster._shadow_kernel")


def layer_names(layers) -> tuple[str, ...]:
    """``"merges,body"`` or a sequence of names -> the names."""
    if isinstance(layers, str):
        return tuple(x.strip() for x in layers.split(",") if x.strip())
    return tuple(layers)


def map_for(
    map_or_trials,
    lab: Lab | None = None,
    *,
    weights=None,
    normalise: bool | None = None,
    layers=None,
    segments=None,
    progress: Progress | None = None,
    source: str = "the map",
    jobs: int | None = 1,
    scheduler=None,
    scheduler_timeout: float | None = None,
) -> tuple[Lab, OcclusionMap]:
    """The lab and the map a layout is solved or scored on.

    A map made earlier is checked against ``lab`` (which it needs: a map holds no
    mounting rules) and made to count ``layers`` (None: every layer it holds); trials
    are mapped, on ``lab`` or on the default lab around them (:func:`lab_for`), counting ``layers``
    (None: all three), with the body ``segments`` of each trial if given.  ``source``
    names the map in errors; ``jobs``, ``scheduler`` and ``scheduler_timeout`` say where the trials are mapped
    (:func:`occlusion_map`).
    """
    if isinstance(map_or_trials, OcclusionMap):
        if lab is None:
            raise ConfigError("solve: a lab is needed with a precomputed map (the map does not hold mounting rules)")
        check_map_matches(map_or_trials, lab, source)
        return lab, map_or_trials.with_layers(layers, "--layers" if source == "the map" else f"--layers ({source})")
    trials = [map_or_trials] if isinstance(map_or_trials, Trial) else list(map_or_trials)
    lab = lab_for(trials, lab)
    return lab, occlusion_map(
        trials,
        lab,
        weights=weights,
        normalise=normalise,
        layers=layers,
        segments=segments,
        progress=progress,
        jobs=jobs,
        scheduler=scheduler,
        scheduler_timeout=scheduler_timeout,
    )


def check_map_matches(omap: OcclusionMap, lab: Lab, source: str = "the map") -> None:
    """Raise when ``omap`` was not made for ``lab``'s room (its cells would be misplaced)."""
    if omap.room is not None and not (np.allclose(omap.room.lo, lab.room.lo) and np.allclose(omap.room.hi, lab.room.hi)):
        raise ConfigError(
            f"{source}: its room {omap.room.lo.tolist()} .. {omap.room.hi.tolist()} differs from the lab's room "
            f"{lab.room.lo.tolist()} .. {lab.room.hi.tolist()}; expected a map made with the same lab"
        )
    if omap.up != lab.up:
        raise ConfigError(f"{source}: made with up axis {omap.up!r}, the lab says {lab.up!r}; expected the same")
