"""The result of a visibility prediction: :class:`Visibility` and the figures a report
gives per camera and per marker (loss, runs, transitions, cameras seeing each marker)."""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from camplace.errors import ConfigError
from camplace.model import ArrayEq, frozen_array, json_number
from camplace.visibility.states import CAUSES, LOST, MISSING

#: The fewest cameras that can reconstruct a marker.
MIN_CAMERAS = 2


# ----------------------------------------------------------------------------- result


def longest_true_run(b: np.ndarray) -> np.ndarray:
    """Longest run of True along axis 0 of a bool array (F, ...)."""
    if b.shape[0] == 0:
        return np.zeros(b.shape[1:], dtype=np.int64)
    c = np.cumsum(b, axis=0, dtype=np.int64)
    last_reset = np.maximum.accumulate(np.where(b, 0, c), axis=0)
    return (c - last_reset).max(axis=0)


@dataclass(frozen=True, eq=False)
class Visibility(ArrayEq):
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
        Bit flags: :data:`MERGED`, :data:`HIDDEN`, :data:`BODY`, :data:`OBSTACLE`,
        :data:`OUTSIDE`, :data:`MISSING`; 0 = seen.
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
    body_segments : tuple of str
        Names of the body segments tested (over all trials; empty = no body).
    obstacles : tuple of str
        Names of the obstacles tested.
    inside_obstacles : tuple of (str, int)
        Per obstacle, the (frame, marker) samples inside it (left out of its shadow).
    views : tuple of str
        Per camera, its view as reports show it (``60° x 45°, up to 12 m``,
        ``unlimited``; :func:`~camplace.visibility.predict.view_text`); empty when not
        known.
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
    body_segments: tuple[str, ...] = ()
    obstacles: tuple[str, ...] = ()
    inside_obstacles: tuple[tuple[str, int], ...] = ()
    views: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "cameras", tuple(self.cameras))
        object.__setattr__(self, "labels", tuple(self.labels))
        object.__setattr__(self, "trials", tuple(self.trials))
        object.__setattr__(self, "rates", tuple(float(r) for r in self.rates))
        object.__setattr__(self, "body_segments", tuple(self.body_segments))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "inside_obstacles", tuple((str(n), int(k)) for n, k in self.inside_obstacles))
        object.__setattr__(self, "views", tuple(str(v) for v in self.views))
        if self.views and len(self.views) != len(self.cameras):
            raise ValueError("one view per camera")
        state = frozen_array(self.state, dtype=np.uint8)
        shape = (len(self.cameras), state.shape[1] if state.ndim == 3 else -1, len(self.labels))
        if state.ndim != 3 or state.shape[0] != shape[0] or state.shape[2] != shape[2]:
            raise ValueError(f"state must have shape (n_cameras, n_frames, n_markers) = {shape}, got {state.shape}")
        object.__setattr__(self, "state", state)
        object.__setattr__(self, "frames", frozen_array(self.frames, dtype=np.int64, shape=(state.shape[1],)))
        object.__setattr__(self, "segment", frozen_array(self.segment, dtype=np.int64, shape=(state.shape[1],)))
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
        it (merged, hidden by a marker, by the body, by an obstacle, outside the view, or
        behind the skin its marker sits on)."""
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

    def set_changes(self) -> np.ndarray:
        """(n_frames, n_markers) bool: the set of cameras seeing the marker differs from
        the previous frame's (same trial, the marker in the data in both; False in each
        trial's first frame).  A camera joining and another leaving in one frame is one
        change; a change to or from fewer than 2 cameras is one too."""
        out = np.zeros((self.n_frames, self.n_markers), dtype=bool)
        if self.n_frames < 2 or self.n_cameras == 0:
            return out
        both = self._continues()[1:, None] & self.valid[1:] & self.valid[:-1]
        seen = self.seen
        out[1:] = (seen[:, 1:] != seen[:, :-1]).any(axis=0) & both
        return out

    def longest_gap(self) -> np.ndarray:
        """(n_cameras, n_markers) longest run of consecutive frames [frames] in which the
        camera loses the marker (runs end at data gaps and at trial boundaries)."""
        lost = np.moveaxis(self.lost, 1, 0)  # (F, C, M)
        return longest_true_run(self._with_breaks(lost))

    def longest_unreconstructed(self, min_cameras: int = MIN_CAMERAS) -> np.ndarray:
        """(n_markers,) longest run of consecutive frames in which the marker is in the data
        but seen by fewer than ``min_cameras`` cameras: the longest hole the cameras would
        leave in its trajectory."""
        below = self.valid & (self.n_seeing() < min_cameras)
        return longest_true_run(self._with_breaks(below))

    def first_cause(self) -> np.ndarray:
        """(n_cameras, n_frames, n_markers) int8: 0 where the camera sees the marker (or it
        is missing), else 1 + the index in :data:`~camplace.visibility.states.CAUSES` of
        the first cause the lost sample carries (the cause reports give it under)."""
        s = self.state
        out = np.zeros(s.shape, dtype=np.int8)
        for k, flag in reversed(list(enumerate(CAUSES.values()))):
            out[(s & flag) != 0] = k + 1  # the earliest cause is written last and wins
        return out

    def reasons(self) -> dict[str, np.ndarray]:
        """(n_cameras,) lost samples per cause (:data:`~camplace.visibility.states.CAUSES`):
        merged, hidden by a marker, body, obstacle, outside the view, facing.  Each lost sample
        counts once, under the first cause it carries."""
        first = self.first_cause()
        return {name: (first == k + 1).sum(axis=(1, 2)) for k, name in enumerate(CAUSES)}

    def loss_by_cause_percent(self) -> dict[str, np.ndarray]:
        """(n_cameras,) % of the marker samples in the data (frames x markers) that the
        camera loses, per cause (first cause, as :meth:`reasons`); NaN without data."""
        n = int(self.valid.sum())
        return {k: (100.0 * v / n if n else np.full(self.n_cameras, np.nan)) for k, v in self.reasons().items()}

    def below_by_cause(self, min_cameras: int = MIN_CAMERAS) -> dict[str, np.ndarray]:
        """(n_markers,) per cause: marker-frames seen by fewer than ``min_cameras``
        cameras in which at least one camera loses the marker to that cause (first
        cause, as :meth:`reasons`).  A marker-frame counts under every cause that takes a
        camera from it, so the causes' figures overlap."""
        below = self.valid & (self.n_seeing() < min_cameras)
        first = self.first_cause()
        return {name: (below & (first == k + 1).any(axis=0)).sum(axis=0) for k, name in enumerate(CAUSES)}

    # -- lookup

    def marker_index(self, label: str) -> int:
        """Index of marker ``label`` (exact, else the one label whose part after ':' or
        whose case-insensitive form matches); ConfigError naming close matches."""
        return label_index(self.labels, label, ", ".join(self.trials))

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
        below3 = self.frames_below(MIN_CAMERAS + 1)
        changes = self.count_changes()
        hole = self.longest_unreconstructed()
        n_seeing = self.n_seeing()
        valid = self.valid
        reasons = self.reasons()
        pct = self.loss_by_cause_percent()
        by_cause = self.below_by_cause()
        cams = []
        for c, name in enumerate(self.cameras):
            cams.append(
                {
                    "name": name,
                    "frames_losing_a_marker_pct": json_number(loss[c]),
                    "lost_samples": {k: int(v[c]) for k, v in reasons.items()},
                    "lost_samples_pct": {k: json_number(v[c]) for k, v in pct.items()},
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
                    "lost_pct": {cam: json_number(mloss[c, m]) for c, cam in enumerate(self.cameras)},
                    "cameras_seeing": {
                        "min": int(seeing.min()) if nv else None,
                        "mean": json_number(seeing.mean()) if nv else None,
                        "max": int(seeing.max()) if nv else None,
                    },
                    "frames_below_2": int(below[m]),
                    "frames_below_3": int(below3[m]),
                    "frames_below_2_by_cause": {k: int(v[m]) for k, v in by_cause.items()},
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
            "body_segments": list(self.body_segments),
            "obstacles": list(self.obstacles),
            "inside_obstacles": {n: k for n, k in self.inside_obstacles},
            "views": dict(zip(self.cameras, self.views)),
            "cameras": cams,
            "markers": markers,
            "totals": {
                "marker_frames_below_2": int(below.sum()),
                "marker_frames_below_3": int(below3.sum()),
                "marker_frames_below_2_by_cause": {k: int(v.sum()) for k, v in by_cause.items()},
                "lost_samples": {k: int(v.sum()) for k, v in reasons.items()},
                "frames_with_a_marker_below_2": int(any_below.sum()),
                "transitions": int(tr.sum()),
                "count_changes": int(changes.sum()),
                "longest_unreconstructed": int(hole.max()) if len(hole) else 0,
                "mean_frames_losing_a_marker_pct": json_number(np.nanmean(loss)) if len(loss) and np.isfinite(loss).any() else None,
            },
        }

    # -- combining

    @classmethod
    def concat(cls, items: Sequence[Visibility]) -> Visibility:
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
            body_segments=tuple(dict.fromkeys(n for v in items for n in v.body_segments)),
            obstacles=tuple(dict.fromkeys(n for v in items for n in v.obstacles)),
            inside_obstacles=tuple(_summed(v.inside_obstacles for v in items).items()),
            views=first.views,
        )


def _summed(pairs) -> dict[str, int]:
    out: dict[str, int] = {}
    for items in pairs:
        for name, k in items:
            out[name] = out.get(name, 0) + int(k)
    return out


def label_index(labels: Sequence[str], label: str, where: str = "") -> int:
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
