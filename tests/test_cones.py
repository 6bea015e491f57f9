import numpy as np
import pytest
from support.twins import cones as twin

from camplace.errors import CamplaceWarning
from camplace.mapping.cones import cones_from_positions, make_cones
from camplace.model import Trial


def _key(apex, axis):
    return np.lexsort(np.hstack([apex, axis]).T)


@pytest.mark.twins
@pytest.mark.parametrize("seed", range(8))
def test_cones_match_naive_twin(seed):
    rng = np.random.default_rng(seed)
    n_frames, n_markers = 4, 6
    pos = rng.uniform(0, 0.3, size=(n_frames, n_markers, 3))
    pos[rng.random((n_frames, n_markers)) < 0.2] = np.nan
    radius = rng.uniform(0.005, 0.03, size=n_markers)
    cones, skipped = cones_from_positions(pos, radius)
    apex, axis, cos_half, skipped_naive = twin.cones(pos, radius)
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
