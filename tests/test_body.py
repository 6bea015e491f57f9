"""Body segments: built-in templates, segments_for, and what camplace info lists."""

import warnings

import numpy as np
import pytest
from support.c3dfactory import write_c3d
from support.realdata import real_c3d_files

import camplace
from camplace.body import choose_template, describe, segments_for, template_names
from camplace.body.templates import TEMPLATES, Estimate, Mean
from camplace.cli import main
from camplace.errors import ConfigError
from camplace.model import Body, SegmentSpec, Trial


@pytest.fixture(scope="module")
def script():
    """examples/make_trials.py (on pytest's pythonpath), for its poses (true joint centres)
    and marker set."""
    import make_trials

    return make_trials


@pytest.fixture(scope="module")
def walk(script):
    """(trial of the example walk01's markers, its pose)."""
    t = script.TRIALS[0]
    pose = script.walk(t.movement, 120)
    xyz = script.markers(pose)
    trial = Trial("walk01", tuple(script.MARKER_LABELS), xyz, 100.0, np.arange(120), 0.007)
    return trial, pose


def _col(trial, label):
    return trial.positions[:, trial.labels.index(label)]


def _seg(segs, name):
    i = segs.names.index(name)
    return segs.start[:, i], segs.end[:, i]


# ---------------------------------------------------------------- generated trials


def test_the_example_marker_set_is_plug_in_gait(walk):
    trial, _ = walk
    name, formed, not_formed = choose_template(trial.labels)
    assert name == "plug-in-gait"
    assert not not_formed
    for part in ("trunk", "pelvis", "head", "right thigh", "left shank", "right foot", "left upper arm", "right forearm"):
        assert part in formed


def test_mean_ends_equal_the_means_by_hand(walk):
    trial, _ = walk
    segs = segments_for(trial, Body())
    assert segs.template == "plug-in-gait"
    start, end = _seg(segs, "trunk")
    by_hand = (_col(trial, "RASI") + _col(trial, "LASI") + _col(trial, "RPSI") + _col(trial, "LPSI")) / 4
    np.testing.assert_allclose(start, by_hand, atol=1e-12)
    np.testing.assert_allclose(end, (_col(trial, "C7") + _col(trial, "CLAV")) / 2, atol=1e-12)
    start, end = _seg(segs, "right forearm")
    np.testing.assert_allclose(start, _col(trial, "RELB"), atol=1e-12)
    np.testing.assert_allclose(end, (_col(trial, "RWRA") + _col(trial, "RWRB")) / 2, atol=1e-12)
    assert segs.radius[segs.names.index("trunk")] == 0.15
    assert segs.radius[segs.names.index("right thigh")] == 0.08


def test_estimated_joint_centres_land_near_the_true_ones(walk):
    # the generator knows where its hip, knee and ankle centres are
    trial, pose = walk
    segs = segments_for(trial)
    for side, s in (("right", "R"), ("left", "L")):
        hip, knee = _seg(segs, f"{side} thigh")
        _, ankle = _seg(segs, f"{side} shank")
        assert np.linalg.norm(hip - pose.origin[f"{s}.thigh"], axis=1).max() < 0.03
        assert np.linalg.norm(knee - pose.origin[f"{s}.shank"], axis=1).max() < 0.02
        assert np.linalg.norm(ankle - pose.origin[f"{s}.foot"], axis=1).max() < 0.02


