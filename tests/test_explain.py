"""``camplace explain``: which markers a camera at a place loses, and why."""

import json
from dataclasses import replace

import numpy as np
import pytest
from support.c3dfactory import write_c3d

from camplace.cli import main
from camplace.errors import ConfigError
from camplace.model import Body, Box, Lab, Obstacle, SegmentSpec, Trial

N = 5


def _positions():
    """A at the origin, B and C the ends of a bar 1 m along +x (the segment 'bar');
    B is missing in the last frame."""
    pos = np.zeros((N, 3, 3))
    pos[:, 0] = [0.0, 0.0, 1.0]
    pos[:, 1] = [1.0, -0.5, 1.0]
    pos[:, 2] = [1.0, 0.5, 1.0]
    pos[-1, 1] = np.nan
    return pos


def _trial():
    return Trial("walk", ("A", "B", "C"), _positions(), 100.0, np.arange(N), 0.007)


LAB = Lab(
    room=Box([-4.0, -4.0, 0.0], [4.0, 4.0, 3.0]),
    body=Body(template="none", segments=(SegmentSpec("bar", ("B",), ("C",), 0.1),)),
    obstacles=(Obstacle("crate", "box", [-2.0, -0.6, 0.0], [-1.5, 0.6, 2.0]),),
)


def _by_label(e):
    return {m.label: m for m in e.markers}


def test_the_body_hides_the_marker_behind_it_and_not_the_ones_that_place_it():
    from camplace.assess.explain import explain

    e = explain([3.0, 0.0, 1.0], _trial(), LAB)
    m = _by_label(e)
    # the bar's shadow: A, behind it, is lost in every frame the bar exists (not the last,
    # where B is missing), B and C never (they place it)
    assert m["A"].frames == N and m["A"].lost == N - 1 and m["A"].causes["body"] == N - 1 and m["A"].main_cause == "body"
    assert m["A"].occluders == (("bar", N - 1),)
    assert m["B"].frames == N - 1 and m["B"].lost == 0 and m["C"].lost == 0
    assert e.markers[0].label == "A" and e.worst(5) == (m["A"],)
    assert e.occluders == (("bar", "segment", N - 1),)
    assert e.samples == 3 * N - 1 and e.lost == N - 1


def test_an_obstacle_hides_every_marker_behind_it():
    from camplace.assess.explain import explain

    e = explain([-3.0, 0.0, 1.0], _trial(), LAB)
    m = _by_label(e)
    for label in "ABC":
        assert m[label].lost == m[label].frames and m[label].causes["obstacle"] == m[label].frames
        assert m[label].occluders[0][0] == "crate"
    assert e.occluders[0] == ("crate", "obstacle", 3 * N - 1)
    assert m["A"].lost_pct == 100.0


def test_a_camera_to_the_side_loses_nothing_and_a_narrow_view_loses_what_it_cannot_frame():
    from camplace.assess.explain import explain

    assert explain([0.5, 3.5, 1.0], _trial(), LAB).lost == 0
    # aimed at C, a 10-degree view cannot frame A (about 8 degrees off axis is in, A is ~ 15 out)
    e = explain([0.5, 3.5, 1.0], _trial(), LAB, target=[1.0, 0.5, 1.0], fov_deg=10.0)
    m = _by_label(e)
    assert m["A"].causes["outside"] == N and m["C"].lost == 0


def _files(tmp_path):
    trial = write_c3d(tmp_path / "walk.c3d", ["A", "B", "C"], _positions() * 1000.0)
    lab = tmp_path / "lab.yaml"
    lab.write_text(
        "room: {x: [-4, 4], y: [-4, 4], z: [0, 3]}\n"
        "body:\n  template: none\n  segments:\n    - {name: bar, from: [B], to: [C], radius: 0.1}\n"
        "obstacles:\n  - name: crate\n    box: {x: [-2.0, -1.5], y: [-0.6, 0.6], z: [0.0, 2.0]}\n"
    )
    return trial, lab


