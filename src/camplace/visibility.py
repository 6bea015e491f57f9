"""Predicted visibility: which markers each camera of a layout sees, frame by frame.

The occlusion map says where a camera would suffer; this module says, for cameras at
given positions, *which* marker each one loses in *which* frame (the paper's Figures 3
and 4, predicted instead of read from the C3D camera mask).

The exact test (a pinhole view from the camera centre)
------------------------------------------------------
From camera centre ``C``, marker i (centre ``p_i``, radius ``r_i``) is a disc of angular
radius ``alpha_i = asin(r_i / |p_i - C|)`` (90° when the camera is inside the marker)
around the direction ``u_i = (p_i - C) / |p_i - C|``.  Markers i and j *conflict* when

    angle(u_i, u_j) < alpha_i + alpha_j + margin

where ``margin`` (default 0) is the merge margin: how far apart [rad] two blobs must be
for the camera to keep them apart.  It is given in degrees, or in pixels converted with
the camera's resolution and field of view (:func:`pixel_angle_deg`).

Which marker is lost
--------------------
For a conflicting pair, with ``n`` the marker nearer the camera and ``f`` the farther:

- **hidden**: if the far disc lies entirely inside the near one
  (``angle + alpha_f <= alpha_n``, margin not applied), only ``f`` is lost: the camera
  images ``n`` as a clean, complete disc and cannot see ``f`` at all;
- **merged**: otherwise *both* are lost: the two discs (or, with a margin, two blobs too
  close to split) make one blob whose centroid belongs to neither marker, so the camera
  contributes to neither reconstruction (or, worse, to a wrong one).  This is the
  conservative reading; ``lost="far"`` counts only the farther marker of a merged pair
  as lost (an optimistic bound, for systems whose blob fitting recovers the nearer,
  mostly visible marker).  At lab distances the discs of two markers of similar size
  differ in angular size by very little, so a near marker almost never covers a far one
  completely: nearly every conflict is a merge, and the rule matters.

A marker is also not seen when it is **outside** the field of view (when one is given:
a circular cone of full angle ``fov_deg`` about the optical axis, the camera aimed at
the target point); a marker outside the view is not imaged, so it hides nothing either.
Markers missing from the data in a frame (gaps) are **missing**, neither seen nor lost.

Pairs whose spheres overlap (closer than the sum of their radii: duplicated or virtual
points, or labelling errors) are skipped, as the map skips them (they have no cone).

Agreement with the map (the cone test)
--------------------------------------
The map counts, for each ordered pair (i, j), the cone with apex at the midpoint, axis
towards j and ``sin(theta) = 2 r_j / |p_i - p_j|``.  Cut both by the plane through
``C``, ``p_i`` and ``p_j``: the exact test becomes two circles seen from a point, whose
angular intervals just touch along a common *internal* tangent, and the internal
tangents of two equal circles cross at the midpoint with exactly that half-angle.  So
**for equal radii and no margin, the exact test and the cone test agree at every camera
position beyond the two markers, at any distance, not only in the far field**: a camera
on a map cell with zero count has no predicted merge, and the count of a cell is the
number of (frame, pair) conflicts a camera there would suffer.  They differ

- between the markers: the nappe starts at the midpoint, where a camera would see the
  two markers in opposite directions (the cone test says lost, the exact test seen);
- for unequal radii: the exact boundary is the internal tangent cone, with its apex at
  the internal centre of similitude (``r_i / (r_i + r_j)`` of the way from i to j) and
  ``sin(theta) = (r_i + r_j) / |p_i - p_j|``, while the map uses the midpoint and
  ``2 r_j``: the map over-counts on the side of the larger marker and under-counts on the
  other, even far away;
- with a merge margin: an angular margin adds about ``margin * distance`` to the
  separation needed, so the exact region widens with distance and is no longer a cone;
- with a field of view, which the map does not know.

The kernel (:mod:`camplace._visibility_kernel`) is numba, parallel over (camera, frame)
tasks that each own their output row; ``tests/naive_visibility.py`` is its slow, obvious
twin (``atan2`` angles and ``asin`` radii, pair by pair).
"""

