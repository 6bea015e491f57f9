"""``camplace solve``: recommend where K cameras go."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from camplace import __version__
from camplace.assess.explain import explain_cameras
from camplace.body import segments_for
from camplace.commands._inputs import map_inputs, read_lab, view_cost
from camplace.commands._outputs import LAB_DEFAULT, body_words, check_folder, lab_default_text, results
from camplace.commands.manifest import MANIFEST, Manifest, check_replace, manifest_for
from camplace.commands.options import STATISTICS, MapOptions, ScoreOptions, SolveOptions, TrialSelection
from camplace.errors import ConfigError
from camplace.io.calibration.convert import cameras_outside
from camplace.io.layout import save_layout
from camplace.io.mapfile import save_map
from camplace.model import CoverageInfo, EvaluationInfo, Lab, Layout, OcclusionMap, SolveInfo, Trial
from camplace.model import Layout as _Layout
from camplace.optimise import build_candidates, installer_info
from camplace.optimise.coverage import layout_coverage
from camplace.optimise.dispatch import solve
from camplace.visibility import visibility
from camplace.visibility.predict import view_text

#: What ``run_solve`` and ``run_evaluate`` write into ``out``.
OUTPUTS = ("map.png", "plan.png", "occlusion.npz", "layout.yaml", "report.html", LAB_DEFAULT, MANIFEST)


@dataclass(frozen=True)
class SolveResult:
    """What :func:`run_solve` (or :func:`~camplace.commands.run_evaluate`) did.

    ``layout`` the recommended (or scored) layout, its ``info`` how it was found (status,
    objective, gap, alternatives...: :class:`~camplace.model.SolveInfo`,
    :class:`~camplace.model.CoverageInfo` or :class:`~camplace.model.EvaluationInfo`); ``elapsed`` [s] the solve (or scoring) time;
    ``inputs`` the report's inputs table; ``trials`` empty when a map file was given.
    """

    lab: Lab
    trials: tuple[Trial, ...]
    omap: OcclusionMap
    layout: Layout
    elapsed: float
    inputs: dict
    notes: tuple[str, ...] = ()
    written: tuple[Path, ...] = field(default_factory=tuple)
    #: the calibration the cameras came from (``evaluate`` of a calibration file,
    #: ``solve --keep-from``), else None
    calibration: object = None
    #: ``evaluate``: predicted against observed drop-out per camera
    #: (:class:`~camplace.assess.masks.MaskAgreement`), None without a camera mask
    agreement: object = None


def _model_words(lab: Lab) -> str:
    return view_text(lab.camera.fov_deg, lab.camera.max_range)


def report_inputs(lab: Lab, omap: OcclusionMap, select: TrialSelection, map_arg, fov=None) -> dict:
    """The inputs table of a solve or evaluate report."""
    import os

    inputs = {
        "lab": lab.source or "default lab around the recorded movement",
        "trials": ", ".join(t[1] or t[0] for t in omap.trials),
        **select.report(),
        "map cell [m]": next(iter(omap.surfaces.values())).surface.cell,
        "cones": f"{omap.n_cones:,}",
        "layers counted": ", ".join(omap.layers),
        "body template": body_words(omap),
        "field of view [°]": "unlimited" if fov is None else f"{fov:g} (candidates pay for the samples outside it)",
        **(
            {
                "default camera model": f"{_model_words(lab)} (candidates and cameras without their own; "
                "candidates pay for the samples outside it)"
            }
            if lab.camera.is_set
            else {}
        ),
        "normalised": omap.normalised,
        "camplace": __version__,
    }
    if map_arg is not None:
        inputs["map"] = os.fspath(map_arg) if not isinstance(map_arg, OcclusionMap) else "given"
    return inputs


def run_solve(
    trials: Sequence = (),
    *,
    request: SolveOptions,
    lab=None,
    map_file=None,
    select: TrialSelection = TrialSelection(),
    mapping: MapOptions = MapOptions(),
    score: ScoreOptions = ScoreOptions(),
    out=None,
    progress=None,
    keep_from=None,
    force: bool = False,
) -> SolveResult:
    """What ``camplace solve`` does: map (or read a map), solve, and given ``out`` write
    ``layout.yaml``, ``report.html``, ``map.png``, ``plan.png``, ``occlusion.npz`` (and
    ``lab-default.yaml``) as one set.

    Parameters
    ----------
    trials : sequence of path or Trial
        C3D files; none when ``map_file`` is given.
    request : SolveOptions
        Cameras, kept ones, solver, time limit, alternatives.
    lab : path, Lab or None
        The lab (needed with ``map_file``); None for a default lab around the movement.
    map_file : path or OcclusionMap, optional
        A map from ``camplace map`` instead of the trials.
    select, mapping, score
        Trial selection; map options; candidate spacing, statistic and separation.
    out : path, optional
        Results folder, replaced as a unit.
    progress : callable(done, total, what), optional
        Called as frames are mapped.
    keep_from : path or Layout, optional
        The lab's current cameras: a calibration file (Vicon ``.xcp``, Qualisys
        ``.qca.txt``, OptiTrack ``.mcal``, recognised by content) or a layout / lab YAML
        file.  Its cameras replace the lab's; all of them stay where they are, or only
        those ``request.keep`` names (names or globs); ``request.cameras`` counts them.
        A kept camera outside the room is an error.
    force : bool
        Replace the results of another command in ``out`` (refused by default).
    """
    check_folder(out)
    check_replace(out, "solve", force)
    manifest = manifest_for("solve", {"trial": list(trials), "lab": lab, "map": map_file, "keep-from": keep_from})
    kept_from = None
    if keep_from is not None:
        lab = read_lab(lab) if lab is not None else None  # read once, to check the file before any mapping
        if lab is not None:
            kept_from = _keep_from(keep_from, lab, request.keep)
    inputs, omap = map_inputs(trials, lab, map_file, select, mapping, score, progress)
    notes = inputs.notes
    keep = request.keep
    if keep_from is not None:
        if kept_from is None:  # the default lab: known only now
            kept_from = _keep_from(keep_from, inputs.lab, request.keep)
        given, kept = kept_from
        notes = notes + given.notes + _replaced_note(inputs.lab, given, kept)
        inputs = replace(inputs, lab=replace(inputs.lab, cameras=kept))
        keep = ()
    objective = request.objective or inputs.lab.objective
    if request.robust and objective != "coverage":
        raise ConfigError(
            f"--robust: needs the coverage objective, not {objective}; expected --objective coverage "
            "(or separation.objective: coverage in the lab file)"
        )
    options = dict(
        keep=keep,
        min_separation_deg=score.min_separation,
        separation=score.separation,
        spacing=score.spacing,
        statistic=score.statistic,
        solver=request.solver,
        time_limit=request.time_limit,
        verbose=request.verbose,
    )
    if objective == "coverage":
        if not inputs.trials and trials:  # with --map the trials are read only when needed
            from camplace.commands._inputs import read_trials

            inputs = replace(inputs, trials=tuple(read_trials(trials, inputs.lab, select)))
        if not inputs.trials:
            raise ConfigError(
                "--objective coverage: needs the trials (a map file holds no marker positions); give the C3D files as well as --map"
            )
        options |= dict(
            min_cameras=request.min_cameras if request.min_cameras is not None else inputs.lab.min_cameras,
            margin=request.margin,
            expected=request.expected,
            perturb=request.perturb,
            stride=request.stride,
            fov_deg=score.fov,
            robust=request.robust,
        )
    else:
        options |= dict(alternatives=request.alternatives, view=view_cost(score, mapping, inputs, omap))
    t0 = time.perf_counter()
    # the map made above, on its own layers; with the coverage objective, on the trials read
    layout = solve(
        omap, inputs.lab, request.cameras, objective=objective, trials=inputs.trials, layers=omap.layers, weights=mapping.weights, **options
    )
    elapsed = time.perf_counter() - t0
    table = report_inputs(inputs.lab, omap, select, map_file, score.fov)
    if objective == "coverage":
        table = table | coverage_inputs(layout)
    calibration = None
    if kept_from is not None:
        given, kept = kept_from
        calibration = given.calibration
        table = table | {"kept from": f"{given.source}: {', '.join(c.name for c in kept if c.kept) or 'none'}"}
    written = ()
    if out is not None:
        written = write_solve_outputs(
            out,
            omap,
            inputs.lab,
            layout,
            table,
            "camplace: recommended camera layout",
            mapping.scale,
            trials=inputs.trials,
            fov=score.fov,
            calibration=calibration,
            manifest=manifest,
            force=force,
        )
    return SolveResult(inputs.lab, inputs.trials, omap, layout, elapsed, table, notes, written, calibration=calibration)


def _keep_from(path, lab: Lab, names) -> tuple:
    """``--keep-from``: the file read against ``lab`` and its cameras, those kept marked
    (all of them, or those ``names`` match); a kept camera outside the room is an error."""
    from fnmatch import fnmatchcase

    from camplace.commands._inputs import read_layout_input

    given = read_layout_input(path, lab, outside="ignore")
    cams = given.layout.cameras
    have = ", ".join(c.name for c in cams)
    wanted = set()
    for name in names:
        found = [c.name for c in cams if fnmatchcase(c.name, str(name))]
        if not found:
            raise ConfigError(
                f"--keep: {given.source} has no camera {'matching' if any(ch in str(name) for ch in '*?[') else 'named'} "
                f"{str(name)!r}; expected one of its cameras ({have})"
            )
        wanted.update(found)
    kept = tuple(replace(c, kept=(not names) or c.name in wanted) for c in cams)
    far = cameras_outside(Layout(cameras=tuple(c for c in kept if c.kept)), lab)
    if far:
        raise ConfigError(
            f"{given.source}: kept camera{'s' if len(far) > 1 else ''} "
            + ", ".join(f"{n} ({d:.2f} m)" for n, d in far[:6])
            + (", ..." if len(far) > 6 else "")
            + f" outside the room of {lab.source or 'the lab'}; expected kept cameras inside it (is the file from this lab, "
            "in its units and up axis? or leave them out of --keep)"
        )
    return given, kept


def _replaced_note(lab: Lab, given, cameras) -> tuple[str, ...]:
    kept = sum(c.kept for c in cameras)
    n = len(cameras)
    what = f"--keep-from {given.source}: {kept} of its {n} cameras kept" + ("" if kept == n else ", the others to be placed anew")
    if lab.cameras:
        what += f"; they replace the {len(lab.cameras)} camera(s) of {lab.source or 'the lab'}"
    return (what,)


def coverage_inputs(layout: Layout) -> dict:
    """The coverage solve's lines of the report's inputs table (``layout.info`` a
    :class:`~camplace.model.CoverageInfo`)."""
    s = layout.info
    assert isinstance(s, CoverageInfo)
    terms = [
        f"margin {s.margin:g}" if s.margin else "",
        f"expected {s.expected:g}" if s.expected else "",
        "perturbed poses" if s.perturb else "",
    ]
    fov = s.fov_deg
    return {
        "field of view [°]": "unlimited" if fov is None else f"{fov:g} (every camera aimed at the target, in the visibility test)",
        "objective": f"coverage: marker-frames seen by fewer than {s.min_cameras} cameras",
        "solved on": ", ".join(s.solved_on),
        "frame stride": s.stride,
        "generalisation terms": ", ".join(t for t in terms if t) or "none",
        **({"robust": "the worst single camera failure first, then the coverage objective"} if s.robust else {}),
    }


def camera_losses(layout: Layout, trials: Sequence[Trial], lab: Lab, fov=None) -> dict:
    """Camera name -> :class:`~camplace.assess.explain.Explanation`: which markers each camera
    of ``layout`` loses over ``trials`` and why (empty without trials)."""
    if not trials:
        return {}

    segments = [segments_for(t, lab.body) for t in trials]
    target = layout.target if layout.target is not None else lab.aim_point()
    return explain_cameras(layout, list(trials), lab, segments=segments, target=target, fov_deg=fov)


def calibration_summary(calibration) -> dict | None:
    """What reports and JSON say of a calibration: source, vendor, convention, notes and
    per camera id, field of view [degrees] and residual [mm] (None when not given)."""
    if calibration is None:
        return None
    import math

    return {
        "source": calibration.source,
        "vendor": calibration.vendor,
        "convention": calibration.convention,
        "notes": list(calibration.notes),
        "cameras": [
            {
                "name": c.name,
                "id": c.id,
                "fov_deg": [round(x, 3) for x in c.fov_deg],
                "residual_mm": None if not math.isfinite(c.residual_mm) else round(float(c.residual_mm), 4),
            }
            for c in calibration.cameras
        ],
    }


def coverage_rows(layout: Layout, trials: Sequence[Trial], lab: Lab, fov=None) -> list[dict]:
    """The coverage report's rows: the recommended layout and, when the lab has cameras,
    the current one: exact figures over every frame and the cameras-seeing picture."""
    if not trials:
        return []
    from camplace.render.plots import plot_camera_count
    from camplace.render.report import png_bytes

    segments = [segments_for(t, lab.body) for t in trials]
    n = int(layout.info.min_cameras) if isinstance(layout.info, CoverageInfo) else 2
    shown = [("recommended", layout)]
    if lab.cameras:
        shown.append(("current (the lab's cameras)", _Layout(cameras=lab.cameras, target=layout.target, name="current")))
    out = []
    for name, lay in shown:
        figures = layout_coverage(lay, trials, lab, fov_deg=fov, min_cameras=n, segments=segments)
        vis = visibility(
            lay, list(trials), lab=lab, target=layout.target, fov_deg=fov, segments=segments, obstacles=lab.obstacles, warn=False
        )
        out.append({"name": name, "figures": figures, "figure": png_bytes(plot_camera_count(vis))})
    return out


def write_solve_outputs(
    out,
    omap: OcclusionMap,
    lab: Lab,
    layout: Layout,
    inputs: dict,
    title: str,
    scale: str,
    *,
    trials=(),
    fov=None,
    calibration=None,
    agreement=None,
    manifest: Manifest | None = None,
    force: bool = False,
) -> tuple[Path, ...]:
    """The results folder of ``solve`` and ``evaluate``, written as one set.  With
    ``trials``, the report lists the markers each camera loses most, with the cause;
    with ``calibration`` (a :class:`~camplace.io.calibration.Calibration`) its cameras'
    residuals and fields of view, with ``agreement`` the predicted against observed
    drop-out."""
    from camplace.render.plots import plot_map, plot_top_view
    from camplace.render.report import png_bytes, solve_report

    info = layout.info
    scored = isinstance(info, (SolveInfo, CoverageInfo, EvaluationInfo))
    cands = build_candidates(omap, lab, info.spacing if scored else None, statistic=info.statistic if scored else STATISTICS[0])
    cand_surfaces = [cands.surface_of(i) for i in range(cands.n)]
    figs = {
        "map": png_bytes(
            plot_map(
                omap,
                cameras=layout.cameras,
                candidates=(cands.position, cand_surfaces),
                zones=lab.mounting.exclude,
                obstacles=lab.obstacles,
                scale=scale,
            )
        ),
        "plan": png_bytes(plot_top_view(lab, [layout], target=layout.target)),
    }
    coverage = coverage_rows(layout, trials, lab, fov) if isinstance(info, CoverageInfo) else ()
    html = solve_report(
        omap,
        lab,
        layout,
        figures=figs,
        inputs=inputs,
        title=title,
        losses=camera_losses(layout, trials, lab, fov),
        coverage=coverage,
        calibration=calibration_summary(calibration),
        agreement=None if agreement is None else agreement.summary(),
    )
    with results(out, manifest, force=force) as s:
        s.write_bytes("map.png", figs["map"])
        s.write_bytes("plan.png", figs["plan"])
        save_map(omap, s.path("occlusion.npz"))
        save_layout(
            layout, s.path("layout.yaml"), lab, inputs, install={c.name: installer_info(c, lab, layout.target) for c in layout.cameras}
        )
        s.write_text("report.html", html)
        if lab.is_default:
            s.write_text(LAB_DEFAULT, lab_default_text(lab))
    return tuple(s.final(n) for n in s.names)
