"""The calibration example of docs/calibration.md: the committed files are the script's
output, the three vendors' files hold the same cameras, and the documented commands run
as written on the example trials."""

from __future__ import annotations

import glob
import json
import re
import shlex
import warnings
from pathlib import Path

import numpy as np
from support.generated import NUMBER, assert_same_calibration

from camplace.cli import main
from camplace.errors import CamplaceWarning

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "calibration"


def _script():
    """examples/make_calibration.py (examples/ is on pytest's pythonpath)."""
    import make_calibration

    return make_calibration


def test_committed_files_are_the_scripts_output(tmp_path):
    # Read back and compared within tolerance, not byte for byte: the script rounds its
    # numbers to fixed decimals, but the last bit of its maths may differ between CPUs.
    script = _script()
    assert script.main(["--out", str(tmp_path)]) == 0
    for name, data in script.files().items():
        assert (tmp_path / name).read_bytes() == data  # what main() writes is files()
        try:
            assert_same_calibration(data, (EXAMPLE / name).read_bytes(), name)
        except AssertionError as e:
            raise AssertionError(f"{e}\n(if the script changed: run python examples/make_calibration.py)") from None


def test_the_script_writes_rounded_numbers():
    # Fixed decimals: at most 6 in any number of the committed files (rotations 6,
    # millimetres 3, metres 6, pixels 3), so no digit reflects floating-point error.
    for name, data in _script().files().items():
        text = data.decode("utf-16") if data.startswith(b"\xff\xfe") else data.decode()
        longest = max(NUMBER.findall(text), key=lambda w: len(w.partition(".")[2]))
        assert len(longest.partition(".")[2]) <= 6, (name, longest)


def test_the_three_vendors_files_hold_the_same_ten_cameras():
    from camplace.io.calibration import read_layout
    from camplace.io.lab import load_lab

    lab = load_lab(EXAMPLE / "lab.yaml")
    script = _script()
    known = [c for c in script.cameras() if c.kind == "marker"]
    for name in ("gait-lab.xcp", "gait-lab.qca.txt", "gait-lab.mcal"):
        got = read_layout(EXAMPLE / name, lab)
        assert [c.name for c in got.layout.cameras] == [c.name for c in known] and len(known) == 10
        for cam, want, (wall, *_rest) in zip(got.layout.cameras, known, script.CAMERAS):
            np.testing.assert_allclose(cam.position, want.position, atol=1e-6)  # written to a micrometre
            np.testing.assert_allclose(cam.rotation, want.rotation, atol=1e-5)  # written to 6 decimals
            assert cam.surface == wall
        assert any("left out: a reference video camera" in n for n in got.notes)


def _documented_commands() -> list[list[str]]:
    text = (ROOT / "docs" / "calibration.md").read_text()
    block = re.search(r"<!-- the commands tests/test_calibration_example.py runs[^>]*-->\n```bash\n(.*?)```", text, re.S)
    assert block, "docs/calibration.md: the example's command block is missing"
    commands = []
    for line in block.group(1).strip().splitlines():
        words = shlex.split(line)
        assert words[0] == "camplace"
        argv = []
        for w in words[1:]:
            if w.startswith("examples/"):
                found = sorted(glob.glob(str(ROOT / w)))
                assert found, w
                argv += found
            else:
                argv.append(w)
        commands.append(argv)
    return commands


def test_the_documented_example_runs(tmp_path, monkeypatch, capsys):
    from camplace.io.calibration import read_layout
    from camplace.io.lab import load_lab

    monkeypatch.chdir(tmp_path)
    commands = _documented_commands()
    assert [c[:2] for c in commands] == [
        ["layout", "convert"],
        ["evaluate", str(EXAMPLE / "gait-lab.xcp")],
        ["solve", "--cameras"],
        ["compare", "current.yaml"],
    ]
    outputs = []
    for argv in commands:
        with warnings.catch_warnings():
            warnings.simplefilter("error", CamplaceWarning)  # the example runs clean
            code = main(argv)
        out, err = capsys.readouterr()
        assert code == 0, err
        assert "warning" not in err
        outputs.append((out, err))
    lab = load_lab(EXAMPLE / "lab.yaml")
    calibrated = read_layout(EXAMPLE / "gait-lab.xcp", lab).layout
    current = read_layout(tmp_path / "current.yaml", lab).layout
    assert [c.name for c in current.cameras] == [f"cam{i}" for i in range(1, 11)]
    assert "cam11 (2107199) left out: a reference video camera" in outputs[0][1]
    assert "10 of 10 cameras look within 80°" in outputs[0][1]
    # evaluate: the ten cameras, scored, separations at least the 30° asked for
    assert outputs[1][0].startswith("gait-lab: 10 cameras, summed occlusion score")
    assert "too close" not in outputs[1][0]
    assert "<h2>Calibration</h2>" in (tmp_path / "current" / "report.html").read_text()
    # solve: the ten kept where they are, with their orientation; two new ones
    twelve = read_layout(tmp_path / "twelve" / "layout.yaml", lab).layout
    assert len(twelve.cameras) == 12
    kept = {c.name: c for c in twelve.cameras if c.kept}
    assert sorted(kept) == sorted(c.name for c in calibrated.cameras)
    for cam in calibrated.cameras:
        np.testing.assert_allclose(kept[cam.name].position, cam.position, atol=1e-4)
        np.testing.assert_allclose(kept[cam.name].rotation, cam.rotation, atol=1e-9)
    new = [c for c in twelve.cameras if not c.kept]
    assert len(new) == 2 and all(c.name not in kept for c in new)
    # compare: both layouts
    summary = json.loads((tmp_path / "cmp" / "comparison.json").read_text())
    assert [r["cameras"] for r in summary["table"]] == [10, 12]