def test_harrington_hip_by_hand():
    # a pelvis squared to the lab: x anterior, y left, z up; ASIS 0.24 apart, sacrum 0.16 behind
    rasi, lasi, sacr = np.array([0.0, -0.12, 1.0]), np.array([0.0, 0.12, 1.0]), np.array([-0.16, 0.0, 1.0])
    labels = ("RASI", "LASI", "SACR", "RKNE", "LKNE", "RANK", "LANK", "RTOE", "LTOE")
    pos = np.array(
        [[rasi, lasi, sacr, [0, -0.15, 0.5], [0, 0.15, 0.5], [0, -0.14, 0.08], [0, 0.14, 0.08], [0.15, -0.1, 0.02], [0.15, 0.1, 0.02]]]
    )
    segs = segments_for(Trial("t", labels, pos, 100.0, [0], 0.007))
    assert segs.template == "plug-in-gait-lower"
    r_hip, l_hip = _seg(segs, "pelvis")
    pw, pd = 0.24, 0.16
    expected = [-0.24 * pd - 0.0099, -(0.33 * pw + 0.0073), 1.0 - 0.30 * pw - 0.0109]
    np.testing.assert_allclose(r_hip[0], expected, atol=1e-12)
    np.testing.assert_allclose(l_hip[0], [expected[0], -expected[1], expected[2]], atol=1e-12)
    # the knee: the lateral marker moved medially along the pelvis' right-left axis
    _, r_knee = _seg(segs, "right thigh")
    np.testing.assert_allclose(r_knee[0], [0, -0.15 + 0.057, 0.5], atol=1e-12)
    _, l_ankle = _seg(segs, "left shank")
    np.testing.assert_allclose(l_ankle[0], [0, 0.14 - 0.042, 0.08], atol=1e-12)
    _, top = _seg(segs, "trunk")
    np.testing.assert_allclose(top[0], (rasi + lasi + sacr) / 3 + [0, 0, 0.5], atol=1e-12)


def test_a_missing_marker_makes_the_segment_absent_in_that_frame(walk):
    trial, _ = walk
    pos = np.array(trial.positions)
    pos[10, trial.labels.index("RELB")] = np.nan
    pos[20, trial.labels.index("LASI")] = np.nan
    t = Trial("gappy", trial.labels, pos, 100.0, np.arange(trial.n_frames), 0.007)
    segs = segments_for(t)
    present = segs.present
    i = segs.names.index
    assert not present[10, i("right upper arm")] and not present[10, i("right forearm")]
    assert present[10, i("left upper arm")] and present[11, i("right upper arm")]
    # LASI places the hips, so the pelvis, the thighs and (through the medio-lateral
    # axis) the knees and ankles are gone in frame 20; the arms and head stay
    for name in ("pelvis", "trunk", "left thigh", "right shank", "left foot"):
        assert not present[20, i(name)], name
        assert np.isnan(segs.start[20, i(name)]).all() and np.isnan(segs.end[20, i(name)]).all()
    for name in ("head", "left forearm"):
        assert present[20, i(name)]
    assert present.sum() == present.size - 2 - 8  # frame 10: two arm segments; frame 20: pelvis, trunk, six leg segments


def test_defines_marks_the_markers_that_place_each_end(walk):
    trial, _ = walk
    segs = segments_for(trial)
    labels = np.array(trial.labels)
    assert set(labels[segs.defines[segs.names.index("right forearm")]]) == {"RELB", "RWRA", "RWRB"}
    assert set(labels[segs.defines[segs.names.index("right shank")]]) == {"RKNE", "RANK", "RASI", "LASI"}
    assert set(labels[segs.defines[segs.names.index("pelvis")]]) == {"RASI", "LASI", "RPSI", "LPSI"}
    assert not segs.defines[:, trial.labels.index("RTHI")].any()  # wands place nothing


def test_lab_segments_replace_and_add(walk):
    trial, _ = walk
    body = Body(
        segments=(
            SegmentSpec("left shank", ("LKNE",), ("LANK",), 0.06),
            SegmentSpec("stick", ("RFIN", "LFIN"), ("C7",), 0.02),
        )
    )
    base = segments_for(trial)
    segs = segments_for(trial, body)
    assert segs.names == base.names + ("stick",)
    start, end = _seg(segs, "left shank")
    np.testing.assert_allclose(start, _col(trial, "LKNE"))
    np.testing.assert_allclose(end, _col(trial, "LANK"))
    assert segs.radius[segs.names.index("left shank")] == 0.06
    start, _ = _seg(segs, "stick")
    np.testing.assert_allclose(start, (_col(trial, "RFIN") + _col(trial, "LFIN")) / 2)
    np.testing.assert_array_equal(segs.defines[segs.names.index("left shank")], np.isin(trial.labels, ["LKNE", "LANK"]))
    # only the lab's segments
    only = segments_for(trial, Body(template="none", segments=body.segments))
    assert only.names == ("left shank", "stick") and only.template == ""


