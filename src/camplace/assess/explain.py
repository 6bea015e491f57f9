"""Which markers a camera at a given place loses, and why (the paper's second limitation:
the map says how much a place loses, not what).

For one camera position the exact visibility test (:func:`camplace.visibility.predict_states`)
is run over every trial with the trial's body segments and the lab's obstacles; each lost
sample (frame, marker) is put under its first cause, in the order of
:data:`camplace.visibility.states.CAUSES` (merged, hidden by a marker, outside the view,
hidden by the body, by an obstacle).  Which segment or obstacle is to blame is found by
testing each occluder alone: the samples it hides by itself (a sample hidden by two
segments counts for both).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from camplace.body import segments_for
from camplace.errors import ConfigError
from camplace.model import Camera, Lab, Layout, Obstacle, Segments, Trial
from camplace.visibility import CAUSES, predict_states
from camplace.visibility.predict import camera_views

#: Causes of loss reported, as the visibility flags name them.
CAUSE_WORDS = {
    "merged": "merged with another marker",
    "hidden": "hidden behind another marker",
    "outside": "outside the field of view",
    "body": "hidden by the body",
    "obstacle": "hidden by an obstacle",
    "facing": "behind its own segment",
}


@dataclass(frozen=True)
class MarkerLoss:
    """One marker's losses for one camera.

    ``frames``: frames where the marker is in the data; ``lost``: of those, the frames
    the camera loses it; ``causes``: cause -> frames (each lost frame under its first
    cause); ``occluders``: (name, frames it hides the marker by itself), worst first.
    """

    label: str
    frames: int
    lost: int
    causes: dict
    occluders: tuple = ()

    @property
    def lost_pct(self) -> float:
        return 100.0 * self.lost / self.frames if self.frames else float("nan")

    def cause_pct(self, cause: str) -> float:
        return 100.0 * self.causes.get(cause, 0) / self.frames if self.frames else float("nan")

    @property
    def main_cause(self) -> str:
        """The cause of most of its lost frames ('' when none is lost)."""
        if not self.lost:
            return ""
        return max(self.causes, key=lambda c: self.causes[c])


@dataclass(frozen=True)
class Explanation:
    """What a camera at ``position`` loses over ``trials``.

    ``markers`` worst first; ``occluders`` (name, kind 'segment' | 'obstacle', samples
    hidden by it alone) worst first; ``causes`` cause -> lost samples over all markers.
    """

    position: np.ndarray
    target: np.ndarray | None
    fov_deg: float | None
    trials: tuple[str, ...]
    samples: int
    markers: tuple[MarkerLoss, ...]
    occluders: tuple[tuple[str, str, int], ...]
    causes: dict
    body: tuple[str, ...] = field(default_factory=tuple)

    @property
    def lost(self) -> int:
        return sum(m.lost for m in self.markers)

    def worst(self, n: int = 5) -> tuple[MarkerLoss, ...]:
        """The ``n`` markers lost most (at least one frame lost)."""
        return tuple(m for m in self.markers if m.lost)[:n]

    def summary(self) -> dict:
        """Plain data for ``--json``: percentages of each marker's frames."""

        def pct(x):
            return None if not math.isfinite(x) else round(x, 3)

        return {
            "position": [round(float(x), 4) for x in self.position],
            "target": None if self.target is None else [round(float(x), 4) for x in self.target],
            "fov_deg": self.fov_deg,
            "trials": list(self.trials),
            "body_templates": list(self.body),
            "samples": self.samples,
            "lost_samples": self.lost,
            "lost_pct": pct(100.0 * self.lost / self.samples) if self.samples else None,
            "causes": {c: int(n) for c, n in self.causes.items()},
            "markers": [
                {
                    "label": m.label,
                    "frames": m.frames,
                    "lost_pct": pct(m.lost_pct),
                    "by_cause_pct": {c: pct(m.cause_pct(c)) for c in m.causes if m.causes[c]},
                    "worst_occluders": [{"name": n, "frames": int(k)} for n, k in m.occluders[:3]],
                }
                for m in self.markers
            ],
            "occluders": [{"name": n, "kind": k, "samples": int(c)} for n, k, c in self.occluders],
        }


def _one_segment(segs: Segments, s: int) -> Segments:
    return Segments(
        (segs.names[s],),
        segs.start[:, s : s + 1],
        segs.end[:, s : s + 1],
        segs.radius[s : s + 1],
        segs.defines[s : s + 1],
        segs.template,
    )


