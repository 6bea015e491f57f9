"""Layouts side by side: occlusion scores and predicted camera drop-out (``camplace compare``).

:func:`compare` computes the occlusion map once from the trials, scores every layout on
it (:func:`camplace.optimise.evaluate_layout`: occlusion score and percentile per camera,
separation angles between adjacent cameras, measured at the same target for every
layout) and predicts, with the exact finite-distance test of
:mod:`camplace.visibility`, which camera loses which marker in which frame and why:
merged with or hidden by another marker, behind the subject's body (the lab's ``body:``
segments, per trial), behind an obstacle (``obstacles:``), or outside the view.
:func:`camplace.assess.masks.observed_contributions` reads the same picture from a C3D file's camera mask, to
set a prediction beside what a real system recorded (the paper's Figures 3 and 4).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from camplace.body import segments_for
from camplace.config import schema
from camplace.errors import ConfigError
from camplace.io.calibration import read_layout
from camplace.io.lab import camera_model_entries
from camplace.io.layout import check_layout
from camplace.mapping.occlusion import lab_for, map_for
from camplace.model import Body, Box, JumpFigures, Lab, Layout, OcclusionMap, Segments, Trial
from camplace.optimise import evaluate_layout, installer_info
from camplace.optimise.coverage import widest_angles
from camplace.optimise.failure import single_failures
from camplace.optimise.fov import ViewCost
from camplace.visibility import CAUSES, MIN_CAMERAS, Visibility, label_index, visibility
from camplace.visibility.jumps import JUMP_MM, check_jump_mm, layout_jumps
from camplace.visibility.predict import camera_model_text

#: Metres: a default lab's room is grown to this much beyond the layouts' cameras.
ROOM_MARGIN = 0.1


@dataclass(frozen=True)
class Comparison:
    """What :func:`compare` found.

    ``layouts`` are the layouts as scored on ``omap`` (each camera's ``score`` and
    ``percentile``; ``info``, an :class:`~camplace.model.EvaluationInfo`, holds the summed
    score, separations and violations),
    ``sources`` where each came from, ``visibility`` the predicted visibility of each
    over all ``trials``, ``marker`` the marker the bar graphs follow, ``lab`` the lab
    used (a default one, grown to hold the cameras, when none was given), ``body`` per
    trial the body segments tested (template, segment names, segments not formed; None
    for a trial without body segments), ``jumps`` per layout the predicted trajectory
    jumps at every change of a marker's camera set (from the same visibility).
    """

    layouts: tuple[Layout, ...]
    sources: tuple[str, ...]
    visibility: tuple[Visibility, ...]
    omap: OcclusionMap
    lab: Lab
    marker: str
    trials: tuple[str, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)
    body: tuple[dict | None, ...] = field(default_factory=tuple)
    # held-out trials and triangulation angles (the coverage objective's figures)
    solved_on: tuple[tuple[str, ...], ...] = field(default_factory=tuple)
    angles: tuple[np.ndarray, ...] = field(default_factory=tuple)
    # the predicted trajectory jumps of each layout (camplace.visibility.jumps)
    jumps: tuple[JumpFigures, ...] = field(default_factory=tuple)

    def by_trial(self) -> list[dict]:
        """Per layout and trial: whether the layout was solved on the trial ("solved on")
        or the trial is held out ("checked on"), marker-frames below 2 and 3 cameras,
        transitions and the widest-angle share below 30 degrees."""
        out = []
        failures = self.failures()
        for i, (layout, vis) in enumerate(zip(self.layouts, self.visibility)):
            solved = set(self.solved_on[i]) if i < len(self.solved_on) else set()
            n = vis.n_seeing()
            continues = np.zeros(vis.n_frames, dtype=bool)
            continues[1:] = vis.segment[1:] == vis.segment[:-1]
            both = continues[1:, None] & vis.valid[1:] & vis.valid[:-1]
            flips = ((vis.seen[:, 1:] != vis.seen[:, :-1]) & both[None]).sum(axis=(0, 2))  # (F - 1,) by the later frame
            for t, name in enumerate(vis.trials):
                rows = vis.segment == t
                valid = vis.valid[rows]
                ang = self.angles[i][rows] if i < len(self.angles) else np.full(valid.shape, np.nan)
                fin = ang[np.isfinite(ang)]
                out.append(
                    {
                        "layout": layout.name,
                        "trial": name,
                        "role": "solved on" if name in solved else "checked on",
                        "marker_frames": int(valid.sum()),
                        "below_2": int((valid & (n[rows] < MIN_CAMERAS)).sum()),
                        "below_3": int((valid & (n[rows] < MIN_CAMERAS + 1)).sum()),
                        "transitions": int(flips[rows[1:]].sum()),
                        "widest_angle_below_30_pct": _num(100.0 * np.mean(fin < 30.0)) if len(fin) else None,
                        # the failure of one camera, on this trial alone
                        "failure_worst": failures[i]["trials"][name]["worst"],
                        "failure_worst_loss": failures[i]["trials"][name]["worst_loss"],
                    }
                )
        return out

    @property
    def min_cameras(self) -> int:
        """N of the one-failure figures: the lab's ``separation.min_cameras`` (default 2)."""
        return int(getattr(self.lab, "min_cameras", MIN_CAMERAS) or MIN_CAMERAS)

    def failures(self) -> list[dict]:
        """Per layout, the failure of one camera (:func:`camplace.optimise.failure.single_failures`
        over all trials, with ``trials`` per trial): marker-frames below N cameras with
        every camera working and with each one removed, and the worst camera."""
        return [
            {"layout": layout.name, **single_failures(vis, self.min_cameras, by_trial=True).to_dict()}
            for layout, vis in zip(self.layouts, self.visibility)
        ]

    def triangulation(self) -> list[dict]:
        """Per layout, the distribution of the widest angle between two cameras seeing each
        marker-frame [degrees]: percentiles 10, 25, 50, 75, 90 and the share below 30."""
        out = []
        for i, layout in enumerate(self.layouts):
            ang = self.angles[i] if i < len(self.angles) else np.zeros((0,))
            fin = ang[np.isfinite(ang)]
            row = {"layout": layout.name, "marker_frames_with_2": int(len(fin))}
            for q in (10, 25, 50, 75, 90):
                row[f"p{q}_deg"] = _num(np.percentile(fin, q), 1) if len(fin) else None
            row["below_30_pct"] = _num(100.0 * np.mean(fin < 30.0)) if len(fin) else None
            out.append(row)
        return out

    def headline(self) -> list[dict]:
        """One row per layout: the figures of the comparison table."""
        rows = []
        failures = self.failures()
        for layout, vis, fail in zip(self.layouts, self.visibility, failures):
            s = layout.info
            loss = vis.camera_loss_percent()
            below = vis.frames_below()
            below3 = vis.frames_below(MIN_CAMERAS + 1)
            by_cause = vis.below_by_cause()
            reasons = vis.reasons()
            n_samples = int(vis.valid.sum()) * vis.n_cameras
            tr = vis.transitions()
            hole = vis.longest_unreconstructed()
            m = vis.marker_index(self.marker)
            rows.append(
                {
                    "layout": layout.name,
                    "cameras": len(layout.cameras),
                    "occlusion_score": _num(s.objective, 6),
                    "min_separation_deg": _num(s.min_separation_found, 1),
                    "separation_violations": len(s.violations),
                    "frames_losing_a_marker_pct_mean": _num(np.nanmean(loss)) if np.isfinite(loss).any() else None,
                    "frames_losing_a_marker_pct_max": _num(np.nanmax(loss)) if np.isfinite(loss).any() else None,
                    "marker_frames_below_2": int(below.sum()),
                    "marker_frames_below_3": int(below3.sum()),
                    "marker_frames_below_2_by_cause": {k: int(v.sum()) for k, v in by_cause.items()},
                    "frames_with_a_marker_below_2": int((vis.valid & (vis.n_seeing() < MIN_CAMERAS)).any(axis=1).sum()),
                    "lost_samples": {k: int(v.sum()) for k, v in reasons.items()},
                    "lost_samples_pct": {k: _num(100.0 * v.sum() / n_samples) if n_samples else None for k, v in reasons.items()},
                    "transitions": int(tr.sum()),
                    **_jump_columns(self.jumps[len(rows)] if len(rows) < len(self.jumps) else None),
                    "longest_unreconstructed": int(hole.max()) if len(hole) else 0,
                    "marker": self.marker,
                    "marker_frames_below_2_chosen": int(below[m]),
                    "marker_transitions_chosen": int(tr[:, m].sum()),
                    # the failure of one camera (N = the lab's min_cameras)
                    "failure_min_cameras": fail["min_cameras"],
                    "failure_below": fail["below"],
                    "failure_worst": fail["worst"],
                    "failure_worst_below": fail["worst_below"],
                    "failure_worst_loss": fail["worst_loss"],
                }
            )
        return rows

    def summary(self) -> dict:
        """Plain data (JSON-ready): the table, and per layout its cameras and figures."""
        layouts = []
        for layout, source, vis in zip(self.layouts, self.sources, self.visibility):
            s = layout.info
            table = s.cameras
            v = vis.summary()
            per_cam = {c["name"]: c for c in v["cameras"]}
            cams = []
            for cam in layout.cameras:
                info = installer_info(cam, self.lab, layout.target)
                row = table.get(cam.name)
                cams.append(
                    {
                        "name": cam.name,
                        "position": [_num(x, 4) for x in cam.position],
                        "surface": cam.surface or None,
                        "kept": bool(cam.kept),
                        "height_m": _num(info["height_m"], 2),
                        "score": _num(cam.score, 6),
                        "percentile": _num(cam.percentile, 1),
                        "azimuth_deg": _num(row.azimuth_deg if row is not None else float("nan"), 1),
                        "view": vis.views[len(cams)] if vis.views else None,
                        "model": _model_info(cam, self.lab),
                        "neighbours": [{"name": n.name, "deg": _num(n.deg, 1)} for n in (row.neighbours if row is not None else ())],
                        **{
                            k: per_cam[cam.name][k]
                            for k in ("frames_losing_a_marker_pct", "lost_samples", "lost_samples_pct", "transitions")
                        },
                    }
                )
            layouts.append(
                {
                    "name": layout.name,
                    "source": source,
                    "occlusion_score": _num(s.objective, 6),
                    "min_separation_deg": _num(s.min_separation_found, 1),
                    "separation": s.separation,
                    "violations": [
                        {"cameras": list(x.cameras), "deg": _num(x.deg, 1), "min_deg": _num(x.min_deg, 1), "rule": x.rule}
                        for x in s.violations
                    ],
                    "cameras": cams,
                    "markers": v["markers"],
                    "totals": v["totals"],
                    "jumps": self.jumps[len(layouts)].to_dict() if len(layouts) < len(self.jumps) else None,
                }
            )
        vis0 = self.visibility[0]
        return {
            "lab": self.lab.source or self.lab.name or "default lab",
            "trials": list(self.trials),
            "frames": vis0.n_frames,
            "marker": self.marker,
            "merge_margin_deg": _num(vis0.merge_margin_deg, 6),
            "fov_deg": vis0.fov_deg,
            "camera_model": None
            if not self.lab.camera.is_set
            else {
                "fov": None if self.lab.camera.fov_deg is None else list(self.lab.camera.fov_deg),
                "max_range": self.lab.camera.max_range,
            },
            "lost_rule": vis0.lost_rule,
            "causes": list(CAUSES),
            "body": [None if b is None else dict(b) for b in self.body],
            "obstacles": [o.name for o in self.lab.obstacles],
            "inside_obstacles": dict(vis0.inside_obstacles),
            "table": self.headline(),
            "by_trial": self.by_trial(),
            "triangulation": self.triangulation(),
            "failures": [{k: v for k, v in f.items() if k != "trials"} for f in self.failures()],
            "layouts": layouts,
            "notes": list(self.notes),
        }