def test_template_none_and_by_name(walk):
    trial, _ = walk
    none = segments_for(trial, Body(template="none"))
    assert none == camplace.model.Segments.empty(trial.n_frames, trial.n_markers)
    lower = segments_for(trial, Body(template="plug-in-gait-lower"))
    assert lower.template == "plug-in-gait-lower" and "head" not in lower.names and lower.n_segments == 8


def test_not_formed_names_the_missing_markers(walk):
    trial, _ = walk
    keep = [j for j, l in enumerate(trial.labels) if l not in ("RELB", "LFHD")]
    t = Trial("t", [trial.labels[j] for j in keep], trial.positions[:, keep], 100.0, np.arange(trial.n_frames), 0.007)
    segs = segments_for(t, Body(template="plug-in-gait"))
    nf = dict(segs.not_formed)
    assert set(nf) == {"right upper arm", "right forearm", "head"}
    assert nf["head"] == "missing LFHD" and "RELB" in nf["right forearm"]
    # a lab segment of that name is no longer "not formed"
    segs = segments_for(t, Body(template="plug-in-gait", segments=(SegmentSpec("head", ("C7",), ("RFHD",), 0.1),)))
    assert "head" not in dict(segs.not_formed) and "head" in segs.names


def test_summary_line(walk):
    from camplace.body import summary

    trial, _ = walk
    keep = [j for j, l in enumerate(trial.labels) if l != "RHEE" and l != "LTOE"]
    t = Trial("t", [trial.labels[j] for j in keep], trial.positions[:, keep], 100.0, np.arange(trial.n_frames), 0.007)
    assert summary(segments_for(t), "t") == "t: body template plug-in-gait, 12 segments; not formed: left foot (missing LTOE)"
    assert summary(segments_for(t, Body(template="none"))) == "body: no segments"
    only = segments_for(t, Body(template="none", segments=(SegmentSpec("a", ("C7",), ("T10",), 0.1),)))
    assert summary(only) == "body the lab's segments only, 1 segments"


def test_errors_are_one_line_config_errors(walk):
    trial, _ = walk
    with pytest.raises(
        ConfigError, match=r"^body.template: 'pig' is not a built-in template; expected auto, none or one of: plug-in-gait, "
    ):
        segments_for(trial, Body(template="pig"))
    with pytest.raises(ConfigError) as exc:
        segments_for(trial, Body(segments=(SegmentSpec("ok", ("C7",), ("T10",), 0.1), SegmentSpec("bad", ("C7",), ("XYZ",), 0.1))))
    msg = str(exc.value)
    assert "\n" not in msg and "body.segments[1]" in msg and "'XYZ'" in msg and "walk01" in msg


def test_prefixed_labels_match_like_the_reader(walk):
    trial, _ = walk
    prefixed = Trial("p", tuple(f"A22:{l}" for l in trial.labels), trial.positions, 100.0, np.arange(trial.n_frames), 0.007)
    a, b = segments_for(trial), segments_for(prefixed, Body(segments=(SegmentSpec("stick", ("RFIN",), ("C7",), 0.02),)))
    assert b.template == a.template and b.names[:-1] == a.names
    np.testing.assert_array_equal(a.start, b.start[:, :-1])
    np.testing.assert_array_equal(a.defines, b.defines[:-1])


