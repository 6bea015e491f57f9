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
    assert _usage_error(capsys, ["layout"]) == "camplace: error: layout: no action given; expected one of convert"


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
