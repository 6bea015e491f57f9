"""The few functions the command line and notebooks call.

Data flows one way: trials -> cones -> surface grids -> map (-> optimiser -> report).
"""

from __future__ import annotations

import math
import warnings
from fnmatch import fnmatchcase
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from camplace import schema
from camplace.cones import cones_from_positions, count_pairs, overlap_warning
from camplace.errors import CamplaceWarning, ConfigError
from camplace.model import AXES, LAYERS, Box, Lab, Mounting, Obstacle, OcclusionMap, Segments, SurfaceMap, Trial, check_layers, horizontal_axes

#: progress(done, total, what): called as long work advances (frames done of total).
Progress = Callable[[int, int, str], None]

#: cones rasterised per kernel call: bounds the memory of one chunk (~60 bytes a cone)
CHUNK_CONES = 1_000_000

# The default lab: a room around the recorded movement.
DEFAULT_WALL_MARGIN = 3.0  # [m] from the movement to each wall
DEFAULT_ROOM_HEIGHT = 3.0  # [m] floor to ceiling, at least
DEFAULT_VOLUME_MARGIN = 0.3  # [m] around the movement for the capture volume
DEFAULT_MOUNT_HEIGHT = 1.5  # [m] lowest camera mount of the default lab
DEFAULT_MAX_SPAN = 100.0  # [m] a movement wider than this is a unit slip or damaged data


def load_trials(paths: Sequence, lab: Lab | None = None, *, frames=None, include=(), exclude=()) -> list[Trial]:
    """Read C3D files into trials (see :func:`camplace.io.c3d.load_trial`)."""
    from camplace.io.c3d import load_trial

    return [load_trial(p, lab, frames=frames, include=include, exclude=exclude) for p in paths]


def _bounds(trials: Sequence[Trial]) -> tuple[np.ndarray, np.ndarray]:
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for t in trials:
        for start, stop in frame_chunks(t.n_frames):
            p = t.positions[start:stop].reshape(-1, 3)
            p = p[np.all(np.isfinite(p), axis=1)]
            if len(p):
                lo = np.minimum(lo, p.min(axis=0))
                hi = np.maximum(hi, p.max(axis=0))
    if not np.all(np.isfinite(lo)):
        raise ConfigError("no marker samples in the trials: cannot derive a default lab; give one with --lab")
    span = hi - lo
    if np.any(span > DEFAULT_MAX_SPAN):
        a = int(np.argmax(span))
        names = ", ".join(t.source or t.name for t in trials[:3]) + (f" and {len(trials) - 3} more" if len(trials) > 3 else "")
        raise ConfigError(
            f"{names}: the markers span {span[a]:.4g} m along {AXES[a]} ({lo[a]:.4g} to {hi[a]:.4g} m), too far to put a "
            f"default lab around; expected a movement within {DEFAULT_MAX_SPAN:.0f} m: check the file's POINT:UNITS and "
            "damaged samples, or give the room with --lab"
        )
    return lo, hi


def default_lab(trials: Sequence[Trial], *, up: str = "z", cell: float = schema.default("grid.cell"), marker_radius: float = schema.default("markers.radius")) -> Lab:
    """A lab around the recorded movement, for when no lab file is given.

    The room reaches ``DEFAULT_WALL_MARGIN`` (3 m) beyond the movement horizontally; its
    floor is at 0 (or below the lowest sample, if lower) and it is at least 3 m high and
    0.5 m above the highest marker.  The capture volume is the movement's bounding box
    grown by 0.3 m horizontally, from the floor to 0.3 m above the highest marker.
    Cameras may be mounted on the four walls between ``DEFAULT_MOUNT_HEIGHT`` (1.5 m)
    and 0.2 m below the ceiling, the band most gait labs use.
    """
    lo, hi = _bounds(trials)
    k = AXES.index(up)
    h = list(horizontal_axes(up))
    room_lo, room_hi = lo.copy(), hi.copy()
    room_lo[h] = np.floor((lo[h] - DEFAULT_WALL_MARGIN) * 10) / 10
    room_hi[h] = np.ceil((hi[h] + DEFAULT_WALL_MARGIN) * 10) / 10
    floor = min(0.0, math.floor(lo[k] * 100) / 100)
    room_lo[k] = floor
    room_hi[k] = max(floor + DEFAULT_ROOM_HEIGHT, math.ceil((hi[k] + 0.5) * 10) / 10)
    vol_lo, vol_hi = lo.copy(), hi.copy()
    vol_lo[h] = np.round(lo[h] - DEFAULT_VOLUME_MARGIN, 2)
    vol_hi[h] = np.round(hi[h] + DEFAULT_VOLUME_MARGIN, 2)
    vol_lo[k] = floor
    vol_hi[k] = round(hi[k] + DEFAULT_VOLUME_MARGIN, 2)
    height = float(room_hi[k] - room_lo[k])
    return Lab(
        room=Box(room_lo, room_hi),
        volume=Box(vol_lo, vol_hi),
        mounting=Mounting(height=(DEFAULT_MOUNT_HEIGHT, round(height - 0.2, 2))),
        up=up,
        cell=cell,
        marker_radius=marker_radius,
        name="default lab (around the recorded movement)",
        is_default=True,
    )


