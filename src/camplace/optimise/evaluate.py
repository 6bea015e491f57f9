"""A layout scored against a map: each camera's cost and percentile, its separations, and
where it goes.

:func:`evaluate_layout` scores a layout the user gives (:func:`score_position` per
camera, :func:`percentile_of` among the candidates); :func:`separation_table`,
:func:`tier_table` and :func:`violations` describe how its cameras stand to each other
under the separation rule; :func:`installer_info` says where a camera goes in words a
person with a tape measure can use.  A camera far from every mapped surface is scored on
the nearest one, with a :class:`~camplace.errors.CamplaceWarning`.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from camplace.config import schema
from camplace.errors import CamplaceWarning, ConfigError, InfeasibleError
from camplace.model import (
    AXES,
    CEILING,
    VOLUME_PREFIX,
    Camera,
    EvaluationInfo,
    Lab,
    Layout,
    Neighbour,
    OcclusionMap,
    SeparationRow,
    Tier,
    TierTable,
    Violation,
    horizontal_axes,
    rotation_angles,
    surface_names,
    wall_names,
)
from camplace.optimise import separation as sep
from camplace.optimise.candidates import (
    FREE_STANDING,
    Candidates,
    azimuth_deg,
    build_candidates,
    check_spacing,
    check_statistic,
    mountable_surfaces,
    patch_bounds,
    patch_cost,
)
from camplace.optimise.problem import check_request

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
            f"{name} is {dist:.2f} m from the nearest mapped surface ({best}): its score is that of the surface behind it",
            CamplaceWarning,
            stacklevel=3,
        )
    return cost, best, dist


def scored_camera(cam: Camera, omap: OcclusionMap, lab: Lab, cands: Candidates, statistic: str, *, kept: bool, view=None) -> Camera:
    """``cam`` with its occlusion score at its position and that score's percentile among
    the candidates."""
    score, surf, _ = score_position(
        omap,
        lab,
        cam.position,
        cam.surface,
        spacing=cands.spacing,
        statistic=statistic,
        name=cam.name,
        view=view,
        target=cands.target,
        camera=cam,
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


def sight_lines(positions: np.ndarray, target: np.ndarray) -> np.ndarray:
    d = np.asarray(positions, dtype=float).reshape(-1, 3) - target
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def camera_tiers(cameras: Sequence[Camera], lab) -> np.ndarray:
    """(n,) the tier of each camera in ``lab.mounting.tiers`` (its height above the floor,
    or the ceiling), :data:`~camplace.optimise.separation.NO_TIER` for none."""
    pos = np.array([c.position for c in cameras]).reshape(-1, 3)
    height = pos[:, AXES.index(lab.up)] - lab.floor_level
    return sep.tier_of(height, [c.surface == CEILING for c in cameras], lab.mounting.tiers)


def tier_table(cameras: Sequence[Camera], target: np.ndarray, lab, min_sight_deg: float) -> TierTable:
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
        out.append(
            Tier(
                label=label,
                cameras=tuple(cameras[i].name for i in members),
                gaps_deg=tuple(gaps),
                min_gap_deg=float(min(gaps)) if gaps else float("nan"),
            )
        )
    sight = sight_lines(pos, target) if len(pos) else np.zeros((0, 3))
    d = sep.sight_angle(sight[:, None, :], sight[None, :, :]) if len(pos) >= 2 else np.zeros((0, 0))
    found = float(d[np.triu_indices(len(pos), 1)].min()) if len(pos) >= 2 else float("nan")
    return TierTable(
        tiers=tuple(out),
        untiered=tuple(cameras[i].name for i in np.flatnonzero(tier == sep.NO_TIER)),
        min_sight_deg=float(min_sight_deg),
        min_sight_found=found,
    )


def layout_tiers(cameras: Sequence[Camera], target: np.ndarray, lab, n_cameras: int, min_sep: float) -> TierTable | None:
    """The :func:`tier_table` of ``cameras`` when the tier rule applies to ``n_cameras``
    cameras at ``min_sep`` degrees in ``lab``'s tiers
    (:func:`~camplace.optimise.separation.tiered_active`), with the lab's line-of-sight
    minimum; None when it does not."""
    if not sep.tiered_active(n_cameras, min_sep, lab.mounting.tiers):
        return None
    return tier_table(cameras, target, lab, lab.min_sight_deg)


def within_tier_separation(tiers: TierTable) -> float:
    """The smallest azimuth gap within a tier of a :func:`tier_table` [degrees] (NaN when
    no tier holds two cameras): the layout's smallest separation under the tier rule."""
    gaps = [t.min_gap_deg for t in tiers.tiers if np.isfinite(t.min_gap_deg)]
    return float(min(gaps)) if gaps else float("nan")