from __future__ import annotations

import difflib
import math
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .errors import CamplaceWarning, ConfigError
from .model import Lab, Layout, Trial, _ArrayEq, _frozen_array

#: State flags of one (camera, frame, marker) sample (bits; several may be set).
MERGED = 1
HIDDEN = 2
OUTSIDE = 4
MISSING = 8
LOST = MERGED | HIDDEN | OUTSIDE

#: The fewest cameras that can reconstruct a marker.
MIN_CAMERAS = 2

__all__ = [
    "HIDDEN",
    "LOST",
    "MERGED",
    "MIN_CAMERAS",
    "LOST_RULES",
    "MISSING",
    "OUTSIDE",
    "Visibility",
    "merge_margin_rad",
    "pixel_angle_deg",
    "predict_states",
    "visibility",
]


# ----------------------------------------------------------------------------- margins


def pixel_angle_deg(resolution_px: float, fov_deg: float) -> float:
    """Angle [degrees] one pixel subtends at the image centre of a pinhole camera whose
    ``resolution_px`` pixels span the field of view ``fov_deg`` [degrees].

    >>> round(pixel_angle_deg(1000, 90), 4)
    0.1146
    """
    if not (math.isfinite(resolution_px) and resolution_px > 0):
        raise ConfigError(f"resolution: {resolution_px!r} is not allowed; expected a positive number of pixels")
    _check_fov(fov_deg)
    return math.degrees(math.atan(2.0 * math.tan(math.radians(fov_deg) / 2.0) / resolution_px))


def merge_margin_rad(margin_deg: float | None = None, margin_px: float | None = None, resolution_px=None, fov_deg=None) -> float:
    """The merge margin [rad] from degrees, or from pixels with the camera's resolution
    [pixels across the field of view] and field of view [degrees]."""
    if margin_deg is not None and margin_px is not None:
        raise ConfigError("merge margin: give it in degrees or in pixels, not both")
    if margin_px is not None:
        if resolution_px is None or fov_deg is None:
            raise ConfigError(
                "merge margin in pixels: needs the camera's resolution and field of view (--resolution PX and --fov DEG)"
            )
        if not (math.isfinite(margin_px) and margin_px >= 0):
            raise ConfigError(f"merge margin: {float(margin_px):g} pixels is not allowed; expected a number >= 0")
        return math.radians(margin_px * pixel_angle_deg(resolution_px, fov_deg))
    margin_deg = 0.0 if margin_deg is None else float(margin_deg)
    if not (math.isfinite(margin_deg) and 0 <= margin_deg < 90):
        raise ConfigError(f"merge margin: {margin_deg:g}° is not allowed; expected an angle >= 0 and < 90 degrees")
    return math.radians(margin_deg)


#: Which markers of a merged pair are lost: ``"both"`` (the default: one blob, neither
#: centroid right) or ``"far"`` (only the farther: an optimistic bound for cameras whose
#: blob fitting recovers the nearer, mostly visible marker).  A hidden marker (its disc
#: entirely behind a nearer one) is lost under both rules.
LOST_RULES = ("both", "far")


def _check_lost(lost) -> None:
    if lost not in LOST_RULES:
        raise ConfigError(f"lost: {lost!r} is not a rule; expected one of {', '.join(LOST_RULES)}")


def _check_fov(fov_deg) -> None:
    if not (isinstance(fov_deg, (int, float)) and math.isfinite(fov_deg) and 0 < fov_deg <= 360):
        raise ConfigError(f"field of view: {fov_deg!r} is not allowed; expected an angle > 0 and <= 360 degrees")


# ----------------------------------------------------------------------------- arrays


