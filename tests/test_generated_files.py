"""Every committed generated file is its script's output, on any CPU.

Each generating script runs afresh, as a user runs it (``python examples/make_X.py --out
DIR``), and every file it writes is compared with the committed one by what it holds
(``support.generated``: parsed values within tolerance, not bytes).  A committed file in
a generated folder that no script writes, or a new ``examples/make_*.py``, fails here
until it is listed below.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from support.generated import assert_same_c3d, assert_same_calibration

import camplace

ROOT = Path(__file__).resolve().parents[1]

#: script -> (the folder it writes by default, the files it writes there, how to compare one)
GENERATED = {
    "examples/make_trials.py": ("examples/trials", ("stairs01.c3d", "walk01.c3d", "walk02.c3d"), assert_same_c3d),
    "examples/make_calibration.py": (
        "examples/calibration",
        ("gait-lab.mcal", "gait-lab.qca.txt", "gait-lab.xcp"),
        lambda new, old, name: assert_same_calibration(new.read_bytes(), old.read_bytes(), name),
    ),
}
#: files in those folders written by hand
HAND_WRITTEN = {"examples/calibration/lab.yaml"}


def test_every_generated_file_and_script_is_listed():
    scripts = {p.relative_to(ROOT).as_posix() for p in (ROOT / "examples").glob("make_*.py")}
    assert scripts == set(GENERATED)
    for folder, names, _ in GENERATED.values():
        present = {p.relative_to(ROOT).as_posix() for p in (ROOT / folder).iterdir() if not p.name.startswith(".")}
        assert present - HAND_WRITTEN == {f"{folder}/{n}" for n in names}, folder


@pytest.mark.parametrize("script", sorted(GENERATED))
def test_committed_files_are_the_scripts_output(script, tmp_path):
    pytest.importorskip("ezc3d")
    folder, names, same = GENERATED[script]
    src = str(Path(camplace.__file__).resolve().parents[1])  # the camplace under test
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    run = subprocess.run(
        [sys.executable, str(ROOT / script), "--out", str(tmp_path)], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300
    )
    assert run.returncode == 0, run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names), "the script writes other files"
    for name in names:
        try:
            same(tmp_path / name, ROOT / folder / name, f"{folder}/{name}")
        except AssertionError as e:
            raise AssertionError(f"{e}\n(if the script changed on purpose: run python {script} and commit the files)") from None
