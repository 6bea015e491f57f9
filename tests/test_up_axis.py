"""The up axis: the default lab stands on the floor the markers show (Z-up or Y-up, as
OptiTrack/Motive write), and a lab whose ``up`` disagrees with the markers is a warning."""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from support.walkers import LABELS, to_y_up, walk_z_up, write

from camplace.body.movement import clear_vertical_axis
from camplace.commands._inputs import load_inputs
from camplace.commands.options import TrialSelection
from camplace.errors import CamplaceWarning
from camplace.io.c3d import load_trial
from camplace.mapping.occlusion import lab_for
from camplace.mapping.room import default_lab
from camplace.model import Trial

pytest.importorskip("ezc3d")


def test_the_markers_are_clearly_vertical_along_the_up_axis():
    z = replace_positions(walk_z_up())
    assert clear_vertical_axis([z]) == "z"
    assert clear_vertical_axis([replace_positions(to_y_up(walk_z_up()))]) == "y"
    # three markers are no body: no clear axis, whatever their extent
    assert clear_vertical_axis([replace_positions(walk_z_up()[:, :3])]) == ""


def replace_positions(p):
    return Trial(
        name="walk", labels=tuple(LABELS[: p.shape[1]]), positions=p, rate=50.0, frames=np.arange(len(p)), radius=np.full(p.shape[1], 0.007)
    )


def test_the_default_lab_of_a_y_up_trial_is_y_up_and_on_its_floor(tmp_path):
    trial = load_trial(write(tmp_path / "motive.c3d", to_y_up(walk_z_up())))
    lab = lab_for([trial])
    assert lab.is_default and lab.up == "y"
    assert lab.room.lo[1] == 0.0 and lab.room.hi[1] >= 3.0  # the floor at y = 0, not the markers' side at z = -0.8
    assert lab.floor_level == 0.0
    inputs = load_inputs([trial], None, TrialSelection())
    assert "up axis y, from the markers" in inputs.notes[0]


def test_the_default_lab_of_a_z_up_trial_is_unchanged(tmp_path):
    trial = load_trial(write(tmp_path / "vicon.c3d", walk_z_up()))
    assert lab_for([trial]) == default_lab([trial], up="z")
    assert "up axis z, from the markers" in load_inputs([trial], None, TrialSelection()).notes[0]


def test_a_z_up_lab_warns_once_about_a_y_up_trial(tmp_path):
    path = write(tmp_path / "motive.c3d", to_y_up(walk_z_up()))
    lab = tmp_path / "lab.yaml"
    lab.write_text("room: {x: [-2, 4], y: [-1, 3], z: [-3, 3]}\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_inputs([path], lab, TrialSelection())
    up = [str(w.message) for w in caught if issubclass(w.category, CamplaceWarning) and "vertical along" in str(w.message)]
    assert len(up) == 1 and "\n" not in up[0]
    assert up[0].startswith(f"{lab}: up is z, but the markers of motive are clearly vertical along y")
    # a lab that agrees says nothing
    lab.write_text("up: y\nroom: {x: [-2, 4], y: [0, 3], z: [-3, 3]}\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error", CamplaceWarning)
        load_inputs([path], lab, TrialSelection())


@pytest.mark.realdata
def test_a_real_walk_turned_y_up_gets_a_y_up_default_lab(real_data, tmp_path):
    """A real clinical walk (QTM, Z up) written in Motive's Y-up frame: the default lab
    follows it, its floor where the feet are, and the gait lab (Z up) warns."""
    source = real_data / "cgm2-web-report-uploader/TestFiles/ClinicalGaitExample/Gait - CGM2 1.c3d"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CamplaceWarning)
        real = load_trial(source)
    y_up = replace(real, positions=to_y_up(real.positions), name="gait-y-up", source="")
    z_lab = lab_for([real])
    y_lab = lab_for([y_up])
    assert (z_lab.up, y_lab.up) == ("z", "y")
    assert y_lab.room.lo[1] == pytest.approx(z_lab.room.lo[2])  # the same floor
    assert y_lab.room.size[1] == pytest.approx(z_lab.room.size[2])
    gait_lab = Path(__file__).resolve().parents[1] / "configs" / "gait-lab.yaml"
    with pytest.warns(CamplaceWarning, match=r"gait-lab\.yaml: up is z, but the markers of gait-y-up are clearly vertical along y"):
        load_inputs([y_up], gait_lab, TrialSelection())
