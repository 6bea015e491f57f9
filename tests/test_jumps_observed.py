"""The observed-jumps benchmark's core (benchmarks/jumps_observed.py): the residual, the
changes of a camera set, the shuffle control, and the first table on one real trial
(skipped when the real recordings are not on this machine)."""

from __future__ import annotations

import warnings

import jumps_observed as jo  # benchmarks/jumps_observed.py, on pytest's pythonpath
import numpy as np
import pytest
import validate_masks as vm


def test_the_residual_of_a_quadratic_is_zero_and_of_a_step_half_the_step():
    t = np.arange(20.0)
    pos = np.zeros((20, 2, 3))
    pos[:, 0, 0] = 0.3 + 0.01 * t - 0.002 * t**2  # a quadratic in time [m]
    pos[10:, 1, 2] = 0.004  # a 4 mm step at frame 10
    valid = np.ones((20, 2), dtype=bool)
    r = jo.residuals(pos, valid)
    assert np.all(np.isnan(r[:3])) and np.all(np.isnan(r[-3:]))
    assert np.allclose(r[3:-3, 0], 0.0, atol=1e-9)
    assert r[10, 1] == pytest.approx(2.0)  # [mm]
    valid[12, 1] = False  # a gap in the window: no residual
    r = jo.residuals(pos, valid)
    assert np.all(np.isnan(r[9:16, 1])) and np.isfinite(r[8, 1]) and np.isfinite(r[16, 1])


def test_changes_are_read_from_the_camera_bits_of_consecutive_reconstructed_samples():
    mask = np.array([[0b011], [0b011], [0b111], [0b111], [0b101], [0b101]], dtype=np.uint8)
    valid = np.array([[True], [True], [True], [False], [True], [True]])
    changed, same = jo.mask_changes(mask | 0x80, valid)  # the top bit is not a camera
    assert changed[:, 0].tolist() == [False, False, True, False, False, False]
    assert same[:, 0].tolist() == [False, True, False, False, False, True]


def test_quiet_samples_have_no_change_in_their_fit_window():
    changed = np.zeros((12, 1), dtype=bool)
    changed[6] = True  # the set differs between frames 5 and 6
    q = jo.quiet(changed)[:, 0]
    # a window f-3..f+3 holds that step when it holds both 5 and 6: f = 3 ... 8
    assert q.tolist() == [True] * 3 + [False] * 6 + [True] * 3


def test_the_shuffles_permute_within_each_group_only():
    rng = np.random.default_rng(1)
    groups = np.array([2, 0, 2, 1, 0, 2, 1])
    values = np.arange(7.0)
    out = jo.shuffles_within(values, groups, 50, rng)
    for row in out:
        for g in np.unique(groups):
            assert sorted(row[groups == g]) == sorted(values[groups == g])
    assert len({tuple(row) for row in out}) > 1


def test_the_control_keeps_what_markers_share_and_loses_what_times_share():
    rng = np.random.default_rng(0)
    marker = np.repeat(np.arange(10), 40)
    level = rng.normal(size=10)[marker]  # each marker's own level, in both
    times = rng.normal(size=len(marker))
    observed = level + times + 0.3 * rng.normal(size=len(marker))
    near = level + rng.normal(size=len(marker))
    remain = rng.integers(2, 5, size=len(marker))
    both = jo.correlation(level + times, observed, near, marker, remain, shuffles=200, rng=rng)
    only_markers = jo.correlation(level + rng.normal(size=len(marker)), observed, near, marker, remain, shuffles=200, rng=rng)
    assert both.n == len(marker) and both.n_nearby == len(marker)
    assert both.rho > both.control_hi and both.p < 0.01 and both.partial > both.partial_hi
    assert only_markers.control_lo <= only_markers.rho <= only_markers.control_hi
    assert only_markers.control_mean > 0.1  # the markers' levels survive the shuffle


TRIAL = vm.DEFAULT_DATA / vm.TRIALS[0]


@pytest.mark.skipif(not TRIAL.is_file(), reason="the real recordings are not on this machine")
def test_gait_raw_residuals_are_larger_where_the_camera_set_changes():
    from camplace.io.c3d import load_trial

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        trial = load_trial(TRIAL)
    c = jo.contrast(trial)
    assert (c.n_change, c.n_same) == (243, 1418)
    assert c.median_change == pytest.approx(1.12, abs=0.01) and c.median_same == pytest.approx(0.65, abs=0.01)