def trial_weights(trials: Sequence[Trial], lab: Lab | None = None, weights=None) -> np.ndarray:
    """Weight of each trial in a composite map.

    ``weights`` is a sequence (one per trial), a mapping of trial-name globs to weights,
    or None for the lab's ``trials.weights`` (default 1 each).
    """
    if weights is None:
        weights = dict(lab.trial_weights) if lab is not None else {}
    if isinstance(weights, Mapping):
        out = []
        for t in trials:
            w = next((float(v) for pat, v in weights.items() if fnmatchcase(t.name, pat)), 1.0)
            out.append(w)
        w = np.array(out, dtype=float)
    else:
        w = np.asarray(list(weights), dtype=float)
        if w.shape != (len(trials),):
            raise ConfigError(f"trial weights: got {w.size} weights for {len(trials)} trials; expected one per trial")
    bad = ~np.isfinite(w) | (w < 0)
    if bad.any():
        raise ConfigError(f"trial weights: {float(w[bad][0])!r} is not allowed; expected a finite number >= 0")
    return w


def check_in_room(trial: Trial, room: Box, up: str = "z") -> None:
    """Warn when samples of ``trial`` lie outside ``room``, saying how many, how far and
    where (real files often put toe markers a few cm below the floor).  Reads the trial
    in chunks of :data:`CHUNK_FRAMES` frames."""
    k = AXES.index(up)
    n = n_valid = 0
    over_count = np.zeros((3, 2), dtype=np.int64)  # samples beyond each side (axis, min/max)
    over_max = np.zeros((3, 2))  # and how far [m]
    for start, stop in frame_chunks(trial.n_frames):
        p = trial.positions[start:stop].reshape(-1, 3)
        p = p[np.all(np.isfinite(p), axis=1)]
        if not len(p):
            continue
        n_valid += len(p)
        below = np.maximum(room.lo - p, 0.0)
        above = np.maximum(p - room.hi, 0.0)
        n += int(np.count_nonzero(np.max(np.maximum(below, above), axis=1) > 0))
        for side, over in enumerate((below, above)):
            over_count[:, side] += np.count_nonzero(over > 0, axis=0)
            over_max[:, side] = np.maximum(over_max[:, side], over.max(axis=0))
        del p, below, above, over  # before the next chunk's are made: one chunk's worth at a time
    if not n:
        return
    # the side most samples leave by
    sides = {}
    for a in range(3):
        for side, end in enumerate(("min", "max")):
            if a == k:
                name = "below the floor" if end == "min" else "above the ceiling"
            else:
                name = f"beyond {AXES[a]}_{end}"
            sides[name] = (int(over_count[a, side]), float(over_max[a, side]))
    where = ", ".join(f"{c} {name} (up to {d:.3f} m)" for name, (c, d) in sorted(sides.items(), key=lambda kv: -kv[1][0]) if c)
    warnings.warn(
        f"{trial.name}: {n} of {n_valid} samples ({100.0 * n / n_valid:.2g}%) lie outside the room: {where}; "
        "their cones are still counted",
        CamplaceWarning,
        stacklevel=3,
    )


#: Markers named in an inside-obstacle warning; the rest are counted.
MAX_MARKERS_NAMED = 6