def test_ties_go_to_the_more_specific_template():
    # RASI LASI SACR + legs: plug-in-gait-lower and helen-hayes both form 8 segments
    # from the same markers; the first in order wins; adding RSHO/LSHO (helen-hayes'
    # trunk top) makes helen-hayes form its trunk from markers and use more of them
    legs = ["RASI", "LASI", "SACR", "RKNE", "LKNE", "RANK", "LANK", "RTOE", "LTOE"]
    assert choose_template(legs)[0] == "plug-in-gait-lower"
    name, formed, _ = choose_template(legs + ["RSHO", "LSHO"])
    assert name == "helen-hayes" and "trunk" in formed
    assert choose_template(["FOO", "BAR"]) == ("", (), ())
    assert segments_for(Trial("x", ("FOO",), np.zeros((2, 1, 3)), 1.0, [0, 1], 0.007)).n_segments == 0


def test_template_data_is_well_formed():
    assert template_names() == tuple(TEMPLATES)
    assert len(set(template_names())) == len(template_names()) >= 10
    for t in TEMPLATES.values():
        names = [s.name for s in t.segments]
        assert len(set(names)) == len(names), t.name
        for s in t.segments:
            assert 0.02 <= s.radius <= 0.2
            for end in (s.start, s.end):
                assert isinstance(end, (Mean, Estimate))
    with pytest.raises(ValueError):
        Mean()
    with pytest.raises(ValueError):
        Estimate("elbow", ())


def test_docstring_examples():
    import doctest

    import camplace.body.segments as module

    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 4 and result.failed == 0


def test_public_names():
    assert camplace.segments_for is segments_for and camplace.template_names is template_names


# ---------------------------------------------------------------------- camplace info


def test_info_lists_the_segments(tmp_path, capsys, script):
    t = script.TRIALS[0]
    xyz = script.markers(script.walk(t.movement, 30)) * 1000.0
    labels = list(script.MARKER_LABELS)
    drop = labels.index("LFHD")
    path = write_c3d(tmp_path / "walk.c3d", labels[:drop] + labels[drop + 1 :], np.delete(xyz, drop, axis=1))
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "body        template plug-in-gait (auto), 12 segments, 1 not formed" in out
    assert "not formed, head: missing LFHD" in out
    line = next(l for l in out.splitlines() if l.strip().startswith("right shank"))
    assert "RKNE 57 mm medial" in line and "RANK 42 mm medial" in line and "0.050" in line and "100.0%" in line
    lab = tmp_path / "lab.yaml"
    lab.write_text("room: {x: [-1, 6], y: [-2, 3], z: [0, 3]}\n")
    assert main(["info", str(path), "--lab", str(lab)]) == 0


def test_info_body_with_a_lab(tmp_path, walk):
    from camplace.io.c3d.info import _body_info
    from camplace.model import Lab

    trial, _ = walk
    lab = Lab(room=camplace.Box([-1, -2, 0], [6, 3, 3]), body=Body(template="none"))
    info = _body_info(trial, lab)
    assert info.template == "" and info.segments == ()
    lab = Lab(room=camplace.Box([-1, -2, 0], [6, 3, 3]), body=Body(segments=(SegmentSpec("x", ("NOPE",), ("C7",), 0.1),)))
    info = _body_info(trial, lab)
    assert "body.segments[0] (x): marker 'NOPE'" in info.error and info.segments == ()
    assert describe(trial)[0] == "plug-in-gait"


# ---------------------------------------------------------------------- real files

MASKED = ("gait-raw.c3d", "Eb015pi.c3d", "TYPE-3.c3d", "Walking_Hybrid_1_1.c3d")

