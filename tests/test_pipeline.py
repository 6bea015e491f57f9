from dataclasses import replace

import numpy as np
import pytest

import camplace
from camplace.errors import CamplaceWarning, ConfigError
from camplace.mapping.occlusion import occlusion_map, trial_weights
from camplace.mapping.room import default_lab
from camplace.model import Box, Lab, Trial


def _trial(name, n_frames, seed, offset=(0.0, 0.0, 0.0)):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n_frames)
    base = np.stack([1.0 + 2.0 * t, 0.5 + 0 * t, 1.0 + 0 * t], axis=1) + offset
    offs = rng.uniform(-0.3, 0.3, size=(6, 3))
    pos = base[:, None, :] + offs[None]
    return Trial(name=name, labels=tuple("ABCDEF"), positions=pos, rate=100, frames=np.arange(n_frames), radius=0.007)


LAB = Lab(room=Box([-1.0, -2.0, 0.0], [5.0, 3.0, 2.5]), cell=0.05)


def test_map_counts_equal_the_sum_of_cones_per_trial():
    a, b = _trial("walk", 12, 1), _trial("stairs", 7, 2)
    both = occlusion_map([a, b], LAB)
    only_a, only_b = occlusion_map(a, LAB), occlusion_map(b, LAB)
    assert both.n_cones == only_a.n_cones + only_b.n_cones == (12 + 7) * 6 * 5
    for name in both.surfaces:
        np.testing.assert_array_equal(both[name].counts, only_a[name].counts + only_b[name].counts)
        np.testing.assert_array_equal(both[name].occlusion, both[name].counts)


def test_weights_and_normalisation():
    a, b = _trial("walk01", 12, 1), _trial("stairs01", 7, 2)
    omap = occlusion_map([a, b], LAB, weights={"walk*": 2.0, "stairs*": 0.5}, normalise=True)
    ma, mb = occlusion_map(a, LAB), occlusion_map(b, LAB)
    assert [t[3] for t in omap.trials] == [2.0, 0.5] and omap.normalised
    for name in omap.surfaces:
        expected = 2.0 * ma[name].counts / 12 + 0.5 * mb[name].counts / 7
        np.testing.assert_allclose(omap[name].occlusion, expected)


def test_chunking_does_not_change_counts(monkeypatch):
    import camplace.mapping.counts as counts

    trial = _trial("walk", 15, 3)
    whole = occlusion_map(trial, LAB)
    monkeypatch.setattr(counts, "CHUNK_CONES", 31)  # one frame (30 cones) per chunk
    chunked = occlusion_map(trial, LAB)
    for name in whole.surfaces:
        np.testing.assert_array_equal(whole[name].counts, chunked[name].counts)


def test_lab_weights_and_bad_weights():
    a, b = _trial("walk01", 3, 1), _trial("stairs01", 3, 2)
    lab = replace(LAB, trial_weights=(("stairs*", 4.0),))
    np.testing.assert_array_equal(trial_weights([a, b], lab), [1.0, 4.0])
    with pytest.raises(ConfigError, match=r"^trial weights: got 1 weights for 2 trials; expected one per trial$"):
        trial_weights([a, b], lab, [1.0])
    with pytest.raises(ConfigError, match=r"^trial weights: -1.0 is not allowed; expected a finite number >= 0$"):
        trial_weights([a, b], lab, [1.0, -1.0])


def test_default_lab_encloses_the_movement():
    trial = _trial("walk", 10, 4)
    lab = default_lab([trial])
    assert lab.is_default and lab.volume is not None
    p = trial.positions.reshape(-1, 3)
    assert lab.room.contains(p).all() and lab.volume.contains(p).all()
    assert lab.room.lo[2] == 0.0 and lab.room.size[2] >= 3.0
    assert np.all(lab.room.lo[:2] <= p[:, :2].min(axis=0) - 3.0 + 1e-9)


def test_samples_outside_the_room_are_a_warning():
    trial = _trial("walk", 5, 5, offset=(0.0, 0.0, -0.95))  # some markers below the floor
    with pytest.warns(
        CamplaceWarning,
        match=r"^walk: \d+ of 30 samples \(\d+%\) lie outside the room: \d+ below the floor \(up to 0\.\d{3} m\); their cones are still counted$",
    ):
        occlusion_map(trial, LAB)


def test_no_trials_is_an_error():
    with pytest.raises(ConfigError, match="no trials given"):
        occlusion_map([], LAB)


def test_public_api_is_lazy_and_complete():
    for name in camplace.__all__:
        assert getattr(camplace, name) is not None


def test_default_lab_refuses_a_movement_no_room_holds():
    """Damaged samples (or a unit slip) 2 km away make no default room: one line naming
    the trial, the axis and the span, before any grid is sized."""
    t = _trial("walk", 5, 3)
    pos = np.array(t.positions)
    pos[2, 1] = [2000.0, 0.5, 1.0]
    bad = replace(t, positions=pos, source="trials/walk.c3d")
    with pytest.raises(ConfigError, match=r"^trials/walk.c3d: the markers span 1999 m along x .*expected a movement within 100 m"):
        default_lab([bad])
    default_lab([t])  # the undamaged trial is fine


def test_out_of_memory_is_one_line(monkeypatch, capsys, tmp_path):
    from camplace import cli

    def no_memory(args):
        raise MemoryError("Unable to allocate 1.17 GiB")

    monkeypatch.setattr(cli, "cmd_info", no_memory)
    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    for action in parser._subparsers._group_actions[0].choices.values():
        if action.prog.endswith(" info"):
            action.set_defaults(func=no_memory)
    assert cli.main(["info", str(tmp_path / "x.c3d")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "camplace: error: out of memory (Unable to allocate 1.17 GiB); expected a smaller job: fewer frames (--frames ::N), a larger grid.cell or a smaller room"
    ]
