import itertools

import numpy as np
import pytest

from camplace.cones import cones_from_positions, make_cones
from camplace.errors import CamplaceWarning
from camplace.model import Trial


def naive_cones(positions, radius):
    """Obvious twin: loop over frames and ordered pairs."""
    apex, axis, cos_half, skipped = [], [], [], 0
    for frame in positions:
        for i, j in itertools.permutations(range(len(frame)), 2):
            if not (np.all(np.isfinite(frame[i])) and np.all(np.isfinite(frame[j]))):
                continue
            a = (frame[i] + frame[j]) / 2
            d = np.linalg.norm(frame[j] - a)
            if np.linalg.norm(frame[j] - frame[i]) < radius[i] + radius[j] or d <= radius[j]:
                skipped += 1
                continue
            apex.append(a)
            axis.append((frame[j] - a) / d)
            cos_half.append(np.cos(np.arcsin(radius[j] / d)))
    return np.array(apex).reshape(-1, 3), np.array(axis).reshape(-1, 3), np.array(cos_half), skipped


def _key(apex, axis):
    return np.lexsort(np.hstack([apex, axis]).T)


@pytest.mark.parametrize("seed", range(8))
def test_cones_match_naive_twin(seed):
    rng = np.random.default_rng(seed)
    n_frames, n_markers = 4, 6
    pos = rng.uniform(0, 0.3, size=(n_frames, n_markers, 3))
    pos[rng.random((n_frames, n_markers)) < 0.2] = np.nan
    radius = rng.uniform(0.005, 0.03, size=n_markers)
    cones, skipped = cones_from_positions(pos, radius)
    apex, axis, cos_half, skipped_naive = naive_cones(pos, radius)
    assert skipped == skipped_naive
    assert len(cones) == len(cos_half)
    a, b = _key(cones.apex, cones.axis), _key(apex, axis)
    np.testing.assert_allclose(cones.apex[a], apex[b], atol=1e-12)
    np.testing.assert_allclose(cones.axis[a], axis[b], atol=1e-12)
    np.testing.assert_allclose(cones.cos_half[a], cos_half[b], atol=1e-12)


def test_cone_geometry_is_tangent_to_far_marker():
    pos = np.array([[[0.0, 0, 1], [0.2, 0, 1]]])
    cones, skipped = cones_from_positions(pos, np.array([0.01, 0.02]))
    assert skipped == 0 and len(cones) == 2
    np.testing.assert_allclose(cones.apex, [[0.1, 0, 1], [0.1, 0, 1]])
    np.testing.assert_allclose(cones.axis, [[1, 0, 0], [-1, 0, 0]])
    # towards marker 1 (r = 0.02 at d = 0.1) then towards marker 0 (r = 0.01)
    np.testing.assert_allclose(cones.cos_half, [np.sqrt(1 - 0.2**2), np.sqrt(1 - 0.1**2)])


def test_overlapping_pairs_are_skipped_and_warned():
    pos = np.array([[[0.0, 0, 1], [0.01, 0, 1], [1.0, 0, 1]]])
    trial = Trial(name="t", labels=("A", "B", "C"), positions=pos, rate=100, frames=[0], radius=0.007)
    with pytest.warns(CamplaceWarning, match=r"^t: skipped 2 of 6 marker pairs \(33%\) whose spheres overlap"):
        cones = make_cones(trial)
    assert len(cones) == 4