def explain(
    position,
    trials: Trial | Sequence[Trial],
    lab: Lab | None = None,
    *,
    segments: Sequence[Segments] | None = None,
    obstacles: Sequence[Obstacle] | None = None,
    target=None,
    fov_deg: float | None = None,
    margin_rad: float = 0.0,
    lost: str = "both",
    camera=None,
) -> Explanation:
    """Which markers a camera at ``position`` [m] loses in ``trials``, and why.

    Parameters
    ----------
    position : (3,) array_like
        The camera's centre [m].
    trials : Trial or sequence of Trial
    lab : Lab, optional
        Its ``body`` gives each trial's segments (unless ``segments`` is given), its
        ``obstacles`` the obstacles (unless ``obstacles`` is), its aim point the target.
    segments : sequence of Segments, optional
        One per trial (default :func:`camplace.body.segments_for` with ``lab.body``).
    obstacles : sequence of Obstacle, optional
    target : (3,) array_like, optional
        Where the camera aims [m], for ``fov_deg``; default ``lab.aim_point()``.
    fov_deg : float, optional
        Full angle of its field of view [degrees]; None: every direction.
    margin_rad, lost
        As for :func:`camplace.visibility.predict_states`.
    camera : Camera, optional
        The camera at ``position``, whose own model (aim or rotation, rectangular field
        of view, range) is used; without it, or for what it leaves out, the lab's default
        (``lab.camera``), aimed at the target (:func:`camplace.visibility.predict.camera_views`).
    """
    if isinstance(trials, Trial):
        trials = [trials]
    trials = list(trials)
    if not trials:
        raise ConfigError("explain: no trials given; expected C3D files")
    p = np.asarray(position, dtype=float).reshape(3)
    if not np.all(np.isfinite(p)):
        raise ConfigError(f"--at: {p.tolist()} is not a point; expected three finite numbers [m]")
    if segments is None:
        body = lab.body if lab is not None else None
        segments = [segments_for(t, body) for t in trials]
    segments = list(segments)
    if len(segments) != len(trials):
        raise ConfigError(f"segments: got {len(segments)} for {len(trials)} trials; expected one per trial")
    obstacles = tuple(lab.obstacles if (obstacles is None and lab is not None) else (obstacles or ()))
    aims = None
    # a candidate under the lab's default rectangle is aimed at the target, as with --fov
    if fov_deg is not None or (camera is None and lab is not None and lab.camera.fov_deg is not None):
        if target is None:
            if lab is None:
                raise ConfigError("--fov: the camera needs a target to aim at (give --lab or a target)")
            target = lab.aim_point()
        target = np.asarray(target, dtype=float).reshape(3)
        if np.linalg.norm(target - p) < 1e-9:
            raise ConfigError("--at: the camera sits on its target; cannot aim it")
        aims = (target - p)[None]
    cam = Camera("camera", p) if camera is None else camera
    views = camera_views(Layout((cam,)), lab, target, fov_deg)
    if fov_deg is not None:
        aims = views.aims  # about the camera's own optical axis (towards the target without an aim)
    kw = dict(
        aims=aims,
        fov_deg=fov_deg,
        margin_rad=margin_rad,
        lost=lost,
        rotations=views.rotations,
        fov_rect_deg=views.fov_rect_deg,
        max_range=views.max_range,
    )
    return _explanations(p[None], kw, trials, segments, obstacles, target, fov_deg)[0]


def explain_cameras(
    layout: Layout,
    trials: Trial | Sequence[Trial],
    lab: Lab | None = None,
    *,
    segments: Sequence[Segments] | None = None,
    target=None,
    fov_deg: float | None = None,
) -> dict[str, Explanation]:
    """:func:`explain` for every camera of ``layout`` at once (camera name ->
    :class:`Explanation`): one visibility run over all the cameras, and one per occluder
    alone, instead of those runs for each camera.  Each camera keeps its own model (aim or
    rotation, field of view, range), else the lab's default aimed at ``target`` (else the
    layout's, else the lab's aim point); the same figures as :func:`explain` of each
    camera with ``camera=`` it."""
    if isinstance(trials, Trial):
        trials = [trials]
    trials = list(trials)
    if not trials:
        raise ConfigError("explain: no trials given; expected C3D files")
    if not layout.cameras:
        return {}
    if segments is None:
        body = lab.body if lab is not None else None
        segments = [segments_for(t, body) for t in trials]
    segments = list(segments)
    if target is None:
        target = layout.target if layout.target is not None else (lab.aim_point() if lab is not None else None)
    obstacles = tuple(lab.obstacles) if lab is not None else ()
    views = camera_views(layout, lab, target, fov_deg)
    kw = dict(
        aims=views.aims if fov_deg is not None else None,
        fov_deg=fov_deg,
        margin_rad=0.0,
        lost="both",
        rotations=views.rotations,
        fov_rect_deg=views.fov_rect_deg,
        max_range=views.max_range,
    )
    positions = np.array([np.asarray(c.position, dtype=float) for c in layout.cameras])
    found = _explanations(positions, kw, trials, segments, obstacles, target, fov_deg)
    return {cam.name: e for cam, e in zip(layout.cameras, found)}


