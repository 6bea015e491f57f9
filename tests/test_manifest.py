"""No command replaces another's results: every results folder carries a manifest of the
run that wrote it, a command refuses to replace another command's set (``--force`` to
allow it), every layout records the trials it was solved on, and ``evaluate`` and
``compare`` say when a camera breaks the lab's mounting rules."""

from __future__ import annotations

import hashlib
import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from camplace.cli import build_parser, main
from camplace.commands import MapOptions, SolveOptions, TrialSelection, run_compare, run_evaluate, run_map, run_solve
from camplace.commands._inputs import read_lab
from camplace.commands.manifest import MANIFEST, check_replace, read_manifest, written_by
from camplace.commands.preview import blank_map
from camplace.errors import CamplaceWarning, ConfigError
from camplace.io.layout import load_layout as read_layout
from camplace.model import Camera, Layout
from camplace.optimise import mounting_problems

ROOT = Path(__file__).resolve().parents[1]
GAIT_LAB = ROOT / "configs" / "gait-lab.yaml"
FAST = dict(select=TrialSelection(frames="::8"), mapping=MapOptions(layers="merges"))


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """A solve's results folder on a small trial, kept pristine (copy it to change it)."""
    root = tmp_path_factory.mktemp("solved")
    trial, other = root / "walk01.c3d", root / "walk02.c3d"
    for path in (trial, other):
        shutil.copyfile(ROOT / "examples" / "trials" / path.name, path)
    out = root / "results"
    run_solve([trial], request=SolveOptions(cameras=2, alternatives=0), out=out, **FAST)
    return root, trial, other, out


def _copy(folder: Path, tmp_path: Path) -> Path:
    dst = tmp_path / folder.name
    shutil.copytree(folder, dst)
    return dst


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_the_manifest_names_the_run_its_inputs_and_every_file(solved):
    root, trial, _, out = solved
    m = read_manifest(out)
    assert m is not None and m["command"] == "solve" and m["camplace"]
    assert m["command_line"] is None  # called from Python, not the command line
    (row,) = [i for i in m["inputs"] if i["role"] == "trial"]
    data = Path(trial).read_bytes()
    assert row["path"] == str(trial) and row["size"] == len(data)
    assert row["sha256"] == hashlib.sha256(data).hexdigest()
    assert sorted(m["files"]) == sorted(p.name for p in out.iterdir())


def test_the_command_line_is_recorded(solved, tmp_path):
    _, trial, _, _ = solved
    out = tmp_path / "maps"
    argv = ["-q", "map", "--layers", "merges", "--frames", "::8", str(trial), "--out", str(out)]
    assert main(argv) == 0
    m = json.loads((out / MANIFEST).read_text())
    assert m["command"] == "map" and m["command_line"] == ["camplace", *argv]