#: template auto picks and the segments it forms, per real file (docs/body.md's table)
EXPECTED = {
    "CB_Dynamic0003.c3d": ("qtm-acromion", 8),
    "CB_Static0001.c3d": ("qtm-acromion", 8),
    "MH0222_BP06.c3d": ("plug-in-gait-lower", 8),
    "MH_Dynamic_BF08.c3d": ("plug-in-gait-lower", 8),
    "QCMAS.dynamic.c3d": ("plug-in-gait", 8),
    "bfnd w1.c3d": ("plug-in-gait", 8),
    "S4-AMGait03.c3d": ("plug-in-gait-lower", 8),
    "codamotion_gaitwands_19970212.c3d": ("codamotion", 8),
    "Gait with EMG.c3d": ("motion-monitor", 8),
    "Walk1.c3d": ("helen-hayes", 13),
    "pyCGM2 lower limb CGM24 Walking01.c3d": ("plug-in-gait-lower", 8),
    "Eb015pi.c3d": ("amass-clusters-lower", 8),
    "Eb015pr.c3d": ("amass-clusters-lower", 8),
    "Eb015si.c3d": ("amass-clusters-lower", 8),
    "Eb015sr.c3d": ("amass-clusters-lower", 8),
    "Eb015vi.c3d": ("amass-clusters-lower", 8),
    "Eb015vr.c3d": ("amass-clusters-lower", 8),
    "dec_int.c3d": ("amass-clusters-full", 12),
    "pc_real.c3d": ("amass-clusters-full", 12),
    "gait-pig.c3d": ("plug-in-gait-lower", 8),
    "gait-raw.c3d": ("plug-in-gait-lower", 8),
    "newwalk.c3d": ("helen-hayes", 12),
    "PlugInC3D.c3d": ("plug-in-gait-lower", 8),
    "VER4C3D.c3d": ("plug-in-gait-lower", 8),
    "TYPE-2.C3D": ("c3d-type2", 8),
    "TYPE-3.c3d": ("c3d-type3", 8),
    "sample14.c3d": ("plug-in-gait-lower", 8),
    "sample21.c3d": ("plug-in-gait-lower", 5),
    "Capture0002.c3d": ("qualisys-anatomical", 8),
    "Capture0003.c3d": ("qualisys-anatomical", 8),
    "Walking_Hybrid_1_1.c3d": ("qualisys-hybrid", 8),
    "Walking_Hybrid_1_2.c3d": ("qualisys-hybrid", 8),
    "Walking_Hybrid_2.c3d": ("qualisys-hybrid", 8),
    "kyowadengyo.c3d": ("trochanter", 8),
    "marche281.c3d": ("biogesta", 13),
    "Gait - CGM2 1.c3d": ("plug-in-gait", 13),
    "Gait - CGM2 2.c3d": ("plug-in-gait", 13),
    "Static - CGM2 1.c3d": ("plug-in-gait", 13),
}


def _load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return camplace.load_trial(path)


@pytest.mark.parametrize("path", real_c3d_files(), ids=lambda p: p.name)
def test_real_files_template_and_sanity(path):
    if path.name not in EXPECTED:
        pytest.skip(f"{path.name}: not in the table")
    trial = _load(path)
    segs = segments_for(trial)
    assert (segs.template, segs.n_segments) == EXPECTED[path.name]
    if not segs.n_segments:
        return
    present = segs.present
    assert present.any(axis=0).all()  # every segment formed exists in some frame
    length = np.linalg.norm(segs.end - segs.start, axis=-1)
    positions = trial.positions
    spec = {seg.name: seg for seg in TEMPLATES[segs.template].segments}
    for s, name in enumerate(segs.names):
        ok = present[:, s]
        # both ends within 0.35 m of some marker of the frame: the body is where the
        # markers are (a trunk top estimated above a lower-body set has none near it)
        for ends, which in ((segs.start, spec[name].start), (segs.end, spec[name].end)):
            if isinstance(which, Estimate) and which.kind == "trunk_top":
                continue
            d = np.linalg.norm(positions[ok] - ends[ok, s][:, None, :], axis=-1)
            assert np.nanmin(d, axis=1).max() < 0.35, name
        median = np.median(length[ok, s])
        if name.endswith("shank"):
            assert 0.25 < median < 0.55, (name, median)
        if name.endswith("thigh"):
            assert 0.25 < median < 0.55, (name, median)
    if "pelvis" in segs.names and segs.template not in ("amass-clusters-full", "trochanter", "biogesta"):
        # hip centres: below the pelvis markers, within their span across the body
        p = segs.names.index("pelvis")
        ok = present[:, p]
        r_hip, l_hip = segs.start[ok, p], segs.end[ok, p]
        used = positions[ok][:, segs.defines[p]]
        centre = np.nanmean(used, axis=1)
        assert np.median(centre[:, 2] - r_hip[:, 2]) > 0.03 and np.median(centre[:, 2] - l_hip[:, 2]) > 0.03
        width = np.median(np.linalg.norm(r_hip - l_hip, axis=1))
        assert 0.1 < width < 0.3, width
        if "trunk" in segs.names:
            t = segs.names.index("trunk")
            top = segs.end[present[:, t], t]
            assert np.median(top[:, 2]) > np.median(centre[:, 2]) + 0.25


