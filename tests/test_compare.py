"""Comparing layouts and reading observed camera masks: the pipeline, the report, the
bar graphs and the ``compare`` and ``masks`` commands."""

from __future__ import annotations

import json
import re
import warnings

import numpy as np
import pytest
from support.c3dfactory import fourth_word, write_c3d

from camplace.assess.compare import compare
from camplace.assess.masks import observed_contributions
from camplace.cli import main
from camplace.commands.compare import comparison_figures, file_stem
from camplace.errors import C3DError, CamplaceWarning, ConfigError
from camplace.model import Camera, Layout

LAB_TEXT = """\
name: test lab
room: {x: [-2.0, 4.0], y: [-2.0, 3.0], z: [0.0, 2.5]}
volume: {x: [-0.5, 2.0], y: [0.0, 1.0], z: [0.0, 1.5]}
grid: {cell: 0.05}
mounting: {surfaces: [x_min, x_max, y_min, y_max], height: [1.5, 2.4], spacing: 0.25}
cameras:
  - {name: c1, position: [-1.95, 0.5, 2.0], surface: x_min}
  - {name: c2, position: [3.95, 0.5, 2.0], surface: x_max}
  - {name: c3, position: [1.0, -1.95, 2.0], surface: y_min}
"""

# cameras at ankle height, in line with the walkway: each looks along a foot
POOR = """\
layout: poor
cameras:
  - {name: p1, position: [-1.95, 0.4, 0.05], surface: x_min}
  - {name: p2, position: [3.95, 0.6, 0.05], surface: x_max}
"""

GOOD = """\
layout: good
cameras:
  - {name: g1, position: [0.75, -1.95, 2.0], surface: y_min}
  - {name: g2, position: [0.75, 2.95, 2.0], surface: y_max}
  - {name: g3, position: [3.95, -1.0, 2.2], surface: x_max}
"""

LABELS = ["LASI", "RASI", "LKNE", "RKNE", "LHEE", "RHEE", "LTOE", "RTOE"]


def _walk_positions(n_frames=30):
    """A walker along +x [m]: left markers at y = 0.4, right ones at y = 0.6; each toe
    20 cm ahead of its heel at the same height, so a camera at ankle height in line with
    a foot sees its toe and heel one behind the other."""
    t = np.linspace(0.0, 1.0, n_frames)
    x = 1.2 * t
    swing = 0.08 * np.sin(2 * np.pi * t)
    rows = [
        (0.4, 0.95, 0.0),
        (0.6, 0.95, 0.0),
        (0.4, 0.5, 0.0),
        (0.6, 0.5, 0.0),
        (0.4, 0.05, 0.0),
        (0.6, 0.05, 0.0),
        (0.4, 0.05, 0.2),
        (0.6, 0.05, 0.2),
    ]
    pos = np.zeros((n_frames, len(rows), 3))
    for m, (y, z, ahead) in enumerate(rows):
        side = 1 if m % 2 else -1
        pos[:, m, 0] = x + ahead + (side * swing if z < 0.9 else 0.0)
        pos[:, m, 1] = y
        pos[:, m, 2] = z
    return pos


@pytest.fixture
def files(tmp_path):
    lab = tmp_path / "lab.yaml"
    lab.write_text(LAB_TEXT)
    poor = tmp_path / "poor.yaml"
    poor.write_text(POOR)
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    trial = write_c3d(tmp_path / "walk01.c3d", LABELS, _walk_positions() * 1000.0, units="mm")
    return {"lab": lab, "poor": poor, "good": good, "trial": trial, "dir": tmp_path}


def _load(files):
    import camplace

    lab = camplace.load_lab(files["lab"])
    return lab, camplace.load_trial(files["trial"], lab)


# ----------------------------------------------------------------------------- the pipeline