class _Tally:
    """One camera's sums over the trials, marker by marker."""

    def __init__(self):
        self.labels: list[str] = []
        self.index: dict[str, int] = {}
        self.frames: list[int] = []
        self.lost: list[int] = []
        self.by_cause: list[dict] = []
        self.blame: list[dict] = []
        self.occluders: dict[tuple[str, str], int] = {}
        self.samples = 0

    def row(self, label: str) -> int:
        if label not in self.index:
            self.index[label] = len(self.labels)
            self.labels.append(label)
            self.frames.append(0)
            self.lost.append(0)
            self.by_cause.append({c: 0 for c in CAUSES})
            self.blame.append({})
        return self.index[label]


def _explanations(positions, kw, trials, segments, obstacles, target, fov_deg) -> list[Explanation]:
    """The explanation of each camera at ``positions`` (K, 3), its views in ``kw`` (the
    keywords of :func:`camplace.visibility.predict_states`)."""
    if len(segments) != len(trials):
        raise ConfigError(f"segments: got {len(segments)} for {len(trials)} trials; expected one per trial")
    causes = list(CAUSES)
    every = sum(CAUSES.values())
    tallies = [_Tally() for _ in range(len(positions))]
    for trial, segs in zip(trials, segments):
        state = predict_states(positions, trial.positions, trial.radius, segments=segs, obstacles=obstacles, **kw)  # (K, F, M)
        present = np.all(np.isfinite(trial.positions), axis=2)
        # each occluder alone: the samples it hides by itself, for every camera at once
        alone = []
        for s in range(segs.n_segments):
            st = predict_states(positions, trial.positions, trial.radius, segments=_one_segment(segs, s), obstacles=(), **kw)
            alone.append((segs.names[s], "segment", present[None] & ((st & CAUSES["body"]) != 0)))
        for ob in obstacles:
            st = predict_states(positions, trial.positions, trial.radius, segments=None, obstacles=(ob,), **kw)
            alone.append((ob.name, "obstacle", present[None] & ((st & CAUSES["obstacle"]) != 0)))
        if segs.facing and segs.host is not None:
            # the facing rule: each sample behind its skin is hidden by its host segment alone
            behind = present[None] & ((state & CAUSES["facing"]) != 0)
            for s in range(segs.n_segments):
                on = segs.host == s
                if on.any():
                    alone.append((f"skin of {segs.names[s]}", "facing", behind & on[None, None, :]))
        for k, tally in enumerate(tallies):
            tally.samples += int(present.sum())
            remaining = present.copy()
            cause_frames = {}
            for c in causes:
                hit = remaining & ((state[k] & CAUSES[c]) != 0)
                cause_frames[c] = hit.sum(axis=0)
                remaining &= ~hit
            lost_m = (present & ((state[k] & every) != 0)).sum(axis=0)
            hidden = [(name, kind, hid[k].sum(axis=0)) for name, kind, hid in alone]
            for m, label in enumerate(trial.labels):
                i = tally.row(label)
                tally.frames[i] += int(present[:, m].sum())
                tally.lost[i] += int(lost_m[m])
                for c in causes:
                    tally.by_cause[i][c] += int(cause_frames[c][m])
                for name, _, per_marker in hidden:
                    n = int(per_marker[m])
                    if n:
                        tally.blame[i][name] = tally.blame[i].get(name, 0) + n
            for name, kind, per_marker in hidden:
                tally.occluders[(name, kind)] = tally.occluders.get((name, kind), 0) + int(per_marker.sum())
    out = []
    for p, tally in zip(positions, tallies):
        markers = [
            MarkerLoss(
                label, tally.frames[i], tally.lost[i], tally.by_cause[i], tuple(sorted(tally.blame[i].items(), key=lambda kv: -kv[1]))
            )
            for i, label in enumerate(tally.labels)
        ]
        markers.sort(key=lambda m: (-(m.lost_pct if m.frames else 0.0), m.label))
        occluders = sorted(((n, k, c) for (n, k), c in tally.occluders.items() if c), key=lambda t: -t[2])
        out.append(
            Explanation(
                position=np.asarray(p, dtype=float),
                target=None if target is None else np.asarray(target, dtype=float),
                fov_deg=None if fov_deg is None else float(fov_deg),
                trials=tuple(t.name for t in trials),
                samples=tally.samples,
                markers=tuple(markers),
                occluders=tuple(occluders),
                causes={c: sum(m.causes[c] for m in markers) for c in causes},
                body=tuple(sg.template for sg in segments),
            )
        )
    return out


__all__ = ["CAUSE_WORDS", "Explanation", "MarkerLoss", "explain", "explain_cameras"]
