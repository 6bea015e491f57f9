"""What a camera with a limited field of view pays for the markers it cannot frame.

A camera at P aimed at the target T sees the directions within half its field of view
of the optical axis ``(T - P) / |T - P|`` (a circular cone of full angle ``fov_deg``, as
in :func:`camplace.visibility.visibility`).  Every marker sample (frame, marker) whose
centre lies outside that cone is lost to the camera: one event, in the unit of the
occlusion map (each trial's events times its weight, divided by its frame count when
the map is normalised).  A candidate's cost is its map cost plus these events, so a
camera too close to the movement, or too high to frame the feet, pays for what it
misses.  See docs/method.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from camplace.errors import ConfigError
from camplace.model import Trial

#: candidates per block of the vectorised test (bounds memory: block x samples floats)
_BLOCK = 64


@dataclass(frozen=True, eq=False)
class ViewCost:
    """The marker samples of the trials, weighted as the map weighs them, and a field
    of view.

    Attributes
    ----------
    fov_deg : float
        Full angle of the camera's view cone [degrees], in (0, 360].
    points : (N, 3) ndarray
        Marker centres of every sample in the data [m] (missing samples left out).
    weight : (N,) ndarray
        Each sample's weight in map units (its trial's weight, / its frames if the map
        is normalised).
    """

    fov_deg: float
    points: np.ndarray
    weight: np.ndarray

    @classmethod
    def from_trials(cls, trials: Sequence[Trial], fov_deg: float, weights=None, normalise: bool = False) -> "ViewCost":
        """Samples of ``trials`` with per-trial ``weights`` (default 1) and the map's
        normalisation."""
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
        return cls(float(fov_deg), points, weight)

    def events(self, positions: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(n,) weighted samples outside the view of cameras at ``positions`` (n, 3) [m]
        aimed at ``target`` (3,) [m]."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        out = np.zeros(len(positions))
        if self.fov_deg >= 360 or not len(self.points):
            return out
        cos_half = math.cos(math.radians(self.fov_deg) / 2.0)
        axis = np.asarray(target, dtype=float) - positions
        norm = np.linalg.norm(axis, axis=1, keepdims=True)
        axis = np.divide(axis, norm, out=np.zeros_like(axis), where=norm > 0)
        for a in range(0, len(positions), _BLOCK):
            b = min(len(positions), a + _BLOCK)
            ray = self.points[None, :, :] - positions[a:b, None, :]  # (block, N, 3)
            d = np.linalg.norm(ray, axis=2)
            dot = np.einsum("bnk,bk->bn", ray, axis[a:b])
            # outside: the angle to the axis exceeds half the view (cos < cos_half); a
            # marker exactly at the camera is not outside
            outside = dot < cos_half * d
            out[a:b] = outside.astype(np.float64) @ self.weight
        return out


def check_fov(fov_deg) -> float:
    if isinstance(fov_deg, bool) or not isinstance(fov_deg, (int, float)) or not math.isfinite(fov_deg) or not 0 < fov_deg <= 360:
        raise ConfigError(f"--fov: {fov_deg!r} is not allowed; expected an angle > 0 and <= 360 [degrees]")
    return float(fov_deg)


__all__ = ["ViewCost", "check_fov"]