def test_compare_scores_and_predicts_every_layout(files):
    lab, trial = _load(files)
    c = compare([files["poor"], files["good"]], [trial], lab)
    assert [l.name for l in c.layouts] == ["poor", "good"]
    assert c.sources == (str(files["poor"]), str(files["good"]))
    poor, good = c.visibility
    assert poor.cameras == ("p1", "p2") and good.cameras == ("g1", "g2", "g3")
    # the poor cameras look along the rows of markers: one hides behind the other
    assert poor.camera_loss_percent().tolist() == [100.0, 100.0]
    assert good.frames_below().sum() < poor.frames_below().sum()
    head = {r["layout"]: r for r in c.headline()}
    assert head["poor"]["marker_frames_below_2"] == int(poor.frames_below().sum())
    assert head["good"]["cameras"] == 3
    # every camera scored on the map, separations measured
    for layout in c.layouts:
        assert all(np.isfinite(cam.score) for cam in layout.cameras)
        assert "min_separation_found" in layout.info.to_dict()
    # the default marker is the one lost most
    total = sum(v.marker_loss_percent().sum(axis=0) for v in c.visibility)
    assert c.marker == LABELS[int(np.argmax(total))]
    summary = json.loads(json.dumps(c.summary()))
    assert summary["marker"] == c.marker and [l["name"] for l in summary["layouts"]] == ["poor", "good"]
    assert summary["layouts"][0]["cameras"][0]["frames_losing_a_marker_pct"] == pytest.approx(poor.camera_loss_percent()[0], abs=1e-3)


def test_compare_marker_and_names(files):
    lab, trial = _load(files)
    c = compare([files["good"], files["good"]], trial, lab, marker="rhee")
    assert c.marker == "RHEE"
    assert [l.name for l in c.layouts] == ["good (1)", "good (2)"]  # same name, same file
    with pytest.raises(ConfigError, match=re.escape("walk01: no marker 'RHE'; close matches: RHEE")):
        compare([files["good"]], trial, lab, marker="RHE")


def test_compare_layout_objects_and_default_lab(files):
    _, trial = _load(files)
    far = Layout((Camera("a", [9.0, 0.5, 2.0]), Camera("b", [-6.0, 0.5, 2.0])), name="far")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CamplaceWarning)  # cameras far from the default room's walls
        c = compare([far], trial)
    assert c.lab.is_default and c.lab.room.contains(far.positions).all()
    assert any("grown to hold the layouts' cameras" in n for n in c.notes)


def test_compare_refuses_cameras_outside_the_lab(files):
    lab, trial = _load(files)
    out = Layout((Camera("x", [9.0, 0.5, 2.0]),), name="out")
    with pytest.raises(ConfigError, match=r"out: camera x at \[9.0, 0.5, 2.0\] is outside the room"):
        compare([out], trial, lab)


def test_file_stem():
    assert file_stem("results/recommended") == "results_recommended"
    assert file_stem("cam set #2") == "cam_set_2"


# ----------------------------------------------------------------------------- masks


def _masked_file(path, masks, labels=("A", "B", "C")):
    """A trial whose fourth words carry the given camera masks (negative = gap)."""
    masks = np.asarray(masks)
    n_frames, n_markers = masks.shape
    pos = np.zeros((n_frames, n_markers, 3))
    pos[:, :, 0] = np.arange(n_frames)[:, None] * 10.0 + 100.0
    pos[:, :, 1] = np.arange(n_markers)[None, :] * 200.0 + 300.0
    pos[:, :, 2] = 900.0
    words = np.where(masks >= 0, [[fourth_word(int(m), 7) for m in row] for row in np.maximum(masks, 0)], -1)
    return write_c3d(path, list(labels), pos, fourth_words=words)


def test_observed_contributions_from_hand_made_fourth_words(tmp_path):
    masks = [
        [0b0000111, 0b0000011, 0b1000000],
        [0b0000101, 0b0000011, 0b1000000],
        [-1, 0b0000001, 0b1000001],  # A missing in frame 2
        [0b0000111, 0b0000011, 0b1000001],
    ]
    path = _masked_file(tmp_path / "masked.c3d", masks)
    c = observed_contributions(path, "A")
    assert c.cameras == (1, 2, 3, 7)  # every camera the file's mask names
    assert c.valid.tolist() == [True, True, False, True]
    assert c.contributed.astype(int).tolist() == [[1, 1, 0, 1], [1, 0, 0, 1], [1, 1, 0, 1], [0, 0, 0, 0]]
    s = c.summary()
    assert s["frames"] == 3 and s["cameras"][1] == {"camera": 2, "contributed_pct": pytest.approx(66.667), "transitions": 1}
    assert s["frames_below_2"] == 0
    b = observed_contributions(path, "B")
    assert b.n_contributing.tolist() == [2, 2, 1, 2] and b.summary()["frames_below_2"] == 1
    assert b.summary()["count_changes"] == 2
    # without a marker: the one whose camera count changes most (A: 3 -> 2, gap, 3: once;
    # B: 2, 2, 1, 2: twice; C: 1, 1, 2, 2: once)
    assert observed_contributions(path).marker == "B"