def check_obstacles(trial: Trial, obstacles: Sequence[Obstacle]) -> dict[str, dict[str, int]]:
    """Warn, once per obstacle, about samples of ``trial`` that lie inside it.

    A marker cannot be inside a solid obstacle: the obstacle is probably placed wrong
    (or given in other coordinates).  Those samples are left out of that obstacle's
    shadow (:class:`~camplace.model.Obstacle`); the warning says how many of which
    markers, so the obstacle can be fixed.

    Parameters
    ----------
    trial : Trial
    obstacles : sequence of Obstacle

    Returns
    -------
    dict
        Obstacle name -> {marker label: samples inside}, for the obstacles that hold any
        (labels in the order of the trial's markers).
    """
    out: dict[str, dict[str, int]] = {}
    n_samples = int(np.count_nonzero(np.all(np.isfinite(trial.positions), axis=2)))
    for ob in obstacles:
        inside = np.zeros(trial.n_markers, dtype=np.int64)  # NaN samples are never inside
        for start, stop in frame_chunks(trial.n_frames):
            inside += ob.contains(trial.positions[start:stop]).sum(axis=0)
        if not inside.any():
            continue
        counts = {trial.labels[m]: int(inside[m]) for m in np.flatnonzero(inside)}
        out[ob.name] = counts
        total = sum(counts.values())
        ranked = sorted(counts.items(), key=lambda kv: -kv[1])
        named = ", ".join(f"{label} ({n})" for label, n in ranked[:MAX_MARKERS_NAMED])
        more = len(ranked) - MAX_MARKERS_NAMED
        if more > 0:
            named += f" and {more} more marker{'s' * (more > 1)}"
        warnings.warn(
            f"{trial.name}: {total} of {n_samples} samples lie inside obstacle {ob.name!r}: {named}; they are "
            "left out of its shadow: check the obstacle's extent in the lab file",
            CamplaceWarning,
            stacklevel=2,
        )
    return out