def _model_info(cam, lab: Lab) -> dict | None:
    """A camera's own model as plain data (None without one): the keys of its file entry
    (:func:`camplace.io.lab.camera_model_entries`) and the line reports show."""
    if not cam.has_model and not math.isfinite(cam.residual_mm):
        return None
    return {**camera_model_entries(cam, lab.up), "text": camera_model_text(cam, lab)}


def _num(x, nd: int = 3):
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return None if not math.isfinite(x) else round(x, nd)


def _unique_names(layouts: list[Layout], sources: list[str]) -> list[Layout]:
    """Give layouts that share a name (two solve outputs are both 'recommended') their
    file's stem, else its folder and stem, else their name numbered by position."""
    base = [l.name or Path(s).stem or f"layout{i + 1}" for i, (l, s) in enumerate(zip(layouts, sources))]

    def duplicated(names):
        return [i for i, n in enumerate(names) if names.count(n) > 1]

    names = list(base)
    for rename in (
        lambda i: Path(sources[i]).stem if sources[i] else base[i],
        lambda i: f"{Path(sources[i]).parent.name}/{Path(sources[i]).stem}" if sources[i] else base[i],
        lambda i: f"{base[i]} ({i + 1})",
    ):
        dup = duplicated(names)
        if not dup:
            break
        for i in dup:
            names[i] = rename(i)
    return [replace(l, name=n) for l, n in zip(layouts, names)]


