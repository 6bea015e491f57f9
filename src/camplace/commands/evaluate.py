"""``camplace evaluate``: score a layout the user gives."""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import replace

from camplace.assess.masks import mask_agreement
from camplace.commands._inputs import map_inputs, read_lab, read_layout_input, view_cost
from camplace.commands._outputs import check_folder
from camplace.commands.manifest import check_replace, manifest_for
from camplace.commands.options import MapOptions, ScoreOptions, TrialSelection
from camplace.commands.solve import SolveResult, report_inputs, write_solve_outputs
from camplace.errors import CamplaceWarning
from camplace.model import Layout
from camplace.optimise import evaluate_layout, mounting_problems
from camplace.optimise.failure import layout_visibility, single_failures
from camplace.visibility.jumps import layout_jumps


def run_evaluate(
    layout,
    trials: Sequence = (),
    *,
    lab=None,
    map_file=None,
    select: TrialSelection = TrialSelection(),
    mapping: MapOptions = MapOptions(),
    score: ScoreOptions = ScoreOptions(),
    out=None,
    progress=None,
    force: bool = False,
) -> SolveResult:
    """What ``camplace evaluate`` does: score ``layout`` on the map of the trials (or
    ``map_file``) and, given ``out``, write the same set of files as
    :func:`~camplace.commands.run_solve`.

    ``layout`` is a Layout, a layout file, a lab file whose cameras are the layout, or a
    calibration file (Vicon ``.xcp``, Qualisys ``.qca.txt``, OptiTrack ``.mcal``,
    recognised by its content; :func:`camplace.io.calibration.read_layout`): its cameras
    keep their own orientation, field of view and residual, and a camera outside the
    room is a warning.  When the trials carry a camera mask and the layout is a
    calibration, the result's ``agreement`` says per camera how well the predicted lost
    samples agree with the observed drop-out (:func:`camplace.assess.masks.mask_agreement`,
    cameras matched by their order in the file).

    The result's ``layout.info`` (an :class:`~camplace.model.EvaluationInfo`) holds the
    summed score, the separations, the pairs closer than the minimum (``violations``)
    and, with trials, the failure of one camera and the predicted trajectory jump at
    every change of a marker's camera set (``jumps``, threshold ``score.jump_mm``), both
    from one visibility run.  ``force`` replaces the results of
    another command in ``out`` (refused by default).
    """
    check_folder(out)
    check_replace(out, "evaluate", force)
    manifest = manifest_for("evaluate", {"layout": layout, "trial": list(trials), "lab": lab, "map": map_file})
    # with a lab, the layout is read (and refused) before any mapping
    lab = read_lab(lab)
    given = read_layout_input(layout, lab) if lab is not None else None
    inputs, omap = map_inputs(trials, lab, map_file, select, mapping, score, progress)
    if given is None:
        given = read_layout_input(layout, inputs.lab)
    if not inputs.lab.is_default:  # the lab's own mounting rules, not the default room's
        for text in mounting_problems(given.layout.cameras, omap, inputs.lab):
            warnings.warn(f"{given.source}: {text}", CamplaceWarning, stacklevel=2)
    view = view_cost(score, mapping, inputs, omap)
    _warn_if_long(given, inputs.trials)
    t0 = time.perf_counter()
    scored = evaluate_layout(given.layout, omap, inputs.lab, **score.evaluate_kwargs(), view=view)
    agreement = _agreement(given, scored, inputs, score)
    if inputs.trials and scored.cameras:  # the failure of one camera and the jumps, from one visibility run
        trials = list(inputs.trials)
        vis = layout_visibility(scored, trials, inputs.lab, fov_deg=score.fov)
        failure = single_failures(vis, inputs.lab.min_cameras)
        jumps = layout_jumps(vis, scored, trials, inputs.lab, score.jump_mm)
        scored = replace(scored, info=replace(scored.info, failure=failure, jumps=jumps))
    elapsed = time.perf_counter() - t0
    table = report_inputs(inputs.lab, omap, select, map_file, score.fov)
    notes = inputs.notes + given.notes
    if given.calibration is not None:
        cal = given.calibration
        table = table | {
            "layout": f"{given.source} ({cal.vendor} calibration, {len(cal.cameras)} cameras, rotations read as {cal.convention})"
        }
    elif not isinstance(layout, Layout):
        table = table | {"layout": given.source}
    if agreement is not None:
        notes = notes + agreement.notes
    solved = set(given.layout.info.solved_on if given.layout.info is not None else ())
    if solved and inputs.trials:  # the layout says what it was solved on: tell held-out trials apart
        names = [t.name for t in inputs.trials]
        table = table | {
            "solved on": ", ".join(n for n in names if n in solved) or "none of these trials",
            "checked on (held out)": ", ".join(n for n in names if n not in solved) or "none",
        }
    written = ()
    if out is not None:
        written = write_solve_outputs(
            out,
            omap,
            inputs.lab,
            scored,
            table,
            f"camplace: layout {scored.name}",
            mapping.scale,
            trials=inputs.trials,
            fov=score.fov,
            calibration=given.calibration,
            agreement=agreement,
            manifest=manifest,
            force=force,
        )
    return replace(
        SolveResult(inputs.lab, inputs.trials, omap, scored, elapsed, table, notes, written),
        calibration=given.calibration,
        agreement=agreement,
    )


