"""From an occlusion map and a lab to a :class:`~camplace.model.Layout`, and back.

:func:`solve_layout` recommends cameras; :func:`evaluate_layout` scores a layout the user
gives; :func:`installer_info` says where a camera goes in words a person with a tape
measure can use.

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
from dataclasses import replace
from typing import Iterable, Sequence

import numpy as np

from camplace.config import schema
from camplace.errors import CamplaceWarning, ConfigError, InfeasibleError
from camplace.model import AXES, CEILING, VOLUME_PREFIX, Camera, Lab, Layout, OcclusionMap, horizontal_axes, surface_names, wall_names
from camplace.optimise import separation as sep
from camplace.optimise.candidates import (
    Candidates,
    azimuth_deg,
    build_candidates,
    check_spacing,
    check_statistic,
    mountable_surfaces,
    patch_bounds,
    patch_cost,
)
from camplace.optimise.placement import ALTERNATIVE_RADIUS, Fixed, check_request, place

#: Metres: a camera further than this (beyond the setback) from every mapped surface is
#: scored on the nearest one, with a warning.
_FAR_FROM_SURFACE = 0.5


# ----------------------------------------------------------------------------- scoring


def score_position(
    omap: OcclusionMap,
    lab: Lab,
    position: np.ndarray,
    surface: str = "",
    *,
    spacing: float | None = None,
    statistic: str = schema.default("--statistic"),
    name: str = "camera",
    view=None,
    target: np.ndarray | None = None,
    camera: Camera | None = None,
) -> tuple[float, str, float]:
    """Occlusion cost of a camera at ``position`` [m]: the ``statistic`` over the
    ``spacing`` square patch of map cells around its foot on ``surface`` (or, when it
    names no mapped surface, on the nearest mountable one, where the candidates are).
    Returns (cost, surface name, distance [m] from it).

    The same patch rule as the candidates', so a camera at a candidate's position scores
    that candidate's cost.  With ``view`` (a :class:`~camplace.optimise.fov.ViewCost`),
    the camera aimed at ``target`` (default ``lab.aim_point()``) also pays for the
    marker samples outside its field of view; given ``camera``, with its own model (aim
    or rotation, field of view, range: :meth:`ViewCost.camera_events`).
    """
    statistic = check_statistic(statistic)
    s = check_spacing(lab.mounting.spacing if spacing is None else spacing)
    p = np.asarray(position, dtype=float)
    if surface and surface in omap.surfaces:
        names = [surface]
    else:
        try:
            names = list(mountable_surfaces(omap, lab))
        except (ConfigError, InfeasibleError):
            names = [n for n in omap.surfaces if not n.startswith(VOLUME_PREFIX)] or list(omap.surfaces)
    if not names:
        return float("nan"), "", float("nan")
    dists = [(omap.surfaces[n].surface.locate(p), n) for n in names]
    (dist, a, b), best = min(dists, key=lambda t: t[0][0])
    surf = omap.surfaces[best].surface
    rows, cols = patch_bounds(np.array([a]), np.array([b]), s, surf.cell, surf.shape)
    cost = float(patch_cost(omap.surfaces[best].occlusion, rows, cols, statistic)[0])
    if view is not None:
        aim_at = lab.aim_point() if target is None else target
        if camera is not None and camera.has_model:
            cost += view.camera_events(camera, aim_at)
        else:
            cost += float(view.events(p[None], aim_at)[0])
    if dist > lab.mounting.setback + _FAR_FROM_SURFACE:
        warnings.warn(
            f"{name} is {dist:.2f} m from the nearest mapped surface ({best}): "
            f"its score is that of the surface behind it",
            CamplaceWarning,
            stacklevel=3,
        )
    return cost, best, dist


def _scored(cam: Camera, omap: OcclusionMap, lab: Lab, cands: Candidates, statistic: str, *, kept: bool, view=None) -> Camera:
    """``cam`` with its occlusion score at its position and that score's percentile among
    the candidates."""
    score, surf, _ = score_position(
        omap, lab, cam.position, cam.surface, spacing=cands.spacing, statistic=statistic, name=cam.name, view=view,
        target=cands.target, camera=cam,
    )
    # replace, not a new Camera: the camera's model (aim, rotation, field of view) stays
    return replace(cam, surface=cam.surface or surf, kept=kept, score=score, percentile=percentile_of(score, cands.cost))


def percentile_of(cost: float, candidate_costs: np.ndarray) -> float:
    """Where ``cost`` ranks among the candidates' [percent]: 0 = cleaner than every
    candidate, 100 = darker than every one, ties counted half (mid-rank)."""
    c = np.asarray(candidate_costs, dtype=float)
    if not len(c) or not np.isfinite(cost):
        return float("nan")
    tol = 1e-12 * max(1.0, float(np.abs(c).max()))
    below = np.count_nonzero(c < cost - tol)
    equal = np.count_nonzero(np.abs(c - cost) <= tol)
    return float(100.0 * (below + 0.5 * equal) / len(c))


# ----------------------------------------------------------------------------- separation table


def _sight(positions: np.ndarray, target: np.ndarray) -> np.ndarray:
    d = np.asarray(positions, dtype=float).reshape(-1, 3) - target
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def kept_fixed(kept_scored: Sequence[Camera], target: np.ndarray, lab) -> Fixed:
    """The kept cameras as the optimiser's :class:`~.placement.Fixed` directions, with their
    mounting height above the floor and whether they hang from the ceiling (their tier)."""
    kpos = np.array([c.position for c in kept_scored]).reshape(-1, 3)
    k = AXES.index(lab.up)
    floor = float(lab.floor_level)
    return Fixed(
        names=tuple(c.name for c in kept_scored),
        azimuth=azimuth_deg(kpos, target, lab.up) if len(kpos) else np.zeros(0),
        sight=_sight(kpos, target) if len(kpos) else np.zeros((0, 3)),
        cost=[c.score for c in kept_scored],
        height=kpos[:, k] - floor,
        on_ceiling=[c.surface == CEILING for c in kept_scored],
    )


def camera_tiers(cameras: Sequence[Camera], lab) -> np.ndarray:
    """(n,) the tier of each camera in ``lab.mounting.tiers`` (its height above the floor,
    or the ceiling), :data:`~camplace.optimise.separation.NO_TIER` for none."""
    pos = np.array([c.position for c in cameras]).reshape(-1, 3)
    height = pos[:, AXES.index(lab.up)] - lab.floor_level
    return sep.tier_of(height, [c.surface == CEILING for c in cameras], lab.mounting.tiers)


def tier_table(cameras: Sequence[Camera], target: np.ndarray, lab, min_sight_deg: float) -> dict:
    """The layout by height tier (``lab.mounting.tiers``): ``tiers``, a list with per tier
    its ``label`` ('1.8–2.4 m' or 'ceiling'), its cameras in azimuth order and the
    azimuth angle [degrees] from each to the next counter-clockwise (``gaps``; none for a
    tier of one camera), the smallest of them; ``untiered``: cameras in no tier; and
    ``min_sight_deg`` / ``min_sight_found``: the required and the smallest 3-D angle
    between any two lines of sight."""
    target = np.asarray(target, dtype=float)
    pos = np.array([c.position for c in cameras]).reshape(-1, 3)
    tier = camera_tiers(cameras, lab)
    az = azimuth_deg(pos, target, lab.up) if len(pos) else np.zeros(0)
    out = []
    for t, band in enumerate(lab.mounting.tiers):
        members = np.flatnonzero(tier == t)
        members = members[np.lexsort((members, az[members]))]
        gaps = [float((az[b] - az[a]) % 360.0) for a, b in zip(members, np.roll(members, -1))] if len(members) >= 2 else []
        label = "ceiling" if isinstance(band, str) else f"{band[0]:g}–{band[1]:g} m"
        out.append({
            "label": label,
            "cameras": [cameras[i].name for i in members],
            "gaps_deg": gaps,
            "min_gap_deg": float(min(gaps)) if gaps else float("nan"),
        })
    sight = _sight(pos, target) if len(pos) else np.zeros((0, 3))
    d = sep.sight_angle(sight[:, None, :], sight[None, :, :]) if len(pos) >= 2 else np.zeros((0, 0))
    found = float(d[np.triu_indices(len(pos), 1)].min()) if len(pos) >= 2 else float("nan")
    return {
        "tiers": out,
        "untiered": [cameras[i].name for i in np.flatnonzero(tier == sep.NO_TIER)],
        "min_sight_deg": float(min_sight_deg),
        "min_sight_found": found,
    }


def separation_table(cameras: Sequence[Camera], target: np.ndarray, up: str, measure: str) -> dict:
    """Per camera: azimuth [deg], elevation [deg] and its adjacent cameras with the angle
    to each (azimuth: the previous and next camera counter-clockwise around the target;
    3d: the nearest camera in angle)."""
    target = np.asarray(target, dtype=float)
    names = [c.name for c in cameras]
    pos = np.array([c.position for c in cameras]).reshape(-1, 3)
    out = {}
    if not len(names):
        return out
    az = azimuth_deg(pos, target, up)
    sight = _sight(pos, target)
    k = AXES.index(up)
    elev = np.degrees(np.arcsin(np.clip(sight[:, k], -1, 1)))
    for i, n in enumerate(names):
        out[n] = {"azimuth_deg": float(az[i]), "elevation_deg": float(elev[i]), "neighbours": [], "nearest_deg": float("nan")}
    if len(names) < 2:
        return out
    if measure == "azimuth":
        order = np.lexsort((np.arange(len(names)), az))
        for r, i in enumerate(order):
            prev_i, next_i = order[r - 1], order[(r + 1) % len(order)]
            nb = [
                {"name": names[prev_i], "side": "clockwise", "deg": float(sep.circular_difference(az[i], az[prev_i]))},
                {"name": names[next_i], "side": "counter-clockwise", "deg": float(sep.circular_difference(az[i], az[next_i]))},
            ]
            out[names[i]]["neighbours"] = nb
            out[names[i]]["nearest_deg"] = min(x["deg"] for x in nb)
    else:
        d = sep.sight_angle(sight[:, None, :], sight[None, :, :])
        np.fill_diagonal(d, np.inf)
        for i in range(len(names)):
            j = int(np.argmin(d[i]))
            out[names[i]]["neighbours"] = [{"name": names[j], "side": "nearest", "deg": float(d[i, j])}]
            out[names[i]]["nearest_deg"] = float(d[i, j])
    return out


def _pairwise_separation(cameras: Sequence[Camera], target, up, measure) -> np.ndarray:
    """(n, n) separation [deg] between every two cameras, as ``measure`` defines it."""
    pos = np.array([c.position for c in cameras]).reshape(-1, 3)
    if measure == "azimuth":
        a = azimuth_deg(pos, target, up)
        return sep.circular_difference(a[:, None], a[None, :])
    s = _sight(pos, target)
    return sep.sight_angle(s[:, None, :], s[None, :, :])


def _violations(cameras: Sequence[Camera], target, up, measure, min_sep, lab=None) -> list[dict]:
    """Pairs of cameras closer than the rule allows: ``cameras`` (two names), ``deg`` (their
    angle), ``min_deg`` (the minimum it breaks) and ``rule``.  Under the tier rule
    (:func:`~camplace.optimise.separation.tiered_active` for ``lab``'s tiers) that is the
    azimuth within a tier and the line-of-sight minimum; otherwise every pair at ``measure``."""
    if len(cameras) < 2:
        return []
    names = [c.name for c in cameras]
    if lab is not None and sep.tiered_active(len(cameras), min_sep, lab.mounting.tiers):
        pos = np.array([c.position for c in cameras]).reshape(-1, 3)
        tier = camera_tiers(cameras, lab)
        az = azimuth_deg(pos, target, up)
        d_tier = sep.tier_separation(az, tier, az, tier)
        s = _sight(pos, target)
        d_sight = sep.sight_angle(s[:, None, :], s[None, :, :])
        out = []
        for d, minimum, rule in ((d_tier, min_sep, "within a tier"), (d_sight, lab.min_sight_deg, "lines of sight")):
            if minimum <= sep.ANGLE_TOL:
                continue
            i, j = np.nonzero(np.triu(sep.conflicts(d, minimum), 1))
            out += [{"cameras": (names[a], names[b]), "deg": float(d[a, b]), "min_deg": float(minimum), "rule": rule}
                    for a, b in zip(i, j)]
        return out
    d = _pairwise_separation(cameras, target, up, measure)
    i, j = np.nonzero(np.triu(sep.conflicts(d, min_sep), 1))
    return [{"cameras": (names[a], names[b]), "deg": float(d[a, b]), "min_deg": float(min_sep), "rule": measure}
            for a, b in zip(i, j)]


# ----------------------------------------------------------------------------- kept cameras


def _kept_cameras(lab: Lab, keep: Iterable) -> list[Camera]:
    """The lab's cameras marked ``kept``, plus those named in ``keep`` (names, globs such
    as ``cam*``, or Camera objects), in that order, each once."""
    from fnmatch import fnmatchcase

    out = [c for c in lab.cameras if c.kept]
    have = ", ".join(c.name for c in lab.cameras) or "none"
    for item in keep:
        if isinstance(item, Camera):
            found = [item]
        elif any(ch in str(item) for ch in "*?["):
            found = [c for c in lab.cameras if fnmatchcase(c.name, str(item))]
            if not found:
                raise ConfigError(f"keep: no camera in the lab matches {item!r} (its cameras: {have})")
        else:
            found = [c for c in lab.cameras if c.name == item]
            if not found:
                raise ConfigError(f"keep: no camera named {item!r} in the lab (its cameras: {have})")
        for cam in found:
            if all(c.name != cam.name for c in out):
                out.append(cam)
    names = [c.name for c in lab.cameras]
    dup = sorted({c.name for c in out if names.count(c.name) > 1})
    if dup:
        raise ConfigError(f"keep: camera names must be unique, {', '.join(dup)} repeated in the lab")
    return out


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


# ----------------------------------------------------------------------------- solve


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
        ``percentile`` among the candidates.  ``solver`` holds status, objective (summed
        cost of all cameras), gap, time_s (the MILP stages), time_total_s (with the
        candidates), n_candidates, n_constraints, separation,
        min_separation_deg, statistic, spread, alternatives (list of {cost, relative,
        cameras, moved}), stable (cameras present in every alternative) and a per-camera
        table ``cameras`` (azimuth, elevation, neighbours).

    Raises
    ------
    InfeasibleError
        The request cannot be met; the message names the constraint.
    ConfigError
        A bad option.
    """
    t0 = time.perf_counter()
    measure = lab.separation if separation is None else separation
    min_sep = lab.min_separation_deg if min_separation_deg is None else min_separation_deg
    k_total, min_sep, measure = check_request(cameras, min_sep, measure)
    cands = build_candidates(omap, lab, spacing, statistic=statistic, view=view)
    target = cands.target
    kept = _kept_cameras(lab, keep)
    kept_scored = [_scored(cam, omap, lab, cands, statistic, kept=True, view=view) for cam in kept]
    fixed = kept_fixed(kept_scored, target, lab)
    if k_total > len(fixed):
        _equal_cost_warning(cands)
    result = place(
        cands,
        k_total,
        fixed=fixed,
        measure=measure,
        min_separation_deg=min_sep,
        solver=solver,
        time_limit=time_limit,
        tie_tolerance=tie_tolerance,
        spread=spread,
        alternatives=alternatives,
        alternative_radius=alternative_radius,
        height_tiers=lab.mounting.tiers,
        min_sight_deg=lab.min_sight_deg,
    )
    if k_total == len(fixed):
        warnings.warn(
            f"all {k_total} cameras are kept ({', '.join(fixed.names)}): nothing to place; "
            f"the kept layout is evaluated as it is",
            CamplaceWarning,
            stacklevel=2,
        )

    # new cameras never reuse a name the lab already has, so "cam3" means one camera
    # in the lab file, the layout and a comparison of the two
    taken = set(fixed.names) | {c.name for c in lab.cameras}
    new_names = _fresh_names(len(result.chosen), taken, cands, result.chosen)
    placed = [_candidate_camera(cands, i, n) for i, n in zip(result.chosen, new_names)]
    everyone = _by_azimuth(kept_scored + placed, target, lab.up)
    kept_cost = float(np.nansum(fixed.cost)) if len(fixed) else 0.0
    objective = kept_cost + result.cost

    alts = []
    moved_sets = []
    for alt in result.alternatives:
        names = _match_names(cands, result.chosen, new_names, alt.chosen)
        cams = [_candidate_camera(cands, i, n) for i, n in zip(alt.chosen, names)]
        total = kept_cost + alt.cost
        best_pos = {n: cands.position[i] for n, i in zip(new_names, result.chosen)}
        moved = sorted(
            n for n, i in zip(names, alt.chosen)
            if np.linalg.norm(cands.position[i] - best_pos[n]) > alternative_radius + 1e-9
        )
        moved_sets.append(set(moved))
        alts.append(
            {
                "cost": total,
                "relative": _relative(total, objective),
                "cameras": tuple(_by_azimuth(kept_scored + cams, target, lab.up)),
                "moved": moved,
            }
        )
    stable = [n for n in new_names if all(n not in m for m in moved_sets)] if alts else []

    info = {
        "status": result.status,
        "objective": objective,
        "objective_placed": result.cost,
        "gap": result.gap,
        "time_s": result.time_s,
        "time_total_s": time.perf_counter() - t0,
        "solver": _solver_name(solver, time_limit),
        "n_candidates": cands.n,
        "n_constraints": result.n_constraints,
        "n_variables": result.n_variables,
        "n_solves": result.n_solves,
        "separation": measure,
        "min_separation_deg": min_sep,
        "min_separation_found": _min_found(everyone, target, lab.up, measure),
        "statistic": statistic,
        "spacing": cands.spacing,
        "fov_deg": None if view is None else view.fov_deg,
        "layers": list(omap.layers),
        "tie_tolerance": tie_tolerance,
        "spread": dict(result.spread),
        "alternatives": alts,
        "alternative_radius": alternative_radius,
        "stable": stable,
        "notes": list(result.notes),
        "cameras": separation_table(everyone, target, lab.up, measure),
    }
    if result.tiers:
        info["tiers"] = tier_table(everyone, target, lab, result.tiers["min_sight_deg"])
        gaps = [t["min_gap_deg"] for t in info["tiers"]["tiers"] if np.isfinite(t["min_gap_deg"])]
        info["min_separation_found"] = float(min(gaps)) if gaps else float("nan")  # within a tier
        info["notes"].append(
            f"{k_total} cameras × {min_sep:g}° > 360°: the tier rule applies ({min_sep:g}° in azimuth within each of "
            f"the lab's tiers, {result.tiers['min_sight_deg']:g}° between any two lines of sight)"
        )
    return Layout(cameras=tuple(everyone), target=target, name="recommended", solver=info)


