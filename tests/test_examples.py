"""The bundled example trials (examples/trials): the script regenerates them, and they hold
what examples/README.md says they hold."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.generated import assert_same_c3d

ezc3d = pytest.importorskip("ezc3d")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TRIALS = EXAMPLES / "trials"

# As documented in examples/README.md.
MARKERS = [
    "LFHD",
    "RFHD",
    "LBHD",
    "RBHD",
    "C7",
    "T10",
    "CLAV",
    "STRN",
    "RBAK",
    "LSHO",
    "LUPA",
    "LELB",
    "LFRM",
    "LWRA",
    "LWRB",
    "LFIN",
    "RSHO",
    "RUPA",
    "RELB",
    "RFRM",
    "RWRA",
    "RWRB",
    "RFIN",
    "LASI",
    "RASI",
    "LPSI",
    "RPSI",
    "LTHI",
    "LKNE",
    "LTIB",
    "LANK",
    "LHEE",
    "LTOE",
    "RTHI",
    "RKNE",
    "RTIB",
    "RANK",
    "RHEE",
    "RTOE",
]
FRAMES = {"walk01": 280, "walk02": 300, "stairs01": 370}
GAPS = {  # label: (first frame, number of frames)
    "walk01": {"LHEE": (141, 5), "RWRB": (88, 9), "RFIN": (0, 4), "LTOE": (212, 3)},
    "walk02": {"RHEE": (176, 6), "LWRA": (57, 11), "T10": (240, 4)},
    "stairs01": {"RTOE": (118, 7), "LASI": (201, 5), "LFIN": (260, 10)},
}
SPEED = {"walk01": 1.30, "walk02": 1.18}  # [m/s]
WALKS = sorted(SPEED)


def stair_height(x):
    """The staircase of stairs01 [m]: 4 rises of 0.17 m, treads 0.28 m, first riser at 2 m."""
    return 0.17 * np.clip(np.floor((np.asarray(x) - 2.0) / 0.28) + 1, 0, 4)


def read(path):
    """Labels, points (n_frames, n_points, 3) in file units, fourth-word residuals, params."""
    c = ezc3d.c3d(str(path))
    xyz = np.transpose(c["data"]["points"][:3], (2, 1, 0))
    residuals = c["data"]["meta_points"]["residuals"][0].T
    return c["parameters"]["POINT"]["LABELS"]["value"], xyz, residuals, c["parameters"]


def markers(name):
    """{label: (n_frames, 3) [m]} of a committed trial, NaN at gaps."""
    labels, xyz, _, _ = read(TRIALS / f"{name}.c3d")
    return {label: xyz[:, i] / 1000.0 for i, label in enumerate(labels) if label in MARKERS}


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    """The trials written afresh by examples/make_trials.py into a temporary folder."""
    import make_trials  # examples/, on pytest's pythonpath

    out = tmp_path_factory.mktemp("trials")
    assert make_trials.main(["--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_regenerating_gives_the_committed_file(regenerated, name):
    # What the files hold, not their bytes: another CPU, numpy or ezc3d may round the
    # last bit differently.
    assert_same_c3d(regenerated / f"{name}.c3d", TRIALS / f"{name}.c3d", name)


def test_regenerating_leaves_only_the_trials(regenerated):
    assert sorted(p.name for p in regenerated.iterdir()) == sorted(f"{n}.c3d" for n in FRAMES)


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_parameters_are_as_documented(name):
    path = TRIALS / f"{name}.c3d"
    labels, xyz, _, params = read(path)
    point = params["POINT"]
    assert labels == MARKERS + ["LKneeAngles"]
    assert point["ANGLES"]["value"] == ["LKneeAngles"]
    assert point["RATE"]["value"][0] == 100.0
    assert point["UNITS"]["value"] == ["mm"]
    assert point["FRAMES"]["value"][0] == xyz.shape[0] == FRAMES[name]
    assert params["MANUFACTURER"]["SOFTWARE"]["value"] == ["examples/make_trials.py"]
    assert path.stat().st_size < 300_000


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_gaps_are_as_documented_and_written_as_invalid_samples(name):
    labels, xyz, residuals, _ = read(TRIALS / f"{name}.c3d")
    gap = np.isnan(xyz).any(axis=-1)
    assert np.array_equal(gap, residuals < 0)  # fourth word -1 exactly at the gaps
    found = {}
    for i, label in enumerate(labels):
        frames = np.flatnonzero(gap[:, i])
        if frames.size:
            found[label] = (int(frames[0]), int(frames.size))
            assert np.array_equal(frames, np.arange(frames[0], frames[0] + frames.size)), label
    assert found == GAPS[name]


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_markers_stay_above_the_floor(name):
    for label, p in markers(name).items():
        ground = stair_height(p[:, 0]) if name.startswith("stairs") else 0.0
        assert np.nanmin(p[:, 2] - ground) > 0.02, label


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_left_and_right_markers_are_a_body_width_apart(name):
    m = markers(name)
    lateral = {  # median left-minus-right y [m]: (low, high)
        ("LASI", "RASI"): (0.23, 0.27),
        ("LPSI", "RPSI"): (0.07, 0.11),
        ("LKNE", "RKNE"): (0.18, 0.32),
        ("LANK", "RANK"): (0.14, 0.28),
        ("LSHO", "RSHO"): (0.33, 0.41),
        ("LELB", "RELB"): (0.35, 0.55),
        ("LFHD", "RFHD"): (0.10, 0.16),
    }
    for (left, right), (low, high) in lateral.items():
        width = np.nanmedian(m[left][:, 1] - m[right][:, 1])
        assert low < width < high, (left, right, width)


@pytest.mark.parametrize("name", WALKS)
def test_walks_cross_the_walkway_at_their_speed(name):
    m = markers(name)
    pelvis = (m["LASI"] + m["RASI"] + m["LPSI"] + m["RPSI"]) / 4
    duration = (FRAMES[name] - 1) / 100.0
    assert (pelvis[-1, 0] - pelvis[0, 0]) / duration == pytest.approx(SPEED[name], abs=0.03)
    assert 0.02 < np.ptp(pelvis[:, 2]) < 0.06  # bobbing [m]
    x = np.concatenate([p[:, 0] for p in m.values()])
    assert -0.1 < np.nanmin(x) and np.nanmax(x) < 4.5


@pytest.mark.parametrize("name", WALKS)
def test_a_flat_foot_does_not_slide(name):
    m = markers(name)
    for side in "LR":
        heel, toe = m[f"{side}HEE"], m[f"{side}TOE"]
        flat = (np.abs(heel[:, 2] - 0.035) < 0.002) & (np.abs(toe[:, 2] - 0.035) < 0.002)
        edges = np.flatnonzero(np.diff(np.r_[0, flat.astype(int), 0]))
        runs = [(a, b) for a, b in zip(edges[::2], edges[1::2]) if b - a >= 10]
        assert len(runs) >= 2, side
        for a, b in runs:
            for p in (heel, toe):
                assert np.nanmax(np.ptp(p[a:b, :2], axis=0)) < 0.004, (side, a, b)


def test_stairs_climb_to_the_landing():
    m = markers("stairs01")
    for side in "LR":
        heel, ankle = m[f"{side}HEE"], m[f"{side}ANK"]
        assert heel[0, 2] < 0.05 and ankle[0, 0] < 2.0  # standing on the floor before the stairs
        assert ankle[-1, 0] > 2.84 and heel[-1, 2] == pytest.approx(0.68 + 0.035, abs=0.005)  # on the landing