#: What scoring costs a camera and a marker sample [s], the one-camera failure included:
#: about 60 ms a camera on the 10,920 samples of the bundled walk01.c3d (2-core machine).
SECONDS_PER_CAMERA_SAMPLE = 5.5e-6
#: Scoring longer than this is announced before it starts [s].
LONG_SCORING_S = 30.0


def _warn_if_long(given, trials) -> None:
    """Say before it starts when scoring will take a while: many cameras on long trials."""
    samples = sum(int(t.positions.shape[0]) * int(t.positions.shape[1]) for t in trials)
    seconds = SECONDS_PER_CAMERA_SAMPLE * len(given.layout.cameras) * samples
    if seconds > LONG_SCORING_S:
        warnings.warn(
            f"{given.source}: scoring {len(given.layout.cameras)} cameras on {samples:,} marker samples takes about "
            f"{seconds:.0f} s; fewer trials or --frames (a stride) make it quicker",
            CamplaceWarning,
            stacklevel=3,
        )


def _agreement(given, layout, inputs, score):
    """Per camera, predicted against observed drop-out, for a calibration's cameras and
    the trials with a camera mask (None otherwise)."""
    if not given.mask_order or not inputs.trials or all(t.camera_mask is None for t in inputs.trials):
        return None

    return mask_agreement(layout, inputs.trials, given.mask_order, lab=inputs.lab, fov_deg=score.fov)


def _num(x, nd=4):
    import math

    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return round(x, nd) if math.isfinite(x) else None


def cameras_summary(layout: Layout) -> list[dict]:
    """Plain data (JSON-ready) of a layout's cameras: name, position, surface, kept,
    score, percentile, optical axis, field of view and residual."""
    num = _num
    cams = []
    for cam in layout.cameras:
        axis = None if cam.rotation is None else [num(v) for v in cam.rotation[:, 2]]
        cams.append(
            {
                "name": cam.name,
                "position": [num(v) for v in cam.position],
                "surface": cam.surface or None,
                "kept": bool(cam.kept),
                "score": num(cam.score, 6),
                "percentile": num(cam.percentile, 1),
                "optical_axis": axis,
                "fov_deg": None if cam.fov_deg is None else [num(v, 3) for v in cam.fov_deg],
                "residual_mm": num(cam.residual_mm),
            }
        )
    return cams


def evaluate_summary(result: SolveResult) -> dict:
    """Plain data (JSON-ready) of an evaluation: the layout's cameras (position, surface,
    score, percentile, optical axis, field of view, residual), the summed score, the
    separation violations, the calibration it came from, the agreement with the
    camera mask (None when there is none) and, with trials, the failure of one camera
    (:func:`camplace.optimise.failure.single_failures`) and the predicted trajectory
    jumps (:func:`camplace.visibility.jumps.layout_jumps`; both None without trials)."""
    from camplace.commands.solve import calibration_summary

    num = _num
    layout = result.layout
    s = layout.info
    return {
        "layout": layout.name,
        "lab": result.lab.source or result.lab.name or "default lab",
        "occlusion_score": num(s.objective, 6),
        "min_separation_deg": num(s.min_separation_deg, 1),
        "min_separation_found": num(s.min_separation_found, 1),
        "violations": [{"cameras": list(v.cameras), "deg": num(v.deg, 1)} for v in s.violations],
        "cameras": cameras_summary(layout),
        "calibration": calibration_summary(result.calibration),
        "agreement": None if result.agreement is None else result.agreement.summary(),
        "failure": None if s.failure is None else s.failure.to_dict(),
        "jumps": None if s.jumps is None else s.jumps.to_dict(),
        "notes": list(result.notes),
    }


def solve_summary(result: SolveResult) -> dict:
    """Plain data (JSON-ready) of a solve, in the shape of :func:`evaluate_summary`: the
    layout's cameras, the solver's status, objective, gap and time, the candidates, the
    separations, the next best layouts and the notes."""
    num = _num
    layout = result.layout
    s = layout.info
    return {
        "layout": layout.name,
        "lab": result.lab.source or result.lab.name or "default lab",
        "objective_kind": getattr(s, "objective_kind", None),
        "status": s.status,
        "objective": num(s.objective, 6),
        "gap": num(s.gap, 6),
        "time_s": num(result.elapsed, 3),
        "solver": s.solver,
        "n_candidates": int(s.n_candidates),
        "min_separation_deg": num(s.min_separation_deg, 1),
        "min_separation_found": num(s.min_separation_found, 1),
        "cameras": cameras_summary(layout),
        "alternatives": [{"cost": num(a.cost, 6), "relative": num(a.relative, 6), "moved": list(a.moved)} for a in s.alternatives],
        "notes": list(result.notes),
    }