def centroid_path(trial: Trial, max_points: int = 200) -> np.ndarray:
    """Centroid of the visible markers over time, subsampled [m] (n, 3)."""
    c = np.empty((trial.n_frames, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with no marker give NaN
        for start, stop in frame_chunks(trial.n_frames):
            c[start:stop] = np.nanmean(trial.positions[start:stop], axis=1)
    c = c[np.all(np.isfinite(c), axis=1)]
    step = max(1, math.ceil(len(c) / max_points))
    return c[::step]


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
) -> OcclusionMap:
    """The ray projection method: occlusion maps of the lab's surfaces from trials,
    one layer per kind of occluder.

    Parameters
    ----------
    trials : Trial or sequence of Trial
        Recordings to combine (a composite map, as in the paper's Discussion).
    lab : Lab, optional
        The lab; by default :func:`default_lab` around the movement.  Its ``body`` says
        which body segments each trial gets, its ``obstacles`` the static obstacles.
    weights : sequence of float or mapping of str to float, optional
        Weight of each trial (or of trial-name globs); default the lab's, else 1.
    normalise : bool, optional
        Divide each trial's counts by its frame count so a long trial does not dominate;
        default the lab's setting (off).
    layers : str or sequence of str, optional
        The layers to count, some of :data:`camplace.model.LAYERS` (``merges``,
        ``body``, ``obstacles``; a comma-separated string works too); default all
        three.  ``"merges"`` alone is the paper's map.
    segments : Segments or sequence of Segments, optional
        Body segments of each trial, instead of those of ``lab.body``
        (:func:`camplace.body.segments_for`).
    progress : callable(done, total, what), optional
        Called as frames are processed (each layer's frames count once).
    jobs : int or None
        Trials mapped at once, each in its own process (:mod:`camplace.parallel`);
        None = every core when the trials are big enough to gain from it
        (:data:`camplace.parallel.MIN_CONES_PER_PROCESS`), else 1; 1 (default) maps
        them one after the other here.
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler's address (``tcp://host:8786``) or client: the trials are
        mapped on that cluster instead (needs ``pip install "camplace[dask]"``).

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
    from camplace.parallel import map_trials

    if isinstance(trials, Trial):
        trials = [trials]
    trials = list(trials)
    if not trials:
        raise ConfigError("no trials given; expected at least one C3D file")
    layers = LAYERS if layers is None else check_layers(layers, "layers")
    lab = lab if lab is not None else default_lab(trials)
    normalise = lab.normalise if normalise is None else bool(normalise)
    w = trial_weights(trials, lab, weights)
    given = _given_segments(trials, segments) if "body" in layers else None
    surfaces = lab.surfaces()

    counts = {k: [np.zeros(s.shape, dtype=np.int64) for s in surfaces] for k in layers}
    occlusion = {k: [np.zeros(s.shape, dtype=np.float64) for s in surfaces] for k in layers}
    notes: list[str] = []
    body: list[str] = []
    for i, trial in enumerate(trials):
        if "body" not in layers:
            body.append("")
            continue
        # the template and what it cannot form depend on the labels only: one frame tells
        plan = given[i] if given is not None else _plan_segments(trial, lab)
        notes.extend(body_notes(trial.name, plan, lab.body.template if given is None else "given"))
        body.append(plan.template if plan.n_segments else "")
    n_cones = 0
    for trial, weight, result in zip(trials, w, map_trials(trials, lab, layers, given, jobs=jobs, scheduler=scheduler, progress=progress)):
        scale = weight / trial.n_frames if (normalise and trial.n_frames) else weight
        n_cones += result.n_cones
        for kind in layers:
            for acc, occ, c in zip(counts[kind], occlusion[kind], result.counts[kind]):
                acc += c
                occ += scale * c
    path = np.concatenate([np.vstack([centroid_path(t), np.full((1, 3), np.nan)]) for t in trials])[:-1]
    radii = np.concatenate([t.radius for t in trials])
    return OcclusionMap(
        surfaces={
            s.name: SurfaceMap.from_layers(s, {k: counts[k][i] for k in layers}, {k: occlusion[k][i] for k in layers})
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


#: Frames a trial is cut into for the checks and sums over its samples (7 MB of
#: positions at 60 markers): bounds their memory whatever the trial's length.
CHUNK_FRAMES = 5_000


def frame_chunks(n_frames: int, step: int | None = None):
    """(start, stop) of consecutive chunks of at most ``step`` frames (default
    :data:`CHUNK_FRAMES`)."""
    step = max(1, int(CHUNK_FRAMES if step is None else step))
    return ((a, min(n_frames, a + step)) for a in range(0, n_frames, step))


def trial_frames(trial: Trial, start: int, stop: int) -> Trial:
    """Frames ``start:stop`` of ``trial`` (labels, radii and name unchanged)."""
    from dataclasses import replace

    mask = trial.camera_mask[start:stop] if trial.camera_mask is not None else None
    return replace(trial, positions=trial.positions[start:stop], frames=trial.frames[start:stop], camera_mask=mask)


@dataclass(frozen=True)
class TrialCounts:
    """What one trial adds to a map: ``counts[layer][k]`` the events on surface k
    (int64, in the order of ``lab.surfaces()``), and the cones it made."""

    counts: dict
    n_cones: int


def trial_counts(
    trial: Trial,
    lab: Lab,
    layers: Sequence[str],
    segments: Segments | None = None,
    advance: Callable[[int, str], None] | None = None,
) -> TrialCounts:
    """Count one trial's events on ``lab``'s surfaces, layer by layer, in frame chunks.

    The memory it takes beyond the trial itself is bounded by :data:`CHUNK_CONES` and
    :data:`CHUNK_FRAMES`, not by the trial's length.  ``segments``: the trial's body
    segments if given (else from ``lab.body``, chunk by chunk); ``advance(frames,
    what)`` is called as frames are done (each layer's frames count once).  Warns as
    :func:`occlusion_map` does (samples outside the room, overlapping markers, samples
    inside obstacles).
    """
    from camplace.raster import count_cones

    surfaces = lab.surfaces()
    check_in_room(trial, lab.room, lab.up)
    counts = {}
    n_cones = 0
    for kind in layers:
        per_trial = [np.zeros(s.shape, dtype=np.int64) for s in surfaces]
        if kind == "merges":
            pairs_per_frame = max(1, trial.n_markers * (trial.n_markers - 1))
            step = max(1, CHUNK_CONES // pairs_per_frame)
            n_overlap = 0
            for start, stop in frame_chunks(trial.n_frames, step):
                cones, skipped = cones_from_positions(trial.positions[start:stop], trial.radius)
                n_overlap += skipped
                n_cones += len(cones)
                count_cones(cones, surfaces, out=per_trial)
                del cones
                if advance is not None:
                    advance(stop - start, trial.name)
            if n_overlap:
                overlap_warning(trial.name, n_overlap, count_pairs(trial))
        else:
            count = _body_chunks(trial, lab, segments, surfaces) if kind == "body" else _obstacle_chunks(trial, lab, surfaces)
            for n_done in count(per_trial):
                if advance is not None:
                    advance(n_done, f"{trial.name} ({kind})")
        counts[kind] = per_trial
    return TrialCounts(counts, n_cones)


def _given_segments(trials: Sequence[Trial], segments) -> list[Segments] | None:
    """The body segments given for each trial, checked against them (None: none given)."""
    if segments is None:
        return None
    segs = [segments] if isinstance(segments, Segments) else list(segments)
    if len(segs) != len(trials):
        raise ConfigError(f"segments: got {len(segs)} for {len(trials)} trials; expected one Segments per trial")
    for t, sg in zip(trials, segs):
        if sg.n_frames != t.n_frames or sg.defines.shape[1] != t.n_markers:
            raise ConfigError(
                f"segments of {t.name}: {sg.n_frames} frames x {sg.defines.shape[1]} markers; "
                f"expected the trial's {t.n_frames} x {t.n_markers}"
            )
    return segs


def _plan_segments(trial: Trial, lab: Lab) -> Segments:
    """The trial's segments in its first frame: the template, the segments' names and
    what cannot be formed (which depend on the labels only)."""
    from camplace.body import segments_for

    return segments_for(trial_frames(trial, 0, min(1, trial.n_frames)), lab.body)


def body_notes(trial_name: str, segs: Segments, template: str) -> list[str]:
    """What the user is told about a trial's body segments: the template chosen and the
    segments that could not be formed (:func:`camplace.body.summary`), or that no
    template fits its markers (the body layer is then empty); nothing for ``none``."""
    from camplace.body import summary

    if template == "none":
        return []
    if not segs.n_segments and not segs.not_formed:
        return [
            f"{trial_name}: no body template fits its markers, so the body layer is empty; "
            "name the segments in the lab file's body.segments (docs/body.md)"
        ]
    return [summary(segs, trial_name)]


def frames_of(segs: Segments, start: int, stop: int) -> Segments:
    """The segments of frames ``start:stop``."""
    from dataclasses import replace

    return replace(segs, start=segs.start[start:stop], end=segs.end[start:stop])


def _body_chunks(trial: Trial, lab: Lab, segs: Segments | None, surfaces):
    """Count the body layer into ``out`` chunk by chunk, yielding the frames done; the
    segments are the given ``segs`` or, made chunk by chunk, those of ``lab.body``."""

    def run(out):
        plan = segs if segs is not None else _plan_segments(trial, lab)
        if not plan.n_segments:
            yield trial.n_frames
            return
        from camplace.raster import count_segment_shadows

        step = max(1, CHUNK_CONES // max(1, trial.n_markers * plan.n_segments))
        for start, stop in frame_chunks(trial.n_frames, step):
            if segs is not None:
                chunk = frames_of(segs, start, stop)
            else:
                from camplace.body import segments_for

                chunk = segments_for(trial_frames(trial, start, stop), lab.body)
            count_segment_shadows(trial.positions[start:stop], trial.radius, chunk, surfaces, out=out)
            yield stop - start

    return run


def _obstacle_chunks(trial: Trial, lab: Lab, surfaces):
    """Count the obstacles layer into ``out`` chunk by chunk, yielding the frames done."""

    def run(out):
        if not lab.obstacles:
            yield trial.n_frames
            return
        from camplace.raster import count_obstacle_shadows

        check_obstacles(trial, lab.obstacles)
        step = max(1, CHUNK_CONES // max(1, trial.n_markers * len(lab.obstacles)))
        for start in range(0, trial.n_frames, step):
            stop = min(trial.n_frames, start + step)
            count_obstacle_shadows(trial.positions[start:stop], trial.radius, lab.obstacles, surfaces, out=out)
            yield stop - start

    return run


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
        f"mapping {n_frames:,} frames took {_clock(elapsed)}; --frames ::{step} would map every {_ordinal(step)} frame "
        f"({rate / step:g} Hz for the {rate:g} Hz trials) in about {_clock(after)}, saving about {_clock(elapsed - after)}"
    )


def _ordinal(n: int) -> str:
    """``2nd``, ``3rd``, ``4th``, ``11th``, ``21st``."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def kernels_cold(layers=None) -> bool:
    """True when the kernels that mapping ``layers`` runs will be compiled on their first
    call (a fresh install).  ``layers``: the layers asked for, None = every layer; the
    shadow kernel counts only for the body and obstacle layers (``--layers merges``
    never compiles it, so its empty cache must not hide the ``--frames`` note)."""
    from camplace._jit import is_cold

    if is_cold("camplace.raster._kernel"):
        return True
    shadows = layers is None or bool({"body", "obstacles"} & set(_layer_names(layers)))
    return shadows and is_cold("camplace.raster._shadow_kernel")


def _layer_names(layers) -> tuple[str, ...]:
    """``"merges,body"`` or a sequence of names -> the names."""
    if isinstance(layers, str):
        return tuple(x.strip() for x in layers.split(",") if x.strip())
    return tuple(layers)


def _clock(seconds: float) -> str:
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s} s"
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d} h" if h else f"{rest // 60}:{rest % 60:02d} min"


def solve(
    map_or_trials,
    lab: Lab | None = None,
    cameras: int = 3,
    *,
    weights=None,
    normalise: bool | None = None,
    layers=None,
    progress: Progress | None = None,
    objective: str | None = None,
    **options,
):
    """Recommend a layout of ``cameras`` cameras from an occlusion map or from trials.

    Parameters
    ----------
    map_or_trials : OcclusionMap, Trial or sequence of Trial
        A map from :func:`occlusion_map`, or trials to map first.
    lab : Lab, optional
        Mounting rules, existing cameras, separation; default :func:`default_lab`.
    cameras : int
        Total number of cameras (kept ones included).
    weights, normalise, layers, progress
        As for :func:`occlusion_map` when trials are given (``layers`` also picks the
        layers a given map counts).
    objective : {'summed-occlusion', 'coverage'}, optional
        What is optimised (default ``lab.objective``): the paper's summed occlusion, or
        the fewest marker-frames seen by fewer than ``min_cameras`` cameras
        (:func:`camplace.optimise.coverage.solve_coverage`; needs trials, not a map).
    **options
        Passed to :func:`camplace.optimise.solve_layout`: ``keep``,
        ``min_separation_deg``, ``separation``, ``spacing``, ``statistic``, ``solver``,
        ``time_limit``, ``alternatives``; with the coverage objective to
        :func:`~camplace.optimise.coverage.solve_coverage` (``min_cameras``, ``fov_deg``,
        ``stride``, ``margin``, ``expected``, ``perturb``, ``robust``: the worst single
        camera failure first, :mod:`camplace.optimise.failure`, ...).

    Returns
    -------
    Layout
    """
    from camplace.optimise import solve_layout

    lab, omap = map_for(map_or_trials, lab, weights=weights, normalise=normalise, layers=layers, progress=progress)
    if objective is None:
        objective = lab.objective
    if objective == "coverage":
        from camplace.optimise.coverage import solve_coverage

        if isinstance(map_or_trials, OcclusionMap):
            raise ConfigError("objective coverage: needs the trials (a map holds no marker positions); pass trials, not a map")
        trials = [map_or_trials] if isinstance(map_or_trials, Trial) else list(map_or_trials)
        options.setdefault("min_cameras", lab.min_cameras)
        return solve_coverage(omap, lab, trials, cameras, weights=weights, **options)
    if options.pop("robust", False):  # the failure of one camera is a coverage figure
        raise ConfigError("robust: needs the coverage objective, not summed-occlusion; expected objective='coverage'")
    if objective != "summed-occlusion":
        raise ConfigError(f"objective: {objective!r} is not allowed; expected one of {', '.join(schema.choices('separation.objective'))}")
    return solve_layout(omap, lab, cameras, **options)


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
) -> tuple[Lab, OcclusionMap]:
    """The lab and the map a layout is solved or scored on.

    A map made earlier is checked against ``lab`` (which it needs: a map holds no
    mounting rules) and made to count ``layers`` (None: every layer it holds); trials
    are mapped, on ``lab`` or on :func:`default_lab` around them, counting ``layers``
    (None: all three), with the body ``segments`` of each trial if given.  ``source``
    names the map in errors; ``jobs`` and ``scheduler`` say where the trials are mapped
    (:func:`occlusion_map`).
    """
    if isinstance(map_or_trials, OcclusionMap):
        if lab is None:
            raise ConfigError("solve: a lab is needed with a precomputed map (the map does not hold mounting rules)")
        check_map_matches(map_or_trials, lab, source)
        return lab, map_or_trials.with_layers(layers, "--layers" if source == "the map" else f"--layers ({source})")
    trials = [map_or_trials] if isinstance(map_or_trials, Trial) else list(map_or_trials)
    lab = lab if lab is not None else default_lab(trials)
    return lab, occlusion_map(
        trials, lab, weights=weights, normalise=normalise, layers=layers, segments=segments, progress=progress, jobs=jobs,
        scheduler=scheduler,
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