def _solver_name(solver, time_limit) -> str:
    from camplace.optimise.milp import resolve_solver

    return resolve_solver(solver, time_limit)


def _relative(cost: float, best: float) -> float:
    """(cost - best) / best, as a fraction; 0 for equal costs, inf above a zero optimum."""
    if best > 0:
        return (cost - best) / best
    return 0.0 if abs(cost - best) <= 1e-12 else float("inf")


def _min_found(cameras, target, up, measure) -> float:
    if len(cameras) < 2:
        return float("nan")
    d = _pairwise_separation(cameras, target, up, measure)
    return float(d[np.triu_indices(len(cameras), 1)].min())


def _fresh_names(n: int, taken: set, cands: Candidates, chosen) -> list[str]:
    """cam1, cam2, ... in azimuth order of the chosen candidates, skipping taken names."""
    order = sorted(range(n), key=lambda r: (cands.azimuth[chosen[r]], chosen[r]))
    names = [""] * n
    i = 1
    for r in order:
        while f"cam{i}" in taken:
            i += 1
        names[r] = f"cam{i}"
        i += 1
    return names


def _match_names(cands, best, best_names, alt) -> list[str]:
    """Name an alternative's cameras after the optimum's cameras they replace (an
    assignment minimising summed distance), so 'cam2 moved' reads naturally."""
    from scipy.optimize import linear_sum_assignment

    if not len(alt):
        return []
    d = np.linalg.norm(cands.position[list(alt)][:, None, :] - cands.position[list(best)][None, :, :], axis=2)
    rows, cols = linear_sum_assignment(d)
    names = [""] * len(alt)
    for r, c in zip(rows, cols):
        names[r] = best_names[c]
    return names


