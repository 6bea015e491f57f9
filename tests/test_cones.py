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


def _numpy_cones(positions, radius):
    """The former NumPy construction of cones_from_positions, kept as the kernel's
    bit-for-bit reference: (apex, axis, cos_half, skipped)."""
    pos = np.asarray(positions, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    i, j = np.triu_indices(pos.shape[1], k=1)
    pi, pj = pos[:, i], pos[:, j]
    apex = 0.5 * (pi + pj)
    half = 0.5 * (pj - pi)
    d = np.sqrt(np.einsum("fpk,fpk->fp", half, half))
    ri, rj = r[i][None, :], r[j][None, :]
    with np.errstate(invalid="ignore"):
        seen = np.isfinite(d)
        apart = seen & (2.0 * d >= ri + rj)
        to_j = apart & (d > rj)
        to_i = apart & (d > ri)
    skipped = int(2 * np.count_nonzero(seen) - np.count_nonzero(to_j) - np.count_nonzero(to_i))
    keep = np.stack([to_j, to_i], axis=-1)
    apex2 = np.broadcast_to(apex[:, :, None, :], keep.shape + (3,))
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = half / d[..., None]
        axis2 = np.stack([unit, -unit], axis=2)
        sin2 = np.stack([(rj / d) ** 2, (ri / d) ** 2], axis=-1)
    return apex2[keep], axis2[keep], np.sqrt(1.0 - sin2[keep]), skipped


@pytest.mark.parametrize("seed", range(6))
def test_kernel_cones_equal_the_numpy_construction_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    n_frames, n_markers = 7, 9
    pos = rng.uniform(-2, 2, size=(n_frames, n_markers, 3))
    pos[rng.random((n_frames, n_markers)) < 0.2] = np.nan
    pos[0, 1] = pos[0, 2] + 0.001  # overlapping spheres
    radius = rng.uniform(0.005, 0.03, size=n_markers)
    cones, skipped = cones_from_positions(pos, radius)
    apex, axis, cos_half, skipped_np = _numpy_cones(pos, radius)
    assert skipped == skipped_np
    assert np.array_equal(cones.apex, apex) and np.array_equal(cones.axis, axis) and np.array_equal(cones.cos_half, cos_half)


def test_kernel_cones_of_a_recorded_trial_equal_the_numpy_construction():
    from pathlib import Path

    from camplace.io.c3d import load_trial

    trial = load_trial(Path(__file__).resolve().parents[1] / "examples" / "trials" / "walk01.c3d")
    cones, skipped = cones_from_positions(trial.positions, trial.radius)
    apex, axis, cos_half, skipped_np = _numpy_cones(trial.positions, trial.radius)
    assert skipped == skipped_np
    assert np.array_equal(cones.apex, apex) and np.array_equal(cones.axis, axis) and np.array_equal(cones.cos_half, cos_half)


def test_no_frames_and_no_markers_give_no_cones():
    for shape in [(0, 5, 3), (3, 0, 3), (3, 1, 3)]:
        cones, skipped = cones_from_positions(np.zeros(shape), np.full(shape[1], 0.007))
        assert len(cones) == 0 and skipped == 0
