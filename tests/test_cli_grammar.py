"""The command line's one grammar: one error format, a closed pipe, bare commands, the
exit-code table, --json, the outputs' flags, --fov and the help of each command."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support.c3dfactory import fourth_word, write_c3d

from camplace.cli import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_TERMINATED, EXIT_USAGE, main

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
TRIALS = ROOT / "examples" / "trials"
WALK = TRIALS / "walk01.c3d"
CALIBRATION = ROOT / "examples" / "calibration"
GAIT_LAB = ROOT / "configs" / "gait-lab.yaml"


def _usage_error(capsys, argv) -> str:
    """The one error line of a usage error (after argparse's usage)."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == EXIT_USAGE
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert lines[0].startswith("usage: camplace")
    errors = [line for line in lines if "error" in line]
    assert len(errors) == 1 and errors == lines[-1:]
    return errors[0]


# ----------------------------------------------------------------------------- one error format


@pytest.mark.parametrize(
    "argv, line",
    [
        (["map"], "camplace: error: map: the following arguments are required: TRIAL.c3d"),
        (["map", "x.c3d", "--bogus"], "camplace: error: map: unrecognized arguments: --bogus"),
        (["solve", "-k", "x"], "camplace: error: solve: argument --cameras/-k: invalid int value: 'x'"),
        (["info", "x.c3d", "--frames"], "camplace: error: info: argument --frames: expected one argument"),
        (["layout", "convert", "x.xcp"], "camplace: error: layout convert: the following arguments are required: --lab, -o/--out"),
        (["--bogus"], "camplace: error: unrecognized arguments: --bogus"),
        (["nope"], "camplace: error: argument COMMAND: invalid choice: 'nope'"),
    ],
)
def test_usage_errors_have_camplaces_one_format(capsys, argv, line):
    assert _usage_error(capsys, argv).startswith(line)


# ----------------------------------------------------------------------------- bare commands


def test_bare_camplace_is_a_usage_error(capsys):
    line = _usage_error(capsys, [])
    assert line.startswith("camplace: error: no command given; expected one of map, solve,")


def test_bare_layout_is_a_usage_error(capsys):
    assert _usage_error(capsys, ["layout"]) == "camplace: error: layout: no action given; expected one of convert, install"


# ----------------------------------------------------------------------------- the exit codes


def test_help_lists_the_exit_codes(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    table = out[out.index("exit codes:") :]
    codes = [int(line.split()[0]) for line in table.splitlines()[1:] if line[:3].strip().isdigit()]
    assert codes == [EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED, EXIT_TERMINATED] == [0, 1, 2, 130, 143]
    assert "Ctrl-C" in table and "SIGTERM" in table


def test_the_readme_lists_the_same_exit_codes():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Exit codes") :]
    section = section[: section.find("\n## ", 1) if "\n## " in section[1:] else len(section)]
    for code in ("0", "1", "2", "130", "143"):
        assert f"| {code} |" in section


# ----------------------------------------------------------------------------- a closed pipe


def test_a_closed_pipe_ends_quietly():
    """``camplace info FILE | head -c 0``: the reader is gone before camplace writes."""
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "camplace", "info", str(WALK), str(WALK)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=ROOT
    )
    proc.stdout.close()
    err = proc.stderr.read()
    proc.stderr.close()
    assert proc.wait(timeout=60) == 0
    assert err == b""


def test_a_pipe_closed_after_the_first_byte_ends_quietly():
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "camplace", "info", *[str(WALK)] * 8], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env
    )
    assert proc.stdout.read(1)
    proc.stdout.close()
    err = proc.stderr.read()
    proc.stderr.close()
    assert proc.wait(timeout=60) == 0
    assert err == b""


# ----------------------------------------------------------------------------- one-file outputs