def predict_states(
    cameras: np.ndarray,
    positions: np.ndarray,
    radius: np.ndarray,
    *,
    aims: np.ndarray | None = None,
    fov_deg: float | None = None,
    margin_rad: float | np.ndarray = 0.0,
    lost: str = "both",
) -> np.ndarray:
    """State flags of every camera, frame and marker (the array layer of :func:`visibility`).

    Parameters
    ----------
    cameras : (C, 3) array_like
        Camera centres [m].
    positions : (F, M, 3) array_like
        Marker centres [m]; NaN where a marker is missing.
    radius : (M,) array_like
        Marker radii [m], > 0.
    aims : (C, 3) array_like, optional
        Optical axes (need not be unit length); required with ``fov_deg``.
    fov_deg : float, optional
        Full angle of the circular field of view [degrees]; None = every direction.
    margin_rad : float or (C,) array_like
        Merge margin [rad] (per camera, or one for all).
    lost : {'both', 'far'}
        Which markers of a merged pair are lost (see :data:`LOST_RULES`).

    Returns
    -------
    (C, F, M) ndarray of uint8
        Bit flags :data:`MERGED`, :data:`HIDDEN`, :data:`OUTSIDE`, :data:`MISSING`
        (0 = seen).
    """
    from ._visibility_kernel import visibility_states

    cams = np.ascontiguousarray(cameras, dtype=np.float64).reshape(-1, 3)
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[2] != 3:
        raise ValueError(f"positions must have shape (n_frames, n_markers, 3), got {pos.shape}")
    r = np.ascontiguousarray(np.broadcast_to(np.asarray(radius, dtype=np.float64), (pos.shape[1],)))
    if not np.all(np.isfinite(cams)):
        raise ValueError("camera positions must be finite")
    if not np.all(np.isfinite(r) & (r > 0)):
        raise ValueError("marker radii must be finite and positive")
    n = len(cams)
    margin = np.ascontiguousarray(np.broadcast_to(np.asarray(margin_rad, dtype=np.float64), (n,)))
    if not np.all(np.isfinite(margin) & (margin >= 0)):
        raise ValueError("merge margins must be finite and >= 0")
    cos_fov = np.full(n, -2.0)
    unit = np.zeros((n, 3))
    if fov_deg is not None:
        _check_fov(fov_deg)
        if aims is None:
            raise ValueError("a field of view needs the cameras' optical axes (aims)")
        a = np.asarray(aims, dtype=np.float64).reshape(n, 3)
        norm = np.linalg.norm(a, axis=1)
        if not np.all(np.isfinite(norm) & (norm > 0)):
            raise ValueError("optical axes must be finite and non-zero (a camera sits on its target?)")
        unit = np.ascontiguousarray(a / norm[:, None])
        if fov_deg < 360:
            cos_fov[:] = math.cos(math.radians(fov_deg) / 2.0)
    _check_lost(lost)
    out = np.zeros((n, pos.shape[0], pos.shape[1]), dtype=np.uint8)
    if out.size:
        visibility_states(cams, unit, cos_fov, margin, pos, r, lost == "far", out)
    return out