def test_explain_command_table_and_json(tmp_path, capsys):
    trial, lab = _files(tmp_path)
    assert main(["explain", "--at", "3,0,1", "--lab", str(lab), str(trial)]) == 0
    out = capsys.readouterr().out
    assert "camera at (3.00, 0.00, 1.00) m: loses 4 of 14 marker samples (28.6%)" in out
    assert "hidden by the body 4" in out and "bar (80%)" in out and "segment bar: hides 4 samples by itself" in out
    assert main(["explain", "--at", "3,0,1", "--lab", str(lab), str(trial), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    a = next(m for m in s["markers"] if m["label"] == "A")
    assert a["lost_pct"] == 80.0 and a["by_cause_pct"] == {"body": 80.0} and a["worst_occluders"] == [{"name": "bar", "frames": 4}]
    assert s["causes"]["body"] == 4 and s["lost_samples"] == 4 and s["samples"] == 14


@pytest.mark.parametrize(
    "at, message",
    [
        ("3,0", r"^camplace: error: --at: '3,0' is not a point; expected X,Y,Z in metres"),
        ("a,b,c", r"^camplace: error: --at: 'a,b,c' is not a point"),
        ("9,0,1", r"^camplace: error: --at: \[9.0, 0.0, 1.0\] is outside the room .*expected a point inside it\n"),
        (
            "3000,0,1000",
            r"^camplace: error: --at: \[3000.0, 0.0, 1000.0\] is outside the room .*; expected a point inside it; "
            r"did you mean metres\? \(3, 0, 1 is inside\)\n",
        ),
    ],
)
def test_explain_bad_positions_are_one_line_errors(tmp_path, capsys, at, message):
    import re

    trial, lab = _files(tmp_path)
    assert main(["explain", "--at", at, "--lab", str(lab), str(trial)]) != 0
    err = capsys.readouterr().err
    assert re.match(message, err) and err.count("\n") == 1


def test_run_explain_refuses_a_bad_fov():
    from camplace.commands import run_explain

    with pytest.raises(ConfigError, match=r"^--fov: 0 is not allowed"):
        run_explain([_trial()], at=(3, 0, 1), lab=LAB, fov=0)


def test_the_solve_report_lists_the_markers_each_camera_loses(tmp_path):
    from camplace.commands import MapOptions, ScoreOptions, SolveOptions, run_solve
    from camplace.model import Mounting

    lab = replace(LAB, mounting=Mounting(height=(0.5, 2.5), spacing=0.5))
    r = run_solve(
        [_trial()],
        request=SolveOptions(cameras=2, alternatives=0),
        lab=lab,
        mapping=MapOptions(layers="merges"),
        score=ScoreOptions(min_separation=0),
        out=tmp_path / "res",
    )
    html = (tmp_path / "res" / "report.html").read_text()
    assert "Which markers each camera loses" in html and "layers <b>merges</b>" in html
    from camplace.commands.solve import camera_losses

    losses = camera_losses(r.layout, [_trial()], lab)
    assert set(losses) == {c.name for c in r.layout.cameras}
    for name, e in losses.items():
        for m in e.worst(5):  # every marker a camera loses is in its rows, with its main cause
            assert f"<td>{m.label}</td>" in html
    # without trials (a map file) the report says what it needs
    from camplace.render.report import solve_report

    assert "Give the trials" in solve_report(r.omap, lab, r.layout, figures={}, inputs={})


def test_fov_with_a_map_file_needs_the_trials(tmp_path):
    from camplace.commands import MapOptions, ScoreOptions, SolveOptions, run_map, run_solve

    lab = replace(LAB, body=Body(template="none"), obstacles=())
    run_map([_trial()], lab=lab, mapping=MapOptions(layers="merges"), out=tmp_path / "maps")
    with pytest.raises(ConfigError, match=r"^--fov: needs the trials \(a map file holds no marker positions\)"):
        run_solve(
            (),
            request=SolveOptions(cameras=1, alternatives=0),
            lab=lab,
            map_file=tmp_path / "maps" / "occlusion.npz",
            score=ScoreOptions(fov=60),
        )
    r = run_solve(
        [_trial()],
        request=SolveOptions(cameras=1, alternatives=0),
        lab=lab,
        map_file=tmp_path / "maps" / "occlusion.npz",
        score=ScoreOptions(fov=60),
    )
    assert r.layout.info.fov_deg == 60.0 and r.layout.info.layers == ("merges",)


def _same(a, b):
    assert a.markers == b.markers and a.occluders == b.occluders and a.causes == b.causes
    assert a.samples == b.samples and a.trials == b.trials and a.body == b.body
    np.testing.assert_array_equal(a.position, b.position)


@pytest.mark.parametrize("fov", [None, 70.0])
def test_every_camera_at_once_is_each_camera_alone(fov):
    """``explain_cameras`` (one visibility run over the layout, as the reports use it)
    gives each camera what ``explain`` of that camera alone gives: cameras with their own
    aim, field of view and range, and the lab's default, on the body, the skin, an
    obstacle, merges and the lens."""
    from camplace.assess.explain import explain, explain_cameras
    from camplace.model import Camera, CameraModel, Layout

    rng = np.random.default_rng(3)
    pos = _positions() + rng.uniform(-0.05, 0.05, size=(N, 3, 3))
    trial = replace(_trial(), positions=pos)
    lab = replace(LAB, camera=CameraModel(fov_deg=(60.0, 40.0), max_range=None), body=replace(LAB.body, facing_deg=10.0))
    target = np.array([0.5, 0.0, 1.0])
    cams = (
        Camera("front", np.array([0.5, -3.5, 2.0])),
        Camera("behind", np.array([3.5, 0.0, 1.5]), aim=np.array([0.0, 0.0, 1.0]), fov_deg=(40.0, 30.0)),
        Camera("crate", np.array([-3.5, 0.2, 1.0]), max_range=3.6),
        Camera("above", np.array([0.4, 0.3, 2.9])),
    )
    layout = Layout(cameras=cams, target=target)
    many = explain_cameras(layout, [trial, trial], lab, target=target, fov_deg=fov)
    assert list(many) == [c.name for c in cams]
    lost = 0
    for cam in cams:
        one = explain(cam.position, [trial, trial], lab, target=target, fov_deg=fov, camera=cam)
        _same(many[cam.name], one)
        lost += one.lost
    assert lost > 0
