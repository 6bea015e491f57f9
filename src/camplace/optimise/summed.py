"""The summed-occlusion solve: from an occlusion map and a lab to a recommended
:class:`~camplace.model.Layout` (:func:`solve_layout`; the programme is :mod:`.placement`).

Errors and warnings
-------------------
An :class:`~camplace.errors.InfeasibleError` (one line, naming the constraint) when no
layout meets the request: more cameras than fit at the minimum separation (around the
target, on the mountable surfaces, or beside the kept cameras); no candidate left (the
height band above the ceiling or between grid rows, every candidate in an exclusion
zone, or within the minimum separation of a kept camera); fewer cameras than kept
ones; two kept cameras closer than the minimum; no layout found within the time limit.
A :class:`~camplace.errors.CamplaceWarning` when the layout returned is valid but says
less than the user may think: every candidate has the same cost (an all-zero map: the
cameras are placed for spread alone); every camera is kept (nothing placed, the kept
layout is evaluated); a camera far from every mapped surface (scored on the nearest).
A :class:`~camplace.errors.ConfigError` for a bad option.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Iterable

import numpy as np

from camplace.config import schema
from camplace.errors import CamplaceWarning
from camplace.model import Alternative, Lab, Layout, OcclusionMap, SolveInfo
from camplace.optimise.cameras import by_azimuth, candidate_camera, fresh_names, kept_cameras, kept_fixed, match_names
from camplace.optimise.candidates import Candidates, build_candidates
from camplace.optimise.evaluate import (
    layout_tiers,
    min_separation_found,
    scored_camera,
    separation_table,
    within_tier_separation,
)
from camplace.optimise.milp import resolve_solver
from camplace.optimise.placement import ALTERNATIVE_RADIUS, place
from camplace.optimise.problem import check_request


def _equal_cost_warning(cands: Candidates) -> None:
    c = cands.cost
    if len(c) >= 2 and float(np.ptp(c)) <= 1e-12 * max(1.0, float(np.abs(c).max())):
        if float(np.abs(c).max()) == 0.0:
            what = "the occlusion map is zero at every candidate"
        else:
            what = f"every candidate has the same occlusion cost ({c[0]:g})"
        warnings.warn(
            f"{what}: every layout ties on occlusion, so the cameras are placed for the widest separation only",
            CamplaceWarning,
            stacklevel=3,
        )


def solve_layout(
    omap: OcclusionMap,
    lab: Lab,
    cameras: int,
    *,
    keep: Iterable = (),
    min_separation_deg: float | None = None,
    separation: str | None = None,
    spacing: float | None = None,
    statistic: str = schema.default("--statistic"),
    solver: str | None = None,
    time_limit: float | None = None,
    alternatives: int = 0,
    tie_tolerance: float = 1e-6,
    spread: bool = True,
    alternative_radius: float = ALTERNATIVE_RADIUS,
    view=None,
) -> Layout:
    """Recommend where ``cameras`` cameras go: least occlusion, far enough apart.

    Parameters
    ----------
    omap : OcclusionMap
        Occlusion maps of the lab's surfaces.
    lab : Lab
        Mounting rules, existing cameras, target point, separation defaults.
    cameras : int
        Total number of cameras, kept ones included.
    keep : iterable of str or Camera
        Cameras that stay where they are, by name or glob (``cam*``) in ``lab.cameras``,
        or given whole, in addition to the lab's cameras marked ``kept``.
    min_separation_deg : float, optional
        Minimum angle between cameras [degrees]; default ``lab.min_separation_deg`` (45).
    separation : {'azimuth', '3d'}, optional
        How it is measured (see :mod:`camplace.optimise.separation`); default
        ``lab.separation``.
    spacing : float, optional
        Candidate grid spacing [m]; default ``lab.mounting.spacing`` (0.1).
    statistic : {'mean', 'max', 'mean+max'}
        Candidate cost from its patch (see :mod:`camplace.optimise.candidates`).
    solver : str, optional
        cvxpy MILP solver; default HiGHS.
    time_limit : float, optional
        Wall-time budget [s] for the whole solve.
    alternatives : int
        How many next-best distinct layouts to report.
    tie_tolerance : float
        Layouts within this relative cost of the optimum count as ties; the most spread
        out of them is returned.
    spread : bool
        Break ties towards wider separation (default True).
    alternative_radius : float
        An alternative must move at least one camera further than this [m].
    view : ViewCost, optional
        A field of view and the trials' marker samples: each candidate (and kept
        camera), aimed at the target, also pays for the samples outside its view, in
        map units (:mod:`camplace.optimise.fov`).

    Returns
    -------
    Layout
        ``cameras`` sorted by azimuth about the target; new ones named ``cam1``, ``cam2``,
        ... (skipping kept cameras' names), with ``score`` (their cost) and
        ``percentile`` among the candidates.  ``info`` is a :class:`~camplace.model.SolveInfo`:
        status, objective (summed cost of all cameras), gap, times, sizes, the
        separations, the alternatives, the cameras present in every alternative
        (``stable``) and the per-camera table (azimuth, elevation, neighbours).

    Raises
    ------
    InfeasibleError
        The request cannot be met; the message names the constraint.
    ConfigError
        A bad option.
    """
    t0 = time.perf_counter()
    resolve_solver(solver, time_limit)  # a bad solver or limit before any work (the limit is then shortened by it)
    measure = lab.separation if separation is None else separation
    min_sep = lab.min_separation_deg if min_separation_deg is None else min_separation_deg
    k_total, min_sep, measure = check_request(cameras, min_sep, measure)
    cands = build_candidates(omap, lab, spacing, statistic=statistic, view=view)
    target = cands.target
    kept = kept_cameras(lab, keep)
    kept_scored = [scored_camera(cam, omap, lab, cands, statistic, kept=True, view=view) for cam in kept]
    fixed = kept_fixed(kept_scored, target, lab)
    if k_total > len(fixed):
        _equal_cost_warning(cands)
    # the budget is the whole solve's: the candidates' and kept cameras' costs come out of it
    remaining = None if time_limit is None else max(1e-3, float(time_limit) - (time.perf_counter() - t0))
    result = place(
        cands,
        k_total,
        fixed=fixed,
        measure=measure,
        min_separation_deg=min_sep,
        solver=solver,
        time_limit=remaining,
        tie_tolerance=tie_tolerance,
        spread=spread,
        alternatives=alternatives,
        alternative_radius=alternative_radius,
        height_tiers=lab.mounting.tiers,
        min_sight_deg=lab.min_sight_deg,
    )
    if k_total == len(fixed):
        warnings.warn(
            f"all {k_total} cameras are kept ({', '.join(fixed.names)}): nothing to place; the kept layout is evaluated as it is",
            CamplaceWarning,
            stacklevel=2,
        )

    # new cameras never reuse a name the lab already has, so "cam3" means one camera
    # in the lab file, the layout and a comparison of the two
    taken = set(fixed.names) | {c.name for c in lab.cameras}
    new_names = fresh_names(len(result.chosen), taken, cands, result.chosen)
    placed = [candidate_camera(cands, i, n) for i, n in zip(result.chosen, new_names)]
    everyone = by_azimuth(kept_scored + placed, target, lab.up)
    kept_cost = float(np.nansum(fixed.cost)) if len(fixed) else 0.0
    objective = kept_cost + result.cost

    alts = []
    moved_sets = []
    for alt in result.alternatives:
        names = match_names(cands, result.chosen, new_names, alt.chosen)
        cams = [candidate_camera(cands, i, n) for i, n in zip(alt.chosen, names)]
        total = kept_cost + alt.cost
        best_pos = {n: cands.position[i] for n, i in zip(new_names, result.chosen)}
        moved = sorted(n for n, i in zip(names, alt.chosen) if np.linalg.norm(cands.position[i] - best_pos[n]) > alternative_radius + 1e-9)
        moved_sets.append(set(moved))
        alts.append(
            Alternative(
                cost=total,
                relative=_relative(total, objective),
                cameras=tuple(by_azimuth(kept_scored + cams, target, lab.up)),
                moved=tuple(moved),
            )
        )
    stable = [n for n in new_names if all(n not in m for m in moved_sets)] if alts else []

    notes = list(result.notes)
    found = min_separation_found(everyone, target, lab.up, measure)
    tiers = layout_tiers(everyone, target, lab, k_total, min_sep)
    if tiers:
        found = within_tier_separation(tiers)
        notes.append(
            f"{k_total} cameras × {min_sep:g}° > 360°: the tier rule applies ({min_sep:g}° in azimuth within each of "
            f"the lab's tiers, {tiers.min_sight_deg:g}° between any two lines of sight)"
        )
    info = SolveInfo(
        status=result.status,
        objective=objective,
        objective_placed=result.cost,
        gap=result.gap,
        time_s=result.time_s,
        time_total_s=time.perf_counter() - t0,
        solver=resolve_solver(solver, time_limit),
        n_candidates=cands.n,
        n_constraints=result.n_constraints,
        n_variables=result.n_variables,
        n_solves=result.n_solves,
        separation=measure,
        min_separation_deg=min_sep,
        min_separation_found=found,
        statistic=statistic,
        spacing=cands.spacing,
        fov_deg=None if view is None else view.fov_deg,
        layers=tuple(omap.layers),
        tie_tolerance=tie_tolerance,
        spread=dict(result.spread),
        alternatives=tuple(alts),
        alternative_radius=alternative_radius,
        stable=tuple(stable),
        notes=tuple(notes),
        cameras=separation_table(everyone, target, lab.up, measure),
        tiers=tiers,
        solved_on=tuple(str(t[0]) for t in omap.trials),
    )
    return Layout(cameras=tuple(everyone), target=target, name="recommended", info=info)


def _relative(cost: float, best: float) -> float:
    """(cost - best) / best, as a fraction; 0 for equal costs, inf above a zero optimum."""
    if best > 0:
        return (cost - best) / best
    return 0.0 if abs(cost - best) <= 1e-12 else float("inf")