def overlapping_pairs(positions: np.ndarray, radius: np.ndarray) -> tuple[int, int]:
    """(frame, pair) samples whose spheres overlap (skipped), and all valid (frame, pair)
    samples, over unordered pairs."""
    pos = np.asarray(positions, dtype=float)
    n_markers = pos.shape[1]
    r = np.broadcast_to(np.asarray(radius, dtype=float), (n_markers,))
    valid = np.all(np.isfinite(pos), axis=-1)
    n = valid.sum(axis=1)
    total = int(np.sum(n * (n - 1) // 2))
    overlap = 0
    limit = (r[:, None] + r[None, :]) ** 2
    upper = np.triu(np.ones((n_markers, n_markers), dtype=bool), k=1)
    step = max(1, 1_000_000 // max(1, n_markers * n_markers))
    with np.errstate(invalid="ignore"):
        for s in range(0, pos.shape[0], step):
            p = pos[s : s + step]
            d2 = np.zeros(p.shape[:1] + (n_markers, n_markers))
            for k in range(3):  # squared distances, axis by axis: no (F, M, M, 3) temporary
                diff = p[:, :, None, k] - p[:, None, :, k]
                d2 += diff * diff
            overlap += int(np.count_nonzero((d2 < limit) & upper))  # NaN compares False
    return overlap, total


# ----------------------------------------------------------------------------- result


def _longest_true_run(b: np.ndarray) -> np.ndarray:
    """Longest run of True along axis 0 of a bool array (F, ...)."""
    if b.shape[0] == 0:
        return np.zeros(b.shape[1:], dtype=np.int64)
    c = np.cumsum(b, axis=0, dtype=np.int64)
    last_reset = np.maximum.accumulate(np.where(b, 0, c), axis=0)
    return (c - last_reset).max(axis=0)


@dataclass(frozen=True, eq=False)
class Visibility(_ArrayEq):
    """Predicted visibility of markers by the cameras of one layout, over trials.

    Attributes
    ----------
    layout : str
        Name of the layout.
    cameras : tuple of str
        Camera names, one per first axis of ``state``.
    labels : tuple of str
        Marker labels, one per last axis of ``state``.
    state : (n_cameras, n_frames, n_markers) ndarray of uint8
        Bit flags: :data:`MERGED`, :data:`HIDDEN`, :data:`OUTSIDE`, :data:`MISSING`;
        0 = seen.
    frames : (n_frames,) ndarray of int
        Frame index in its file of each frame (0 = first frame stored).
    segment : (n_frames,) ndarray of int
        Which trial each frame comes from (an index into ``trials``).  Runs and
        transitions never cross from one trial into the next.
    trials : tuple of str
        Trial names.
    rates : tuple of float
        Frame rate [Hz] of each trial.
    merge_margin_deg : float
        Merge margin used [degrees].
    fov_deg : float or None
        Field of view used [degrees] (None = every direction).
    n_overlapping : int
        (frame, marker pair) samples skipped because the spheres overlap.
    lost_rule : {'both', 'far'}
        Which markers of a merged pair were counted lost (:data:`LOST_RULES`).
    """

    layout: str
    cameras: tuple[str, ...]
    labels: tuple[str, ...]
    state: np.ndarray
    frames: np.ndarray
    segment: np.ndarray
    trials: tuple[str, ...]
    rates: tuple[float, ...]
    merge_margin_deg: float = 0.0
    fov_deg: float | None = None
    n_overlapping: int = 0
    lost_rule: str = "both"

    def __post_init__(self):
        object.__setattr__(self, "cameras", tuple(self.cameras))
        object.__setattr__(self, "labels", tuple(self.labels))
        object.__setattr__(self, "trials", tuple(self.trials))
        object.__setattr__(self, "rates", tuple(float(r) for r in self.rates))
        state = _frozen_array(self.state, dtype=np.uint8)
        shape = (len(self.cameras), state.shape[1] if state.ndim == 3 else -1, len(self.labels))
        if state.ndim != 3 or state.shape[0] != shape[0] or state.shape[2] != shape[2]:
            raise ValueError(f"state must have shape (n_cameras, n_frames, n_markers) = {shape}, got {state.shape}")
        object.__setattr__(self, "state", state)
        object.__setattr__(self, "frames", _frozen_array(self.frames, dtype=np.int64, shape=(state.shape[1],)))
        object.__setattr__(self, "segment", _frozen_array(self.segment, dtype=np.int64, shape=(state.shape[1],)))
        if len(self.trials) != len(self.rates):
            raise ValueError("one rate per trial")

    # -- shapes and masks

    @property
    def n_cameras(self) -> int:
        return self.state.shape[0]

    @property
    def n_frames(self) -> int:
        return self.state.shape[1]

    @property
    def n_markers(self) -> int:
        return self.state.shape[2]

    @property
    def valid(self) -> np.ndarray:
        """(n_frames, n_markers) bool: the marker is in the data in that frame."""
        if self.n_cameras == 0:
            return np.zeros(self.state.shape[1:], dtype=bool)
        return (self.state[0] & MISSING) == 0

    @property
    def lost(self) -> np.ndarray:
        """(n_cameras, n_frames, n_markers) bool: in the data, but the camera does not see
        it (merged, hidden or outside the view)."""
        return (self.state & LOST) != 0

    @property
    def seen(self) -> np.ndarray:
        """(n_cameras, n_frames, n_markers) bool: in the data and seen by the camera."""
        return self.state == 0

    def n_seeing(self) -> np.ndarray:
        """(n_frames, n_markers) int: how many cameras see each marker (0 where missing)."""
        return self.seen.sum(axis=0)

    def _continues(self) -> np.ndarray:
        """(n_frames,) bool: frame t follows frame t - 1 in the same trial (False at 0)."""
        out = np.zeros(self.n_frames, dtype=bool)
        out[1:] = self.segment[1:] == self.segment[:-1]
        return out

    def _with_breaks(self, b: np.ndarray) -> np.ndarray:
        """``b`` (n_frames, ...) with a False row inserted before each new trial."""
        starts = np.flatnonzero(~self._continues()[1:]) + 1
        return np.insert(b, starts, False, axis=0) if len(starts) else b

    # -- the per-layout figures

    def camera_loss_percent(self) -> np.ndarray:
        """(n_cameras,) % of frames in which the camera loses at least one marker
        (of the frames with at least one marker in the data)."""
        any_valid = self.valid.any(axis=1)
        n = int(any_valid.sum())
        if n == 0:
            return np.full(self.n_cameras, np.nan)
        return 100.0 * self.lost.any(axis=2)[:, any_valid].sum(axis=1) / n

    def marker_loss_percent(self) -> np.ndarray:
        """(n_cameras, n_markers) % of the frames with the marker in the data in which the
        camera loses it (NaN for a marker never in the data)."""
        n = self.valid.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n > 0, 100.0 * self.lost.sum(axis=1) / np.maximum(n, 1), np.nan)

    def frames_below(self, min_cameras: int = MIN_CAMERAS) -> np.ndarray:
        """(n_markers,) frames in which the marker is in the data but fewer than
        ``min_cameras`` cameras see it (with fewer than 2 it cannot be reconstructed)."""
        return (self.valid & (self.n_seeing() < min_cameras)).sum(axis=0)

    def transitions(self) -> np.ndarray:
        """(n_cameras, n_markers) drop-in/out transitions: consecutive frames of one trial,
        the marker in the data in both, in which the camera goes from seeing it to losing
        it or back.  Gaps in the data are not transitions."""
        both = self._continues()[1:, None] & self.valid[1:] & self.valid[:-1]
        seen = self.seen
        return ((seen[:, 1:] != seen[:, :-1]) & both[None]).sum(axis=1)

    def count_changes(self) -> np.ndarray:
        """(n_markers,) consecutive frames (same trial, marker in the data in both) in which
        the number of cameras seeing the marker changes: where its trajectory can jump."""
        both = self._continues()[1:, None] & self.valid[1:] & self.valid[:-1]
        n = self.n_seeing()
        return ((n[1:] != n[:-1]) & both).sum(axis=0)

    def longest_gap(self) -> np.ndarray:
        """(n_cameras, n_markers) longest run of consecutive frames [frames] in which the
        camera loses the marker (runs end at data gaps and at trial boundaries)."""
        lost = np.moveaxis(self.lost, 1, 0)  # (F, C, M)
        return _longest_true_run(self._with_breaks(lost))

    def longest_unreconstructed(self, min_cameras: int = MIN_CAMERAS) -> np.ndarray:
        """(n_markers,) longest run of consecutive frames in which the marker is in the data
        but seen by fewer than ``min_cameras`` cameras: the longest hole the cameras would
        leave in its trajectory."""
        below = self.valid & (self.n_seeing() < min_cameras)
        return _longest_true_run(self._with_breaks(below))

    def reasons(self) -> dict[str, np.ndarray]:
        """(n_cameras,) samples per reason: merged, hidden (only), outside the view."""
        s = self.state
        return {
            "merged": ((s & MERGED) != 0).sum(axis=(1, 2)),
            "hidden": (((s & HIDDEN) != 0) & ((s & MERGED) == 0)).sum(axis=(1, 2)),
            "outside": ((s & OUTSIDE) != 0).sum(axis=(1, 2)),
        }

    # -- lookup

    def marker_index(self, label: str) -> int:
        """Index of marker ``label`` (exact, else the one label whose part after ':' or
        whose case-insensitive form matches); ConfigError naming close matches."""
        return _label_index(self.labels, label, ", ".join(self.trials))

    def most_lost_marker(self) -> str:
        """The marker with the most lost (camera, frame) samples relative to its frames."""
        return self.labels[int(np.nanargmax(np.nan_to_num(self.marker_loss_percent().sum(axis=0), nan=-1.0)))]

    def times(self) -> np.ndarray:
        """(n_frames,) time [s] of each frame from the start of its file."""
        rates = np.asarray(self.rates, dtype=float)[self.segment]
        return self.frames / rates

    # -- summary

    def summary(self) -> dict:
        """Plain data (JSON-ready) with every figure per camera and per marker."""
        loss = self.camera_loss_percent()
        mloss = self.marker_loss_percent()
        tr = self.transitions()
        gap = self.longest_gap()
        below = self.frames_below()
        changes = self.count_changes()
        hole = self.longest_unreconstructed()
        n_seeing = self.n_seeing()
        valid = self.valid
        reasons = self.reasons()
        cams = []
        for c, name in enumerate(self.cameras):
            cams.append(
                {
                    "name": name,
                    "frames_losing_a_marker_pct": _num(loss[c]),
                    "lost_samples": {k: int(v[c]) for k, v in reasons.items()},
                    "transitions": int(tr[c].sum()),
                }
            )
        markers = []
        for m, label in enumerate(self.labels):
            nv = int(valid[:, m].sum())
            seeing = n_seeing[valid[:, m], m]
            markers.append(
                {
                    "label": label,
                    "frames": nv,
                    "lost_pct": {cam: _num(mloss[c, m]) for c, cam in enumerate(self.cameras)},
                    "cameras_seeing": {
                        "min": int(seeing.min()) if nv else None,
                        "mean": _num(seeing.mean()) if nv else None,
                        "max": int(seeing.max()) if nv else None,
                    },
                    "frames_below_2": int(below[m]),
                    "transitions": int(tr[:, m].sum()),
                    "count_changes": int(changes[m]),
                    "longest_gap": {cam: int(gap[c, m]) for c, cam in enumerate(self.cameras)},
                    "longest_unreconstructed": int(hole[m]),
                }
            )
        any_below = (valid & (n_seeing < MIN_CAMERAS)).any(axis=1)
        return {
            "layout": self.layout,
            "trials": list(self.trials),
            "frames": self.n_frames,
            "merge_margin_deg": self.merge_margin_deg,
            "fov_deg": self.fov_deg,
            "lost_rule": self.lost_rule,
            "cameras": cams,
            "markers": markers,
            "totals": {
                "marker_frames_below_2": int(below.sum()),
                "frames_with_a_marker_below_2": int(any_below.sum()),
                "transitions": int(tr.sum()),
                "count_changes": int(changes.sum()),
                "longest_unreconstructed": int(hole.max()) if len(hole) else 0,
                "mean_frames_losing_a_marker_pct": _num(np.nanmean(loss)) if len(loss) and np.isfinite(loss).any() else None,
            },
        }

    # -- combining

    @classmethod
    def concat(cls, items: Sequence["Visibility"]) -> "Visibility":
        """One Visibility over the frames of several (same layout and cameras); the
        labels are the union in order of first appearance, missing where a trial lacks
        one."""
        items = list(items)
        if not items:
            raise ValueError("nothing to concatenate")
        first = items[0]
        for v in items[1:]:
            if v.cameras != first.cameras:
                raise ValueError("cannot concatenate visibilities of different cameras")
        labels = list(dict.fromkeys(label for v in items for label in v.labels))
        index = {label: k for k, label in enumerate(labels)}
        states, frames, segments, trials, rates = [], [], [], [], []
        for v in items:
            s = np.full((first.n_cameras, v.n_frames, len(labels)), MISSING, dtype=np.uint8)
            s[:, :, [index[label] for label in v.labels]] = v.state
            states.append(s)
            frames.append(v.frames)
            segments.append(v.segment + len(trials))
            trials.extend(v.trials)
            rates.extend(v.rates)
        return cls(
            layout=first.layout,
            cameras=first.cameras,
            labels=tuple(labels),
            state=np.concatenate(states, axis=1),
            frames=np.concatenate(frames),
            segment=np.concatenate(segments),
            trials=tuple(trials),
            rates=tuple(rates),
            merge_margin_deg=first.merge_margin_deg,
            fov_deg=first.fov_deg,
            n_overlapping=sum(v.n_overlapping for v in items),
            lost_rule=first.lost_rule,
        )


def _num(x, nd: int = 3):
    x = float(x)
    return None if not math.isfinite(x) else round(x, nd)


def _label_index(labels: Sequence[str], label: str, where: str = "") -> int:
    """Index of ``label`` among ``labels``: exact, else the one label whose part after
    the last ':' matches (``RHEE`` finds ``A22:RHEE``), else the one that matches ignoring
    case; otherwise a ConfigError naming ``where`` and the close matches."""
    labels = list(labels)
    if label in labels:
        return labels.index(label)
    by_short = [i for i, l in enumerate(labels) if l.rsplit(":", 1)[-1] == label]
    if len(by_short) == 1:
        return by_short[0]
    by_case = [i for i, l in enumerate(labels) if l.rsplit(":", 1)[-1].lower() == label.lower()]
    if len(by_case) == 1:
        return by_case[0]
    upper = {}
    for l in labels:
        upper.setdefault(l.upper(), l)
    close = [upper[c] for c in difflib.get_close_matches(label.upper(), list(upper), n=5, cutoff=0.5)]
    hint = f"close matches: {', '.join(close)}" if close else f"markers: {', '.join(labels[:12])}" + (" ..." if len(labels) > 12 else "")
    raise ConfigError(f"{where + ': ' if where else ''}no marker {label!r}; {hint}")


# ----------------------------------------------------------------------------- public


def visibility(
    layout: Layout,
    trials: Trial | Sequence[Trial],
    *,
    lab: Lab | None = None,
    target=None,
    merge_margin_deg: float | None = None,
    merge_margin_px: float | None = None,
    resolution_px: float | None = None,
    fov_deg: float | None = None,
    lost: str = "both",
    warn: bool = True,
) -> Visibility:
    """Which markers each camera of ``layout`` sees in every frame of ``trials``.

    Parameters
    ----------
    layout : Layout
        Cameras (names unique, positions [m]).
    trials : Trial or sequence of Trial
        Recordings; several are concatenated (runs and transitions stay within a trial).
    lab : Lab, optional
        Supplies the target point (``lab.aim_point()``) when a field of view is given
        and neither ``target`` nor ``layout.target`` is.
    target : (3,) array_like, optional
        Point every camera is aimed at [m] (for the field of view).
    merge_margin_deg : float, optional
        Merge margin [degrees] (default 0: discs merge only when they overlap).
    merge_margin_px, resolution_px : float, optional
        The margin in pixels instead, with the resolution [pixels across the field of
        view]; needs ``fov_deg`` too.
    fov_deg : float, optional
        Full angle [degrees] of each camera's (circular) field of view, aimed at the
        target; None = the camera sees in every direction.
    lost : {'both', 'far'}
        Which markers of a merged pair are lost: both (default) or only the farther
        (:data:`LOST_RULES`).
    warn : bool
        Warn (:class:`~camplace.errors.CamplaceWarning`) when marker pairs overlap and
        are skipped.

    Returns
    -------
    Visibility

    Examples
    --------
    Two markers 10 cm apart on the x axis; a camera on that axis sees them one behind the
    other, a camera to the side sees both:

    >>> from camplace.model import Camera, Layout, Trial
    >>> trial = Trial("t", ("A", "B"), [[[0, 0, 0], [0.1, 0, 0]]], 100.0, [0], 0.007)
    >>> cams = Layout((Camera("end", [3.0, 0, 0]), Camera("side", [0.05, 3.0, 0])))
    >>> v = visibility(cams, trial)
    >>> v.lost[:, 0].tolist()  # end camera: A is hidden behind B
    [[True, False], [False, False]]
    """
    if isinstance(trials, Trial):
        trials = [trials]
    trials = list(trials)
    if not trials:
        raise ConfigError("no trials given; expected at least one")
    names = [c.name for c in layout.cameras]
    if not names:
        raise ConfigError(f"layout {layout.name or ''}: no camera; expected at least one".replace("  ", " "))
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ConfigError(f"layout {layout.name}: camera name {dup!r} is used twice; expected unique names")
    margin = merge_margin_rad(merge_margin_deg, merge_margin_px, resolution_px, fov_deg)
    _check_lost(lost)
    cams = layout.positions
    aims = None
    if fov_deg is not None:
        _check_fov(fov_deg)
        if target is None:
            target = layout.target if layout.target is not None else (lab.aim_point() if lab is not None else None)
        if target is None:
            raise ConfigError("field of view: the cameras need a target to aim at (give target= or a lab)")
        aims = np.asarray(target, dtype=float).reshape(1, 3) - cams
        close = np.linalg.norm(aims, axis=1) < 1e-9
        if close.any():
            raise ConfigError(f"field of view: camera {names[int(np.argmax(close))]} sits on its target; cannot aim it")
    parts = []
    for trial in trials:
        state = predict_states(cams, trial.positions, trial.radius, aims=aims, fov_deg=fov_deg, margin_rad=margin, lost=lost)
        n_overlap, n_pairs = overlapping_pairs(trial.positions, trial.radius)
        if warn and n_overlap:
            warnings.warn(
                f"{trial.name}: skipped {n_overlap} of {n_pairs} (frame, marker pair) samples "
                f"({100.0 * n_overlap / max(n_pairs, 1):.2g}%) whose spheres overlap: they cannot hide one another",
                CamplaceWarning,
                stacklevel=2,
            )
        parts.append(
            Visibility(
                layout=layout.name,
                cameras=tuple(names),
                labels=trial.labels,
                state=state,
                frames=trial.frames,
                segment=np.zeros(trial.n_frames, dtype=np.int64),
                trials=(trial.name,),
                rates=(trial.rate,),
                merge_margin_deg=math.degrees(margin),
                fov_deg=None if fov_deg is None else float(fov_deg),
                n_overlapping=n_overlap,
                lost_rule=lost,
            )
        )
    return parts[0] if len(parts) == 1 else Visibility.concat(parts)


#: ``camplace.predict_visibility``: the package exports :func:`visibility` under this name,
#: since ``camplace.visibility`` is this module.
predict_visibility = visibility