def test_preview_takes_o_and_makes_the_missing_folder(tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "preview.png"
    assert main(["preview", "--lab", str(GAIT_LAB), "-o", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert f"wrote {out}" in capsys.readouterr().out


def _masked(path):
    """A small trial whose samples carry a camera mask (cameras 1 and 2 of 7)."""
    masks = [[3, 3, 1], [1, 3, 1], [3, 2, 1]]
    pos = np.zeros((3, 3, 3))
    pos[:, :, 0] = np.arange(3)[:, None] * 10.0 + 100.0
    pos[:, :, 1] = np.arange(3)[None, :] * 200.0 + 300.0
    pos[:, :, 2] = 900.0
    words = np.array([[fourth_word(m, 7) for m in row] for row in masks])
    return write_c3d(path, ["A", "B", "C"], pos, fourth_words=words)


@pytest.fixture
def masked(tmp_path):
    return _masked(tmp_path / "masked.c3d")


def test_masks_takes_o_and_makes_the_missing_folder(masked, tmp_path, capsys):
    out = tmp_path / "new" / "masks.png"
    assert main(["masks", str(masked), "--marker", "A", "-o", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_layout_convert_makes_the_missing_folder(tmp_path, capsys):
    out = tmp_path / "new" / "current.yaml"
    assert main(["layout", "convert", str(CALIBRATION / "gait-lab.xcp"), "--lab", str(CALIBRATION / "lab.yaml"), "-o", str(out)]) == 0
    assert out.read_text(encoding="utf-8").startswith("# camplace layout")


@pytest.mark.parametrize("name", ["new/x.unknownext", "afile/new/x.png"])
def test_a_refused_picture_leaves_no_new_folder(tmp_path, capsys, name):
    (tmp_path / "afile").write_text("not a folder")
    out = tmp_path / name
    assert main(["preview", "--lab", str(GAIT_LAB), "-o", str(out)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.startswith("camplace: error: --out: ") and err.count("\n") == 1
    assert not (tmp_path / "new").exists()


def test_a_failed_masks_run_leaves_no_new_folder(masked, tmp_path, capsys):
    out = tmp_path / "new" / "masks.png"
    assert main(["masks", str(masked), "--marker", "NOSUCH", "-o", str(out)]) == EXIT_USAGE
    assert not (tmp_path / "new").exists()


# ----------------------------------------------------------------------------- --fov DEG or H,V


def _explain(capsys, *extra, lab=CALIBRATION / "lab.yaml") -> dict:
    import json

    argv = ["-q", "explain", str(WALK), "--lab", str(lab), "--at", "2.0,-2.0,2.9", "--frames", "0:40", "--json", *extra]
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_fov_h_v_means_the_labs_camera_fov(tmp_path, capsys):
    lab = (CALIBRATION / "lab.yaml").read_text(encoding="utf-8")
    assert "fov: [60.0, 34.1]" in lab
    no_camera = tmp_path / "lab.yaml"  # the same lab with the default lens
    no_camera.write_text("\n".join(line for line in lab.splitlines() if not line.startswith(("camera:", "  fov:"))), encoding="utf-8")
    own = _explain(capsys)
    assert _explain(capsys, "--fov", "60,34.1") == own
    default_lens = _explain(capsys, lab=no_camera)
    assert _explain(capsys, "--fov", "44.8,33.7") == default_lens
    assert default_lens["causes"]["outside"] != own["causes"]["outside"]
    # one number keeps its meaning: a cone; 360 sees in every direction
    assert _explain(capsys, "--fov", "360", lab=no_camera)["causes"]["outside"] == 0


def test_fov_h_v_replaces_the_labs_lens_at_the_options_level():
    from camplace.commands._inputs import load_inputs
    from camplace.commands.options import ScoreOptions, TrialSelection, VisibilityOptions, parse_fov
    from camplace.config import schema

    assert parse_fov("44.8,33.7") == schema.DEFAULT_LENS and parse_fov("60") == 60.0
    score = ScoreOptions(fov="44.8,33.7")
    assert score.fov is None and score.lens == schema.DEFAULT_LENS
    assert VisibilityOptions(fov="30, 20").lens == (30.0, 20.0)
    inputs = load_inputs([], CALIBRATION / "lab.yaml", TrialSelection(), fov=score.fov, lens=score.lens)
    assert inputs.lab.camera.fov_deg == schema.DEFAULT_LENS


@pytest.mark.parametrize(
    "value, words",
    [
        ("40,x", "--fov: '40,x' is not a field of view; expected DEG"),
        ("1,2,3", "--fov: '1,2,3' is not a field of view (3 numbers); expected DEG"),
        ("200,30", "--fov: '200,30' is not allowed: a lens's angles are each > 0 and < 180 [degrees]"),
        ("0", "--fov: 0.0 is not allowed; expected an angle > 0 and <= 360 [degrees]"),
        ("400", "--fov: 400.0 is not allowed"),
    ],
)
@pytest.mark.parametrize("command", ["solve", "evaluate", "compare", "explain"])
def test_a_bad_fov_is_one_line(tmp_path, capsys, command, value, words):
    argv = {
        "solve": ["solve", "-k", "2", str(WALK)],
        "evaluate": ["evaluate", str(CALIBRATION / "gait-lab.xcp"), str(WALK)],
        "compare": ["compare", str(CALIBRATION / "gait-lab.xcp"), str(WALK)],
        "explain": ["explain", str(WALK), "--at", "2,0,2"],
    }[command]
    extra = [] if command == "explain" else ["--out", str(tmp_path / "out")]
    assert main([*argv, "--lab", str(CALIBRATION / "lab.yaml"), "--fov", value, *extra]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.startswith(f"camplace: error: {words}") and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- --json


def _json_out(capsys, argv) -> dict:
    import json

    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_info_json(capsys):
    data = _json_out(capsys, ["info", str(WALK), "--frames", "0:40", "--json"])
    (f,) = data["files"]
    assert f["file"].endswith("walk01.c3d") and f["frames"] == 40 and f["rate"] == 100.0 and f["units"] == "mm"
    assert f["markers_count"] == len(f["markers"]) > 0 and {"label", "n_valid", "gap_fraction", "longest_gap"} <= set(f["markers"][0])
    assert f["movement"]["up"] == "z"


SMALL = ["--lab", str(CALIBRATION / "lab.yaml"), "--frames", "0:40", "--layers", "merges"]


def test_map_json(tmp_path, capsys):
    out = tmp_path / "maps"
    data = _json_out(capsys, ["-q", "map", str(WALK), *SMALL, "--out", str(out), "--json"])
    assert data["trials"] == ["walk01"] and data["frames"] == 40 and data["cones"] > 0 and data["layers"] == ["merges"]
    floor = next(s for s in data["surfaces"] if s["surface"] == "floor")
    assert len(floor["cells"]) == 2 and 0 < floor["reached_pct"] <= 100 and floor["max_occlusion"] > 0 and len(floor["max_at"]) == 3
    assert {Path(p).name for p in data["outputs"]} == {"map.png", "occlusion.npz", "manifest.json"}
    assert (out / "occlusion.npz").is_file()


def test_solve_json(tmp_path, capsys):
    out = tmp_path / "results"
    data = _json_out(capsys, ["-q", "solve", "-k", "2", str(WALK), *SMALL, "--alternatives", "0", "--out", str(out), "--json"])
    assert data["status"] == "optimal" and data["objective"] is not None and data["gap"] is not None and data["time_s"] >= 0
    assert len(data["cameras"]) == 2
    assert {"name", "position", "surface", "score", "percentile"} <= set(data["cameras"][0])
    assert "layout.yaml" in {Path(p).name for p in data["outputs"]}


def test_layout_convert_json(tmp_path, capsys):
    out = tmp_path / "current.yaml"
    argv = ["-q", "layout", "convert", str(CALIBRATION / "gait-lab.xcp"), "--lab", str(CALIBRATION / "lab.yaml"), "-o", str(out), "--json"]
    data = _json_out(capsys, argv)
    assert data["output"] == str(out) and out.is_file() and data["vendor"] == "vicon"
    assert len(data["cameras"]) == 10 and {"name", "position", "surface", "pan_deg", "tilt_deg", "fov_deg"} <= set(data["cameras"][0])


# ----------------------------------------------------------------------------- each command's help


def _help(capsys, command) -> str:
    with pytest.raises(SystemExit):
        main([command, "--help"])
    return capsys.readouterr().out


def test_compare_shows_no_parallel_mapping_options(capsys):
    """compare maps the trials itself, in this process: --jobs and --scheduler would do nothing."""
    text = _help(capsys, "compare")
    assert "--jobs" not in text and "--scheduler" not in text
    assert "--jobs" in _help(capsys, "map")


def test_evaluate_says_what_spacing_does_there(capsys):
    assert "percentile ranks it among" in " ".join(_help(capsys, "evaluate").split())
