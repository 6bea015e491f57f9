"""The failure of one camera: what a layout loses when any one of its cameras stops.

A lab with many cameras keeps recording when one fails, is knocked or is recalibrated;
what matters then is how many marker-frames fall below ``N`` cameras (``min_cameras``,
default 2) without it.  For a layout S, with ``n_p`` the cameras of S seeing
marker-frame p (the exact visibility test's seen arrays, :mod:`camplace.visibility`):

    U      = sum_p w_p [n_p < N]                      (nothing failed)
    U_j    = sum_p w_p [n_p - s_pj < N]               (camera j failed)
           = U + sum_p w_p [n_p == N and s_pj]        (the loss of camera j)

so every camera's figure comes from the same seen arrays in one pass, without running
the visibility test again with each camera removed.  The **worst single failure** is
``max_j U_j`` (the camera whose loss is largest).

The robust solve that minimises the worst single failure is :mod:`.robust`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from camplace.body import segments_for
from camplace.errors import ConfigError
from camplace.model import CameraFailure, FailureFigures
from camplace.visibility import Visibility, visibility

#: Default number of cameras that must see a marker for it to count as reconstructed.
MIN_CAMERAS = 2


# ----------------------------------------------------------------------------- figures


def check_min_cameras(min_cameras) -> int:
    """``min_cameras`` as an int; ConfigError unless a whole number >= 1."""
    ok = isinstance(min_cameras, (int, np.integer)) and not isinstance(min_cameras, bool) and min_cameras >= 1
    if not ok:
        raise ConfigError(f"min_cameras: {min_cameras!r} is not allowed; expected a whole number >= 1")
    return int(min_cameras)


def failure_figures(
    seen: np.ndarray,
    valid: np.ndarray | None = None,
    min_cameras: int = MIN_CAMERAS,
    *,
    weight: np.ndarray | None = None,
    names: Sequence[str] | None = None,
) -> FailureFigures:
    """What the layout loses when any one camera fails, from its seen arrays.

    Parameters
    ----------
    seen : (K, ...) array_like of bool
        Per camera, which marker-frames it sees (``Visibility.seen``: (K, F, M)).
    valid : (...) array_like of bool, optional
        The marker-frames in the data (default every one).
    min_cameras : int
        Cameras a marker needs to be reconstructed (N).
    weight : (...) array_like of float, optional
        What each marker-frame stands for (default 1 each).
    names : sequence of str, optional
        Camera names (default ``cam1``, ``cam2``, ...).

    Returns
    -------
    FailureFigures
        ``min_cameras``; ``marker_frames`` (weighted); ``below`` the marker-frames below N
        with every camera working; ``cameras``: per camera its ``name``, ``below`` (below
        N without it) and ``loss`` (``below`` minus the layout's); ``worst`` the camera
        whose failure loses most (the first such in camera order; None when no camera's
        failure loses anything), ``worst_below`` and ``worst_loss`` its figures (the
        layout's own then).
        Counts are ints when no weights are given.

    Examples
    --------
    >>> seen = np.array([[1, 1, 0], [1, 0, 1], [1, 1, 1]], dtype=bool)  # 3 cameras, 3 marker-frames
    >>> f = failure_figures(seen)
    >>> f.below, [c.loss for c in f.cameras], f.worst, f.worst_loss
    (0, [1, 1, 2], 'cam3', 2)
    """
    n_cam_min = check_min_cameras(min_cameras)
    seen = np.asarray(seen, dtype=bool)
    if seen.ndim < 1:
        raise ValueError("seen must have a first axis over the cameras")
    k = seen.shape[0]
    shape = seen.shape[1:]
    v = np.ones(shape, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    if v.shape != shape:
        raise ValueError(f"valid must have the shape {shape} of one camera's seen array, got {v.shape}")
    integer = weight is None
    w = np.ones(shape) if weight is None else np.broadcast_to(np.asarray(weight, dtype=float), shape)
    names = [f"cam{i + 1}" for i in range(k)] if names is None else [str(x) for x in names]
    if len(names) != k:
        raise ValueError(f"{len(names)} names given for {k} cameras")
    n = (seen & v).sum(axis=0)
    wv = np.where(v, w, 0.0)
    below = float(wv[n < n_cam_min].sum())
    # a camera's failure breaks exactly the marker-frames at N that it sees
    at = np.where(n == n_cam_min, wv, 0.0)
    loss = np.array([float(at[seen[j]].sum()) for j in range(k)])

    def num(x):
        return int(round(x)) if integer else float(x)

    cams = tuple(CameraFailure(nm, num(below + lj), num(lj)) for nm, lj in zip(names, loss))
    j = int(np.argmax(loss)) if k else -1
    return FailureFigures(
        min_cameras=n_cam_min,
        marker_frames=num(float(wv.sum())),
        below=num(below),
        cameras=cams,
        worst=names[j] if k and loss[j] > 0 else None,
        worst_below=num(below + (loss[j] if k else 0.0)),
        worst_loss=num(loss[j] if k else 0.0),
    )


def single_failures(visibility, min_cameras: int = MIN_CAMERAS, *, by_trial: bool = False) -> FailureFigures:
    """The failure of one camera for a predicted :class:`~camplace.visibility.Visibility`
    (:func:`failure_figures` on its seen arrays); with ``by_trial``, also
    ``trials``: the same figures per trial (name -> FailureFigures).

    >>> import camplace  # doctest: +SKIP
    >>> vis = camplace.predict_visibility(layout, trials, lab=lab)  # doctest: +SKIP
    >>> single_failures(vis).worst  # doctest: +SKIP
    'cam4'
    """
    seen, valid = visibility.seen, visibility.valid
    out = failure_figures(seen, valid, min_cameras, names=visibility.cameras)
    if by_trial:
        out = replace(
            out,
            trials={
                name: failure_figures(
                    seen[:, visibility.segment == t], valid[visibility.segment == t], min_cameras, names=visibility.cameras
                )
                for t, name in enumerate(visibility.trials)
            },
        )
    return out


def layout_visibility(layout, trials: Sequence, lab, *, fov_deg=None, segments=None) -> Visibility:
    """The exact visibility test of ``layout`` over every frame of ``trials``, once, with
    the lab's body segments and obstacles: what :func:`layout_failures` and the
    predicted trajectory jumps (:func:`camplace.visibility.jumps.layout_jumps`) share."""
    if segments is None:
        segments = [segments_for(t, lab.body) for t in trials]
    target = layout.target if layout.target is not None else lab.aim_point()
    return visibility(layout, list(trials), lab=lab, target=target, fov_deg=fov_deg, segments=segments, obstacles=lab.obstacles, warn=False)


def layout_failures(layout, trials: Sequence, lab, *, fov_deg=None, min_cameras: int = MIN_CAMERAS, segments=None) -> FailureFigures:
    """:func:`single_failures` of ``layout`` over every frame of ``trials`` (the exact
    visibility test, once, with the lab's body segments and obstacles:
    :func:`layout_visibility`)."""
    return single_failures(layout_visibility(layout, trials, lab, fov_deg=fov_deg, segments=segments), min_cameras)