def _room_holding(lab: Lab, layouts: Sequence[Layout]) -> tuple[Lab, str | None]:
    """The default lab grown, if need be, so that every camera is inside its room."""
    pos = np.concatenate([l.positions for l in layouts]) if layouts else np.zeros((0, 3))
    if not len(pos) or lab.room.contains(pos).all():
        return lab, None
    lo = np.minimum(lab.room.lo, pos.min(axis=0) - ROOM_MARGIN)
    hi = np.maximum(lab.room.hi, pos.max(axis=0) + ROOM_MARGIN)
    k = "xyz".index(lab.up)
    lo[k] = min(lab.room.lo[k], pos[:, k].min())  # the floor stays where it is unless a camera is below it
    room = Box(np.round(lo, 2), np.round(hi, 2))
    note = (
        "the default room was grown to hold the layouts' cameras: "
        + " ".join(f"{a} [{a0:.2f}, {a1:.2f}]" for a, a0, a1 in zip("xyz", room.lo, room.hi))
        + " m"
    )
    return replace(lab, room=room), note


def body_segments(trial: Trial, body: Body) -> Segments:
    """The body segments of ``trial`` under the lab's ``body:`` section
    (:func:`camplace.body.segments_for`)."""
    return segments_for(trial, body)


def _body_info(seg: Segments | None) -> dict | None:
    if seg is None:
        return None
    return {"template": seg.template, "segments": list(seg.names), "not_formed": [list(x) for x in seg.not_formed]}


