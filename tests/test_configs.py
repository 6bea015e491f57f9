"""The example labs in configs/ keep their own rules: each previews, its own cameras meet
its separation rule, and the gait lab takes an 8-camera request."""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from support.c3dfactory import write_c3d

from camplace.commands.evaluate import run_evaluate
from camplace.commands.options import ScoreOptions
from camplace.commands.preview import run_preview
from camplace.io.lab import load_lab
from camplace.optimise.cameras import kept_fixed
from camplace.optimise.problem import Problem, fitting

pytest.importorskip("ezc3d")

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
LABS = sorted(CONFIGS.glob("*.yaml"))


def small_trial(path, lab):
    """Six trunk markers (the ones a lab's own body segments name) moving 10 cm along x
    about the capture-volume centre, 6 frames, in mm."""
    centre = (lab.volume.lo + lab.volume.hi) / 2
    frames = np.arange(6)[:, None, None] * np.array([0.02, 0.0, 0.0])
    offsets = np.array([[0.0, 0.0, 0.4], [0.1, 0.0, 0.3], [0.1, 0.1, 0.0], [0.1, -0.1, 0.0], [-0.1, 0.1, 0.0], [-0.1, -0.1, 0.0]])
    labels = ["C7", "CLAV", "LASI", "RASI", "LPSI", "RPSI"]
    return write_c3d(path, labels, (centre + offsets + frames) * 1000.0, units="mm")


def test_there_are_example_labs():
    assert {"gait-lab.yaml", "gait-lab-truss.yaml", "minimal.yaml", "sports-lab.yaml"} <= {p.name for p in LABS}


@pytest.mark.parametrize("path", LABS, ids=[p.stem for p in LABS])
def test_example_lab_previews_and_its_cameras_keep_its_separation(path, tmp_path):
    preview = run_preview(path)
    assert preview.candidates.n > 0
    lab = load_lab(path)
    if not lab.cameras:
        return
    # named as the lab's trial weights expect (a name no glob matches is a warning)
    stem = next((g.strip("*?") for g, _ in lab.trial_weights), "t") or "t"
    trial = small_trial(tmp_path / f"{stem}01.c3d", lab)
    coarse = replace(lab, cell=0.2, obstacles=())  # the rule does not depend on the map: a quick one
    result = run_evaluate(path, [trial], lab=coarse, score=ScoreOptions(fov=None))
    assert result.layout.info.violations == ()


def test_eight_cameras_fit_in_the_gait_lab():
    lab = load_lab(CONFIGS / "gait-lab.yaml")
    cands = run_preview(lab).candidates
    kept = [c for c in lab.cameras if c.kept]
    assert kept
    fixed = kept_fixed(kept, lab.aim_point(), lab)
    problem = Problem.define(
        cands,
        8,
        fixed=fixed,
        measure=lab.separation,
        min_separation_deg=lab.min_separation_deg,
        min_sight_deg=lab.min_sight_deg,
        height_tiers=lab.mounting.tiers,
    )
    assert not problem.tiered  # eight cameras at the lab's minimum go round the target in one ring
    assert len(fitting(problem)) > 0  # no InfeasibleError: the six new cameras fit beside the kept two


@pytest.mark.parametrize("calibration", ["gait-lab.xcp", "gait-lab.qca.txt", "gait-lab.mcal"])
def test_the_example_calibration_keeps_its_labs_rules(calibration, tmp_path):
    """The bundled calibration lab (examples/calibration/lab.yaml) and its ten cameras: no
    separation violation and no mounting problem, so the worked example starts clean."""
    root = CONFIGS.parent / "examples" / "calibration"
    lab = load_lab(root / "lab.yaml")
    assert run_preview(lab).candidates.n > 0
    trial = small_trial(tmp_path / "walk01.c3d", lab)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a mounting problem is a warning
        result = run_evaluate(root / calibration, [trial], lab=replace(lab, obstacles=()), score=ScoreOptions(fov=None))
    assert len(result.layout.cameras) == 10
    assert result.layout.info.violations == ()
