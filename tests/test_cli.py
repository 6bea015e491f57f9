import subprocess
import sys

import numpy as np
import pytest
from support.c3dfactory import write_c3d

from camplace.cli import main, parse_frames, parse_weights
from camplace.errors import ConfigError


def _walker(path, n_frames=20, units="mm", offset=0.0):
    t = np.linspace(0, 1, n_frames)
    base = np.stack([1.2 * t + offset, 0.5 + 0 * t, 0.9 + 0.02 * np.sin(6 * t)], axis=1)
    offs = np.array([[0, -0.12, 0.1], [0, 0.12, 0.1], [0.05, -0.1, -0.4], [0.05, 0.1, -0.4], [0.1, -0.1, -0.85]])
    pos = (base[:, None, :] + offs[None]) * {"mm": 1000.0, "m": 1.0}[units]
    return write_c3d(path, ["LASI", "RASI", "LKNE", "RKNE", "LTOE"], pos, units=units)


@pytest.fixture
def trial_file(tmp_path):
    return _walker(tmp_path / "walk01.c3d")


def test_no_command_prints_the_usage(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    assert "usage: camplace" in capsys.readouterr().err


def test_help_exits_zero(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for command in ("map", "info"):
        assert command in out


def test_help_imports_no_heavy_module():
    code = (
        "import sys, camplace.cli; camplace.cli.build_parser(); "
        "print(sorted(m for m in ('numba', 'cvxpy', 'matplotlib', 'ezc3d', 'scipy', 'yaml') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_map_with_default_lab(trial_file, tmp_path, capsys):
    out = tmp_path / "maps"
    assert main(["map", str(trial_file), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "no --lab given: using a default lab around the recorded movement" in captured.err
    assert {p.name for p in out.iterdir()} == {"map.png", "occlusion.npz", "lab-default.yaml", "manifest.json"}
    assert "cones" in captured.out
    import camplace

    omap = camplace.load_map(out / "occlusion.npz")
    assert omap.n_cones == 20 * 5 * 4
    assert sum(int(s.counts.sum()) for s in omap) > 0
    # the default lab written out loads back as a lab file
    lab = camplace.load_lab(out / "lab-default.yaml")
    np.testing.assert_allclose(lab.room.lo, omap.room.lo)


def test_map_frames_and_markers(trial_file, tmp_path):
    import camplace

    out = tmp_path / "m"
    assert main(["-q", "map", str(trial_file), "--out", str(out), "--frames", "0:10:2", "--exclude", "LTOE"]) == 0
    omap = camplace.load_map(out / "occlusion.npz")
    assert omap.n_cones == 5 * 4 * 3
    assert omap.trials[0][2] == 5


def test_composite_with_weights(tmp_path):
    import camplace

    a = _walker(tmp_path / "walk01.c3d")
    b = _walker(tmp_path / "stairs01.c3d", n_frames=10, offset=0.3)
    out = tmp_path / "m"
    assert main(["-q", "map", str(a), str(b), "--out", str(out), "--trial-weights", "walk*=1,stairs*=3", "--normalise"]) == 0
    omap = camplace.load_map(out / "occlusion.npz")
    assert [t[3] for t in omap.trials] == [1.0, 3.0]
    assert omap.normalised


@pytest.mark.parametrize(
    "argv, message, code",
    [
        (["map", "{missing}"], "nope.c3d", 1),
        (
            ["map", "{trial}", "--frames", "1:2:3:4"],
            "camplace: error: --frames: '1:2:3:4' is not START:STOP:STEP; expected e.g. 0:300:2 or ::5\n",
            2,
        ),
        (["map", "{trial}", "--frames", "::0"], "camplace: error: --frames: step 0 must be a positive integer\n", 2),
        (["map", "{trial}", "--lab", "{missing_lab}"], "nolab.yaml", 2),
        (["map", "{trial}", "--trial-weights", "a=b"], "--trial-weights: 'a=b' is not understood", 2),
    ],
)
def test_errors_are_one_line_and_nonzero(trial_file, tmp_path, capsys, argv, message, code):
    argv = [a.format(missing=tmp_path / "nope.c3d", trial=trial_file, missing_lab=tmp_path / "nolab.yaml") for a in argv] + [
        "--out",
        str(tmp_path / "out"),
    ]
    assert main(argv) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("camplace: error: ")
    assert message in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_outputs_are_replaced_atomically(trial_file, tmp_path):
    out = tmp_path / "maps"
    out.mkdir()
    (out / "map.png").write_bytes(b"old")
    assert main(["-q", "map", str(trial_file), "--out", str(out)]) == 0
    assert (out / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_info(trial_file, capsys):
    assert main(["info", str(trial_file)]) == 0
    out = capsys.readouterr().out
    assert "walk01" in out and "LASI" in out


def test_python_m_camplace(trial_file):
    r = subprocess.run([sys.executable, "-m", "camplace", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("camplace ")


def test_parse_frames_and_weights():
    assert parse_frames("10:200:2") == (10, 200, 2)
    assert parse_frames("::5") == (None, None, 5)
    assert parse_frames("100") == (None, 100, None)
    assert parse_frames(None) is None
    with pytest.raises(ConfigError, match="expected integers"):
        parse_frames("a:b")
    assert parse_weights("1,2,0.5") == [1.0, 2.0, 0.5]
    assert parse_weights("walk*=1, stairs*=2") == {"walk*": 1.0, "stairs*": 2.0}


LAB_YAML = """
name: test lab
room: {x: [-2.0, 4.0], y: [-2.0, 3.0], z: [0.0, 2.5]}
grid: {cell: 0.05}
volume: {x: [-0.5, 1.8], y: [0.0, 1.0], z: [0.0, 1.5]}
mounting:
  height: [0.3, 2.5]
  spacing: 0.25
  exclude:
    - {name: door, surface: x_max, y: [0.0, 1.0], z: [0.0, 2.2]}
cameras:
  - {name: wall1, position: [-2.0, 0.5, 2.2], surface: x_min, keep: true}
  - {name: wall2, position: [4.0, -1.5, 2.2], surface: x_max}
"""


@pytest.fixture
def lab_file(tmp_path):
    p = tmp_path / "lab.yaml"
    p.write_text(LAB_YAML)
    return p


def test_solve_writes_layout_and_report(trial_file, lab_file, tmp_path, capsys):
    import camplace

    out = tmp_path / "results"
    assert main(["-q", "solve", "--cameras", "3", "--lab", str(lab_file), str(trial_file), "--out", str(out), "--alternatives", "2"]) == 0
    assert {p.name for p in out.iterdir()} == {"layout.yaml", "report.html", "map.png", "plan.png", "occlusion.npz", "manifest.json"}
    lab = camplace.load_lab(lab_file)
    layout = camplace.load_layout(out / "layout.yaml", lab)
    assert len(layout.cameras) == 3
    assert [c.name for c in layout.cameras if c.kept] == ["wall1"]
    html = (out / "report.html").read_text()
    for text in ("<img", "optimal", "wall1", "Alternatives", "walk01", "optimality gap"):
        assert text in html
    stdout = capsys.readouterr().out
    assert "3 cameras: optimal" in stdout and "wall1" in stdout


def test_solve_reuses_a_map_and_evaluates_a_layout(trial_file, lab_file, tmp_path, capsys):
    maps = tmp_path / "maps"
    assert main(["-q", "map", "--lab", str(lab_file), str(trial_file), "--out", str(maps)]) == 0
    out = tmp_path / "r"
    assert main(["-q", "solve", "-k", "2", "--lab", str(lab_file), "--map", str(maps / "occlusion.npz"), "--out", str(out)]) == 0
    capsys.readouterr()
    assert (
        main(["-q", "evaluate", str(lab_file), "--lab", str(lab_file), "--map", str(maps / "occlusion.npz"), "--out", str(tmp_path / "e")])
        == 0
    )
    stdout = capsys.readouterr().out
    assert "lab: 2 cameras, summed occlusion score" in stdout
    assert (tmp_path / "e" / "report.html").is_file()


def test_solve_infeasible_is_one_line(trial_file, lab_file, tmp_path, capsys):
    code = main(["-q", "solve", "-k", "9", "--lab", str(lab_file), str(trial_file), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.splitlines()
    errors = [line for line in err if line.startswith("camplace: error: ")]
    assert code != 0 and len(errors) == 1 and errors == err[-1:]
    assert "9 cameras" in errors[0]
    assert not (tmp_path / "r").exists()


def test_solve_map_needs_lab(tmp_path, capsys):
    assert main(["solve", "-k", "3", "--map", str(tmp_path / "x.npz")]) == 2
    assert "--map: give the lab it was made with" in capsys.readouterr().err


def test_preview(lab_file, tmp_path, capsys):
    out = tmp_path / "preview.png"
    assert main(["preview", "--lab", str(lab_file), "--out", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert "1 exclusion zone(s), 2 camera(s)" in capsys.readouterr().out


def test_new_cameras_never_reuse_a_lab_camera_name(trial_file, tmp_path):
    import camplace

    lab_file = tmp_path / "lab.yaml"
    lab_file.write_text(LAB_YAML.replace("wall1", "cam1").replace("wall2", "cam2"))
    out = tmp_path / "r"
    assert main(["-q", "solve", "-k", "3", "--lab", str(lab_file), str(trial_file), "--out", str(out), "--alternatives", "0"]) == 0
    names = [c.name for c in camplace.load_layout(out / "layout.yaml").cameras]
    assert "cam1" in names  # the kept one
    assert "cam2" not in names  # the lab's other camera is not where a new one goes
    assert len(set(names)) == 3


def test_progress_bar_on_a_terminal_only():
    import io

    from camplace.cli import ProgressBar

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    term, pipe = Terminal(), io.StringIO()
    for stream in (term, pipe):
        bar = ProgressBar("mapping", stream=stream)
        bar(5, 10, "walk01")
        bar(10, 10, "walk01")
        bar.close()
    assert "mapping [" in term.getvalue() and "100%" in term.getvalue() and term.getvalue().endswith("\n")
    assert pipe.getvalue() == ""


def test_quiet_after_the_command(trial_file, tmp_path, capsys):
    assert main(["map", "-q", str(trial_file), "--out", str(tmp_path / "m")]) == 0
    assert "default lab" not in capsys.readouterr().err
