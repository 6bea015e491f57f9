"""``camplace layout install``: the installer's sheet, the same rows as the solve's
installer lines, as CSV, Markdown, JSON and text."""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path

import pytest

from camplace.cli import main
from camplace.commands import run_layout_install
from camplace.commands._inputs import read_lab, read_layout_input
from camplace.commands.install import COLUMNS
from camplace.errors import CamplaceWarning, ConfigError
from camplace.optimise import installer_info

ROOT = Path(__file__).resolve().parents[1]
CAL = ROOT / "examples" / "calibration"
LAB = CAL / "lab.yaml"
XCP = CAL / "gait-lab.xcp"


def test_the_rows_are_the_installer_lines_of_each_camera():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the example's cameras keep its mounting rules
        r = run_layout_install(XCP, lab=LAB)
    lab = read_lab(LAB)
    layout = read_layout_input(XCP, lab).layout
    assert [row["name"] for row in r.rows] == [c.name for c in layout.cameras]
    for row, cam in zip(r.rows, layout.cameras):
        assert row == installer_info(cam, lab, layout.target)
    assert r.problems == () and r.written is None


@pytest.mark.parametrize("suffix", [".csv", ".md"])
def test_the_sheet_holds_every_camera(tmp_path, suffix):
    out = tmp_path / "new" / f"install{suffix}"  # a missing folder is made
    r = run_layout_install(XCP, lab=LAB, out=out)
    assert r.written == out and out.is_file()
    text = out.read_text()
    if suffix == ".csv":
        table = list(csv.reader(text.splitlines()))
        assert table[0] == [h for _, h in COLUMNS]
        body = table[1:]
    else:
        lines = text.splitlines()
        assert lines[0].startswith("| camera |") and set(lines[1]) <= set("|-")
        body = [[c.strip() for c in line.strip("|").split(" | ")] for line in lines[2:]]
    assert len(body) == len(r.rows) == 10
    height = [h for _, h in COLUMNS].index("height [m]")
    for cells, row in zip(body, r.rows):
        assert cells[0] == row["name"]
        assert float(cells[height]) == pytest.approx(row["height_m"], abs=0.005)


def test_bad_outputs_are_refused_before_any_work(tmp_path):
    with pytest.raises(ConfigError, match=r"-o: .*install\.txt: '\.txt' is not a sheet format; expected \.csv or \.md"):
        run_layout_install(XCP, lab=LAB, out=tmp_path / "install.txt")
    with pytest.raises(ConfigError, match="is a folder"):
        run_layout_install(XCP, lab=LAB, out=tmp_path)
    with pytest.raises(ConfigError, match="no lab given"):
        run_layout_install(XCP, lab=None)


def test_a_camera_in_an_exclusion_zone_is_said(tmp_path):
    lab = tmp_path / "lab.yaml"
    # the example lab with a door where cam3 hangs (y_min, x 1.5-3.0)
    lab.write_text(
        LAB.read_text().replace("  setback: 0.1", "  setback: 0.1\n  exclude:\n    - name: door\n      surface: y_min\n      x: [1.5, 3.0]")
    )
    with pytest.warns(CamplaceWarning, match="camera cam3 is inside the exclusion zone 'door'"):
        r = run_layout_install(XCP, lab=lab)
    assert len(r.problems) == 1


def test_the_command_line(tmp_path, capsys):
    out = tmp_path / "install.csv"
    assert main(["layout", "install", str(XCP), "--lab", str(LAB), "-o", str(out)]) == 0
    text = capsys.readouterr().out.splitlines()
    assert len(text) == 12 and text[1].startswith("  cam1: on x_min") and text[-1] == f"wrote {out}"
    assert main(["layout", "install", str(XCP), "--lab", str(LAB), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["cameras"]) == 10 and data["problems"] == [] and data["output"] is None
    assert main(["layout", "install", str(XCP), "--lab", str(LAB), "-o", str(tmp_path / "x.pdf")]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("camplace: error: -o:")