def load_layouts(
    paths: Sequence, lab: Lab | None = None, *, axes_from: Lab | None = None, notes: list | None = None
) -> tuple[list[Layout], list[str]]:
    """Read layout files (or lab files, whose cameras are the layout, or calibration
    files, recognised by content: :func:`camplace.io.calibration.read_layout`); names
    made unique.  ``axes_from``: without ``lab``, the lab whose up axis and target a
    calibration is read with; ``notes`` (a list) receives the calibrations' notes."""
    layouts, sources = [], []
    for p in paths:
        if isinstance(p, Layout):
            layouts.append(p)
            sources.append("")
        else:
            # a camera outside the given lab's room is refused below, with the others
            got = read_layout(p, lab, outside="ignore", axes_from=axes_from)
            layouts.append(got.layout)
            sources.append(got.source)
            if notes is not None:
                notes.extend(got.notes)
    return _unique_names(layouts, sources), sources


def compare(
    layouts: Sequence,
    trials: Sequence[Trial] | Trial,
    lab: Lab | None = None,
    *,
    omap: OcclusionMap | None = None,
    marker: str | None = None,
    merge_margin_deg: float | None = None,
    merge_margin_px: float | None = None,
    resolution_px: float | None = None,
    fov_deg: float | None = None,
    lost: str = schema.default("--lost"),
    spacing: float | None = None,
    statistic: str = schema.default("--statistic"),
    separation: str | None = None,
    min_separation_deg: float | None = None,
    weights=None,
    normalise: bool | None = None,
    layers=None,
    progress=None,
    segments: Sequence[Segments | None] | None = None,
    jump_mm: float = JUMP_MM,
) -> Comparison:
    """Score and predict the drop-out of several layouts on the same trials.

    Parameters
    ----------
    layouts : sequence of Layout or path
        The layouts (layout YAML files, or lab files whose ``cameras:`` are the layout).
    trials : Trial or sequence of Trial
        The recordings: the map is made from them (once), and each layout's visibility
        is predicted over all of them.
    lab : Lab, optional
        The lab; by default the one around the movement
        (:func:`camplace.mapping.occlusion.lab_for`), grown to hold every camera (as is a
        default lab given: ``lab.is_default``).
    omap : OcclusionMap, optional
        A map made earlier with the same lab (skips mapping).
    marker : str, optional
        The marker the bar graphs follow; default the one lost most (the largest summed
        % of its frames lost, over the cameras of all layouts).
    merge_margin_deg, merge_margin_px, resolution_px, fov_deg, lost
        As for :func:`camplace.visibility.visibility`.
    spacing, statistic, separation, min_separation_deg
        As for :func:`camplace.optimise.evaluate_layout`.
    weights, normalise, layers, progress
        As for :func:`camplace.mapping.occlusion.occlusion_map` (``layers`` also picks the layers
        a given map counts).
    segments : sequence of (Segments or None), optional
        The body segments of each trial; by default made from ``lab.body``
        (:func:`body_segments`).  The lab's obstacles are always tested.
    jump_mm : float
        Threshold [mm] of a large predicted trajectory jump (``--jump-mm``).

    Returns
    -------
    Comparison
    """
    jump_mm = check_jump_mm(jump_mm)  # before any mapping
    if isinstance(trials, Trial):
        trials = [trials]
    trials = list(trials)
    if not trials:
        raise ConfigError("compare: no trials given; expected C3D files")
    if not layouts:
        raise ConfigError("compare: no layouts given; expected layout files (or lab files with cameras)")
    notes = []
    lab = lab_for(trials, lab)
    if lab.is_default:
        # a made-up room: the layouts are read without it, then it grows to hold their cameras
        loaded, sources = load_layouts(layouts, None, axes_from=lab, notes=notes)
        lab, note = _room_holding(lab, loaded)
        if note:
            notes.append(note)
        for layout, source in zip(loaded, sources):  # read before their lab was known
            check_layout(layout, lab, source)
    else:
        loaded, sources = load_layouts(layouts, lab, notes=notes)
        for layout, source in zip(loaded, sources):
            outside = ~lab.room.contains(layout.positions, tol=1e-9)
            if outside.any():
                cam = layout.cameras[int(np.argmax(outside))]
                raise ConfigError(
                    f"{source or layout.name}: camera {cam.name} at {[round(float(x), 3) for x in cam.position]} is outside "
                    f"the room of {lab.source or 'the lab'}; expected a point inside it"
                )
    solved_on = tuple(tuple(str(t) for t in (l.info.solved_on if l.info is not None else ())) for l in loaded)
    if segments is None:
        segments = [body_segments(t, lab.body) for t in trials]
    else:
        segments = list(segments)
        if len(segments) != len(trials):
            raise ConfigError(f"compare: {len(segments)} segment sets given for {len(trials)} trials; expected one per trial")
    # the map counts the same segments the visibility test uses
    given = segments if all(s is not None for s in segments) else None
    _, omap = map_for(
        trials if omap is None else omap,
        lab,
        weights=weights,
        normalise=normalise,
        layers=layers,
        segments=given,
        progress=progress,
    )
    notes.extend(omap.notes)
    # as camplace evaluate scores: the map, and the samples outside the lab's camera model
    view = ViewCost.of_lab(trials, lab, None, weights, omap.normalised)
    scored = [
        evaluate_layout(
            layout,
            omap,
            lab,
            spacing=spacing,
            statistic=statistic,
            separation=separation,
            min_separation_deg=min_separation_deg,
            view=view,
        )
        for layout in loaded
    ]
    scored = [replace(s, name=l.name, target=l.target if l.target is not None else s.target) for s, l in zip(scored, loaded)]
    vis = tuple(
        visibility(
            layout,
            trials,
            lab=lab,
            merge_margin_deg=merge_margin_deg,
            merge_margin_px=merge_margin_px,
            resolution_px=resolution_px,
            fov_deg=fov_deg,
            lost=lost,
            segments=segments,
            obstacles=lab.obstacles,
            warn=False,  # the map warns about overlapping pairs and markers inside obstacles
        )
        for layout in scored
    )
    for name, k in vis[0].inside_obstacles:
        if k:
            notes.append(f"obstacle {name}: {k} marker samples are inside it and were left out of its shadow")
    return comparison_of(
        scored, sources, vis, trials, lab, omap, segments, marker=marker, notes=notes, solved_on=solved_on, jump_mm=jump_mm
    )


