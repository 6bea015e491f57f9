"""Drop-out in millimetres: the trajectory jump each camera drop-in and drop-out causes.

The ray-error model
-------------------
Camera i's ray to a marker at X (distance ``d_i``, unit direction ``u_i`` from the
camera to the marker) misses X by a small angle: a 2-D error perpendicular to ``u_i``
whose two components are independent with standard deviation ``sigma_i`` [rad] each.
At the marker it is an offset ``delta_i`` perpendicular to the ray with covariance
``(sigma_i d_i)^2 P_i``, ``P_i = I - u_i u_i^T``.

``sigma_i`` comes from the camera's own ``ray_error_deg`` (a Vicon calibration's
``IMAGE_ERROR`` over its focal length) or from the lab's ``camera.ray_error_px`` with
``camera.resolution_px`` pixels across the camera's horizontal field of view.  Both are
the RMS of the 2-D error (both image axes together), as calibrations report it, so each
axis has ``1 / sqrt(2)`` of it.

The least-squares point of a set S of rays (the point minimising the summed squared
perpendicular distances to the rays, each weighted by ``w_i = 1 / (sigma_i d_i)^2``)
is, to first order in the errors, ``X + y_S`` with

    A_S y_S = sum_{i in S} w_i P_i delta_i,      A_S = sum_{i in S} w_i P_i,

so its error has covariance ``Sigma_S = A_S^-1`` (``cov(P_i delta_i) = P_i / w_i``).
With fewer than two cameras, or with rays all parallel, ``A_S`` is singular: the marker
is not reconstructed and no jump is defined (such changes are counted apart, as
``unreconstructed``).

The jump at a change of the camera set
--------------------------------------
When the set seeing a marker changes from B (the previous frame) to A, the
reconstruction jumps by ``y_A - y_B`` (the marker's own motion aside).  With
independent errors per camera, ``cov(y_A, y_B) = Sigma_A A_{A&B} Sigma_B``, so

    E|y_A - y_B|^2 = tr Sigma_A + tr Sigma_B - 2 tr(Sigma_A A_{A&B} Sigma_B).

For nested sets (one camera joins or leaves, B inside A) ``A_{A&B} = A_B`` and this is
``tr(Sigma_B - Sigma_A)``: the difference of the finer and the coarser estimate is
independent of the finer one.  The **predicted RMS jump** is the square root, in
millimetres.  The geometry is the current frame's (a frame is 5-10 ms: the rays turn by
a fraction of a degree between the two).  docs/method.md derives it; the simulation twin
(tests/twins/jumps.py) reconstructs noisy rays and does not use the formula.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from camplace.config import schema
from camplace.errors import ConfigError
from camplace.model import CameraModel, JumpFigures, Layout, MarkerJumps, Trial, json_number
from camplace.visibility.result import MIN_CAMERAS, Visibility

#: Default threshold of a large jump [mm] (``--jump-mm``).
JUMP_MM: float = schema.default("--jump-mm")
#: Thresholds [mm] whose counts every report gives, beside ``--jump-mm``.
REPORTED_MM = (0.5, 1.0, 2.0)
#: (camera, marker-frame) pairs per block of the batched 3 x 3 algebra: a few hundred
#: bytes each, so a block takes some 50 MB whatever the number of cameras.
_BLOCK_PAIRS = 2**18
#: A normal matrix whose determinant is below this fraction of (trace / 3)^3 is taken as
#: singular (two rays within about 0.002 degrees of parallel).
_SINGULAR = 1e-9


# ----------------------------------------------------------------------------- ray errors


def ray_error_rad(layout: Layout, lab=None) -> np.ndarray:
    """(n_cameras,) each camera's ray error [rad], per image axis: its own
    ``ray_error_deg`` when it has one, else the lab's ``camera.ray_error_px`` with
    ``camera.resolution_px`` pixels across the camera's horizontal field of view (its
    own, else the lab's, else the default lens); both are RMS 2-D errors, so divided by
    sqrt(2).

    >>> from camplace.model import Camera, Layout
    >>> lay = Layout((Camera("a", [0, 0, 0], ray_error_deg=0.01), Camera("b", [1, 0, 0])))
    >>> [round(math.degrees(s) * math.sqrt(2), 5) for s in ray_error_rad(lay)]
    [0.01, 0.00402]
    """
    model = lab.camera if lab is not None else CameraModel()
    out = np.empty(len(layout.cameras))
    for k, cam in enumerate(layout.cameras):
        if math.isfinite(cam.ray_error_deg):
            total = math.radians(cam.ray_error_deg)
        else:
            fov = cam.fov_deg or model.fov_deg or schema.DEFAULT_LENS
            total = math.atan(model.ray_error_px * 2.0 * math.tan(math.radians(fov[0]) / 2.0) / model.resolution_px)
        out[k] = total / math.sqrt(2.0)
    return out


def point_covariance(cameras, point, sigma_rad) -> np.ndarray:
    """(3, 3) covariance [m^2] of the least-squares point of the rays from ``cameras``
    (K, 3) [m] to ``point`` (3,) [m] with angular errors ``sigma_rad`` (K,) [rad per
    axis]: ``(sum_i w_i (I - u_i u_i^T))^-1``, ``w_i = 1 / (sigma_i d_i)^2``.

    >>> c = point_covariance([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0, 0, 0], [1e-3] * 3)
    >>> np.round(np.diag(c) * 1e6, 3).tolist()  # each axis seen by two rays: (1 mm)^2 / 2
    [0.5, 0.5, 0.5]
    """
    c = np.asarray(cameras, dtype=float)
    v = np.asarray(point, dtype=float)[None] - c
    d = np.linalg.norm(v, axis=1)
    u = v / d[:, None]
    w = 1.0 / (np.asarray(sigma_rad, dtype=float) * d) ** 2
    a = (w[:, None, None] * (np.eye(3)[None] - u[:, :, None] * u[:, None, :])).sum(axis=0)
    return np.linalg.inv(a)


# ----------------------------------------------------------------------------- transitions


@dataclass(frozen=True, eq=False)
class Jumps:
    """The predicted jump at every change of a marker's camera set.

    ``frame`` (T,) index into the visibility's frames of the frame after the change,
    ``marker`` (T,) the marker's index, ``n_before`` and ``n_after`` (T,) the cameras
    seeing it in the frame before and in that frame, ``rms_mm`` (T,) the predicted RMS
    jump [mm] (NaN where either set cannot reconstruct the marker); ``labels`` the
    markers' labels.
    """

    frame: np.ndarray
    marker: np.ndarray
    n_before: np.ndarray
    n_after: np.ndarray
    rms_mm: np.ndarray
    labels: tuple[str, ...]

    @property
    def defined(self) -> np.ndarray:
        """(T,) bool: the marker is reconstructed on both sides, so a jump is predicted."""
        return np.isfinite(self.rms_mm)

    def figures(self, threshold_mm: float = JUMP_MM) -> JumpFigures:
        """The totals and the per-marker figures, with counts above ``threshold_mm``
        and above :data:`REPORTED_MM`."""
        threshold_mm = check_jump_mm(threshold_mm)
        ok = self.defined
        jumps = self.rms_mm[ok]
        marks = self.marker[ok]
        limits = tuple(dict.fromkeys((*REPORTED_MM, threshold_mm)))
        markers = []
        n_m = len(self.labels)
        n_def = np.bincount(marks, minlength=n_m)
        n_und = np.bincount(self.marker[~ok], minlength=n_m)
        n_above = np.bincount(marks[jumps > threshold_mm], minlength=n_m)
        order = np.argsort(marks, kind="stable")
        split = np.split(jumps[order], np.cumsum(n_def)[:-1])
        for m, label in enumerate(self.labels):
            markers.append(MarkerJumps(label, int(n_def[m]), int(n_und[m]), int(n_above[m]), *_stats(split[m])))
        med, p95, top = _stats(jumps)
        return JumpFigures(
            threshold_mm=threshold_mm,
            transitions=int(ok.sum()),
            unreconstructed=int((~ok).sum()),
            above=tuple((mm, int((jumps > mm).sum())) for mm in limits),
            median_mm=med,
            p95_mm=p95,
            max_mm=top,
            rms_mm=json_number(np.sqrt(np.mean(jumps**2))) if len(jumps) else None,
            markers=tuple(markers),
        )


def _stats(x: np.ndarray) -> tuple[float | None, float | None, float | None]:
    if not len(x):
        return None, None, None
    return json_number(np.median(x)), json_number(np.percentile(x, 95)), json_number(x.max())


def check_jump_mm(value) -> float:
    """``--jump-mm`` as a float; ConfigError unless a finite number > 0 [mm]."""
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    if not ok:
        raise ConfigError(f"--jump-mm: {value!r} is not allowed; expected a number of millimetres > 0")
    return float(value)


def changes(vis: Visibility) -> tuple[np.ndarray, np.ndarray]:
    """(frame, marker) index arrays of the marker-frames whose set of seeing cameras
    differs from the previous frame's (same trial, the marker in the data in both)."""
    t, m = np.nonzero(vis.set_changes())
    return t.astype(np.int64), m.astype(np.int64)


