"""camplace.io.c3d: generated files first, then every real recording in ../shared/data/c3d."""

from __future__ import annotations

import functools
import struct
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.c3dfactory import fourth_word, write_c3d
from support.realdata import REAL_DATA, real_c3d_files

from camplace.body.movement import walking_direction
from camplace.errors import C3DError, CamplaceWarning, ConfigError
from camplace.io import c3d
from camplace.io.c3d import decode_fourth_word, format_info, load_trial, reading, trial_info
from camplace.model import Box, Lab, Trial

ROOM = Box([-5.0, -5.0, 0.0], [5.0, 5.0, 3.0])


def walk(n_frames=50, n_markers=4, speed=1.2, rate=100.0, axis=0, sign=1.0, seed=0) -> np.ndarray:
    """Markers [mm] of a subject walking along ``sign * axis`` (Z up), 0.05 to 1.5 m high."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / rate
    offsets = rng.uniform(-150, 150, size=(n_markers, 3))
    offsets[:, 2] = np.linspace(50, 1500, n_markers)
    pos = np.repeat(offsets[None], n_frames, axis=0)
    pos[:, :, axis] += sign * 1000 * speed * t[:, None]
    return pos


def lab(**kw) -> Lab:
    return Lab(room=ROOM, **kw)


def messages(record) -> list[str]:
    return [str(w.message) for w in record]


# ----------------------------------------------------------------------------- units


@pytest.mark.parametrize(
    "units, to_m",
    [("mm", 1e-3), ("cm", 1e-2), ("m", 1.0), ("M", 1.0), ("MM", 1e-3), (" mm ", 1e-3), ("m\x00", 1.0), ("Cm", 1e-2)],
)
def test_units_become_metres(tmp_path, units, to_m):
    pos = walk()
    trial = load_trial(write_c3d(tmp_path / "u.c3d", ["A", "B", "C", "D"], pos, units=units))
    np.testing.assert_allclose(trial.positions, pos * to_m, rtol=1e-6)
    assert trial.units.strip("\x00 ").lower() == units.strip("\x00 ").lower()


@pytest.mark.parametrize("units", ["mm", "cm", "m", "MM", "M ", "\x00cm\x00"])
def test_unit_scale_ignores_case_blanks_and_nuls(units):
    assert c3d.unit_scale(units) == {"mm": 1e-3, "cm": 1e-2, "m": 1.0}[units.strip(" \x00").lower()]


def test_unknown_units_name_the_file_and_the_value(tmp_path):
    path = write_c3d(tmp_path / "inches.c3d", ["A"], walk(n_markers=1), units="in")
    with pytest.raises(C3DError) as e:
        load_trial(path)
    assert str(e.value) == "inches.c3d: unknown POINT:UNITS 'in'; expected mm, cm or m"


def test_missing_units_are_taken_as_mm_with_a_warning(tmp_path):
    path = write_c3d(tmp_path / "nounits.c3d", ["A"], walk(n_markers=1))
    path.write_bytes(path.read_bytes().replace(b"UNITS", b"UNITZ"))
    with pytest.warns(CamplaceWarning) as record:
        trial = load_trial(path)
    assert messages(record) == ["nounits.c3d: no POINT:UNITS, assuming mm"]
    assert trial.units == "mm" and 0.04 < np.nanmin(trial.positions[..., 2]) < 0.06


# ----------------------------------------------------------------------------- gaps


def test_nan_gaps_stay_nan(tmp_path):
    pos = walk()
    pos[10:20, 1] = np.nan
    trial = load_trial(write_c3d(tmp_path / "g.c3d", ["A", "B", "C", "D"], pos))
    assert np.all(np.isnan(trial.positions[10:20, 1]))
    assert trial.valid.sum() == pos.shape[0] * 4 - 10


def test_zero_gaps_are_nan_unless_the_lab_says_otherwise(tmp_path):
    pos = walk()
    pos[5:8, 2] = 0.0
    path = write_c3d(tmp_path / "q.c3d", ["A", "B", "C", "D"], pos)
    trial = load_trial(path)
    assert np.all(np.isnan(trial.positions[5:8, 2]))
    assert trial.valid[:, [0, 1, 3]].all()
    kept = load_trial(path, lab(zero_is_gap=False))
    np.testing.assert_array_equal(kept.positions[5:8, 2], 0.0)


def test_negative_fourth_word_is_a_gap(tmp_path):
    pos = walk(n_frames=6, n_markers=2)
    words = np.zeros((6, 2))
    words[2, 0] = -1.0
    words[3, 1] = 65535.0  # Qualisys: 0xFFFF written as an unsigned float
    trial = load_trial(write_c3d(tmp_path / "w.c3d", ["A", "B"], pos, fourth_words=words))
    assert not trial.valid[2, 0] and not trial.valid[3, 1]
    assert trial.valid.sum() == 10


def test_marker_without_valid_sample_is_excluded(tmp_path):
    pos = walk()
    pos[:, 1] = np.nan
    pos[:, 3] = 0.0
    trial = load_trial(write_c3d(tmp_path / "e.c3d", ["A", "B", "C", "D"], pos))
    assert trial.labels == ("A", "C")
    assert trial.excluded == (("B", "no valid sample"), ("D", "no valid sample"))


# ----------------------------------------------------------------------------- labels


def test_model_outputs_are_excluded_with_their_group(tmp_path):
    labels = ["LASI", "LKneeAngles", "LHipForce", "LHipMoment", "LHipPower", "Fwd", "LGRF", "CentreOfMass", "RASI"]
    groups = {
        "ANGLES": ["LKneeAngles"],
        "FORCES": ["LHipForce"],
        "MOMENTS": ["LHipMoment"],
        "POWERS": ["LHipPower"],
        "SCALARS": ["Fwd"],
        "REACTIONS": ["LGRF"],
        "MODELED_MARKERS": ["CentreOfMass"],
    }
    pos = walk(n_markers=len(labels))
    trial = load_trial(write_c3d(tmp_path / "pig.c3d", labels, pos, groups=groups))
    assert trial.labels == ("LASI", "RASI")
    assert dict(trial.excluded) == {
        "LKneeAngles": "model output (POINT:ANGLES)",
        "LHipForce": "model output (POINT:FORCES)",
        "LHipMoment": "model output (POINT:MOMENTS)",
        "LHipPower": "model output (POINT:POWERS)",
        "Fwd": "model output (POINT:SCALARS)",
        "LGRF": "model output (POINT:REACTIONS)",
        "CentreOfMass": "model output (POINT:MODELED_MARKERS)",
    }


def test_type_groups_declare_other_model_output_groups(tmp_path):
    labels = ["LASI", "LElbowThing"]
    groups = {"TYPE_GROUPS": ["ANGLES", "ANGLE", "GIZMOS", "GIZMO"], "GIZMOS": ["LElbowThing"]}
    trial = load_trial(write_c3d(tmp_path / "tg.c3d", labels, walk(n_markers=2), groups=groups))
    assert trial.labels == ("LASI",)
    assert trial.excluded == (("LElbowThing", "model output (POINT:GIZMOS)"),)


BONES = ["PELO", "PELA", "PELL", "PELP"]


def test_bone_axes_are_excluded_when_the_file_declares_model_outputs(tmp_path):
    labels = BONES + ["LFEO", "LFEA", "LASI", "LTOO"]  # LFE and LTO lack their other axes
    groups = {"ANGLES": ["LHipAngles"]}
    pos = walk(n_markers=len(labels))
    trial = load_trial(write_c3d(tmp_path / "bones.c3d", labels, pos, groups=groups))
    assert trial.labels == ("LFEO", "LFEA", "LASI", "LTOO")
    assert trial.excluded == tuple((b, "bone axis of PEL (model output)") for b in BONES)


def test_bone_axis_names_in_a_raw_capture_are_markers(tmp_path):
    trial = load_trial(write_c3d(tmp_path / "raw.c3d", BONES, walk(n_markers=4)))
    assert trial.labels == tuple(BONES)


def test_prefixed_model_outputs_and_bone_axes(tmp_path):
    labels = ["A22:RKNE", "A22:LHipAngles", "A22:PELO", "A22:PELA", "A22:PELL", "A22:PELP"]
    groups = {"ANGLES": ["A22:LHipAngles"]}
    trial = load_trial(write_c3d(tmp_path / "a22.c3d", labels, walk(n_markers=6), groups=groups))
    assert trial.labels == ("A22:RKNE",)
    assert trial.excluded[0] == ("A22:LHipAngles", "model output (POINT:ANGLES)")
    assert trial.excluded[1] == ("A22:PELO", "bone axis of A22:PEL (model output)")


def test_a_named_include_brings_a_model_output_back(tmp_path):
    labels = ["LASI", "CentreOfMass", "LKneeAngles"]
    groups = {"MODELED_MARKERS": ["CentreOfMass"], "ANGLES": ["LKneeAngles"]}
    path = write_c3d(tmp_path / "com.c3d", labels, walk(n_markers=3), groups=groups)
    assert load_trial(path, include=["LASI", "CentreOfMass"]).labels == ("LASI", "CentreOfMass")
    # a wildcard never does: R* or * would otherwise sweep all model outputs back in
    assert load_trial(path, include=["*"]).labels == ("LASI",)


def test_parse_trial_from_arrays():
    """Parsing needs no file: a RawC3D of plain arrays is enough."""
    header = c3d.Header("intel", 3, 0, 5, 8, -1.0, 2, 100.0, 2)
    xyz = walk(n_frames=4, n_markers=3)
    words = np.array([[fourth_word(3, 1), fourth_word(5, 2), fourth_word(0, 0)]] * 4, dtype=float)
    raw = c3d.RawC3D(
        name="mem.c3d", source="", header=header, labels=("A22:RKNE", "RKNE", "LHipAngles"), xyz=xyz,
        words=words, units="mm", rate=100.0, scale=-1.0, groups={"ANGLES": ("A22:LHipAngles",)},
        declares_model_outputs=True,
    )  # fmt: skip
    trial, parsed = c3d.parse_trial(raw, include=["RKNE"])
    assert trial.labels == ("A22:RKNE", "RKNE")
    assert trial.excluded == (("LHipAngles", "model output (POINT:ANGLES)"),)  # matched without its prefix
    assert parsed.mask_kind == "per-sample mask" and trial.first_frame == 5
    np.testing.assert_array_equal(trial.camera_mask, [[3, 5]] * 4)


def test_empty_and_blank_labels_are_excluded(tmp_path):
    trial = load_trial(write_c3d(tmp_path / "blank.c3d", ["A", "", "  ", "D"], walk()))
    assert trial.labels == ("A", "D")
    assert trial.excluded == (("", "empty label"), ("", "empty label"))


def test_duplicate_labels_are_made_unique_with_a_warning(tmp_path):
    labels = ["RKNE", "RKNE", "LKNE", "RKNE", "LKNE"]
    path = write_c3d(tmp_path / "dup.c3d", labels, walk(n_markers=5))
    with pytest.warns(CamplaceWarning) as record:
        trial = load_trial(path)
    assert messages(record) == ["dup.c3d: duplicate marker labels made unique: RKNE -> RKNE_2, RKNE_3; LKNE -> LKNE_2"]
    assert trial.labels == ("RKNE", "RKNE_2", "LKNE", "RKNE_3", "LKNE_2")
    assert record[0].filename == __file__


def test_duplicates_without_data_are_not_renamed(tmp_path):
    pos = walk(n_markers=3)
    pos[:, 1] = np.nan
    trial = load_trial(write_c3d(tmp_path / "dup0.c3d", ["RKNE", "RKNE", "LKNE"], pos))  # no warning
    assert trial.labels == ("RKNE", "LKNE")


def test_renaming_avoids_labels_that_exist(tmp_path):
    with pytest.warns(CamplaceWarning, match="RKNE -> RKNE_3"):
        trial = load_trial(write_c3d(tmp_path / "dup3.c3d", ["RKNE", "RKNE_2", "RKNE"], walk(n_markers=3)))
    assert trial.labels == ("RKNE", "RKNE_2", "RKNE_3")


def test_renamed_duplicates_keep_the_radius_of_their_label(tmp_path):
    path = write_c3d(tmp_path / "dupr.c3d", ["RKNE", "RKNE"], walk(n_markers=2))
    with pytest.warns(CamplaceWarning):
        trial = load_trial(path, lab(radius_overrides=(("RKNE", 0.012),)))
    assert trial.labels == ("RKNE", "RKNE_2") and trial.radius.tolist() == [0.012, 0.012]


def test_more_than_255_labels_via_labels2(tmp_path):
    labels = [f"M{i:03d}" for i in range(300)]
    pos = walk(n_frames=5, n_markers=300)
    path = write_c3d(tmp_path / "many.c3d", labels, pos)
    raw = c3d.read_raw(path)
    assert len(raw.labels) == 300
    trial = load_trial(path)
    assert trial.labels == tuple(labels)
    np.testing.assert_allclose(trial.positions, pos * 1e-3, rtol=1e-6)


# ----------------------------------------------------------------------------- globs


@pytest.fixture
def prefixed(tmp_path):
    labels = ["A22:RKNE", "A22:LKNE", "A22:RTOE", "RHEE", "LHEE"]
    return write_c3d(tmp_path / "prefixed.c3d", labels, walk(n_markers=5))


def test_globs_match_the_label_after_its_prefix(prefixed):
    assert load_trial(prefixed, include=["RKNE"]).labels == ("A22:RKNE",)
    assert load_trial(prefixed, include=["A22:*"]).labels == ("A22:RKNE", "A22:LKNE", "A22:RTOE")
    assert load_trial(prefixed, exclude=["*KNE"]).labels == ("A22:RTOE", "RHEE", "LHEE")
    assert load_trial(prefixed, include=["R*"], exclude=["*TOE"]).labels == ("A22:RKNE", "RHEE")


def test_globs_are_case_sensitive(prefixed):
    with pytest.raises(C3DError, match="no usable marker"):
        load_trial(prefixed, include=["rkne"])


def test_lab_globs_and_keyword_globs_add_up(prefixed):
    trial = load_trial(prefixed, lab(include=("R*",), exclude=("RHEE",)), include=["LHEE"], exclude=["*TOE"])
    assert trial.labels == ("A22:RKNE", "LHEE")
    reasons = dict(trial.excluded)
    assert reasons["A22:LKNE"] == "not matched by include R*, LHEE"
    assert reasons["A22:RTOE"] == "excluded by '*TOE'"
    assert reasons["RHEE"] == "excluded by 'RHEE'"


def test_radius_per_marker(prefixed):
    trial = load_trial(prefixed, lab(marker_radius=0.007, radius_overrides=(("*HEE", 0.01), ("RKNE", 0.0125))))
    np.testing.assert_allclose(trial.radius, [0.0125, 0.007, 0.007, 0.01, 0.01])
    assert load_trial(prefixed).radius.tolist() == [Lab.__dataclass_fields__["marker_radius"].default] * 5


# ----------------------------------------------------------------------------- frames


@pytest.fixture
def hundred(tmp_path):
    pos = walk(n_frames=100)
    pos[:40, 3] = np.nan  # D is only seen from frame 40 on
    return write_c3d(tmp_path / "f.c3d", ["A", "B", "C", "D"], pos, first_frame=101), pos


@pytest.mark.parametrize(
    "frames, expected",
    [
        ((10, 50, 2), np.arange(10, 50, 2)),
        (slice(None, None, 10), np.arange(0, 100, 10)),
        ((None, 30), np.arange(30)),
        ((-5, None, None), np.arange(95, 100)),
        (None, np.arange(100)),
    ],
)
def test_frame_selection(hundred, frames, expected):
    path, pos = hundred
    trial = load_trial(path, frames=frames)
    np.testing.assert_array_equal(trial.frames, expected)
    np.testing.assert_allclose(trial.positions[:, :3], pos[expected, :3] * 1e-3, rtol=1e-6)
    assert trial.first_frame == 101


def test_keyword_frames_override_the_lab(hundred):
    path, _ = hundred
    assert load_trial(path, lab(frames=(0, 10, None))).n_frames == 10
    assert load_trial(path, lab(frames=(0, 10, None)), frames=(0, 20)).n_frames == 20


def test_marker_unseen_in_the_selected_frames(hundred):
    path, _ = hundred
    trial = load_trial(path, frames=(0, 40))
    assert trial.labels == ("A", "B", "C")
    assert trial.excluded == (("D", "no valid sample in the selected frames"),)


def test_empty_frame_selection_is_an_error(hundred):
    path, _ = hundred
    with pytest.raises(C3DError) as e:
        load_trial(path, frames=(200, 300))
    assert str(e.value) == "f.c3d: frames 200:300 select no frame (the file has 100)"


@pytest.mark.parametrize("frames", [(0, 10, 0), (0, 10, -1), "0:10", (1, 2, 3, 4), (0.5, 10)])
def test_bad_frame_selection_is_a_config_error(hundred, frames):
    path, _ = hundred
    with pytest.raises(ConfigError, match="frames"):
        load_trial(path, frames=frames)


# ----------------------------------------------------------------------------- fourth word


@settings(max_examples=200, deadline=None)
@given(
    mask=st.integers(0, 127),
    residual=st.integers(0, 255),
    scale=st.floats(0.01, 2.0) | st.floats(-2.0, -0.01),
    as_float=st.booleans(),
)
def test_decode_hand_made_fourth_words(mask, residual, scale, as_float):
    word = fourth_word(mask, residual)
    stored = np.array([float(word)]) if as_float else np.array([word], dtype=np.int16)
    r, m, v = decode_fourth_word(stored, scale)
    assert v.tolist() == [True]
    assert m.tolist() == [mask]
    assert m.dtype == np.uint8
    np.testing.assert_allclose(r, [residual * abs(scale)])


@pytest.mark.parametrize("word", [-1, -32768, -0x0105, 32768.0, 65535.0, -1.0, np.nan])
def test_decode_invalid_words(word):
    r, m, v = decode_fourth_word([word], 0.1)
    assert v.tolist() == [False] and m.tolist() == [0] and np.isnan(r[0])


def test_decode_words_that_are_not_words():
    # Biogesta writes 1.7e38 in every fourth word: valid (positive), but no mask or residual
    r, m, v = decode_fourth_word([1.7e38, -1.7e38, 1e6], -1.0)
    assert v.tolist() == [True, False, True] and m.tolist() == [0, 0, 0] and np.isnan(r).all()


def test_decode_keeps_the_shape():
    words = np.array([[fourth_word(1, 2), fourth_word(0x7F, 0)], [-1, fourth_word(0x40, 255)]], dtype=np.int16)
    r, m, v = decode_fourth_word(words, 0.5)
    assert m.tolist() == [[1, 0x7F], [0, 0x40]]
    assert v.tolist() == [[True, True], [False, True]]
    np.testing.assert_allclose(r, [[1.0, 0.0], [np.nan, 127.5]])


def test_camera_mask_from_hand_made_words(tmp_path):
    rng = np.random.default_rng(3)
    masks = rng.integers(1, 128, size=(30, 3))
    residuals = rng.integers(0, 256, size=(30, 3))
    words = (masks << 8 | residuals).astype(float)
    words[4, 1] = -1
    path = write_c3d(tmp_path / "mask.c3d", ["A", "B", "C"], walk(n_frames=30, n_markers=3), fourth_words=words)
    trial = load_trial(path)
    expected = masks.astype(np.uint8)
    expected[4, 1] = 0
    np.testing.assert_array_equal(trial.camera_mask, expected)
    info = trial_info(path)
    assert info.mask_kind == "per-sample mask" and info.camera_mask
    assert info.cameras_seen == (1, 2, 3, 4, 5, 6, 7)
    assert info.residual_median == pytest.approx(np.median(residuals[words >= 0]))
    sub = load_trial(path, frames=(0, 30, 3), include=["C", "A"])
    np.testing.assert_array_equal(sub.camera_mask, expected[::3][:, [0, 2]])
    # the kind of mask is the file's: one frame of one marker is still a per-sample mask
    np.testing.assert_array_equal(load_trial(path, frames=(0, 1), include=["A"]).camera_mask, expected[:1, :1])


@pytest.mark.parametrize(
    "mask, kind",
    [(0x7F, "constant placeholder 0x7F"), (0, "none (all zero)"), (0x07, "constant placeholder 0x07")],
)
def test_constant_or_zero_masks_are_not_usable(tmp_path, mask, kind):
    words = np.full((20, 2), float(fourth_word(mask, 12)))
    path = write_c3d(tmp_path / "c.c3d", ["A", "B"], walk(n_frames=20, n_markers=2), fourth_words=words)
    assert load_trial(path).camera_mask is None
    info = trial_info(path)
    assert info.mask_kind == kind and not info.camera_mask


def test_non_standard_fourth_words(tmp_path):
    words = np.full((20, 2), 1.7e38)
    path = write_c3d(tmp_path / "b.c3d", ["A", "B"], walk(n_frames=20, n_markers=2), fourth_words=words)
    trial = load_trial(path)
    assert trial.valid.all() and trial.camera_mask is None
    assert trial_info(path).mask_kind == "none (non-standard fourth word)"


def test_fourth_words_out_of_step_with_ezc3d_are_not_used(tmp_path):
    path = write_c3d(tmp_path / "step.c3d", ["A"], walk(n_markers=1))
    buf = path.read_bytes()
    header = c3d.parse_header(buf)
    xyz, words = c3d.read_point_block(buf, header, header.n_frames)
    assert reading.words_in_step(buf, header, xyz, header.n_frames, "step.c3d") is not None
    with pytest.warns(CamplaceWarning, match="^step.c3d: camera masks not read: the data section does not decode"):
        assert reading.words_in_step(buf, header, xyz + 1.0, header.n_frames, "step.c3d") is None


# ----------------------------------------------------------------------------- errors


def one_line_error(path, **kw) -> str:
    with pytest.raises(C3DError) as e:
        load_trial(path, **kw)
    text = str(e.value)
    assert "\n" not in text
    return text


def test_missing_file(tmp_path):
    assert one_line_error(tmp_path / "nope.c3d") == "nope.c3d: cannot read: no such file"


def test_directory(tmp_path):
    (tmp_path / "dir.c3d").mkdir()
    assert one_line_error(tmp_path / "dir.c3d") == "dir.c3d: cannot read: is a directory"


def test_empty_file(tmp_path):
    (tmp_path / "empty.c3d").write_bytes(b"")
    assert one_line_error(tmp_path / "empty.c3d") == "empty.c3d: cannot read: file is empty"


def test_garbage_bytes(tmp_path):
    (tmp_path / "garbage.c3d").write_bytes(b"GARBAGE!" * 200)
    assert one_line_error(tmp_path / "garbage.c3d") == ("garbage.c3d: cannot read: not a C3D file (byte 2 is 0x41, expected 0x50)")


def test_shorter_than_a_header(tmp_path):
    good = write_c3d(tmp_path / "good.c3d", ["A"], walk(n_markers=1)).read_bytes()
    (tmp_path / "stub.c3d").write_bytes(good[:100])
    assert one_line_error(tmp_path / "stub.c3d") == ("stub.c3d: cannot read: not a C3D file (100 bytes, shorter than the 512-byte header)")


@pytest.mark.parametrize("keep", [0.5, 0.99])
def test_truncated_file(tmp_path, keep):
    good = write_c3d(tmp_path / "good.c3d", ["A", "B"], walk(n_frames=100, n_markers=2)).read_bytes()
    start = (struct.unpack("<H", good[16:18])[0] - 1) * 512
    cut = start + int(keep * 100 * 2 * 4 * 4)  # 100 frames of 2 points of 4 float32
    (tmp_path / "cut.c3d").write_bytes(good[:cut])
    n_fit = (cut - start) // (2 * 4 * 4)
    assert one_line_error(tmp_path / "cut.c3d") == (f"cut.c3d: cannot read: file is truncated (point data for {n_fit} of 100 frames)")


def test_truncated_in_the_parameters(tmp_path):
    good = write_c3d(tmp_path / "good.c3d", ["A"], walk(n_markers=1)).read_bytes()
    (tmp_path / "cut.c3d").write_bytes(good[:600])
    assert one_line_error(tmp_path / "cut.c3d") == "cut.c3d: cannot read: file is truncated (point data for 0 of 50 frames)"


def test_little_endian_file_claiming_sgi_mips(tmp_path):
    # read big-endian, the header's 1 point per frame becomes 256: the data cannot fit
    buf = bytearray(write_c3d(tmp_path / "good.c3d", ["A"], walk(n_markers=1)).read_bytes())
    buf[(buf[0] - 1) * 512 + 3] = 86
    (tmp_path / "mips.c3d").write_bytes(bytes(buf))
    assert one_line_error(tmp_path / "mips.c3d").startswith("mips.c3d: cannot read: file is truncated")


def test_ezc3d_errors_become_c3d_errors(tmp_path):
    # ezc3d refuses a file whose MANUFACTURER is Vicon but that has no TRIAL group
    path = write_c3d(tmp_path / "v.c3d", ["A"], walk(n_markers=1), parameters={"MANUFACTURER": {"COMPANY": ["Qualisys"]}})
    path.write_bytes(path.read_bytes().replace(b"Qualisys", b"Vicon   "))
    assert one_line_error(path) == "v.c3d: cannot read: ezc3d: Parameters::groupIdx could not find TRIAL"


def test_no_point_data(tmp_path):
    path = write_c3d(tmp_path / "nopoints.c3d", [], np.zeros((5, 0, 3)))
    assert one_line_error(path) == "nopoints.c3d: no POINT data (the file stores 0 points per frame)"


def test_no_usable_marker(tmp_path):
    pos = walk(n_markers=3)
    pos[:, 2] = np.nan
    path = write_c3d(tmp_path / "none.c3d", ["", "LKneeAngles", "C"], pos, groups={"ANGLES": ["LKneeAngles"]})
    assert one_line_error(path) == ("none.c3d: no usable marker (3 points: 1 empty label, 1 model output, 1 no valid sample)")
    info = trial_info(path)  # reported, not refused
    assert info.n_markers == 0 and len(info.excluded) == 3
    assert "0 used, 3 left out" in format_info(info)


# ----------------------------------------------------------------------------- info, direction


def test_walking_direction_and_movement(tmp_path):
    pos = walk(n_frames=200, n_markers=6, axis=1, sign=-1.0)
    pos[:30, 0] = np.nan  # a marker that drops in late must not bend the direction
    path = write_c3d(tmp_path / "walk.c3d", [f"M{i}" for i in range(6)], pos)
    trial = load_trial(path)
    np.testing.assert_allclose(walking_direction(trial), [0.0, -1.0, 0.0], atol=1e-9)
    m = trial_info(path).movement
    assert (m.progression_axis, m.direction, m.vertical_guess, m.up) == ("y", -1, "z", "z")
    assert m.distance == pytest.approx(1.2 * 199 / 100)
    assert m.speed == pytest.approx(1.2)
    assert not m.static


def test_walking_direction_of_a_y_up_lab():
    pos = np.zeros((10, 2, 3))
    pos[:, :, 2] = np.linspace(0, 2, 10)[:, None]  # walking along +z in a Y-up lab
    pos[:, 1, 1] = 1.0
    trial = Trial(name="t", labels=("a", "b"), positions=pos, rate=10, frames=np.arange(10), radius=0.007)
    np.testing.assert_allclose(walking_direction(trial, up="y"), [0.0, 0.0, 1.0])


def test_static_trial_has_no_direction(tmp_path):
    pos = walk(n_frames=50, speed=0.0)
    trial = load_trial(write_c3d(tmp_path / "static.c3d", ["A", "B", "C", "D"], pos))
    np.testing.assert_array_equal(walking_direction(trial), np.zeros(3))
    info = trial_info(tmp_path / "static.c3d")
    assert info.movement.static
    assert "static or in place" in format_info(info)


def test_trial_info_and_its_text(tmp_path):
    pos = walk(n_frames=100)
    pos[10:15, 0] = np.nan
    pos[50:58, 0] = np.nan
    pos[90:, 1] = 0.0
    pos[:, 3] = np.nan
    path = write_c3d(
        tmp_path / "info.c3d",
        ["A", "B", "C", "D"],
        pos,
        first_frame=11,
        parameters={"MANUFACTURER": {"COMPANY": ["Qualisys"], "SOFTWARE": ["Qualisys Track Manager"], "VERSION": [2023, 1, 7985]}},
    )
    info = trial_info(path, frames=(0, 100, 2))
    assert (info.rate, info.n_frames_stored, info.n_frames, info.selection) == (100.0, 100, 50, "0:100:2")
    assert (info.first_frame, info.last_frame, info.units, info.format) == (11, 110, "mm", "Intel REAL")
    a, b, c_ = info.markers
    assert (a.label, a.n_valid, a.longest_gap) == ("A", 50 - 3 - 4, 4)
    assert a.gap_fraction == pytest.approx(7 / 50)
    assert (b.n_valid, b.longest_gap) == (45, 5)
    assert c_.gap_fraction == 0.0
    assert info.excluded == (("D", "no valid sample"),)
    assert info.mask_kind == "none (all zero)"
    assert dict(info.manufacturer)["SOFTWARE"] == "Qualisys Track Manager"
    text = format_info(info)
    assert "written by Qualisys Track Manager 2023.1.7985 (Qualisys)" in text
    assert "100 stored at 100 Hz (1.00 s), header frames 11-110" in text
    assert "50 kept (frames 0:100:2)" in text
    assert "left out, no valid sample: D" in text
    assert "camera mask none (all zero)" in text
    assert "movement    along +x" in text
    assert "units       mm, converted to m\n" in text  # the file's unit, and that lengths are used in metres


def test_import_does_not_load_ezc3d():
    import subprocess
    import sys

    code = "import sys, camplace, camplace.io.c3d; assert 'ezc3d' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# ============================================================================= real data

REAL = real_c3d_files()
realdata = pytest.mark.realdata
skip_no_data = pytest.mark.skipif(not REAL, reason=f"real recordings not found at {REAL_DATA}")


def _id(path) -> str:
    return path.relative_to(REAL_DATA).as_posix() if REAL else str(path)


@functools.cache
def load_real(path):
    """(trial or the C3DError, CamplaceWarning messages), read once per session."""
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always", CamplaceWarning)
        try:
            result = load_trial(path)
        except C3DError as e:
            result = e
    return result, tuple(str(w.message) for w in record if issubclass(w.category, CamplaceWarning))


def real(name: str):
    """The real file called ``name`` (skip when absent)."""
    hits = [p for p in REAL if p.name == name]
    if not hits:
        pytest.skip(f"{name} not found under {REAL_DATA}")
    return hits[0]


#: Markers used, per file, where our filter differs from the 'markers w/ data' figure of
#: SOURCES.md, and why.  Every other readable file gives exactly the SOURCES.md figure.
DIFFERENT_COUNT = {
    # SOURCES counts the 36 Plug-in Gait bone points A22:PELO..A22:RTOL: their 'A22:'
    # prefix hid them from its filter.  All four axes of each segment are there and the
    # file declares ANGLES/FORCES/...: bone axes (rule 3), left out.
    "gait-pig.c3d": (13, 49),
    # SOURCES counts the 36 PEL_MO.. bone points (its filter missed the _M suffix) and the
    # 2 POINT:MODELED_MARKERS (CentreOfMass_M, CentreOfMassFloor_M); we leave both out.
    "QCMAS.dynamic.c3d": (21, 59),
    # SOURCES counts CentreOfMass and CentreOfMassFloor, listed in POINT:MODELED_MARKERS.
    "bfnd w1.c3d": (21, 23),
    # RCLA and LCLA ('Right/Left Clavicle', 209 and 185 valid frames of 281) are real
    # markers; SOURCES leaves them out for a reason it does not give.
    "VER4C3D.c3d": (18, 16),
    "PlugInC3D.c3d": (18, 16),
}

#: 'markers w/ data' of SOURCES.md.
SOURCES_COUNT = {
    "gait-raw.c3d": 13, "TYPE-2.C3D": 13, "TYPE-3.c3d": 21, "sample14.c3d": 13,
    "Walking_Hybrid_1_1.c3d": 25, "Walking_Hybrid_1_2.c3d": 25, "Capture0002.c3d": 18,
    "Capture0003.c3d": 18, "Walking_Hybrid_2.c3d": 73, "Eb015pi.c3d": 26, "Eb015pr.c3d": 26,
    "Eb015vi.c3d": 26, "Eb015vr.c3d": 26, "pc_real.c3d": 36, "dec_int.c3d": 36,
    "kyowadengyo.c3d": 11, "sample21.c3d": 14, "newwalk.c3d": 21, "Walk1.c3d": 41,
    "codamotion_gaitwands_19970212.c3d": 24, "pyCGM2 lower limb CGM24 Walking01.c3d": 28,
    "Gait with EMG.c3d": 24, "marche281.c3d": 29, "MH0222_BP06.c3d": 18, "MH_Dynamic_BF08.c3d": 19,
    "S4-AMGait03.c3d": 18, "CB_Dynamic0003.c3d": 23, "CB_Static0001.c3d": 29, "Gait - CGM2 1.c3d": 49,
    "Gait - CGM2 2.c3d": 49, "Static - CGM2 1.c3d": 53,
}  # fmt: skip
SOURCES_COUNT.update({k: v[1] for k, v in DIFFERENT_COUNT.items()})

SOURCES_COUNT.update({"Eb015si.c3d": 26, "Eb015sr.c3d": 26})  # SGI/MIPS: same data as Eb015pi

#: Files that cannot be read, with the one-line error (none since camplace reads SGI/MIPS).
UNREADABLE: dict[str, str] = {}

#: Warnings the real files give (anything else fails the test).
EXPECTED_WARNINGS = {
    "Walk1.c3d": "duplicate marker labels made unique",
    "sample21.c3d": "duplicate marker labels made unique",
    "Walking_Hybrid_2.c3d": "duplicate marker labels made unique",
    "kyowadengyo.c3d": "the header says 11 points per frame but POINT:USED says 12",
}


@realdata
@skip_no_data
@pytest.mark.parametrize("path", REAL, ids=_id)
def test_every_real_file_loads_or_fails_in_one_line(path):
    result, warned = load_real(path)
    if path.name in UNREADABLE:
        assert isinstance(result, C3DError)
        assert str(result) == UNREADABLE[path.name]
        return
    assert not isinstance(result, C3DError), str(result)
    trial = result
    expected = DIFFERENT_COUNT.get(path.name, (SOURCES_COUNT[path.name],))[0]
    assert trial.n_markers == expected
    if path.name not in DIFFERENT_COUNT:
        assert abs(trial.n_markers - SOURCES_COUNT[path.name]) <= 1  # SOURCES.md tolerance
    assert len(set(trial.labels)) == trial.n_markers
    # metres, in a plausible lab: within 10 m of the origin, a body's worth of height
    p = trial.positions[trial.valid]
    assert np.all(np.abs(p) < 10.0)
    assert 0.3 < np.ptp(p[:, 2]) < 2.5
    # consecutive frames of a marker are close: right units and frames in step
    step = np.linalg.norm(np.diff(trial.positions, axis=0), axis=-1)
    assert np.nanmedian(step) < 0.05
    assert all(EXPECTED_WARNINGS.get(path.name, "\0") in w for w in warned), warned


@realdata
@skip_no_data
def test_metres_file_comes_out_in_metres():
    trial, _ = load_real(real("Gait with EMG.c3d"))
    assert trial.units == "m"
    z = trial.positions[..., 2][trial.valid]
    assert 0.0 < np.nanmin(z) < 0.15 and 0.8 < np.nanmax(z) < 2.0
    rasi = trial.positions[:, trial.labels.index("RASI"), 2]
    assert 0.7 < np.nanmedian(rasi) < 1.2


@realdata
@skip_no_data
@pytest.mark.parametrize(
    "name", ["Walking_Hybrid_1_1.c3d", "Walking_Hybrid_1_2.c3d", "Capture0002.c3d", "Capture0003.c3d", "Walking_Hybrid_2.c3d"]
)
def test_qualisys_zero_gaps_are_nan(name):
    path = real(name)
    trial, _ = load_real(path)
    raw = c3d.read_raw(path)
    zeros = np.all(raw.xyz == 0.0, axis=-1)
    assert zeros.any()  # ezc3d gives these back as points at the origin
    assert trial.n_markers == len(raw.labels)  # every point is a marker: same columns
    assert not np.any(np.all(trial.positions == 0.0, axis=-1))
    np.testing.assert_array_equal(~trial.valid, zeros | ~np.all(np.isfinite(raw.xyz), axis=-1))


@realdata
@skip_no_data
def test_eb015_encodings_agree():
    trials = {k: load_real(real(f"Eb015{k}.c3d"))[0] for k in ("pi", "pr", "vi", "vr")}
    ref = trials["pi"]
    assert ref.camera_mask is not None
    for key, t in trials.items():
        assert t.labels == ref.labels, key
        np.testing.assert_array_equal(t.valid, ref.valid, err_msg=key)
        # INT and REAL differ by float32 rounding of (integer x scale) only
        np.testing.assert_allclose(t.positions, ref.positions, rtol=0, atol=2e-7, err_msg=key)
        np.testing.assert_array_equal(t.camera_mask, ref.camera_mask, err_msg=key)


@realdata
@skip_no_data
@pytest.mark.parametrize("key", ["si", "sr"])
def test_sgi_mips_encodings_decode_like_the_others(key):
    """ezc3d cannot read the SGI/MIPS files; our byte-level reader can, and agrees."""
    ref = load_real(real("Eb015pi.c3d"))[0]
    buf = real(f"Eb015{key}.c3d").read_bytes()
    header = c3d.parse_header(buf)
    assert header.processor == "mips"
    xyz, words = c3d.read_point_block(buf, header, header.n_frames)
    _, mask, valid = decode_fourth_word(words, header.scale)
    np.testing.assert_array_equal(valid, ref.valid)
    np.testing.assert_array_equal(np.where(valid, mask, 0), ref.camera_mask)
    np.testing.assert_allclose(np.where(valid[..., None], xyz * 1e-3, np.nan), ref.positions, rtol=0, atol=2e-7)


#: Per-sample camera masks of SOURCES.md (independent decoder): cameras seen, distinct mask
#: values (0 included), mean cameras per valid sample.
SOURCES_MASKS = {
    "gait-raw.c3d": ((1, 2, 3, 4, 5, 6), 41, 4.0),
    "VER4C3D.c3d": ((1, 2, 3, 4, 5, 6), 58, 3.45),
    "PlugInC3D.c3d": ((1, 2, 3, 4, 5, 6), 58, 3.45),
    "TYPE-2.C3D": ((1, 2, 3, 4, 5, 6), 53, 3.73),
    "TYPE-3.c3d": ((1, 2, 3, 4, 5, 6), 56, 3.96),
    "sample14.c3d": ((1, 2, 3, 4, 5, 6), 48, 3.08),
    "Walking_Hybrid_1_1.c3d": ((3, 4, 5, 6, 7), 32, 2.17),
    "Walking_Hybrid_1_2.c3d": ((3, 4, 5, 6, 7), 32, 2.19),
    "Capture0002.c3d": ((3, 4, 5, 6, 7), 32, 2.45),
    "Capture0003.c3d": ((3, 4, 5, 6, 7), 32, 2.47),
    "Eb015pi.c3d": ((1, 2, 3, 4, 5, 6), 51, 3.64),
    "pc_real.c3d": ((1, 2, 3, 4, 5, 6), 53, 3.61),
    "dec_int.c3d": ((1, 2, 3, 4, 5, 6), 57, 3.63),
    "kyowadengyo.c3d": ((1, 2, 3, 4, 5, 6), 39, 3.64),
    "sample21.c3d": ((1, 2, 3, 4, 5, 6, 7), 52, 4.25),
}


@realdata
@skip_no_data
@pytest.mark.parametrize("name", sorted(SOURCES_MASKS))
def test_per_sample_masks_match_sources(name):
    trial, _ = load_real(real(name))
    cams, n_patterns, mean_cams = SOURCES_MASKS[name]
    assert trial.camera_mask is not None
    m = trial.camera_mask[trial.valid]
    assert tuple(b + 1 for b in range(7) if np.bitwise_or.reduce(m) >> b & 1) == cams
    assert len(np.unique(np.concatenate([m, [0]]))) == pytest.approx(n_patterns, abs=1)
    # VER4C3D/PlugInC3D: SOURCES leaves out RCLA and LCLA, hence the 0.05
    assert np.unpackbits(m[:, None], axis=1).sum(axis=1).mean() == pytest.approx(mean_cams, abs=0.05)


@realdata
@skip_no_data
def test_gait_raw_has_a_real_mask_and_ezc3d_swaps_its_bytes():
    import ezc3d

    path = real("gait-raw.c3d")
    trial, _ = load_real(path)
    info = trial_info(path)
    assert info.mask_kind == "per-sample mask" and info.cameras_seen == (1, 2, 3, 4, 5, 6)
    assert info.residual_median == pytest.approx(1.17, abs=0.01)  # mm, SOURCES.md
    # ezc3d 1.7.2: its 'residuals' are our mask byte x |scale|, its masks our residual byte
    c = ezc3d.c3d(str(path))
    scale = abs(float(c["parameters"]["POINT"]["SCALE"]["value"][0]))
    cols = [list(c["parameters"]["POINT"]["LABELS"]["value"]).index(label) for label in trial.labels]
    ez_res = c["data"]["meta_points"]["residuals"][0].T[:, cols]
    v = trial.valid
    np.testing.assert_allclose(ez_res[v] / scale, trial.camera_mask[v], atol=1e-3)


QTM = ["CB_Dynamic0003.c3d", "CB_Static0001.c3d", "Gait - CGM2 1.c3d", "Gait - CGM2 2.c3d", "Static - CGM2 1.c3d"]


@realdata
@skip_no_data
@pytest.mark.parametrize("name", QTM + ["newwalk.c3d", "sample21.c3d", "Walking_Hybrid_2.c3d"])
def test_placeholder_masks_are_not_usable(name):
    path = real(name)
    info = trial_info(path) if name not in EXPECTED_WARNINGS else _info_quietly(path)
    if name == "sample21.c3d":  # EVa 4.5 writes a real mask, EVa 3.3 (newwalk) a placeholder
        assert info.mask_kind == "per-sample mask"
        return
    assert info.mask_kind == "constant placeholder 0x7F"
    assert not info.camera_mask and load_real(path)[0].camera_mask is None
    if name in QTM:
        assert dict(info.manufacturer)["SOFTWARE"] == "Qualisys Track Manager"


def _info_quietly(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CamplaceWarning)
        return trial_info(path)


@realdata
@skip_no_data
@pytest.mark.parametrize(
    "name, kind",
    [
        ("MH0222_BP06.c3d", "none (all zero)"),
        ("Walk1.c3d", "none (all zero)"),
        ("codamotion_gaitwands_19970212.c3d", "none (all zero)"),
        ("marche281.c3d", "none (non-standard fourth word)"),
    ],
)
def test_files_without_masks(name, kind):
    assert _info_quietly(real(name)).mask_kind == kind


@realdata
@skip_no_data
@pytest.mark.parametrize(
    "name, axis, direction, distance",
    [
        ("gait-raw.c3d", "x", 1, 3.7),
        ("pyCGM2 lower limb CGM24 Walking01.c3d", "y", -1, 6.86),
        ("kyowadengyo.c3d", "y", 1, 3.0),
        ("Eb015pi.c3d", "y", 1, 2.2),
        ("bfnd w1.c3d", "y", 1, 2.0),
    ],
)
def test_real_movement(name, axis, direction, distance):
    info = _info_quietly(real(name))
    m = info.movement
    assert (m.vertical_guess, m.progression_axis, m.direction) == ("z", axis, direction)
    assert m.distance == pytest.approx(distance, abs=0.15)
    trial, _ = load_real(real(name))
    d = walking_direction(trial)
    assert d["xyz".index(axis)] * direction > 0.99


@realdata
@skip_no_data
def test_kyowadengyo_is_read_with_the_header_layout():
    path = real("kyowadengyo.c3d")
    with pytest.warns(CamplaceWarning) as record:
        trial = load_trial(path)
    assert messages(record) == [
        "kyowadengyo.c3d: the header says 11 points per frame but POINT:USED says 12; read with the header's layout"
    ]
    assert trial.n_frames == 152 and trial.first_frame == 33
    assert trial.labels[:3] == ("LSHO", "RSHO", "PELR")


@realdata
@skip_no_data
def test_format_info_of_every_readable_file():
    for path in REAL:
        if path.name in UNREADABLE:
            continue
        text = format_info(_info_quietly(path))
        assert text.startswith(path.name)
        assert "camera mask" in text and "movement" in text


def test_long_trials_are_read_without_ezc3d(tmp_path, monkeypatch):
    """Above OWN_READER_SAMPLES point samples camplace reads the file itself (ezc3d's
    per-sample objects would make reading memory grow with the trial), and gives the
    trial ezc3d gives."""
    from camplace.io.c3d import reading

    rng = np.random.default_rng(3)
    pos = rng.uniform(-500, 500, (400, 5, 3))
    pos[10:20, 2] = np.nan
    path = write_c3d(tmp_path / "long.c3d", [f"M{i}" for i in range(5)], pos, rate=200.0)
    via_ezc3d = reading.read_raw(path)

    def no_ezc3d(*args, **kwargs):
        raise AssertionError("ezc3d was called for a long trial")

    monkeypatch.setattr(reading, "_read_ezc3d", no_ezc3d)
    monkeypatch.setattr(reading, "OWN_READER_SAMPLES", 400 * 5 - 1)
    own = reading.read_raw(path)
    for name in ("labels", "units", "rate", "scale", "groups", "manufacturer", "notes"):
        assert getattr(own, name) == getattr(via_ezc3d, name), name
    np.testing.assert_array_equal(own.xyz, via_ezc3d.xyz)
    np.testing.assert_array_equal(own.words, via_ezc3d.words)
    monkeypatch.setattr(reading, "OWN_READER_SAMPLES", 400 * 5)  # not above: ezc3d again
    with pytest.raises(AssertionError, match="ezc3d was called"):
        reading.read_raw(path)
