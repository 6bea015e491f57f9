"""What a camera with a limited view pays for the markers it cannot frame.

A camera at P aimed at the target T (roll 0: the image's rows parallel to the floor) sees

- with a circular field of view of full angle ``fov_deg`` (the ``--fov DEG`` option), the
  directions within half of it of the optical axis ``(T - P) / |T - P|``, as in
  :func:`camplace.visibility.visibility`;
- with a rectangular one (the lab's default camera model ``camera: {fov: [h, v]}``, by
  default :data:`camplace.config.schema.DEFAULT_LENS`, or a camera's own), the points
  in front of it with ``|x/z| <= tan(h/2)`` and ``|y/z| <= tan(v/2)`` in camera
  coordinates (x image right, y image down, z the optical axis);
- with a range (``max_range``), the points no farther than it.

Every marker sample (frame, marker) whose centre is outside the view is lost to the
camera: one event, in the unit of the occlusion map (each trial's events times its
weight, divided by its frame count when the map is normalised).  A candidate's cost is
its map cost plus these events, so a camera too close to the movement, too high to frame
the feet, or too far for its lens, pays for what it misses.  See docs/method.md.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from camplace.errors import ConfigError
from camplace.mapping.occlusion import trial_weights
from camplace.model import Camera, CameraModel, Trial, horizontal_axes


@dataclass(frozen=True, eq=False)
class ViewCost:
    """The marker samples of the trials, weighted as the map weighs them, and the view
    a candidate camera has.

    Attributes
    ----------
    fov_deg : float or None
        Full angle of the camera's circular view cone [degrees], in (0, 360]; None = no
        cone.
    points : (N, 3) ndarray
        Marker centres of every sample in the data [m] (missing samples left out).
    weight : (N,) ndarray
        Each sample's weight in map units (its trial's weight, / its frames if the map
        is normalised).
    fov_rect_deg : (h, v) or None
        The candidates' rectangular field of view [degrees] (the lab's default camera
        model), each in (0, 180); None = none.
    max_range : float or None
        The candidates' range [m]; None = no limit.
    up : {'x', 'y', 'z'}
        The lab's up axis (roll 0 keeps the image's rows level with its floor).
    """

    fov_deg: float | None
    points: np.ndarray
    weight: np.ndarray
    fov_rect_deg: tuple[float, float] | None = None
    max_range: float | None = None
    up: str = "z"

    @classmethod
    def from_trials(
        cls,
        trials: Sequence[Trial],
        fov_deg: float | None = None,
        weights=None,
        normalise: bool = False,
        *,
        camera: CameraModel | None = None,
        up: str = "z",
    ) -> ViewCost:
        """Samples of ``trials`` with per-trial ``weights`` (default 1) and the map's
        normalisation; the circular ``fov_deg`` and/or the default ``camera`` model
        (:attr:`camplace.model.Lab.camera`; None: no rectangle and no range)."""
        if fov_deg is not None:
            check_fov(fov_deg)
        w = np.ones(len(trials)) if weights is None else np.asarray(weights, dtype=float)
        pts, wts = [], []
        for trial, wt in zip(trials, w):
            p = trial.positions.reshape(-1, 3)
            p = p[np.all(np.isfinite(p), axis=1)]
            scale = wt / trial.n_frames if (normalise and trial.n_frames) else wt
            pts.append(p)
            wts.append(np.full(len(p), float(scale)))
        points = np.concatenate(pts) if pts else np.zeros((0, 3))
        weight = np.concatenate(wts) if wts else np.zeros(0)
        camera = CameraModel(fov_deg=None, max_range=None) if camera is None else camera  # no model given: none
        return cls(None if fov_deg is None else float(fov_deg), points, weight, camera.fov_deg, camera.max_range, up)

    @classmethod
    def of_lab(cls, trials: Sequence[Trial], lab, fov_deg: float | None = None, weights=None, normalised: bool = False) -> ViewCost | None:
        """What ``camplace evaluate``, ``compare`` and ``view`` score besides the map: the
        samples of ``trials`` outside the circular ``fov_deg`` and the lab's camera model
        (``lab.camera``), each trial weighted as the map weighs it (``weights`` as
        :func:`camplace.mapping.occlusion.trial_weights` takes them, ``normalised`` the
        map's); None when there is neither."""
        if fov_deg is None and not lab.camera.is_set:
            return None
        w = trial_weights(list(trials), lab, weights)
        return cls.from_trials(list(trials), fov_deg, w, normalised, camera=lab.camera, up=lab.up)

    def events(self, positions: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(n,) weighted samples outside the view of cameras at ``positions`` (n, 3) [m]
        aimed at ``target`` (3,) [m] with roll 0."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        axis = np.asarray(target, dtype=float) - positions
        norm = np.linalg.norm(axis, axis=1, keepdims=True)
        axis = np.divide(axis, norm, out=np.zeros_like(axis), where=norm > 0)
        return self._events(positions, _level_frames(axis, self.up), self.fov_rect_deg, self.max_range)

    def camera_events(self, camera: Camera, target: np.ndarray) -> float:
        """Weighted samples outside the view of one camera with its own model: its
        orientation (:meth:`~camplace.model.Camera.orientation`: its rotation, else aimed
        at its aim or ``target`` with its roll), its field of view and range, else this
        view's (the lab's default); the circular ``fov_deg`` about its optical axis."""
        try:
            rot = camera.orientation(target, self.up)[None]
        except ValueError as e:  # a camera on the point it should look at
            raise ConfigError(f"camera {camera.name}: {e}") from None
        fov = camera.fov_deg if camera.fov_deg is not None else self.fov_rect_deg
        reach = camera.max_range if camera.max_range is not None else self.max_range
        return float(self._events(np.asarray(camera.position, dtype=float)[None], rot, fov, reach)[0])

    @functools.cached_property
    def _groups(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The distinct weights, the samples as the kernel takes them, and each sample's
        weight group (made once: a view session scores one camera at a time)."""
        values, group = np.unique(self.weight, return_inverse=True)
        points = np.ascontiguousarray(self.points, dtype=np.float64)
        return values, points, np.ascontiguousarray(group.reshape(-1), dtype=np.int64)

    def _events(self, positions, frames, fov_rect, max_range) -> np.ndarray:
        """positions (n, 3), frames (n, 3, 3) camera-to-lab rotations.  The samples of
        each weight (one trial's) are counted whole by a numba kernel
        (:func:`camplace.optimise._view_kernel.outside_counts`), then weighted."""
        circle = self.fov_deg is not None and self.fov_deg < 360
        if not len(positions) or not len(self.points) or not (circle or fov_rect is not None or max_range is not None):
            return np.zeros(len(positions))
        from camplace._jit import readonly
        from camplace.optimise._view_kernel import outside_counts

        cos_half = math.cos(math.radians(self.fov_deg) / 2.0) if circle else -2.0
        tan_h = tan_v = -1.0
        if fov_rect is not None:
            tan_h, tan_v = (math.tan(math.radians(float(a)) / 2.0) for a in fov_rect)
        values, points, group = self._groups
        args = readonly(np.ascontiguousarray(positions, dtype=np.float64), np.ascontiguousarray(frames, dtype=np.float64), points, group)
        reach = -1.0 if max_range is None else float(max_range)
        counts = outside_counts(*args, len(values), cos_half, tan_h, tan_v, reach)
        return counts @ values


def _level_frames(axis: np.ndarray, up: str) -> np.ndarray:
    """(n, 3, 3) camera-to-lab rotations of cameras looking along the unit ``axis`` (n, 3)
    with roll 0 (:func:`camplace.model.pan_tilt_rotation`): the image's right is
    horizontal, ``sin(pan) e1 - cos(pan) e2`` for the horizontal axes e1, e2."""
    h1, h2 = horizontal_axes(up)
    pan = np.arctan2(axis[:, h2], axis[:, h1])
    right = np.zeros_like(axis)
    right[:, h1] = np.sin(pan)
    right[:, h2] = -np.cos(pan)
    down = np.cross(axis, right)
    return np.stack([right, down, axis], axis=2)


def check_fov(fov_deg) -> float:
    if isinstance(fov_deg, bool) or not isinstance(fov_deg, (int, float)) or not math.isfinite(fov_deg) or not 0 < fov_deg <= 360:
        raise ConfigError(f"--fov: {fov_deg!r} is not allowed; expected an angle > 0 and <= 360 [degrees]")
    return float(fov_deg)


__all__ = ["ViewCost", "check_fov"]