def _candidate_camera(cands: Candidates, i: int, name: str) -> Camera:
    return Camera(
        name=name,
        position=cands.position[i],
        surface=cands.surface_of(i),
        kept=False,
        score=float(cands.cost[i]),
        percentile=percentile_of(float(cands.cost[i]), cands.cost),
    )


def _by_azimuth(cameras: list[Camera], target, up) -> list[Camera]:
    if not cameras:
        return []
    az = azimuth_deg(np.array([c.position for c in cameras]), target, up)
    return [cameras[i] for i in np.lexsort((np.arange(len(cameras)), az))]


# ----------------------------------------------------------------------------- evaluate


def evaluate_layout(
    layout: Layout,
    omap: OcclusionMap,
    lab: Lab,
    *,
    spacing: float | None = None,
    statistic: str = schema.default("--statistic"),
    separation: str | None = None,
    min_separation_deg: float | None = None,
    view=None,
    candidates: Candidates | None = None,
    scored: bool = False,
) -> Layout:
    """Score a layout the user gives against a map (and, with ``view``, the marker
    samples outside each camera's field of view, as :func:`solve_layout` counts them).
    ``candidates``: those :func:`build_candidates` makes of this map and lab with the
    same ``spacing``, ``statistic`` and ``view``, built once by a caller that scores many
    layouts (``camplace view``); ``scored``: the cameras carry their score and percentile
    on those candidates already (each scored by this function before), only the
    layout's figures are computed.

    Each camera's ``score`` is the cost at its position (the ``statistic`` over the patch
    around its foot on its surface, or on the nearest mapped surface), its
    ``percentile`` ranks that among the lab's candidates (0 = cleanest).  Separations
    are measured at ``lab.aim_point()``, the same for every layout compared.

    Returns
    -------
    Layout
        The same cameras, scored, and ``solver`` = {evaluated, objective (summed score),
        statistic, spacing, separation, min_separation_deg, min_separation_found,
        violations (pairs closer than the minimum), n_candidates, cameras (per-camera
        azimuth, elevation, neighbours)}.
    """
    measure = lab.separation if separation is None else separation
    min_sep = lab.min_separation_deg if min_separation_deg is None else min_separation_deg
    _, min_sep, measure = check_request(1, min_sep, measure)
    cands = build_candidates(omap, lab, spacing, statistic=statistic, view=view) if candidates is None else candidates
    target = lab.aim_point()
    if scored:
        scored = list(layout.cameras)
    else:
        scored = [_scored(cam, omap, lab, cands, statistic, kept=cam.kept, view=view) for cam in layout.cameras]
    info = {
        "evaluated": True,
        "objective": float(np.nansum([c.score for c in scored])),
        "statistic": statistic,
        "spacing": cands.spacing,
        "fov_deg": None if view is None else view.fov_deg,
        "layers": list(omap.layers),
        "separation": measure,
        "min_separation_deg": min_sep,
        "min_separation_found": _min_found(scored, target, lab.up, measure),
        "violations": _violations(scored, target, lab.up, measure, min_sep, lab),
        "n_candidates": cands.n,
        "cameras": separation_table(scored, target, lab.up, measure),
    }
    if sep.tiered_active(len(scored), min_sep, lab.mounting.tiers):
        info["tiers"] = tier_table(scored, target, lab, lab.min_sight_deg)
    return Layout(cameras=tuple(scored), target=target, name=layout.name, solver=info)


