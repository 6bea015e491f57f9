"""The movement against a lab's room: ``preview --lab LAB TRIALS`` draws it and says, per
trial, the share of marker samples outside the room and the capture volume; ``info --lab``
says the same; both warn when any sample is outside the room."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from camplace.cli import main
from camplace.commands import TrialSelection, run_info, run_preview
from camplace.errors import CamplaceWarning
from camplace.io.c3d import load_trial
from camplace.io.lab import load_lab
from camplace.mapping.room import marker_sample, room_fit

pytest.importorskip("ezc3d")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "trials"
TRIALS = sorted(EXAMPLES.glob("*.c3d"))

# The walks run from x = 0 to 4.3 m: this room ends at x = 2 m, its volume at 1.5 m.
SMALL_LAB = """\
room:
  x: [-1.0, 2.0]
  y: [-2.0, 3.0]
  z: [0.0, 3.0]
volume:
  x: [0.0, 1.5]
  y: [0.0, 1.0]
  z: [0.0, 2.0]
"""

BIG_LAB = """\
room:
  x: [-4.0, 8.0]
  y: [-4.0, 5.0]
  z: [0.0, 3.0]
"""


@pytest.fixture
def small_lab(tmp_path) -> Path:
    path = tmp_path / "small.yaml"
    path.write_text(SMALL_LAB)
    return path


def expected(path, lab_path, frames=None) -> tuple[int, int, int]:
    """(valid samples, outside the room, outside the volume) counted here from the arrays."""
    lab = load_lab(lab_path)
    p = load_trial(path, lab, frames=frames).positions.reshape(-1, 3)
    p = p[~np.isnan(p).any(axis=1)]

    def outside(lo, hi):
        return int(np.sum((p < np.asarray(lo)).any(axis=1) | (p > np.asarray(hi)).any(axis=1)))

    return len(p), outside([-1.0, -2.0, 0.0], [2.0, 3.0, 3.0]), outside([0.0, 0.0, 0.0], [1.5, 1.0, 2.0])


def test_preview_with_trials_says_the_share_outside_a_small_room_and_warns(small_lab, tmp_path):
    png = tmp_path / "preview.png"
    with pytest.warns(CamplaceWarning, match="marker samples lie outside the room") as caught:
        r = run_preview(small_lab, trials=TRIALS, out=png)
    assert png.read_bytes()[:4] == b"\x89PNG" and r.written == png
    assert [f.trial for f in r.fits] == [p.stem for p in TRIALS] and len(r.trials) == len(TRIALS)
    message = str(caught[0].message)
    for path, fit in zip(TRIALS, r.fits):
        n, out_room, out_volume = expected(path, small_lab)
        assert (fit.samples, fit.outside_room, fit.outside_volume) == (n, out_room, out_volume)
        assert 0.3 < fit.room_share < 0.9 and fit.volume_share > fit.room_share  # most of the walk is beyond x = 2 m
        share = f"{100.0 * out_room / n:.1f}%"
        assert f"{fit.trial}: {out_room:,} of {n:,} marker samples ({share}) outside the room" in fit.text()
        assert f"{fit.trial} {share} of {n:,}" in message


def test_preview_on_the_command_line_prints_each_trial_and_the_warning(small_lab, tmp_path, capsys):
    png = tmp_path / "p.png"
    assert main(["preview", "--lab", str(small_lab), *map(str, TRIALS[:2]), "--out", str(png), "--frames", "::3"]) == 0
    out, err = capsys.readouterr()
    assert png.is_file()
    for path in TRIALS[:2]:
        n, out_room, out_volume = expected(path, small_lab, frames=(None, None, 3))
        line = (
            f"  {path.stem}: {out_room:,} of {n:,} marker samples ({100.0 * out_room / n:.1f}%) outside the room, "
            f"{out_volume:,} ({100.0 * out_volume / n:.1f}%) outside the capture volume"
        )
        assert line in out.splitlines()
    warned = [x for x in err.splitlines() if x.startswith("camplace: warning:")]
    assert len(warned) == 1 and f"{small_lab}: marker samples lie outside the room (x [-1, 2], y [-2, 3], z [0, 3] m)" in warned[0]


def test_preview_of_a_room_that_holds_the_walk_warns_nothing(tmp_path):
    lab = tmp_path / "big.yaml"
    lab.write_text(BIG_LAB)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CamplaceWarning)
        r = run_preview(lab, trials=TRIALS[:1], select=TrialSelection(frames=(0, 50, None)))
    assert r.fits[0].outside_room == 0 and r.fits[0].outside_volume is None  # no capture volume in this lab
    assert "0 of" in r.fits[0].text() and "capture volume" not in r.fits[0].text()
    assert r.trials[0].n_frames == 50


def test_preview_without_trials_is_as_before(small_lab, tmp_path, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("error", CamplaceWarning)
        r = run_preview(small_lab, out=tmp_path / "p.png")
    assert r.fits == () and r.trials == () and r.candidates.n > 0
    assert main(["preview", "--lab", str(small_lab), "--out", str(tmp_path / "q.png")]) == 0
    out = capsys.readouterr().out
    assert "marker samples" not in out and (tmp_path / "q.png").is_file()


def test_the_picture_shows_the_samples_outside_in_red(small_lab, monkeypatch, tmp_path):
    import camplace.render.plots as plots

    drawn = {}

    def draw(ax, points, box, up):
        drawn["points"], drawn["box"] = points, box

    monkeypatch.setattr(plots, "draw_markers", draw)
    with pytest.warns(CamplaceWarning):
        run_preview(small_lab, trials=TRIALS[:1], out=tmp_path / "p.png")
    trial = load_trial(TRIALS[0], load_lab(small_lab))
    assert 1000 < len(drawn["points"]) <= 4000
    np.testing.assert_array_equal(drawn["points"], marker_sample([trial]))
    assert not drawn["box"].contains(drawn["points"]).all()


def test_marker_sample_goes_round_every_marker():
    trial = load_trial(TRIALS[0])
    p = marker_sample([trial], max_points=trial.n_markers * 10)
    assert len(p) <= trial.n_markers * 10 + 1
    # samples of many markers, not every so many frames of one: a body's height, not a point's
    assert np.ptp(p[:, 2]) > 1.0


def test_info_with_a_small_room_warns_with_the_same_share(small_lab):
    with pytest.warns(CamplaceWarning, match="marker samples lie outside the room") as caught:
        r = run_info(TRIALS[:1], lab=small_lab)
    n, out_room, out_volume = expected(TRIALS[0], small_lab)
    fit = r.fits[0]
    assert (fit.samples, fit.outside_room, fit.outside_volume) == (n, out_room, out_volume)
    assert f"  in the lab: {out_room:,} of {n:,} marker samples ({100.0 * out_room / n:.1f}%) outside the room" in r.text[0]
    assert f"{TRIALS[0].stem} {100.0 * out_room / n:.1f}% of {n:,}" in str(caught[0].message)
    # the same figure as preview's, from the same helper
    assert fit == room_fit(load_trial(TRIALS[0], load_lab(small_lab)), load_lab(small_lab))


def test_info_on_the_command_line_warns(small_lab, capsys):
    assert main(["info", "--lab", str(small_lab), str(TRIALS[0])]) == 0
    out, err = capsys.readouterr()
    assert "in the lab:" in out and "outside the room" in out
    assert any(x.startswith("camplace: warning:") and "outside the room" in x for x in err.splitlines())


def test_info_without_a_lab_says_nothing_of_a_room():
    with warnings.catch_warnings():
        warnings.simplefilter("error", CamplaceWarning)
        r = run_info(TRIALS[:1])
    assert r.fits == () and "in the lab:" not in r.text[0]
