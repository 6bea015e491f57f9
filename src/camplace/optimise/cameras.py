"""The cameras of a recommended layout: the kept ones a request names, new ones on the
chosen candidates (named ``cam1``, ``cam2``, ... in azimuth order, never a name the lab
already has), and every camera in azimuth order about the target."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from fnmatch import fnmatchcase

import numpy as np

from camplace.errors import ConfigError
from camplace.model import AXES, CEILING, Camera, Lab
from camplace.optimise.candidates import Candidates, azimuth_deg
from camplace.optimise.evaluate import percentile_of, sight_lines
from camplace.optimise.problem import Fixed


def kept_cameras(lab: Lab, keep: Iterable) -> list[Camera]:
    """The lab's cameras marked ``kept``, plus those named in ``keep`` (names, globs such
    as ``cam*``, or Camera objects), in that order, each once."""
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


def kept_fixed(kept_scored: Sequence[Camera], target: np.ndarray, lab) -> Fixed:
    """The kept cameras as the optimiser's :class:`~.placement.Fixed` directions, with their
    mounting height above the floor and whether they hang from the ceiling (their tier)."""
    kpos = np.array([c.position for c in kept_scored]).reshape(-1, 3)
    k = AXES.index(lab.up)
    floor = float(lab.floor_level)
    return Fixed(
        names=tuple(c.name for c in kept_scored),
        azimuth=azimuth_deg(kpos, target, lab.up) if len(kpos) else np.zeros(0),
        sight=sight_lines(kpos, target) if len(kpos) else np.zeros((0, 3)),
        cost=[c.score for c in kept_scored],
        height=kpos[:, k] - floor,
        on_ceiling=[c.surface == CEILING for c in kept_scored],
    )


def fresh_names(n: int, taken: set, cands: Candidates, chosen) -> list[str]:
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


def match_names(cands, best, best_names, alt) -> list[str]:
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


def candidate_camera(cands: Candidates, i: int, name: str) -> Camera:
    return Camera(
        name=name,
        position=cands.position[i],
        surface=cands.surface_of(i),
        kept=False,
        score=float(cands.cost[i]),
        percentile=percentile_of(float(cands.cost[i]), cands.cost),
    )


def by_azimuth(cameras: list[Camera], target, up) -> list[Camera]:
    if not cameras:
        return []
    az = azimuth_deg(np.array([c.position for c in cameras]), target, up)
    return [cameras[i] for i in np.lexsort((np.arange(len(cameras)), az))]
