"""``camplace lab init``: a commented starter lab file from the trials alone, the lab
map and solve use without --lab, that reads back to that lab."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from support.walkers import to_y_up, walk_z_up, write

import camplace
from camplace.cli import main
from camplace.commands import TrialSelection, run_lab_init
from camplace.errors import ConfigError
from camplace.io.c3d import load_trial
from camplace.io.lab import load_lab
from camplace.mapping.occlusion import lab_for

pytest.importorskip("ezc3d")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "trials"
TRIALS = sorted(EXAMPLES.glob("*.c3d"))


def y_up_walk(path, n: int = 50) -> Path:
    """A C3D file of the walk in Motive's frame: Y up, (x, y, z) -> (x, z, -y) [mm]."""
    return write(path, to_y_up(walk_z_up(n)))


def assert_same_lab(read, lab):
    assert read.up == lab.up
    assert read.room == lab.room
    assert read.volume == lab.volume
    assert read.mounting == lab.mounting
    assert np.array_equal(read.aim_point(), lab.aim_point())
    assert (read.target is None) == (lab.target is None)
    assert read.body.template == lab.body.template


def test_the_starter_lab_is_the_default_lab_and_reads_back_to_it(tmp_path):
    out = tmp_path / "new folder" / "lab.yaml"  # a missing folder is made
    r = run_lab_init(TRIALS, out=out)
    assert r.written == out and out.is_file()
    assert out.read_text() == r.text
    default = lab_for([load_trial(p) for p in TRIALS])
    assert_same_lab(load_lab(out), default)
    assert_same_lab(r.lab, default)
    assert not r.lab.is_default and [t.name for t in r.trials] == [p.stem for p in TRIALS]
    # the comments: where it came from, how, and what to measure
    text = r.text
    assert text.startswith("# camplace starter lab, derived from the recorded movement of these trials:")
    for p in TRIALS:
        assert f"#   {p.stem} ({p}):" in text
    assert "The room is the movement's extent" in text and "plus 3 m each side along x and y" in text
    assert "the markers look vertical along z" in text
    assert "measure the lowest and highest mount" in text
    assert "#   - name: door" in text and "#     surface: y_min" in text  # an example zone, commented out
    assert "#   - name: cam1" in text
    assert "template plug-in-gait for every trial" in text and "left thigh" in text
    # commented examples only: no zone, no camera in the data
    data = yaml.safe_load(text)
    assert data["mounting"]["exclude"] == [] and data["cameras"] == [] and data["up"] == "z"
    assert r.notes[1].startswith("up axis z: the markers look vertical along z")


def test_the_trial_options_choose_the_frames_and_markers(tmp_path):
    r = run_lab_init(TRIALS[:1], select=TrialSelection(frames=(0, 100, None), exclude=("*HEAD", "*FHD", "*BHD")))
    assert r.written is None
    assert r.trials[0].n_frames == 100 and not any(label.endswith("HD") for label in r.trials[0].labels)
    assert "# with frames 0:100:; markers left out *HEAD, *FHD, *BHD." in r.text
    default = lab_for([load_trial(TRIALS[0], frames=(0, 100, None), exclude=("*HEAD", "*FHD", "*BHD"))])
    assert_same_lab(r.lab, default)


def test_a_y_up_trial_gets_a_y_up_starter_lab_that_holds_it(tmp_path):
    trial = y_up_walk(tmp_path / "motive.c3d")
    r = run_lab_init([trial], out=tmp_path / "lab.yaml")
    lab = load_lab(tmp_path / "lab.yaml")
    assert lab.up == "y" and "\nup: y" in r.text
    assert "the markers look vertical along y: a frame's markers span 1.62 m along y" in r.text
    positions = load_trial(trial).positions.reshape(-1, 3)
    assert lab.room.contains(positions[np.all(np.isfinite(positions), axis=1)]).all()
    assert lab.room.lo[1] == 0.0  # on its floor at y = 0
    assert "#     surface: x_min" in r.text  # the zone example on a wall of a Y-up room (walls z_min, z_max, x_min, x_max)
    assert_same_lab(lab, lab_for([load_trial(trial)]))


def test_an_existing_file_is_kept_unless_forced(tmp_path, capsys):
    out = tmp_path / "lab.yaml"
    out.write_text("room: {x: [0, 1], y: [0, 1], z: [0, 1]}\n")
    with pytest.raises(ConfigError, match="lab.yaml already exists; expected a new file name, or --force to replace it"):
        run_lab_init(TRIALS, out=out)
    assert main(["lab", "init", *map(str, TRIALS), "-o", str(out)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(out) in err[0]
    assert out.read_text().startswith("room: {x")
    assert main(["lab", "init", *map(str, TRIALS), "-o", str(out), "--force"]) == 0
    assert out.read_text().startswith("# camplace starter lab")
    with pytest.raises(ConfigError, match="is a folder"):
        run_lab_init(TRIALS, out=tmp_path)


def test_the_file_is_written_atomically(tmp_path, monkeypatch):
    out = tmp_path / "lab.yaml"
    out.write_text("old\n")

    def fail(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("camplace.io.atomic.os.replace", fail)
    with pytest.raises(OSError):
        run_lab_init(TRIALS[:1], out=out, force=True)
    assert out.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["lab.yaml"]


def test_the_command_line_summary(tmp_path, capsys):
    out = tmp_path / "labs" / "lab.yaml"
    assert main(["lab", "init", *map(str, TRIALS), "-o", str(out), "--frames", "::2"]) == 0
    said = capsys.readouterr().out
    assert said.startswith("room 10.50 x 6.80 x 3.00 m (the movement plus 3 m each side), up z, from 3 trial(s): stairs01, walk01, walk02")
    assert "up axis z: the markers look vertical along z" in said
    assert f"wrote {out}" in said
    assert load_lab(out).room.size.tolist() == [10.5, 6.8, 3.0]


def test_lab_alone_shows_its_actions(capsys):
    assert main(["lab"]) == 0
    assert "init" in capsys.readouterr().out


def test_the_api_is_public():
    assert camplace.run_lab_init is run_lab_init
