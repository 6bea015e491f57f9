"""Calibration files wherever a layout is accepted: evaluate, compare, solve --keep-from.

The files come from ``calibfactory`` (known cameras); the trials are tiny generated C3D
files; the lab is coarse so that mapping takes a moment.  Errors are checked end to end
through the command line: one line naming the file (and the camera), a non-zero exit
code, never a traceback.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from support import calibfactory as cf
from support.c3dfactory import fourth_word, write_c3d

from camplace.cli import main
from camplace.errors import CamplaceWarning, ConfigError

ROOT = Path(__file__).resolve().parents[1]
LE_BOM, BE_BOM = b"\xff\xfe", b"\xfe\xff"
TARGET = (0.3, -0.2, 0.9)  # the factory ring's aim

LAB = """\
name: test lab
room: {x: [-5.0, 5.0], y: [-3.4, 3.4], z: [0.0, 3.2]}
target: [0.3, -0.2, 0.9]
grid: {cell: 0.1}
mounting: {surfaces: [x_min, x_max, y_min, y_max], height: [1.5, 3.1], spacing: 0.5}
body: {template: none}
"""


@pytest.fixture
def lab_file(tmp_path):
    path = tmp_path / "lab.yaml"
    path.write_text(LAB)
    return path


def _markers(n_frames=40, n_markers=16, seed=0):
    """A cloud of markers 24 cm across near the target, drifting along x: the markers
    merge with and hide one another for cameras a few metres away [m]."""
    rng = np.random.default_rng(seed)
    base = np.array(TARGET) + rng.uniform(-0.12, 0.12, (n_markers, 3))
    t = np.arange(n_frames) / 100.0
    drift = np.stack([t, 0 * t, 0 * t], axis=1)[:, None]
    return base[None] + drift + rng.normal(0, 0.003, (n_frames, n_markers, 3)).cumsum(axis=0)


LABELS = [f"M{i}" for i in range(16)]


def _trial(tmp_path, name="walk.c3d", mask=None):
    pos = _markers()
    words = None
    if mask is not None:
        words = np.vectorize(fourth_word)(mask.astype(int), 1).astype(float)
    return write_c3d(tmp_path / name, LABELS, pos * 1000.0, fourth_words=words)


def _calibration(tmp_path, vendor="vicon", cams=None, name=None, **kw):
    cams = cf.ring(6) if cams is None else cams
    text = cf.WRITERS[vendor](cams, **kw)
    if vendor == "optitrack":
        return cf.write(tmp_path, name or "lab.mcal", text, "utf-16-le", LE_BOM)
    return cf.write(tmp_path, name or f"lab{cf.SUFFIXES[vendor]}", text)


def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(code, err, *needles):
    assert code != 0
    assert "Traceback" not in err
    lines = [l for l in err.splitlines() if l.startswith("camplace: error: ")]
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


# ----------------------------------------------------------------------------- to_layout


def _distance_to_faces(p, lo, hi):
    """The six faces of a Z-up box and |distance| of ``p`` to each plane (own formulas)."""
    return {
        "x_min": abs(p[0] - lo[0]),
        "x_max": abs(hi[0] - p[0]),
        "y_min": abs(p[1] - lo[1]),
        "y_max": abs(hi[1] - p[1]),
        "floor": abs(p[2] - lo[2]),
        "ceiling": abs(hi[2] - p[2]),
    }


@pytest.mark.parametrize("vendor", list(cf.WRITERS))
def test_to_layout_keeps_each_cameras_model(tmp_path, lab_file, vendor):
    from camplace.io.calibration import load_calibration, to_layout
    from camplace.io.lab import load_lab

    lab = load_lab(lab_file)
    cams = [cf.with_kind(c, focal=(1500.0, 1400.0)) for c in cf.ring(7)]
    cal = load_calibration(_calibration(tmp_path, vendor, cams), target=lab.aim_point())
    layout = to_layout(cal, lab)
    assert layout.name == "lab" and len(layout) == 7
    np.testing.assert_allclose(layout.target, TARGET)
    for got, want in zip(layout.cameras, cams):
        assert got.name == want.name and not got.kept
        np.testing.assert_allclose(got.position, want.position, atol=1e-9)
        np.testing.assert_allclose(got.rotation, want.rotation, atol=1e-9)  # columns: right, down, optical axis
        h = math.degrees(2 * math.atan(want.sensor[0] / (2 * want.focal[0])))
        v = math.degrees(2 * math.atan(want.sensor[1] / (2 * want.focal[1])))
        assert got.fov_deg == pytest.approx((h, v), abs=1e-9)
        if vendor == "optitrack":
            assert math.isnan(got.residual_mm)
        else:
            assert got.residual_mm == want.residual_mm
        faces = _distance_to_faces(want.position, lab.room.lo, lab.room.hi)
        assert got.surface == min(faces, key=faces.get)
        # the aim lies on the optical axis, in front of the camera, nearest the target
        d = got.aim - got.position
        assert np.dot(d, want.axis) > 0 and np.linalg.norm(np.cross(d, want.axis)) < 1e-9
        np.testing.assert_allclose(np.dot(np.array(TARGET) - got.aim, want.axis), 0.0, atol=1e-9)
    assert all(c.kept for c in to_layout(cal, lab, kept=True).cameras)
    assert all(c.surface == "" for c in to_layout(cal).cameras)


def test_the_factorys_roll_is_the_models():
    # the calibration factory's look_at and the layout files' roll (model.rotation_angles) agree
    from camplace.model import rotation_angles

    for roll in (-30.0, -4.0, 0.0, 7.5, 60.0):
        r = cf.look_at([4.0, 1.0, 2.5], TARGET, roll)
        assert rotation_angles(r)[2] == pytest.approx(roll, abs=1e-9)


@pytest.mark.parametrize(
    "data,kind",
    [
        (b"<?xml version='1.0'?><Cameras/>", "calibration"),
        (b"\n\n  <calibration/>", "calibration"),
        (b"\xef\xbb\xbf<x/>", "calibration"),
        (LE_BOM + "<a/>".encode("utf-16-le"), "calibration"),
        (BE_BOM + "<a/>".encode("utf-16-le"), "calibration"),  # a wrong mark: the reader says so
        ("<a/>".encode("utf-16-be"), "calibration"),
        (b"cameras:\n  - name: a\n", "yaml"),
        (b"", "yaml"),
    ],
)
def test_sniff(tmp_path, data, kind):
    from camplace.io.calibration import sniff

    path = tmp_path / "f"
    path.write_bytes(data)
    assert sniff(path) == kind


def test_sniff_c3d_and_folders(tmp_path):
    from camplace.io.calibration import sniff

    assert sniff(_trial(tmp_path)) == "c3d"
    assert sniff(tmp_path) == "yaml"  # not a regular file: the YAML reader says why
    assert sniff(tmp_path / "missing") == "yaml"


def test_read_layout_falls_back_to_yaml_and_refuses_a_c3d(tmp_path, lab_file):
    from camplace.io.calibration import read_layout
    from camplace.io.lab import load_lab

    lab = load_lab(lab_file)
    yaml_file = tmp_path / "current.yaml"
    yaml_file.write_text("cameras:\n  - name: a\n    position: [4.5, 0.0, 2.5]\n")
    got = read_layout(yaml_file, lab)
    assert got.calibration is None and got.layout.cameras[0].name == "a" and got.mask_order == ()
    with pytest.raises(ConfigError, match=r"walk\.c3d: is a C3D file \(a trial\), not a layout; expected a layout YAML"):
        read_layout(_trial(tmp_path), lab)


def test_read_layout_outside_the_room(tmp_path, lab_file):
    from camplace.io.calibration import CalibrationError, read_layout
    from camplace.io.lab import load_lab

    lab = load_lab(lab_file)
    cams = cf.ring(6)
    cams[2] = cf.with_kind(cams[2], position=cams[2].position * [2.0, 2.0, 1.0])  # beyond the wall
    path = _calibration(tmp_path, "qualisys", cams)
    with pytest.warns(CamplaceWarning, match=r"lab\.qca\.txt: camera cam3 \(\d\.\d\d m\) is outside the room of .*lab\.yaml"):
        got = read_layout(path, lab)
    assert got.calibration.vendor == "qualisys" and got.mask_order == tuple(f"cam{i}" for i in range(1, 7))
    with pytest.raises(CalibrationError, match=r"lab\.qca\.txt: camera cam3 .* outside the room .*; expected cameras inside it"):
        read_layout(path, lab, outside="error")
    with warnings.catch_warnings():
        warnings.simplefilter("error", CamplaceWarning)
        read_layout(path, lab, outside="ignore")


def test_mask_order_is_the_first_seven_cameras_in_file_order(tmp_path, lab_file):
    from camplace.io.calibration import read_layout
    from camplace.io.lab import load_lab

    cams = cf.ring(9)
    cams[1] = cf.with_kind(cams[1], kind="video")  # left out: the next camera moves up
    got = read_layout(_calibration(tmp_path, "vicon", cams), load_lab(lab_file))
    assert got.mask_order == ("cam1", "cam3", "cam4", "cam5", "cam6", "cam7", "cam8")


# ----------------------------------------------------------------------------- evaluate


def test_evaluate_a_calibration_end_to_end(tmp_path, lab_file, capsys):
    cal = _calibration(tmp_path, "optitrack")
    trial = _trial(tmp_path)
    code, out, err = _run(["evaluate", str(cal), "--lab", str(lab_file), str(trial), "--out", str(tmp_path / "r"), "--json"], capsys)
    assert code == 0, err
    summary = json.loads(out)
    cams = cf.ring(6)
    assert [c["name"] for c in summary["cameras"]] == [c.name for c in cams]
    for got, want in zip(summary["cameras"], cams):
        np.testing.assert_allclose(got["position"], want.position, atol=1e-4)
        np.testing.assert_allclose(got["optical_axis"], want.axis, atol=1e-4)
        assert got["fov_deg"] == pytest.approx(list(want.fov), abs=1e-3)
        assert np.isfinite(got["score"])
    assert summary["calibration"]["vendor"] == "optitrack" and summary["agreement"] is None
    assert "convention: camera-to-world-z" in err and "lab.mcal: format: an OptiTrack .mcal calibration" in err
    html = (tmp_path / "r" / "report.html").read_text()
    assert "<h2>Calibration</h2>" in html and "camera-to-world-z" in html


def test_evaluate_warns_about_a_camera_outside_the_room(tmp_path, lab_file, capsys):
    cams = cf.ring(6)
    cams[0] = cf.with_kind(cams[0], position=cams[0].position + [1.5, 0.0, 0.0])
    code, out, err = _run(
        [
            "evaluate",
            str(_calibration(tmp_path, "vicon", cams)),
            "--lab",
            str(lab_file),
            str(_trial(tmp_path)),
            "--out",
            str(tmp_path / "r"),
        ],
        capsys,
    )
    assert code == 0, err
    assert "camplace: warning: " in err and "lab.xcp: camera cam1 (" in err and "is outside the room of" in err
    assert "Traceback" not in err


def _zero_focal(text: str, camera: int) -> str:
    """The ``.xcp`` text with the ``camera``-th FOCAL_LENGTH (1-based) set to 0."""
    import re

    parts = re.split(r'(FOCAL_LENGTH="[^"]*")', text)
    parts[2 * camera - 1] = 'FOCAL_LENGTH="0"'
    return "".join(parts)


TRAPS = [
    (
        "other.xml",
        lambda tmp: cf.write(tmp, "other.xml", "<?xml version='1.0'?><svg><g/></svg>"),
        ("other.xml: is XML with root element <svg>, not a calibration",),
    ),
    ("broken.xcp", lambda tmp: cf.write(tmp, "broken.xcp", cf.vicon_xcp(cf.ring(4))[:-40]), ("broken.xcp: line ", "malformed XML")),
    (
        "bom.mcal",
        lambda tmp: cf.write(tmp, "bom.mcal", cf.optitrack_mcal(cf.ring(4)), "utf-16-le", BE_BOM),
        ("bom.mcal: starts with a UTF-16 big-endian byte-order mark but the text after it is UTF-16 little-endian",),
    ),
    (
        "away.qca.txt",
        lambda tmp: cf.write(tmp, "away.qca.txt", cf.qualisys_qca(cf.ring(8, sideways=True))),
        ("away.qca.txt: the cameras mostly look away from the capture volume",),
    ),
    (
        "zero.xcp",
        lambda tmp: cf.write(tmp, "zero.xcp", _zero_focal(cf.vicon_xcp(cf.ring(4)), 2)),
        ("zero.xcp: camera cam2: <KeyFrame> FOCAL_LENGTH=0 is not above zero",),
    ),
]


@pytest.mark.parametrize("name,make,needles", TRAPS, ids=[t[0] for t in TRAPS])
def test_evaluate_traps_give_one_line_errors(tmp_path, lab_file, capsys, name, make, needles):
    path = make(tmp_path)
    trial = _trial(tmp_path)
    code, out, err = _run(["evaluate", str(path), "--lab", str(lab_file), str(trial), "--out", str(tmp_path / "r")], capsys)
    _one_line_error(code, err, *needles)
    assert code == 2 and not (tmp_path / "r").exists()


def test_a_trial_given_as_the_layout(tmp_path, lab_file, capsys):
    trial = _trial(tmp_path)
    code, out, err = _run(["evaluate", str(trial), "--lab", str(lab_file), str(trial)], capsys)
    _one_line_error(code, err, "walk.c3d: is a C3D file (a trial), not a layout")


def test_traps_through_the_installed_command_have_no_traceback(tmp_path, lab_file):
    path = cf.write(tmp_path, "bom.mcal", cf.optitrack_mcal(cf.ring(4)), "utf-16-le", BE_BOM)
    run = subprocess.run(
        [sys.executable, "-m", "camplace.cli", "evaluate", str(path), "--lab", str(lab_file), str(_trial(tmp_path))],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert run.stderr.strip().splitlines()[-1].startswith(f"camplace: error: {path}: starts with a UTF-16 big-endian")


# ----------------------------------------------------------------------------- agreement with the camera mask


def _agreement_twin(states, valid, mask, order_count):
    """Recall and precision by a loop over samples (own formulas)."""
    out = []
    for k in range(order_count):
        hit = obs = pred = 0
        for f in range(valid.shape[0]):
            for m in range(valid.shape[1]):
                if not valid[f, m]:
                    continue
                o = not (int(mask[f, m]) >> k) & 1
                p = states[k][f, m] != 0
                hit += o and p
                obs += o
                pred += p
        out.append((hit / obs if obs else float("nan"), hit / pred if pred else float("nan"), obs, pred))
    return out


def test_agreement_against_a_mask_made_from_the_prediction(tmp_path, lab_file):
    from camplace.assess.masks import mask_agreement
    from camplace.io.c3d import load_trial
    from camplace.io.calibration import read_layout
    from camplace.io.lab import load_lab
    from camplace.visibility import visibility

    lab = load_lab(lab_file)
    cams = cf.ring(5, radius=2.0, height=1.1)  # low and close: the markers hide one another
    given = read_layout(_calibration(tmp_path, "vicon", cams), lab)
    trial0 = load_trial(_trial(tmp_path, "plain.c3d"), lab)
    lost = (visibility(given.layout, trial0, lab=lab).state & 0b110111) != 0
    assert lost.any() and (~lost).any()
    seen_bits = sum(((~lost[k]).astype(int) << k) for k in range(5))
    # camera 2 also drops out where nothing hides it: its precision stays 1, its recall falls
    extra = np.zeros_like(seen_bits, dtype=bool)
    extra[::3, 2] = True
    seen_bits = np.where(extra, seen_bits & ~(1 << 1), seen_bits)
    trial = load_trial(_trial(tmp_path, "masked.c3d", mask=seen_bits), lab)
    assert trial.camera_mask is not None
    got = mask_agreement(given.layout, [trial0, trial], given.mask_order, lab=lab)
    assert got.trials == ("masked",) and any("plain" in n for n in got.notes)
    twin = _agreement_twin([lost[k] for k in range(5)], trial.valid, trial.camera_mask, 5)
    for c, (recall, precision, obs, pred) in zip(got.cameras, twin):
        assert (c.observed, c.predicted) == (obs, pred)
        assert c.recall == pytest.approx(recall, nan_ok=True) and c.precision == pytest.approx(precision, nan_ok=True)
    assert [c.recall for c in got.cameras if c.camera != "cam2"] == [1.0] * 4
    assert got.cameras[1].precision == 1.0 and got.cameras[1].recall < 1.0
    # cameras matched in the wrong order agree less
    wrong = mask_agreement(given.layout, [trial], ["cam2", "cam1", "cam3", "cam4", "cam5"], lab=lab)
    assert wrong.cameras[0].f1 < got.cameras[1].f1 or wrong.cameras[1].f1 < got.cameras[0].f1


def test_evaluate_reports_the_agreement(tmp_path, lab_file, capsys):
    from camplace.commands import run_evaluate

    cams = cf.ring(5, radius=2.0, height=1.1)
    cal = _calibration(tmp_path, "vicon", cams)
    with pytest.warns(CamplaceWarning, match="from the nearest mapped surface"):  # free-standing, 1.1 m up
        plain = run_evaluate(cal, [_trial(tmp_path, "plain.c3d")], lab=lab_file)
    assert plain.agreement is None
    from camplace.io.c3d import load_trial
    from camplace.visibility import visibility

    lost = (visibility(plain.layout, load_trial(tmp_path / "plain.c3d"), target=TARGET).state & 0b110111) != 0
    bits = sum(((~lost[k]).astype(int) << k) for k in range(5))
    masked = _trial(tmp_path, "masked.c3d", mask=bits)
    code, out, err = _run(["evaluate", str(cal), "--lab", str(lab_file), str(masked), "--out", str(tmp_path / "r")], capsys)
    assert code == 0, err
    assert "predicted against observed drop-out (camera mask of masked; cameras matched by order in the calibration file" in out
    lines = out.splitlines()
    head = next(i for i, l in enumerate(lines) if l.strip().startswith("camera") and "recall" in l)
    rows = [l.split() for l in lines[head + 1 : head + 6]]
    assert [r[:2] for r in rows] == [[f"cam{k}", str(k)] for k in range(1, 6)]
    assert all(r[4:6] == ["1.00", "1.00"] for r in rows)  # the mask is the prediction
    html = (tmp_path / "r" / "report.html").read_text()
    assert "Predicted against observed drop-out (camera mask)" in html
    code, out, err = _run(["evaluate", str(cal), "--lab", str(lab_file), str(masked), "--out", str(tmp_path / "r2"), "--json"], capsys)
    agreement = json.loads(out)["agreement"]
    assert [c["mask_camera"] for c in agreement["cameras"]] == [1, 2, 3, 4, 5]
    assert all(c["recall"] in (1.0, None) and c["precision"] in (1.0, None) for c in agreement["cameras"])
    assert agreement["rule"].startswith("by order in the calibration file")


# ----------------------------------------------------------------------------- compare


def test_compare_a_calibration_with_a_layout_file(tmp_path, lab_file, capsys):
    cal = _calibration(tmp_path, "qualisys", name="current.qca.txt")
    other = tmp_path / "other.yaml"
    other.write_text("layout: other\ncameras:\n  - {name: a, position: [4.5, 0.0, 2.5]}\n  - {name: b, position: [-4.5, 1.0, 2.5]}\n")
    renamed = cf.write(tmp_path, "current.cal", cal.read_text())  # by content, whatever the suffix
    code, out, err = _run(
        ["compare", str(renamed), str(other), "--lab", str(lab_file), str(_trial(tmp_path)), "--out", str(tmp_path / "c"), "--json"], capsys
    )
    assert code == 0, err
    summary = json.loads(out)
    names = [l["name"] for l in summary["layouts"]]
    assert names == ["current", "other"]
    assert [c["name"] for c in summary["layouts"][0]["cameras"]] == [f"cam{i}" for i in range(1, 7)]
    assert any("convention: camera-to-world-z" in n for n in summary["notes"])


def test_compare_refuses_a_calibration_camera_outside_the_room(tmp_path, lab_file, capsys):
    cams = cf.ring(6)
    cams[3] = cf.with_kind(cams[3], position=cams[3].position * [1.6, 1.6, 1.0])
    code, out, err = _run(["compare", str(_calibration(tmp_path, "vicon", cams)), "--lab", str(lab_file), str(_trial(tmp_path))], capsys)
    _one_line_error(code, err, "lab.xcp: camera cam4 at", "is outside the room of")


# ----------------------------------------------------------------------------- solve --keep-from


def test_solve_keep_from_a_calibration(tmp_path, lab_file, capsys):
    from camplace.commands import SolveOptions, run_solve

    cams = cf.ring(4, seed=3, radius=4.6)
    cal = _calibration(tmp_path, "vicon", cams)
    trial = _trial(tmp_path)
    r = run_solve([trial], request=SolveOptions(cameras=6, alternatives=0), lab=lab_file, keep_from=cal)
    kept = [c for c in r.layout.cameras if c.kept]
    assert sorted(c.name for c in kept) == ["cam1", "cam2", "cam3", "cam4"] and len(r.layout) == 6
    for c in kept:
        want = next(k for k in cams if k.name == c.name)
        np.testing.assert_allclose(c.position, want.position, atol=1e-9)
        np.testing.assert_allclose(c.rotation, want.rotation, atol=1e-9)
    new = [c for c in r.layout.cameras if not c.kept]
    assert len(new) == 2 and all(c.name not in {k.name for k in cams} for c in new)
    assert any("--keep-from" in n and "4 of its 4 cameras kept" in n for n in r.notes)
    # some of them: the others are placed anew, and never share a name with the file's
    r = run_solve([trial], request=SolveOptions(cameras=4, keep=("cam1", "cam3"), alternatives=0), lab=lab_file, keep_from=cal)
    assert sorted(c.name for c in r.layout.cameras if c.kept) == ["cam1", "cam3"]
    assert not {"cam2", "cam4"} & {c.name for c in r.layout.cameras}
    code, out, err = _run(
        ["solve", "-k", "5", "--keep-from", str(cal), "--keep", "cam9", "--lab", str(lab_file), str(trial), "--out", str(tmp_path / "s")],
        capsys,
    )
    _one_line_error(code, err, "--keep: ", "lab.xcp has no camera named 'cam9'; expected one of its cameras (cam1, cam2, cam3, cam4)")


def test_solve_keep_from_refuses_kept_cameras_outside_the_room(tmp_path, lab_file, capsys):
    cams = cf.ring(4, radius=4.6)
    cams[1] = cf.with_kind(cams[1], position=cams[1].position * [1.0, 1.7, 1.0])
    cal = _calibration(tmp_path, "vicon", cams)
    trial = _trial(tmp_path)
    code, out, err = _run(
        ["solve", "-k", "6", "--keep-from", str(cal), "--lab", str(lab_file), str(trial), "--out", str(tmp_path / "s")], capsys
    )
    _one_line_error(code, err, "lab.xcp: kept camera cam2 (", "outside the room of")
    assert not (tmp_path / "s").exists()
    # leaving it out of --keep, the others can be kept
    code, out, err = _run(
        [
            "solve",
            "-k",
            "5",
            "--keep-from",
            str(cal),
            "--keep",
            "cam1,cam3,cam4",
            "--lab",
            str(lab_file),
            str(trial),
            "--out",
            str(tmp_path / "s"),
            "--alternatives",
            "0",
        ],
        capsys,
    )
    assert code == 0, err


# ----------------------------------------------------------------------------- layout convert


@pytest.mark.parametrize("vendor", list(cf.WRITERS))
def test_layout_convert_round_trips(tmp_path, lab_file, capsys, vendor):
    from camplace.commands import run_evaluate
    from camplace.io.calibration import read_layout
    from camplace.io.lab import load_lab

    lab = load_lab(lab_file)
    cams = [cf.with_kind(c, focal=(1500.0, 1450.0)) for c in cf.ring(6, radius=4.6)]
    cal = _calibration(tmp_path, vendor, cams)
    out = tmp_path / "current.yaml"
    code, stdout, err = _run(["layout", "convert", str(cal), "--lab", str(lab_file), "-o", str(out)], capsys)
    assert code == 0, err
    assert f"wrote {out}" in stdout and "cam1 " in stdout
    text = out.read_text()
    assert text.startswith("# camplace layout") and f"converted from {cal}" in text
    direct, back = read_layout(cal, lab), read_layout(out, lab)
    assert back.calibration is None and back.mask_order == direct.mask_order  # the file order is kept
    assert len(back.layout) == len(direct.layout) == 6
    for a, b in zip(direct.layout.cameras, back.layout.cameras):
        assert a.name == b.name and a.surface == b.surface and a.kept == b.kept
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_allclose(b.rotation, a.rotation, atol=1e-11)
        assert b.fov_deg == a.fov_deg
        assert (math.isnan(a.residual_mm) and math.isnan(b.residual_mm)) or a.residual_mm == b.residual_mm
    trial = _trial(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CamplaceWarning)  # cameras far from every wall: the same warning for both
        r1, r2 = run_evaluate(cal, [trial], lab=lab), run_evaluate(out, [trial], lab=lab)
    assert [c.score for c in r1.layout.cameras] == [c.score for c in r2.layout.cameras]
    assert r1.layout.info.objective == r2.layout.info.objective
    # converting again replaces the file camplace wrote, atomically, to the same text
    code, _, err = _run(["layout", "convert", str(cal), "--lab", str(lab_file), "-o", str(out)], capsys)
    assert code == 0 and out.read_text() == text
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_layout_convert_refuses_to_overwrite_what_it_did_not_write(tmp_path, lab_file, capsys):
    cal = _calibration(tmp_path, "vicon")
    mine = tmp_path / "mine.yaml"
    mine.write_text("cameras:\n  - {name: a, position: [4.5, 0.0, 2.5]}\n")
    (tmp_path / "afile").write_text("not a folder")
    for target, needle in (
        (mine, "mine.yaml exists and camplace did not write it"),
        (lab_file, "lab.yaml is one of the inputs"),
        (cal, "lab.xcp is one of the inputs"),
        (tmp_path, "is a folder"),
        (tmp_path / "afile" / "x.yaml", "afile is a file, not a folder"),
    ):
        before = target.read_bytes() if target.is_file() else None
        code, _, err = _run(["layout", "convert", str(cal), "--lab", str(lab_file), "-o", str(target)], capsys)
        _one_line_error(code, err, needle)
        if before is not None:
            assert target.read_bytes() == before


@pytest.mark.parametrize(
    "make,needle",
    [
        (lambda tmp: _trial(tmp), "walk.c3d: a C3D file (a trial); expected a calibration file"),
        (lambda tmp: cf.write(tmp, "layout.yaml", "cameras: []\n"), "layout.yaml: not XML; expected a calibration file"),
        (
            lambda tmp: cf.write(tmp, "x.xml", "<calibration><cameras><camera serial='1'/></cameras></calibration>"),
            "x.xml: camera cam1: <camera> has no <transform> element",
        ),
        (lambda tmp: tmp / "missing.xcp", "missing.xcp: no such file"),
    ],
)
def test_layout_convert_errors(tmp_path, lab_file, capsys, make, needle):
    code, _, err = _run(["layout", "convert", str(make(tmp_path)), "--lab", str(lab_file), "-o", str(tmp_path / "o.yaml")], capsys)
    _one_line_error(code, err, needle)
    assert not (tmp_path / "o.yaml").exists()


def test_compare_a_calibration_without_a_lab_grows_the_default_room(tmp_path, capsys):
    cal = _calibration(tmp_path, "vicon", cf.ring(5))
    code, out, err = _run(["compare", str(cal), str(_trial(tmp_path)), "--out", str(tmp_path / "c"), "--json"], capsys)
    assert code == 0, err
    summary = json.loads(out)
    assert any(n.startswith("the default room was grown to hold the layouts' cameras") for n in summary["notes"])
    for got, want in zip(summary["layouts"][0]["cameras"], cf.ring(5)):
        np.testing.assert_allclose(got["position"], want.position, atol=1e-4)