def separation_table(cameras: Sequence[Camera], target: np.ndarray, up: str, measure: str) -> dict[str, SeparationRow]:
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
    sight = sight_lines(pos, target)
    k = AXES.index(up)
    elev = np.degrees(np.arcsin(np.clip(sight[:, k], -1, 1)))
    for i, n in enumerate(names):
        out[n] = SeparationRow(float(az[i]), float(elev[i]))
    if len(names) < 2:
        return out
    if measure == "azimuth":
        order = np.lexsort((np.arange(len(names)), az))
        for r, i in enumerate(order):
            prev_i, next_i = order[r - 1], order[(r + 1) % len(order)]
            nb = (
                Neighbour(names[prev_i], "clockwise", float(sep.circular_difference(az[i], az[prev_i]))),
                Neighbour(names[next_i], "counter-clockwise", float(sep.circular_difference(az[i], az[next_i]))),
            )
            out[names[i]] = replace(out[names[i]], neighbours=nb, nearest_deg=min(x.deg for x in nb))
    else:
        d = sep.sight_angle(sight[:, None, :], sight[None, :, :])
        np.fill_diagonal(d, np.inf)
        for i in range(len(names)):
            j = int(np.argmin(d[i]))
            out[names[i]] = replace(out[names[i]], neighbours=(Neighbour(names[j], "nearest", float(d[i, j])),), nearest_deg=float(d[i, j]))
    return out


def pairwise_separation(cameras: Sequence[Camera], target, up, measure) -> np.ndarray:
    """(n, n) separation [deg] between every two cameras, as ``measure`` defines it."""
    pos = np.array([c.position for c in cameras]).reshape(-1, 3)
    if measure == "azimuth":
        a = azimuth_deg(pos, target, up)
        return sep.circular_difference(a[:, None], a[None, :])
    s = sight_lines(pos, target)
    return sep.sight_angle(s[:, None, :], s[None, :, :])


def min_separation_found(cameras, target, up, measure) -> float:
    if len(cameras) < 2:
        return float("nan")
    d = pairwise_separation(cameras, target, up, measure)
    return float(d[np.triu_indices(len(cameras), 1)].min())


def violations(cameras: Sequence[Camera], target, up, measure, min_sep, lab=None) -> list[Violation]:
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
        s = sight_lines(pos, target)
        d_sight = sep.sight_angle(s[:, None, :], s[None, :, :])
        out = []
        for d, minimum, rule in ((d_tier, min_sep, "within a tier"), (d_sight, lab.min_sight_deg, "lines of sight")):
            if minimum <= sep.ANGLE_TOL:
                continue
            i, j = np.nonzero(np.triu(sep.conflicts(d, minimum), 1))
            out += [Violation((names[a], names[b]), float(d[a, b]), float(minimum), rule) for a, b in zip(i, j)]
        return out
    d = pairwise_separation(cameras, target, up, measure)
    i, j = np.nonzero(np.triu(sep.conflicts(d, min_sep), 1))
    return [Violation((names[a], names[b]), float(d[a, b]), float(min_sep), measure) for a, b in zip(i, j)]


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
        The same cameras, scored, and ``info`` an :class:`~camplace.model.EvaluationInfo`
        (the summed score, the separations, the pairs closer than the minimum, the
        per-camera azimuth, elevation and neighbours).
    """
    measure = lab.separation if separation is None else separation
    min_sep = lab.min_separation_deg if min_separation_deg is None else min_separation_deg
    _, min_sep, measure = check_request(1, min_sep, measure)
    cands = build_candidates(omap, lab, spacing, statistic=statistic, view=view) if candidates is None else candidates
    target = lab.aim_point()
    if scored:
        scored = list(layout.cameras)
    else:
        scored = [scored_camera(cam, omap, lab, cands, statistic, kept=cam.kept, view=view) for cam in layout.cameras]
    info = EvaluationInfo(
        objective=float(np.nansum([c.score for c in scored])),
        statistic=statistic,
        spacing=cands.spacing,
        fov_deg=None if view is None else view.fov_deg,
        layers=tuple(omap.layers),
        separation=measure,
        min_separation_deg=min_sep,
        min_separation_found=min_separation_found(scored, target, lab.up, measure),
        violations=tuple(violations(scored, target, lab.up, measure, min_sep, lab)),
        n_candidates=cands.n,
        cameras=separation_table(scored, target, lab.up, measure),
        tiers=layout_tiers(scored, target, lab, len(scored), min_sep),
        # an evaluation solves nothing: the layout keeps the record of the trials it was solved on
        solved_on=tuple(layout.info.solved_on) if layout.info is not None else (),
    )
    return Layout(cameras=tuple(scored), target=target, name=layout.name, info=info)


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
        info["roll_deg"] = rotation_angles(camera.rotation, lab.up)[2]
    elif camera.roll_deg:
        info["roll_deg"] = float(camera.roll_deg)
    if camera.fov_deg is not None:
        info["fov_deg"] = [float(x) for x in camera.fov_deg]
    if camera.max_range is not None:
        info["max_range_m"] = float(camera.max_range)
    stand = f"free-standing {offset:.2f} m in front of {surface}, " if offset > lab.mounting.setback + FREE_STANDING else ""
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
