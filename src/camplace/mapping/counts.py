"""One trial's counts on a lab's surfaces, layer by layer (merges, body, facing, obstacles), in chunks of frames."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from camplace.body import segments_for, summary
from camplace.errors import ConfigError
from camplace.mapping.chunks import CHUNK_CONES, frame_chunks, frames_of, trial_frames
from camplace.mapping.cones import cones_from_positions, count_pairs, overlap_warning
from camplace.mapping.facing import facing_chunks
from camplace.mapping.room import check_in_room, check_obstacles
from camplace.model import Lab, Segments, Trial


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
    from camplace.mapping.raster import count_cones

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
            # the shadow layers on their own cell, exact at its centres, then on the map's
            grids = lab.shadow_surfaces(surfaces)
            into = per_trial if grids is surfaces else [np.zeros(g.shape, dtype=np.int64) for g in grids]
            if kind == "body":
                count = body_chunks(trial, lab, segments, grids)
            elif kind == "facing":
                count = facing_chunks(trial, lab, segments, grids)
            else:
                count = obstacle_chunks(trial, lab, grids)
            for n_done in count(into):
                if advance is not None:
                    advance(n_done, f"{trial.name} ({kind})")
            if into is not per_trial:
                for fine, coarse in zip(per_trial, into):
                    fine += to_map_cells(coarse, lab.shadow_ratio(), fine.shape)
        counts[kind] = per_trial
    return TrialCounts(counts, n_cones)


def to_map_cells(coarse: np.ndarray, ratio: int, shape: tuple[int, int]) -> np.ndarray:
    """A shadow layer's counts on the map's cells: each map cell takes the count of the
    shadow cell it lies in (``ratio`` map cells along each side of a shadow cell, from the
    same origin), cropped to ``shape``."""
    return np.repeat(np.repeat(coarse, ratio, axis=0), ratio, axis=1)[: shape[0], : shape[1]]


def given_segments(trials: Sequence[Trial], segments) -> list[Segments] | None:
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


def plan_segments(trial: Trial, lab: Lab) -> Segments:
    """The trial's segments in its first frame: the template, the segments' names and
    what cannot be formed (which depend on the labels only)."""
    return segments_for(trial_frames(trial, 0, min(1, trial.n_frames)), lab.body)


def body_notes(trial_name: str, segs: Segments, template: str) -> list[str]:
    """What the user is told about a trial's body segments: the template chosen and the
    segments that could not be formed (:func:`camplace.body.summary`), or that no
    template fits its markers (the body layer is then empty); nothing for ``none``."""
    if template == "none":
        return []
    if not segs.n_segments and not segs.not_formed:
        return [
            f"{trial_name}: no body template fits its markers, so the body layer is empty; "
            "name the segments in the lab file's body.segments (docs/body.md)"
        ]
    return [summary(segs, trial_name)]


def body_chunks(trial: Trial, lab: Lab, segs: Segments | None, surfaces):
    """Count the body layer into ``out`` chunk by chunk, yielding the frames done; the
    segments are the given ``segs`` or, made chunk by chunk, those of ``lab.body``."""

    def run(out):
        plan = segs if segs is not None else plan_segments(trial, lab)
        if not plan.n_segments:
            yield trial.n_frames
            return
        from camplace.mapping.raster import count_segment_shadows

        step = max(1, CHUNK_CONES // max(1, trial.n_markers * plan.n_segments))
        for start, stop in frame_chunks(trial.n_frames, step):
            if segs is not None:
                chunk = frames_of(segs, start, stop)
            else:
                chunk = segments_for(trial_frames(trial, start, stop), lab.body)
            count_segment_shadows(trial.positions[start:stop], trial.radius, chunk, surfaces, out=out)
            yield stop - start

    return run


def obstacle_chunks(trial: Trial, lab: Lab, surfaces):
    """Count the obstacles layer into ``out`` chunk by chunk, yielding the frames done."""

    def run(out):
        if not lab.obstacles:
            yield trial.n_frames
            return
        from camplace.mapping.raster import count_obstacle_shadows

        check_obstacles(trial, lab.obstacles)
        step = max(1, CHUNK_CONES // max(1, trial.n_markers * len(lab.obstacles)))
        for start in range(0, trial.n_frames, step):
            stop = min(trial.n_frames, start + step)
            count_obstacle_shadows(trial.positions[start:stop], trial.radius, lab.obstacles, surfaces, out=out)
            yield stop - start

    return run