def predicted_jumps(vis: Visibility, points: np.ndarray, cameras: np.ndarray, sigma_rad: np.ndarray, frame=None, marker=None) -> Jumps:
    """The predicted RMS jump [mm] at every change of a marker's camera set
    (:func:`changes`, unless ``frame`` and ``marker`` are given).

    Parameters
    ----------
    vis : Visibility
        The visibility result whose seen sets change.
    points : (T, 3) ndarray
        The marker's position [m] at each change (the frame after it).
    cameras : (n_cameras, 3) ndarray
        Camera centres [m], in the order of ``vis.cameras``.
    sigma_rad : (n_cameras,) ndarray
        Each camera's ray error [rad per image axis] (:func:`ray_error_rad`).
    """
    if frame is None or marker is None:
        frame, marker = changes(vis)
    frame = np.asarray(frame, dtype=np.int64)
    marker = np.asarray(marker, dtype=np.int64)
    cams = np.asarray(cameras, dtype=float)
    sigma = np.asarray(sigma_rad, dtype=float)
    pts = np.asarray(points, dtype=float).reshape(len(frame), 3)
    seen = vis.seen
    after = seen[:, frame, marker].T  # (T, C)
    before = seen[:, frame - 1, marker].T
    rms = np.full(len(frame), np.nan)
    block = max(1, _BLOCK_PAIRS // max(len(cams), 1))
    for lo in range(0, len(frame), block):
        sl = slice(lo, lo + block)
        rms[sl] = _block_rms(pts[sl], cams, sigma, after[sl], before[sl])
    return Jumps(frame, marker, before.sum(axis=1), after.sum(axis=1), rms * 1000.0, vis.labels)


def _block_rms(x, cams, sigma, a, b) -> np.ndarray:
    """(T,) RMS jump [m] between the least-squares points of sets ``a`` and ``b``
    (T, C) of rays from ``cams`` to ``x`` (T, 3); NaN where either cannot reconstruct."""
    v = x[:, None, :] - cams[None]  # (T, C, 3)
    d2 = np.einsum("tci,tci->tc", v, v)
    uu = v[:, :, :, None] * v[:, :, None, :] / d2[:, :, None, None]
    p = np.eye(3)[None, None] - uu  # (T, C, 3, 3)
    w = 1.0 / (sigma[None] ** 2 * d2)
    out = np.full(len(x), np.nan)
    ok = (a.sum(axis=1) >= MIN_CAMERAS) & (b.sum(axis=1) >= MIN_CAMERAS)
    mats = [np.einsum("tc,tcij->tij", w * s, p) for s in (a, b, a & b)]
    for m in mats[:2]:
        scale = np.trace(m, axis1=1, axis2=2) / 3.0
        with np.errstate(invalid="ignore", divide="ignore"):
            ok &= np.linalg.det(m) > _SINGULAR * scale**3
    if not ok.any():
        return out
    ma, mb, mab = (m[ok] for m in mats)
    sa, sb = np.linalg.inv(ma), np.linalg.inv(mb)
    e2 = np.trace(sa, axis1=1, axis2=2) + np.trace(sb, axis1=1, axis2=2) - 2.0 * np.einsum("tij,tjk,tki->t", sa, mab, sb)
    out[ok] = np.sqrt(np.maximum(e2, 0.0))
    return out


def change_points(vis: Visibility, trials: Sequence[Trial], frame: np.ndarray, marker: np.ndarray) -> np.ndarray:
    """(T, 3) the positions [m] of marker-frames (``frame`` indexes ``vis``'s frames,
    ``marker`` its labels) from the ``trials`` the visibility was predicted on (in its
    order, one per trial)."""
    if len(trials) != len(vis.trials):
        raise ValueError(f"{len(trials)} trials given for a visibility over {len(vis.trials)}")
    out = np.full((len(frame), 3), np.nan)
    starts = np.searchsorted(vis.segment, np.arange(len(vis.trials)))
    for k, trial in enumerate(trials):
        sel = np.flatnonzero(vis.segment[frame] == k)
        if not len(sel):
            continue
        index = {label: j for j, label in enumerate(trial.labels)}
        cols = np.array([index.get(label, -1) for label in vis.labels])[marker[sel]]
        out[sel] = trial.positions[frame[sel] - starts[k], cols]
    return out


def layout_jumps(vis: Visibility, layout: Layout, trials: Sequence[Trial], lab=None, threshold_mm: float = JUMP_MM) -> JumpFigures:
    """The predicted trajectory jumps of ``layout`` from its visibility ``vis`` over
    ``trials`` (no second visibility run): :func:`predicted_jumps` with the cameras'
    ray errors (:func:`ray_error_rad`), summed up by :meth:`Jumps.figures`."""
    return layout_jump_samples(vis, layout, trials, lab).figures(threshold_mm)


def layout_jump_samples(vis: Visibility, layout: Layout, trials: Sequence[Trial], lab=None) -> Jumps:
    """The per-change :class:`Jumps` behind :func:`layout_jumps`."""
    if tuple(c.name for c in layout.cameras) != vis.cameras:
        raise ValueError("the layout's cameras are not the visibility's")
    frame, marker = changes(vis)
    points = change_points(vis, list(trials), frame, marker)
    return predicted_jumps(vis, points, layout.positions, ray_error_rad(layout, lab), frame, marker)