def _jump_columns(jumps: JumpFigures | None) -> dict:
    """The comparison table's jump figures: the threshold, the marker-frames above it
    and the changes with a predicted jump, their median and 95th percentile [mm]."""
    if jumps is None:
        return {"jump_mm": None, "jumps_above": None, "jump_transitions": None, "jump_median_mm": None, "jump_p95_mm": None}
    return {
        "jump_mm": jumps.threshold_mm,
        "jumps_above": jumps.above_threshold,
        "jump_transitions": jumps.transitions,
        "jump_median_mm": jumps.median_mm,
        "jump_p95_mm": jumps.p95_mm,
    }


def comparison_of(
    layouts: Sequence[Layout],
    sources: Sequence[str],
    visibilities: Sequence[Visibility],
    trials: Sequence[Trial],
    lab: Lab,
    omap: OcclusionMap,
    segments: Sequence[Segments | None],
    *,
    marker: str | None = None,
    notes: Sequence[str] = (),
    solved_on: Sequence[tuple[str, ...]] = (),
    triangulation: bool = True,
    jump_mm: float = JUMP_MM,
) -> Comparison:
    """The :class:`Comparison` of ``layouts`` as scored on ``omap``
    (:func:`camplace.optimise.evaluate_layout`), with their predicted ``visibilities``
    over ``trials`` (tested with the body ``segments`` of each): the marker the bar
    graphs follow (``marker``, default the one lost most over every layout's cameras),
    the widest triangulation angles (``triangulation``; without them the
    triangulation figures are left empty), the body segments tested and the predicted
    trajectory jumps (threshold ``jump_mm`` [mm]).
    :func:`compare` ends here, and so does ``camplace view`` for the layout being
    edited (its panel shows no triangulation figure)."""
    vis = tuple(visibilities)
    if marker is None:
        total = sum(np.nan_to_num(v.marker_loss_percent(), nan=0.0).sum(axis=0) for v in vis)
        marker = vis[0].labels[int(np.argmax(total))]
    else:
        marker = vis[0].labels[label_index(vis[0].labels, marker, ", ".join(t.name for t in trials))]
    angles = (
        tuple(
            np.concatenate([widest_angles(layout.positions, t.positions, v.seen[:, v.segment == j]) for j, t in enumerate(trials)])
            for layout, v in zip(layouts, vis)
        )
        if triangulation
        else ()
    )
    return Comparison(
        layouts=tuple(layouts),
        sources=tuple(sources),
        visibility=vis,
        omap=omap,
        lab=lab,
        marker=marker,
        trials=tuple(t.name for t in trials),
        notes=tuple(notes),
        body=tuple(_body_info(s) for s in segments),
        solved_on=tuple(solved_on),
        angles=angles,
        jumps=tuple(layout_jumps(v, layout, list(trials), lab, jump_mm) for layout, v in zip(layouts, vis)),
    )