@pytest.mark.parametrize(
    "value, message",
    [
        (0, "no usable camera mask: the camera-mask byte is 0 in every sample"),
        (
            0x7F,
            "no usable camera mask: every valid sample has the same mask 0x7F (all seven cameras), a placeholder such as modern QTM files write",
        ),
    ],
)
def test_no_usable_mask_says_why(tmp_path, value, message):
    path = _masked_file(tmp_path / "flat.c3d", np.full((4, 3), value))
    with pytest.raises(C3DError, match=re.escape(f"flat.c3d: {message}")):
        observed_contributions(path, "A")


def test_masks_command(tmp_path, capsys):
    path = _masked_file(tmp_path / "masked.c3d", [[3, 3, 1], [1, 3, 1], [3, 2, 1]])
    png = tmp_path / "m.png"
    assert main(["masks", str(path), "--marker", "A", "--out", str(png)]) == 0
    out = capsys.readouterr().out
    assert png.stat().st_size > 1000
    assert "masked: A, 3 frames in the data, cameras 1, 2 in the mask" in out
    assert "camera 2: contributed in 66.7% of the frames, 2 drop-in/out transitions" in out
    assert "1 frames below 2; the count changes 2 times" in out
    assert main(["masks", str(path), "--marker", "A", "--out", str(png), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["marker"] == "A" and data["output"] == str(png)


def test_masks_command_errors(tmp_path, capsys):
    path = _masked_file(tmp_path / "masked.c3d", [[3, 3, 1], [1, 3, 1]], labels=("RHEE", "RTOE", "LHEE"))
    assert main(["masks", str(path), "--marker", "RHE", "--out", str(tmp_path / "m.png")]) == 2
    assert capsys.readouterr().err.strip() == "camplace: error: masked.c3d: no marker 'RHE'; close matches: RHEE, RTOE, LHEE"
    flat = _masked_file(tmp_path / "qtm.c3d", np.full((3, 3), 0x7F))
    assert main(["masks", str(flat), "--marker", "A", "--out", str(tmp_path / "q.png")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("camplace: error: qtm.c3d: no usable camera mask: every valid sample has the same mask 0x7F")
    assert "\n" not in err and not (tmp_path / "q.png").exists()


def test_masks_on_real_files(real_data):
    raw = observed_contributions(real_data / "c3dio/tests/c3d_org_samples/sample_03/gait-raw.c3d", "LTOE")
    assert raw.cameras == (1, 2, 3, 4, 5, 6)
    assert raw.valid.sum() == 141 and 3 < raw.n_contributing[raw.valid].mean() < 4
    # the four encodings ezc3d reads of one trial give the same bars
    eb = [
        observed_contributions(real_data / f"c3dio/tests/c3d_org_samples/sample_01/Eb015{k}.c3d", "RTH1") for k in ("pi", "pr", "vi", "vr")
    ]
    for other in eb[1:]:
        assert other.cameras == eb[0].cameras == (1, 2, 3, 4, 5, 6)
        assert np.array_equal(other.contributed, eb[0].contributed) and np.array_equal(other.valid, eb[0].valid)
    assert 0 < eb[0].contributed.mean() < 1
    qtm = real_data / "cgm2-web-report-uploader/TestFiles/ClinicalGaitExample/Gait - CGM2 1.c3d"
    with pytest.raises(C3DError, match=re.escape("Gait - CGM2 1.c3d: no usable camera mask: every valid sample has the same mask 0x7F")):
        observed_contributions(qtm, "RHEE")


def test_observed_bars_drawing(tmp_path):
    from camplace.render.plots import plot_observed_bars

    path = _masked_file(tmp_path / "masked.c3d", [[3, 3, 1], [1, 3, 1], [-1, 2, 1]])
    fig = plot_observed_bars(observed_contributions(path, "A"), path=tmp_path / "bars.png")
    image = fig.axes[1].images[0].get_array()
    # rows = cameras 1, 2; codes: 1 = contributed (gray), 2 = did not (black), 0 = not in data
    assert np.asarray(image).tolist() == [[1, 1, 0], [1, 2, 0]]
    assert (tmp_path / "bars.png").exists()


# ----------------------------------------------------------------------------- the command


def test_compare_command_writes_the_report(files, capsys):
    out = files["dir"] / "cmp"
    args = ["compare", str(files["poor"]), str(files["good"]), "--lab", str(files["lab"]), str(files["trial"]), "--out", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "2 layouts, 1 trial(s), 30 frames, 8 markers" in text
    assert re.search(r"^poor\s+2\s", text, re.M) and re.search(r"^good\s+3\s", text, re.M)
    assert "(the marker lost most)" in text
    names = {p.name for p in out.iterdir()}
    assert {"report.html", "comparison.json", "bars.png", "plan.png", "map-poor.png", "map-good.png", "seeing-poor.png"} <= names
    html = (out / "report.html").read_text()
    for words in ("Side by side", "Layout poor", "Layout good", "which camera sees it, frame by frame", "drop-in/out transitions"):
        assert words in html
    assert html.count("data:image/png;base64,") == 6  # self-contained
    data = json.loads((out / "comparison.json").read_text())
    assert [r["layout"] for r in data["table"]] == ["poor", "good"]


def test_compare_command_json_and_options(files, capsys):
    out = files["dir"] / "cmp"
    args = [
        "compare",
        str(files["poor"]),
        str(files["good"]),
        str(files["trial"]),
        "--lab",
        str(files["lab"]),
        "--out",
        str(out),
        "--json",
        "--marker",
        "LHEE",
        "--merge-margin-deg",
        "0.2",
        "--fov",
        "80",
        "--lost",
        "far",
    ]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["marker"] == "LHEE" and data["merge_margin_deg"] == pytest.approx(0.2) and data["fov_deg"] == 80
    assert data["lost_rule"] == "far"
    assert data["outputs"]["report"] == str(out / "report.html")
    good = data["layouts"][1]
    assert [c["name"] for c in good["cameras"]] == ["g1", "g2", "g3"]
    assert {"frames_losing_a_marker_pct", "score", "percentile", "neighbours", "transitions"} <= set(good["cameras"][0])
    assert {"lost_pct", "cameras_seeing", "frames_below_2", "transitions", "longest_gap", "longest_unreconstructed"} <= set(
        good["markers"][0]
    )


def test_compare_command_lab_file_as_layout(files, capsys):
    out = files["dir"] / "cmp"
    assert (
        main(["-q", "compare", str(files["lab"]), str(files["good"]), str(files["trial"]), "--lab", str(files["lab"]), "--out", str(out)])
        == 0
    )
    assert re.search(r"^lab\s+3\s", capsys.readouterr().out, re.M)


@pytest.mark.parametrize(
    "argv, code, message",
    [
        (
            ["{trial}"],
            2,
            "compare: no layout given; expected layout files (from 'camplace solve', or lab files with cameras) before the trials",
        ),
        (["{good}"], 2, "compare: no trials given; expected C3D files after the layouts"),
        (
            ["{good}", "notes.txt", "{trial}"],
            2,
            "notes.txt: neither a layout (.yaml) nor a trial (.c3d); expected layout files, then C3D files",
        ),
        (["{good}", "{trial}", "--lab", "{lab}", "--marker", "RHE"], 2, "walk01: no marker 'RHE'; close matches: RHEE, RTOE, RKNE, LHEE"),
        (
            ["{good}", "{trial}", "--merge-margin-px", "3"],
            2,
            "merge margin in pixels: needs the camera's resolution and field of view (--resolution PX and --fov DEG)",
        ),
        (
            ["{good}", "{trial}", "--map", "m.npz"],
            2,
            "--map: give the lab it was made with (--lab LAB.yaml); a map holds no mounting rules",
        ),
    ],
)
def test_compare_command_errors(files, capsys, argv, code, message):
    argv = [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]
    assert main(["compare", *argv, "--out", str(files["dir"] / "cmp")]) == code
    assert capsys.readouterr().err.strip().splitlines()[-1] == f"camplace: error: {message}"


def test_compare_command_outside_the_room(files, capsys):
    bad = files["dir"] / "bad.yaml"
    bad.write_text("cameras:\n  - {name: z, position: [9, 0, 1]}\n")
    assert main(["compare", str(bad), str(files["trial"]), "--lab", str(files["lab"]), "--out", str(files["dir"] / "c")]) == 2
    assert "bad.yaml: cameras[0].position: [9, 0, 1] is outside the room" in capsys.readouterr().err


def test_help_lists_the_new_commands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "compare" in out and "masks" in out


# ----------------------------------------------------------------------------- real trial


def test_compare_report_from_a_real_trial(real_data, tmp_path, capsys):
    root = real_data.parents[2] / "main"
    trial = real_data / "cgm2-web-report-uploader/TestFiles/ClinicalGaitExample/Gait - CGM2 1.c3d"
    lab = tmp_path / "lab.yaml"
    text = (root / "configs/gait-lab.yaml").read_text().replace("cell: 0.01 ", "cell: 0.05 ")
    lab.write_text(text)
    poor = tmp_path / "poor.yaml"
    poor.write_text(
        "layout: poor\ncameras:\n"
        "  - {name: p1, position: [-3.9, 0.3, 0.6], surface: x_min}\n"
        "  - {name: p2, position: [5.9, 0.3, 0.6], surface: x_max}\n"
        "  - {name: p3, position: [-3.9, 0.6, 0.9], surface: x_min}\n"
    )
    out = tmp_path / "cmp"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CamplaceWarning)
        code = main(["-q", "compare", str(poor), str(lab), "--lab", str(lab), str(trial), "--frames", "::4", "--out", str(out), "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["frames"] == 86 and len(data["layouts"]) == 2
    poor_row, lab_row = data["table"]
    assert poor_row["layout"] == "poor" and lab_row["layout"] == "lab" and lab_row["cameras"] == 8
    # three cameras in line with the walkway lose far more than the lab's eight around it
    assert poor_row["marker_frames_below_2"] > lab_row["marker_frames_below_2"]
    assert poor_row["transitions"] > 0 and lab_row["transitions"] > 0
    html = (out / "report.html").read_text()
    assert "Layout poor" in html and "Layout lab" in html and html.count("data:image/png;base64,") == 6
    assert len(data["layouts"][1]["markers"]) == 49


# ----------------------------------------------------------------------------- body and obstacles


def _leg_segments(trial, radius=0.06):
    """Hand-built shanks (knee to heel) for the walker: one capsule per leg."""
    from camplace.model import Segments

    k = {label: i for i, label in enumerate(trial.labels)}
    pos = trial.positions
    start = pos[:, [k["LKNE"], k["RKNE"]]]
    end = pos[:, [k["LHEE"], k["RHEE"]]]
    defines = np.zeros((2, trial.n_markers), dtype=bool)
    defines[0, [k["LKNE"], k["LHEE"]]] = True
    defines[1, [k["RKNE"], k["RHEE"]]] = True
    return Segments(("left shank", "right shank"), start, end, [radius, radius], defines, template="hand")


def test_compare_splits_the_loss_by_cause(files):
    from dataclasses import replace

    from camplace.model import Obstacle

    lab, trial = _load(files)
    # a wall between the walkway and camera g1 (y_min side), up to 1.6 m
    wall = Obstacle("wall", "box", [-1.0, -1.0, 0.0], [3.0, -0.9, 1.6])
    lab = replace(lab, obstacles=(wall,))
    c = compare([files["poor"], files["good"]], [trial], lab, segments=[_leg_segments(trial)])
    poor, good = c.visibility
    assert good.body_segments == ("left shank", "right shank") and good.obstacles == ("wall",)
    r = good.reasons()
    assert r["body"].sum() > 0 and r["obstacle"].sum() > 0
    # g1 stands behind the wall: it loses every marker below it; g2 and g3 none to the wall
    g1 = good.cameras.index("g1")
    assert r["obstacle"][g1] > 0 and r["obstacle"].sum() == r["obstacle"][g1]
    head = {row["layout"]: row for row in c.headline()}
    for name, vis in (("poor", poor), ("good", good)):
        row = head[name]
        assert row["lost_samples"] == {k: int(v.sum()) for k, v in vis.reasons().items()}
        assert row["marker_frames_below_3"] == int(vis.frames_below(3).sum()) >= row["marker_frames_below_2"]
        assert row["marker_frames_below_2_by_cause"] == {k: int(v.sum()) for k, v in vis.below_by_cause().items()}
        n = vis.valid.sum() * vis.n_cameras
        assert row["lost_samples_pct"]["body"] == pytest.approx(100.0 * vis.reasons()["body"].sum() / n, abs=1e-3)
    # with the body, some marker-frames fall below 2 cameras for the good layout too
    assert head["good"]["marker_frames_below_2"] > 0
    summary = json.loads(json.dumps(c.summary()))
    assert summary["causes"] == ["merged", "hidden", "body", "obstacle", "outside", "facing"]
    assert summary["body"] == [{"template": "hand", "segments": ["left shank", "right shank"], "not_formed": []}]
    assert summary["obstacles"] == ["wall"]
    cam = summary["layouts"][1]["cameras"][g1]
    assert cam["lost_samples"]["obstacle"] == int(r["obstacle"][g1]) and "lost_samples_pct" in cam
    # without segments and obstacles, nothing is lost to them
    plain = compare([files["good"]], [trial], _load(files)[0], segments=[None])
    assert plain.visibility[0].reasons()["body"].sum() == 0 and plain.summary()["body"] == [None]


def test_compare_report_and_figures_show_the_causes(files):
    from dataclasses import replace

    from camplace.model import Obstacle
    from camplace.render.report import compare_report

    lab, trial = _load(files)
    lab = replace(lab, obstacles=(Obstacle("wall", "box", [-1.0, -1.0, 0.0], [3.0, -0.9, 1.6]),))
    c = compare([files["poor"], files["good"]], [trial], lab, segments=[_leg_segments(trial)])
    figs = comparison_figures(c)
    assert set(figs) == {"map:poor", "map:good", "seeing:poor", "seeing:good", "bars", "plan"}
    html = compare_report(c, figures=figs, inputs={})
    for words in (
        "marker-frames seen by &lt; 2 cameras",
        "marker-frames &lt; 3",
        "samples lost: merged",
        "hidden by a marker",
        "walk01: 2 segments (template hand)",
        "obstacles: wall",
    ):
        assert words in html, words
    good = {r["layout"]: r for r in c.headline()}["good"]
    assert f"good <b>{good['marker_frames_below_2']}</b>" in html  # the headline sentence


def test_compare_bars_colour_the_causes(files):
    from matplotlib.colors import to_rgba

    from camplace.render.plots import CAUSE_COLOURS, plot_visibility_bars

    lab, trial = _load(files)
    c = compare([files["good"]], [trial], lab, segments=[_leg_segments(trial)])
    vis = c.visibility[0]
    body = (vis.first_cause() == 3).sum(axis=(0, 1))  # 3: the body, third of the causes
    assert body.max() > 0
    fig = plot_visibility_bars([vis], vis.labels[int(np.argmax(body))])
    image = fig.axes[1].images[0]
    colours = [tuple(x) for x in image.cmap(image.norm(np.unique(image.get_array())))]
    assert to_rgba(CAUSE_COLOURS["body"]) in colours


def test_compare_makes_segments_from_the_lab_body(files, monkeypatch):
    from camplace.assess import compare as comparison

    lab, trial = _load(files)
    seen = []

    def segments_for(t, body):
        seen.append((t.name, body))
        return _leg_segments(t)

    monkeypatch.setattr(comparison, "segments_for", segments_for)
    c = compare([files["good"]], [trial], lab)
    assert seen == [("walk01", lab.body)] and c.visibility[0].body_segments == ("left shank", "right shank")
    assert comparison.body_segments(trial, lab.body).names == ("left shank", "right shank")


def test_compare_takes_the_body_from_the_lab(files):
    from pathlib import Path

    import camplace
    from camplace.assess import compare as comparison
    from camplace.body import segments_for
    from camplace.model import Body

    lab, trial = _load(files)
    assert comparison.body_segments(trial, Body("none")).n_segments == 0
    walk = camplace.load_trial(Path(__file__).parents[1] / "examples" / "trials" / "walk01.c3d")
    auto = comparison.body_segments(walk, lab.body)
    assert auto == segments_for(walk, lab.body) and auto.n_segments > 0


def test_compare_segments_must_be_one_per_trial(files):
    lab, trial = _load(files)
    with pytest.raises(ConfigError, match=r"compare: 2 segment sets given for 1 trials; expected one per trial"):
        compare([files["good"]], [trial], lab, segments=[None, None])


def test_compare_command_prints_the_causes(files, capsys):
    out = files["dir"] / "cmp"
    assert (
        main(["compare", str(files["poor"]), str(files["good"]), "--lab", str(files["lab"]), str(files["trial"]), "--out", str(out)]) == 0
    )
    text = capsys.readouterr().out
    assert "seen by <3" in text and "merged hidden body obstacle outside" in text
    data = json.loads((out / "comparison.json").read_text())
    assert {"marker_frames_below_3", "lost_samples", "lost_samples_pct", "marker_frames_below_2_by_cause"} <= set(data["table"][0])
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [
            "report.html",
            "comparison.json",
            "bars.png",
            "plan.png",
            "map-poor.png",
            "map-good.png",
            "seeing-poor.png",
            "seeing-good.png",
            "manifest.json",
        ]
    )
