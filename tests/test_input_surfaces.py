"""The promise on the surfaces added last: numbers from files held to physical ranges,
outputs checked before any work, sizes bounded, small wrongs put right.

Each test starts from one of the repository's own files (the example calibrations of the
three vendors, the bundled trials, a layout converted from a calibration), damages one
thing the way a hostile-input campaign did, and checks the one-line error (naming the
file, the camera or key, and the value) or the correct result.  Every one ran into a
traceback, a hang, numpy overflow warnings or an unbounded allocation before.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import yaml

from camplace import load_trial
from camplace.cli import main
from camplace.errors import CamplaceError, ConfigError
from camplace.io.calibration import load_calibration
from camplace.io.lab import load_lab
from camplace.io.layout import load_layout

ROOT = Path(__file__).resolve().parents[1]
CALIBRATION = ROOT / "examples" / "calibration"
LAB = CALIBRATION / "lab.yaml"
WALK = ROOT / "examples" / "trials" / "walk01.c3d"
FILES = {"vicon": "gait-lab.xcp", "qualisys": "gait-lab.qca.txt", "optitrack": "gait-lab.mcal"}


def _text(vendor: str) -> tuple[str, str]:
    path = CALIBRATION / FILES[vendor]
    encoding = "utf-16" if path.read_bytes()[:2] in (b"\xff\xfe", b"\xfe\xff") else "utf-8"
    return path.read_text(encoding=encoding), encoding


def _damaged(tmp_path, vendor: str, pattern: str, value: str) -> Path:
    """The vendor's example with the first match of ``pattern`` (an attribute's value in
    quotes) replaced by ``value``."""
    text, encoding = _text(vendor)
    new, n = re.subn(pattern, lambda m: m.group(0).split('"')[0] + f'"{value}"', text, count=1)
    assert n == 1, (vendor, pattern)
    path = tmp_path / FILES[vendor]
    path.write_text(new, encoding=encoding)
    return path


def _refused(path: Path, *needles: str) -> str:
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no numpy overflow on the way
        with pytest.raises(ConfigError) as info:
            load_calibration(path, target=(2.15, 0.5, 1.2))
    text = str(info.value)
    assert "\n" not in text and text.startswith(f"{path}: camera "), text
    for needle in needles:
        assert needle in text, (needle, text)
    return text


# ============================================================================ numbers from calibration files

POSITION = {"vicon": r'POSITION="[^"]*"', "qualisys": r' z="[^"]*"', "optitrack": r' Z="[^"]*"'}
FOCAL = {"vicon": r'FOCAL_LENGTH="[^"]*"', "qualisys": r'focalLengthU="[^"]*"', "optitrack": r'HorizontalFocalLength="[^"]*"'}


@pytest.mark.parametrize("vendor", sorted(FILES))
def test_a_coordinate_beyond_any_number_a_file_needs_is_refused_as_read(tmp_path, vendor):
    value = "1e308 -1200.0 2700.0" if vendor == "vicon" else "1e308"
    _refused(_damaged(tmp_path, vendor, POSITION[vendor], value), "1e308 is out of range", "at most 1e+09")


@pytest.mark.parametrize("vendor", sorted(FILES))
def test_a_camera_further_than_a_kilometre_is_refused_with_the_unit(tmp_path, vendor):
    far = {"vicon": "2000000 -1200.0 2700.0", "qualisys": "2000000", "optitrack": "2000"}[vendor]
    _refused(_damaged(tmp_path, vendor, POSITION[vendor], far), "from the lab's origin", "within 1,000 m")


@pytest.mark.parametrize("vendor", sorted(FILES))
@pytest.mark.parametrize(
    "focal, what", [("1e308", "out of range"), ("1e7", "gives a field of view of"), ("0.5", "gives a field of view of")]
)
def test_a_focal_length_no_lens_has_is_refused_naming_camera_and_value(tmp_path, vendor, focal, what):
    value = str(float(focal) * 64) if vendor == "qualisys" and focal != "1e308" else focal  # QTM: 1/64 px
    text = _refused(_damaged(tmp_path, vendor, FOCAL[vendor], value), what)
    if "field of view" in what:
        assert "expected a focal length that gives 1° to 175°" in text


@pytest.mark.parametrize("vendor, attr", [("vicon", "NAME"), ("qualisys", "serial"), ("optitrack", "Serial")])
def test_a_name_of_megabytes_is_refused_in_a_moment(tmp_path, vendor, attr):
    path = _damaged(tmp_path, vendor, attr + r'="[^"]*"', "x" * 2_000_000)
    text = _refused(path, f"{attr} is 2,000,000 characters long", "at most 100 characters")
    assert len(text) < 300


def test_a_calibration_of_more_cameras_than_any_lab_is_refused(tmp_path):
    text, _ = _text("vicon")
    start, end = text.index("<Camera "), text.rindex("</Camera>") + len("</Camera>")
    one = text[start:end].split("</Camera>")[0] + "</Camera>"
    many = "".join(re.sub(r'DEVICEID="[^"]*"', f'DEVICEID="{i}"', one) for i in range(300))
    path = tmp_path / "many.xcp"
    path.write_text(text[:start] + many + text[end:])
    with pytest.raises(ConfigError, match=r"many\.xcp: holds 300 cameras; expected at most 256"):
        load_calibration(path)


@pytest.mark.parametrize("vendor", sorted(FILES))
def test_the_examples_are_inside_every_range(vendor):
    cal = load_calibration(CALIBRATION / FILES[vendor], target=(2.15, 0.5, 1.2))
    for cam in cal.cameras:
        assert all(1.0 <= a <= 175.0 for a in cam.fov_deg), cam


# ============================================================================ what layout convert writes, its readers read


def _mutations(vendor: str):
    """Seeded damage to each number of the vendor's example, one at a time: values at and
    just inside the limits, where a writer and a reader are most likely to disagree."""
    text, encoding = _text(vendor)
    values = ["0", "-0.0", "1e-9", "1e9", "999999999", "-1e9", "4e5", "1.5", "175", "1e6"]
    spots = [m for m in re.finditer(r'="(-?[0-9.eE+-]+(?: -?[0-9.eE+-]+)*)"', text)]
    picks = [spots[i] for i in range(0, len(spots), max(1, len(spots) // 12))]
    for k, m in enumerate(picks):
        parts = m.group(1).split()
        parts[k % len(parts)] = values[k % len(values)]
        yield k, text[: m.start(1)] + " ".join(parts) + text[m.end(1) :], encoding


@pytest.mark.parametrize("vendor", sorted(FILES))
def test_layout_convert_writes_only_what_its_readers_accept(tmp_path, vendor):
    written = 0
    for k, text, encoding in [(-1, *_text(vendor)), *_mutations(vendor)]:
        source = tmp_path / f"{k}-{FILES[vendor]}"
        source.write_text(text, encoding=encoding)
        out = tmp_path / f"{k}.yaml"
        try:
            code = main(["-q", "layout", "convert", str(source), "--lab", str(LAB), "-o", str(out)])
        except SystemExit as exc:  # pragma: no cover - main returns its code
            code = exc.code
        if code != 0:
            assert not out.exists()
            continue
        written += 1
        layout = load_layout(out, lab=load_lab(LAB))  # must read back, whatever the mutation
        assert len(layout.cameras) >= 1
    assert written >= 2, "the example and at least one harmless mutation convert"


# ============================================================================ numbers and texts of lab and layout files


@pytest.fixture(scope="module")
def converted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("layout") / "gait.yaml"
    assert main(["-q", "layout", "convert", str(CALIBRATION / "gait-lab.xcp"), "--lab", str(LAB), "-o", str(out)]) == 0
    return out


def _edited(converted: Path, tmp_path: Path, edit) -> Path:
    doc = yaml.safe_load(converted.read_text())
    edit(doc["cameras"][0], doc)
    path = tmp_path / "edited.yaml"
    path.write_text("# camplace layout\n" + yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.mark.parametrize(
    "edit, message",
    [
        (
            lambda c, d: c.update(position=[1e300, -1.2, 2.7]),
            r"cameras\[0\]\.position\[0\]: 1\.0e\+300 is out of range; expected a number \[m\]",
        ),
        (lambda c, d: c.update(roll=1e300), r"cameras\[0\]\.roll: 1\.0e\+300 is out of range; expected .* from -360 to 360"),
        (lambda c, d: c["aim"].update(pan=720.5), r"cameras\[0\]\.aim\.pan: 720\.5 is out of range; expected .* from -360 to 360"),
        (
            lambda c, d: c.update(name="c" * 100_000),
            r"cameras\[0\]\.name: a text of 100,000 characters; expected .* at most 256 characters",
        ),
        (lambda c, d: d.update(layout="L" * 2_000_000), r"layout: a text of 2,000,000 characters"),
        (lambda c, d: d.update(cameras=[dict(c, name=f"c{i}") for i in range(300)]), r"cameras: 300 cameras; expected at most 256"),
    ],
    ids=["position", "roll", "pan", "camera name", "layout name", "300 cameras"],
)
def test_a_layout_file_is_held_to_physical_ranges_and_bounded_sizes(converted, tmp_path, edit, message):
    path = _edited(converted, tmp_path, edit)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(ConfigError) as info:
            load_layout(path, lab=load_lab(LAB))
    text = str(info.value)
    assert "\n" not in text and text.startswith(f"{path}: ") and re.search(message, text), text
    assert len(text) < 400


def test_a_lab_name_of_megabytes_is_refused(tmp_path):
    path = tmp_path / "lab.yaml"
    path.write_text("name: " + "n" * 2_000_000 + "\nroom: {x: [0, 10], y: [0, 8], z: [0, 3]}\n")
    with pytest.raises(ConfigError, match=r"lab\.yaml: name: a text of 2,000,000 characters; expected a label for the lab of at most 256"):
        load_lab(path)


# ============================================================================ outputs checked before any work


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["layout", "convert", str(CALIBRATION / "gait-lab.xcp"), "--lab", str(LAB), "-o", "{fifo}"],
            "-o: {fifo} is a FIFO (named pipe), not a regular file",
        ),
        (
            ["layout", "install", str(CALIBRATION / "gait-lab.xcp"), "--lab", str(LAB), "-o", "{fifo}"],
            "-o: {fifo} is a FIFO (named pipe), not a regular file",
        ),
        (["lab", "init", str(WALK), "-o", "{fifo}"], "--out: {fifo} is a FIFO (named pipe), not a regular file"),
        (["map", str(WALK), "--out", "{fifo}"], "--out: {fifo} is a FIFO (named pipe), not a folder"),
        (["solve", "-k", "3", str(WALK), "--out", "{fifo}"], "--out: {fifo} is a FIFO (named pipe), not a folder"),
        (
            ["evaluate", str(CALIBRATION / "gait-lab.xcp"), "--lab", str(LAB), str(WALK), "--out", "{fifo}"],
            "--out: {fifo} is a FIFO (named pipe), not a folder",
        ),
    ],
    ids=["convert", "install", "lab init", "map", "solve", "evaluate"],
)
def test_an_output_that_is_a_fifo_is_refused_at_once(tmp_path, capsys, argv, message):
    fifo = tmp_path / ("out.csv" if "install" in argv else "out.fifo")
    os.mkfifo(fifo)
    argv = [a.replace("{fifo}", str(fifo)) for a in argv]
    # a child process: were the FIFO opened, the test would hang, not fail; the timeout says so
    p = subprocess.run([sys.executable, "-m", "camplace", *argv], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert p.returncode == 2, p.stderr  # bad input
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("camplace: error: "), p.stderr
    assert message.replace("{fifo}", str(fifo)) in lines[0]


def test_a_results_folder_that_cannot_be_written_is_refused_before_loading(tmp_path, monkeypatch):
    # /proc takes no new files, whoever runs the tests (root included)
    import camplace.commands.map as inputs

    def no_loading(*a, **k):  # pragma: no cover - reached only if the check came too late
        raise AssertionError("loaded before the folder was checked")

    monkeypatch.setattr(inputs, "load_inputs", no_loading)
    with pytest.raises(
        ConfigError, match=r"^--out: /proc/camplace-results: cannot write in /proc \(.*\); expected a place this user can write$"
    ):
        from camplace.commands import run_map

        run_map([WALK], out="/proc/camplace-results")


@pytest.mark.parametrize("command", ["map", "solve"])
def test_an_output_file_in_the_way_of_a_folder_is_named(tmp_path, capsys, command):
    blocker = tmp_path / "results"
    blocker.write_text("mine")
    argv = [command, *(["-k", "3"] if command == "solve" else []), str(WALK), "--out", str(blocker / "sub")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == f"camplace: error: --out: {blocker / 'sub'}: {blocker} is a file, not a folder; expected a results folder in a folder"
    assert blocker.read_text() == "mine"


# ============================================================================ C3D files of the size they declare


def test_a_c3d_file_with_a_huge_tail_is_refused_unread(tmp_path):
    path = tmp_path / "tail.c3d"
    shutil.copy(WALK, path)
    os.truncate(path, 3 * 1024**3)  # sparse: no disk used
    import resource

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(
        CamplaceError, match=r"tail\.c3d: cannot read: the file is 3,221,225,472 bytes but its header and parameters declare 181,248"
    ):
        load_trial(path)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 100_000  # [KB]: not read


def test_a_c3d_file_padded_by_a_few_blocks_still_reads(tmp_path):
    path = tmp_path / "padded.c3d"
    path.write_bytes(WALK.read_bytes() + bytes(8 * 512))
    assert load_trial(path).positions.shape == load_trial(WALK).positions.shape


# ============================================================================ small wrongs


def test_explain_top_is_bounded_like_the_other_counts(capsys):
    assert main(["explain", "--at", "0,0,2", str(WALK), "--top", "-1"]) == 2
    assert capsys.readouterr().err.strip() == "camplace: error: --top: -1 is not allowed; expected a whole number from 0 to 10000"


def test_one_camera_has_no_separation_and_says_n_a(converted, tmp_path, capsys):
    path = _edited(converted, tmp_path, lambda c, d: d.update(cameras=[c]))
    assert main(["evaluate", str(path), "--lab", str(LAB), str(WALK), "--out", str(tmp_path / "ev")]) == 0
    out = capsys.readouterr().out
    assert "smallest separation n/a" in out and "nan" not in out
    report = (tmp_path / "ev" / "report.html").read_text()
    assert "smallest separation n/a" in report and "nan°" not in report


def test_long_scoring_is_announced_before_it_starts(converted, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("camplace.commands.evaluate.LONG_SCORING_S", 0.0)  # every scoring is long
    assert main(["evaluate", str(converted), "--lab", str(LAB), str(WALK), "--out", str(tmp_path / "ev")]) == 0
    err = capsys.readouterr().err
    assert f"camplace: warning: {converted}: scoring 10 cameras on 10,920 marker samples takes about 1 s" in err, err  # 0.6 s