@pytest.mark.parametrize("name", MASKED)
def test_masked_trials_get_a_pelvis_and_both_legs(real_data, name):
    path = next(p for p in real_c3d_files() if p.name == name)
    segs = segments_for(_load(path))
    for part in ("pelvis", "trunk", "right thigh", "right shank", "left thigh", "left shank"):
        assert part in segs.names, (name, part)
    assert segs.present.mean(axis=0).min() > 0.4


#: files whose Plug-in Gait / pyCGM2 model outputs give joint centres to check ours
#: against: the CGM2.4 joint centres, or Plug-in Gait's bone origins (FEO = knee centre,
#: TIO = ankle centre, PELO = midway between the hip centres)
MODELLED = {
    "pyCGM2 lower limb CGM24 Walking01.c3d": {"hip": "{s}HJC_CGM_2.4", "knee": "{s}KJC_CGM_2.4", "ankle": "{s}AJC_CGM_2.4"},
    "gait-pig.c3d": {"knee": "A22:{s}FEO", "ankle": "A22:{s}TIO", "mid-hip": "A22:PELO"},
    "MH0222_BP06.c3d": {"knee": "{s}FEO", "ankle": "{s}TIO", "mid-hip": "PELO"},
    "MH_Dynamic_BF08.c3d": {"knee": "{s}FEO", "ankle": "{s}TIO", "mid-hip": "PELO"},
    "S4-AMGait03.c3d": {"knee": "{s}FEO", "ankle": "{s}TIO", "mid-hip": "PELO"},
    "bfnd w1.c3d": {"knee": "{s}FEO", "ankle": "{s}TIO", "mid-hip": "PELO"},
    "PlugInC3D.c3d": {"knee": "{s}FEO", "ankle": "{s}TIO", "mid-hip": "PELO"},
}


@pytest.mark.parametrize("name", sorted(MODELLED))
def test_joint_centres_agree_with_the_modelled_ones(real_data, name):
    import ezc3d

    paths = [p for p in real_c3d_files() if p.name == name]
    if not paths:
        pytest.skip(f"{name} not found")
    c = ezc3d.c3d(str(paths[0]))
    labels = c["parameters"]["POINT"]["LABELS"]["value"]
    units = c["parameters"]["POINT"]["UNITS"]["value"][0].strip()
    points = c["data"]["points"][:3].transpose(2, 1, 0) / {"mm": 1000.0, "m": 1.0}[units]
    trial = _load(paths[0])
    assert points.shape[0] == trial.n_frames
    segs = segments_for(trial)
    i = segs.names.index
    ours = {"mid-hip": (segs.start[:, i("pelvis")] + segs.end[:, i("pelvis")]) / 2}
    for side, s in (("right", "R"), ("left", "L")):
        ours["hip", s] = segs.start[:, i(f"{side} thigh")]
        ours["knee", s] = segs.end[:, i(f"{side} thigh")]
        ours["ankle", s] = segs.end[:, i(f"{side} shank")]
    for kind, pattern in MODELLED[name].items():
        for s in ("",) if kind == "mid-hip" else ("R", "L"):
            ref = points[:, labels.index(pattern.format(s=s))]
            ref = np.where(np.all(ref == 0, axis=1)[:, None], np.nan, ref)
            d = np.linalg.norm((ours[kind] if kind == "mid-hip" else ours[kind, s]) - ref, axis=1)
            assert np.isfinite(d).sum() > 0.5 * trial.n_frames
            assert np.nanmedian(d) < 0.035, (kind, s, np.nanmedian(d))