# ----------------------------------------------------------------------------- installer


def installer_info(camera: Camera, lab: Lab, target: np.ndarray | None = None) -> dict:
    """Where to mount ``camera`` and how to aim it, for someone with a tape measure.

    Returns
    -------
    dict
        ``name``; ``surface``: the room face it is on (or in front of);
        ``position_m``: [x, y, z]; ``height_m``: above the floor;
        ``offset_m``: distance in front of that face;
        ``corner``: the nearer corner of the wall (``"x_min/y_min"``) and
        ``from_corner_m``: horizontal distance along the wall from it (walls only);
        ``from_walls_m``: {wall: distance} to the two nearest walls (floor and ceiling);
        ``pan_deg``: compass direction of the optical axis about the up axis, counter-
        clockwise from the first horizontal axis (-180..180);
        ``pan_from_wall_deg``: the same relative to the wall's inward normal, positive
        turned left (counter-clockwise seen from above), walls only;
        ``tilt_deg``: elevation of the optical axis, negative looking down (the
        axis of the camera's rotation or aim when it has one, else towards the target);
        ``distance_to_target_m``; ``text``: one line for the installer; and, where the
        camera gives them, ``roll_deg``, ``fov_deg`` [h, v] and ``max_range_m``.
    """
    target = lab.aim_point() if target is None else np.asarray(target, dtype=float)
    p = np.asarray(camera.position, dtype=float)
    k = AXES.index(lab.up)
    h1, h2 = horizontal_axes(lab.up)
    walls = [lab.room.face(w, lab.up) for w in wall_names(lab.up)]
    if camera.surface in surface_names(lab.up):
        face = lab.room.face(camera.surface, lab.up)
    else:
        # The nearest wall (the floor and ceiling only when named).
        face = min(walls, key=lambda f: abs(f.distance(p)))
    surface = face.name
    offset = float(face.distance(p))
    to_target = target - p
    # where the camera really looks: its rotation or aim when it has one, else the target
    d = camera.optical_axis(target, lab.up) if (camera.rotation is not None or camera.aim is not None) else to_target
    horiz = np.hypot(d[h1], d[h2])
    pan = float(np.degrees(np.arctan2(d[h2], d[h1])))
    tilt = float(np.degrees(np.arctan2(d[k], horiz)))
    height = float(p[k] - lab.floor_level)
    info = {
        "name": camera.name,
        "surface": surface,
        "position_m": [float(x) for x in p],
        "height_m": height,
        "offset_m": offset,
        "pan_deg": pan,
        "tilt_deg": tilt,
        "distance_to_target_m": float(np.linalg.norm(to_target)),
    }
    if camera.rotation is not None:
        from camplace.model import rotation_angles

        info["roll_deg"] = rotation_angles(camera.rotation, lab.up)[2]
    elif camera.roll_deg:
        info["roll_deg"] = float(camera.roll_deg)
    if camera.fov_deg is not None:
        info["fov_deg"] = [float(x) for x in camera.fov_deg]
    if camera.max_range is not None:
        info["max_range_m"] = float(camera.max_range)
    stand = f"free-standing {offset:.2f} m in front of {surface}, " if offset > lab.mounting.setback + 0.05 else ""
    if face.is_wall:
        # the nearer of the two walls this one meets at its corners (the lower end on a tie)
        end = min((w for w in walls if w.axis == face.u_axis), key=lambda w: float(w.distance(p)))
        corner = f"{surface}/{end.name}"
        along = float(end.distance(p))
        normal = face.inward
        rel = float(np.degrees(np.arctan2(normal[h1] * d[h2] - normal[h2] * d[h1], normal[h1] * d[h1] + normal[h2] * d[h2])))
        info.update(corner=corner, from_corner_m=along, pan_from_wall_deg=rel)
        turn = "left" if rel > 0 else "right"
        aim = f"pan {abs(rel):.0f}° {turn} of straight out" if abs(rel) >= 0.5 else "pan straight out"
        info["text"] = (
            f"{camera.name}: {stand}on {surface}, {along:.2f} m from the {corner} corner, "
            f"{height:.2f} m above the floor; {aim}, tilt {abs(tilt):.0f}° {'down' if tilt < 0 else 'up'}"
        )
    else:
        dists = {}
        for h in (h1, h2):
            # the nearer of the two walls across this horizontal axis (the lower on a tie)
            near = min((w for w in walls if w.axis == h), key=lambda w: float(w.distance(p)))
            dists[near.name] = float(near.distance(p))
        info["from_walls_m"] = dists
        where = " and ".join(f"{v:.2f} m from {n}" for n, v in dists.items())
        info["text"] = (
            f"{camera.name}: {stand}on the {surface}, {where}, {height:.2f} m above the floor; "
            f"pan {pan:.0f}°, tilt {abs(tilt):.0f}° {'down' if tilt < 0 else 'up'}"
        )
    return info