def test_evaluate_refuses_to_replace_the_recommendation(solved, tmp_path, capsys):
    _, trial, _, pristine = solved
    out = _copy(pristine, tmp_path)
    before = _files(out)
    with pytest.raises(ConfigError, match=r"layout\.yaml holds the results of 'camplace solve'.*--force"):
        run_evaluate(out / "layout.yaml", [trial], out=out, **FAST)
    assert _files(out) == before
    # the command line: one line, a non-zero exit, nothing touched
    code = main(["-q", "evaluate", str(out / "layout.yaml"), str(trial), "--out", str(out), "--layers", "merges"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1 and "camplace solve" in err[0] and str(out / "layout.yaml") in err[0]
    assert _files(out) == before


def test_force_replaces_and_the_same_command_may_rerun(solved, tmp_path):
    _, trial, _, pristine = solved
    out = _copy(pristine, tmp_path)
    run_solve([trial], request=SolveOptions(cameras=2, alternatives=0), out=out, **FAST)  # its own results: replaced
    assert written_by(out) == "solve"
    run_evaluate(out / "layout.yaml", [trial], out=out, force=True, **FAST)
    assert written_by(out) == "evaluate"


@pytest.mark.parametrize("command", ["map", "compare"])
def test_other_commands_refuse_a_solve_folder_before_any_work(solved, tmp_path, command):
    _, trial, _, pristine = solved
    out = _copy(pristine, tmp_path)
    before = _files(out)
    with pytest.raises(ConfigError, match="camplace solve"):
        if command == "map":
            run_map([trial], out=out, **FAST)
        else:
            run_compare([out / "layout.yaml"], [trial], out=out, **FAST)
    assert _files(out) == before


def test_a_folder_without_a_manifest_is_known_by_its_layout(solved, tmp_path):
    _, _, _, pristine = solved
    out = _copy(pristine, tmp_path)
    (out / MANIFEST).unlink()  # an older camplace's folder
    assert written_by(out) == "solve"
    with pytest.raises(ConfigError, match="camplace solve"):
        check_replace(out, "evaluate")
    check_replace(out, "solve")  # no error
    check_replace(tmp_path / "missing", "evaluate")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("my notes")
    check_replace(tmp_path / "mine", "evaluate")  # no camplace run's folder


def test_each_command_has_its_own_default_folder():
    parser = build_parser()
    outs = {}
    for cmd, extra in [("map", ["t.c3d"]), ("solve", ["-k", "3"]), ("evaluate", ["l.yaml"]), ("compare", ["a.yaml", "t.c3d"])]:
        outs[cmd] = parser.parse_args([cmd, *extra]).out
    assert len(set(outs.values())) == len(outs), outs


def test_every_layout_records_the_trials_it_was_solved_on(solved, tmp_path):
    _, trial, other, out = solved
    layout = read_layout(out / "layout.yaml")
    assert tuple(layout.info.solved_on) == ("walk01",)
    # evaluate keeps the record, and tells the held-out trial apart
    r = run_evaluate(out / "layout.yaml", [trial, other], out=tmp_path / "eval", **FAST)
    assert r.inputs["solved on"] == "walk01" and r.inputs["checked on (held out)"] == "walk02"
    assert tuple(read_layout(tmp_path / "eval" / "layout.yaml").info.solved_on) == ("walk01",)


def _layout(*cams) -> Layout:
    return Layout(cameras=tuple(Camera(name=n, position=np.array(p, float), surface=s) for n, p, s in cams), name="mine")


def test_mounting_problems_name_the_camera_and_the_rule():
    lab = read_lab(GAIT_LAB)
    _, blank = blank_map(lab)
    y_min = float(lab.room.lo[1]) + lab.mounting.setback
    cams = _layout(
        ("ok", (0.0, y_min, 2.5), "y_min"),
        ("door", (2.6, y_min, 2.0), "y_min"),  # in the door zone (x 2.0-3.2, z up to 2.3)
        ("low", (0.0, y_min, 1.0), "y_min"),  # below the 1.8-2.9 m band
        ("roof", (0.0, 0.0, float(lab.room.hi[2]) - 0.1), "ceiling"),  # not a mountable surface
    ).cameras
    problems = mounting_problems(cams, blank, lab)
    assert not [p for p in problems if "camera ok " in p]
    assert any("camera door" in p and "'door'" in p for p in problems)
    assert any("camera low" in p and "1.00 m" in p and "mounting.height" in p for p in problems)
    assert any("camera roof" in p and "ceiling" in p and "mounting.surfaces" in p for p in problems)
    assert len(problems) == 3
    # the lab's own cameras keep its rules
    assert mounting_problems(lab.cameras, blank, lab) == []


def test_evaluate_warns_of_a_camera_in_an_exclusion_zone(tmp_path):
    lab = read_lab(GAIT_LAB)
    trial = ROOT / "examples" / "trials" / "walk01.c3d"
    y_min = float(lab.room.lo[1]) + lab.mounting.setback
    path = tmp_path / "mine.yaml"
    path.write_text(
        "layout: mine\ncameras:\n"
        f"  - {{name: a, position: [0.0, {y_min}, 2.5], surface: y_min}}\n"
        f"  - {{name: b, position: [2.6, {y_min}, 2.0], surface: y_min}}\n"
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run_evaluate(path, [trial], lab=GAIT_LAB, **FAST)
    texts = [str(w.message) for w in caught if issubclass(w.category, CamplaceWarning)]
    assert any("camera b" in t and "'door'" in t for t in texts), texts
    assert not any("camera a " in t for t in texts)


def _named(*names):
    from types import SimpleNamespace

    return [SimpleNamespace(name=n) for n in names]


def test_trial_weight_globs_ignore_case_and_unmatched_ones_are_said():
    from camplace.mapping.occlusion import trial_weights

    trials = _named("walk01", "Stairs01")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert list(trial_weights(trials, weights={"STAIRS*": 2.0, "Walk*": 3.0})) == [3.0, 2.0]
    with pytest.warns(CamplaceWarning, match=r"--trial-weights: 'Gait\*' matches none of the trials \(walk01, Stairs01\)"):
        assert list(trial_weights(trials, weights={"Gait*": 5.0, "stairs*": 2.0})) == [1.0, 2.0]
    # a lab's globs describe its sessions: said only when none of them matches any trial
    lab = read_lab(GAIT_LAB)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert list(trial_weights(trials, lab)) == [1.0, 2.0]
        assert list(trial_weights(_named("Gait - CGM2 1"), lab)) == [1.0]
    with pytest.warns(CamplaceWarning, match="trials.weights of .*gait-lab.yaml: .* none of the trials"):
        trial_weights(_named("jump01"), lab)


def test_a_free_standing_camera_is_held_to_the_zones_only():
    """A camera on a tripod (more than the setback plus 5 cm from its surface) has no
    surface's rules, but a door is a door."""
    lab = read_lab(GAIT_LAB)
    _, blank = blank_map(lab)
    y_min = float(lab.room.lo[1])
    cams = _layout(
        ("tripod", (0.0, y_min + 1.0, 1.2), "y_min"),  # low, but free-standing
        ("in-door", (2.6, y_min + 0.05, 1.2), "y_min"),  # on the wall, in the door
    ).cameras
    problems = mounting_problems(cams, blank, lab)
    assert problems == [
        f"camera in-door is mounted 1.20 m above the floor, outside the mounting band 1.8-2.9 m of {lab.source} (mounting.height)",
        f"camera in-door is inside the exclusion zone 'door' of {lab.source} (mounting.exclude)",
    ]
