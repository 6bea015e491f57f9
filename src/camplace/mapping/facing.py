"""The facing layer: where a camera is behind the skin a marker sits on.

Per frame and marker with an outward normal n (:mod:`camplace.body.facing`), the cameras
that do not image it fill the closed cone with its apex at the marker's centre, its axis
``-n`` and half-angle 90 - delta (``body.facing_deg``): its cosine is sin(delta), 0 for
the half-space behind the tangent plane.  That is one cone per (frame, marker), counted
by the same exact scanline kernel as the merges' cones
(:func:`camplace.mapping.raster.count_cones`), so a cell's count is the number of marker
samples a camera at its centre would lose to the facing rule, the test
:func:`camplace.visibility.predict_states` flags as ``facing``.
"""

from __future__ import annotations

import numpy as np

from camplace.body import hosted_body, segments_for
from camplace.body.facing import facing_cos
from camplace.mapping.chunks import frame_chunks, trial_frames
from camplace.model import Cones, Lab, Segments, Trial

__all__ = ["FACING_CHUNK_CONES", "facing_chunks", "facing_cones"]

#: Facing cones per kernel call: each covers about half the room, so fewer than the
#: merges' narrow cones keep the progress steady.
FACING_CHUNK_CONES = 50_000


def facing_cones(positions: np.ndarray, segments: Segments) -> Cones:
    """The facing cones of ``positions`` (F, M, 3) [m] with their ``segments`` (the same
    frames): frame-major, then marker; none when the rule is off or no marker has a
    normal.

    >>> import numpy as np
    >>> from camplace.model import Segments
    >>> seg = Segments(("shank",), [[[0, 0, 0]]], [[[0, 0, 1]]], [0.05], [[False]],
    ...                normals=[[[1.0, 0, 0]]], facing_deg=0.0)
    >>> c = facing_cones(np.array([[[0.05, 0, 0.5]]]), seg)
    >>> c.apex.tolist(), c.axis.tolist(), c.cos_half.tolist()
    ([[0.05, 0.0, 0.5]], [[-1.0, 0.0, 0.0]], [0.0])
    """
    pos = np.asarray(positions, dtype=np.float64)
    if not segments.facing:
        return Cones(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    normals = np.asarray(segments.normals)
    ok = np.all(np.isfinite(normals), axis=-1) & np.all(np.isfinite(pos), axis=-1)
    return Cones(apex=pos[ok], axis=-normals[ok], cos_half=np.full(int(ok.sum()), facing_cos(segments.facing_deg)))


def facing_chunks(trial: Trial, lab: Lab, segs: Segments | None, surfaces):
    """Count the facing layer into ``out`` chunk by chunk, yielding the frames done.

    The segments are the given ``segs`` or those of ``lab.body`` made chunk by chunk
    (memory bounded by the chunk, not the trial) with every marker's host chosen once over
    the whole trial (:func:`camplace.body.hosted_body`), so that it does not change from
    one chunk to the next."""

    def run(out):
        from camplace.mapping.raster import count_cones

        no_segments = lab.body.template == "none" and not lab.body.segments
        if (segs is not None and not segs.facing) or (segs is None and (lab.body.facing_deg < 0 or no_segments)):
            yield trial.n_frames  # the rule is off
            return
        body = hosted_body(trial, lab.body) if segs is None else None
        step = max(1, FACING_CHUNK_CONES // max(1, trial.n_markers))
        for start, stop in frame_chunks(trial.n_frames, step):
            chunk = segs.frames(slice(start, stop)) if segs is not None else segments_for(trial_frames(trial, start, stop), body)
            cones = facing_cones(trial.positions[start:stop], chunk)
            if len(cones.cos_half):
                count_cones(cones, surfaces, out=out)
            yield stop - start

    return run
