"""C3D files that cannot crash the process: damaged parameter sections, what is not a
regular file, SGI/MIPS files, and a seeded mutation loop.

Damaged files are refused from bytes (``parse_raw`` with an ezc3d call that fails the
test if reached: the refusal comes before ezc3d sees the file), and end to end through
:func:`load_trial` in a worker process (:mod:`c3dfuzz`), where a segfault or a hang
would fail one test instead of killing the run.
"""

from __future__ import annotations

import os
import socket
import stat
import struct
import warnings

import numpy as np
import pytest
from support import c3dfuzz as fuzz
from support.c3dfactory import fourth_word, to_sgi_mips, write_c3d
from support.realdata import REAL_DATA, real_c3d_files

from camplace.errors import C3DError, CamplaceWarning
from camplace.io import c3d
from camplace.io.c3d import load_trial, parse_header, parse_parameters, reading

REAL = real_c3d_files()
skip_no_data = pytest.mark.skipif(not REAL, reason=f"real recordings not found at {REAL_DATA}")


def walk(n_frames=20, n_markers=3, seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-500, 500, size=(n_frames, n_markers, 3))
    pos[..., 2] = rng.uniform(50, 1500, size=(n_frames, n_markers))
    return pos


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> bytes:
    """A small Intel REAL file as ezc3d writes it."""
    path = tmp_path_factory.mktemp("gen") / "gen.c3d"
    return write_c3d(path, ["RASI", "LASI", "SACR"], walk()).read_bytes()


def _no_ezc3d():
    raise AssertionError("ezc3d was called on a file the checks should have refused")


def refusal(buf: bytes, name: str = "bad.c3d") -> str:
    """The one-line error for ``buf``, checked to come before any ezc3d call."""
    with pytest.raises(C3DError) as e:
        reading.parse_raw(buf, name, ezc3d=_no_ezc3d)
    text = str(e.value)
    assert "\n" not in text and text.startswith(f"{name}: cannot read: ")
    return text


# ============================================================================ the campaign's findings


def test_parameter_section_of_0xff(generated):
    # ezc3d: a group description length of 255 (-1 signed) becomes a 4 GiB read: segfault
    assert refusal(fuzz.fill_parameters(generated)) == (
        "bad.c3d: cannot read: group '\\xff' (byte 516): description length 255, expected 0 to 127"
    )


def test_point_labels_dimensions_255(generated):
    at = fuzz.find_parameter(generated, "POINT", "LABELS")
    assert refusal(fuzz.set_dimensions(generated, "POINT", "LABELS", 255)) == (
        f"bad.c3d: cannot read: POINT:LABELS (byte {at}): dimensions 255x255 need 65025 bytes of data, "
        f"past the end of the file ({len(generated)} bytes)"
    )


def test_point_labels_with_7_dimensions(generated):
    # ezc3d: the label bytes become dimensions, 4x4x82x... strings: gigabytes, then bad_alloc
    text = refusal(fuzz.set_dimension_count(generated, "POINT", "LABELS", 7))
    assert text.startswith("bad.c3d: cannot read: POINT:LABELS (byte ")
    # dimensions 4 (label length) x 3 (labels), then the bytes of 'RASIL' read as dimensions
    assert "): dimensions 4x3x82x65x83x73x76 need 29452556640 bytes of data, past the end of the file" in text


@pytest.mark.parametrize("count", [8, 127, -1, -128])
def test_dimension_count_out_of_range(generated, count):
    text = refusal(fuzz.set_byte(generated, "POINT", "RATE", "dims", count))
    assert text.endswith(f"): {count} dimensions, expected 0 to 7")
    assert "POINT:RATE (byte " in text


def test_character_parameter_without_dimension(generated):
    # ezc3d indexes the empty dimension list: segfault
    at = fuzz.find_parameter(generated, "POINT", "UNITS")
    assert refusal(fuzz.set_byte(generated, "POINT", "UNITS", "dims", 0)).endswith(
        f"POINT:UNITS (byte {at}): a character parameter with no dimension (ezc3d cannot read it)"
    )


def test_description_length_past_127(generated):
    at = fuzz.find_parameter(generated, "ANALOG", "SCALE")
    assert refusal(fuzz.set_byte(generated, "ANALOG", "SCALE", "description", 200)) == (
        f"bad.c3d: cannot read: ANALOG:SCALE (byte {at}): description length 200, expected 0 to 127"
    )


@pytest.mark.parametrize("kind", [0, 3, 5, -2, 100])
def test_unknown_parameter_type(generated, kind):
    assert refusal(fuzz.set_byte(generated, "POINT", "FRAMES", "type", kind)).endswith(
        f"): parameter type {kind}, expected -1 (character), 1 (byte), 2 (integer) or 4 (float)"
    )


def test_offset_to_next_must_point_where_the_record_ends(generated):
    at = fuzz.find_parameter(generated, "POINT", "USED")
    out = bytearray(generated)
    offset = at + 2 + 4
    step = struct.unpack_from("<H", out, offset)[0]
    struct.pack_into("<H", out, offset, step + 3)
    assert refusal(bytes(out)) == (
        f"bad.c3d: cannot read: POINT:USED (byte {at}): its offset to the next record points to byte "
        f"{offset + step + 3}, but the record ends at byte {offset + step}"
    )


def test_a_pointer_backwards_cannot_loop(generated):
    at = fuzz.find_parameter(generated, "POINT", "USED")
    out = bytearray(generated)
    struct.pack_into("<H", out, at + 6, 0xFFFF)  # 65535 bytes on: far past the end
    assert "its offset to the next record points to byte" in refusal(bytes(out))


def test_group_id_zero(generated):
    at = fuzz.find_parameter(generated, "POINT", "RATE")
    out = bytearray(generated)
    out[at + 1] = 0
    assert refusal(bytes(out)) == (
        f"bad.c3d: cannot read: parameter record at byte {at}: record 'RATE' has group id 0 (groups are numbered from 1)"
    )


def test_parameter_section_past_the_end(generated):
    start = (generated[0] - 1) * 512
    assert refusal(generated[: start + 700]).startswith("bad.c3d: cannot read: file is truncated")
    # the header cut out of the check: only the parameter walk sees the end
    at = fuzz.find_parameter(generated, "POINT", "LABELS")
    cut = generated[: at + 9]  # the name 'LABELS' ends at at + 8
    header = parse_header(cut, "bad.c3d")
    with pytest.raises(C3DError) as e:
        parse_parameters(cut, header, "bad.c3d")
    assert str(e.value) == (
        f"bad.c3d: cannot read: POINT:LABELS (byte {at}): the offset to the next record runs past the end "
        f"of the file (byte {at + 10} of {at + 9})"
    )


# ---------------------------------------------------------------------------- the data section


def test_analog_channels_without_scales(generated):
    # ezc3d reads ANALOG:SCALE[i] and ANALOG:OFFSET[i] for every used channel: past the end
    buf = fuzz.set_value(fuzz.set_value(generated, "ANALOG", "USED", 3), "ANALOG", "RATE", 1000)
    assert refusal(buf) == "bad.c3d: cannot read: ANALOG:SCALE: 0 value(s) for the 3 channels of ANALOG:USED"


def test_more_points_per_frame_than_the_file_holds(generated):
    assert refusal(fuzz.set_value(generated, "POINT", "USED", 30000)) == (
        "bad.c3d: cannot read: one frame of 30000 points and 0 analog values per frame takes 480000 bytes, "
        "more than the 1024 bytes of the data section"
    )


@pytest.mark.parametrize(
    "key, value, problem",
    [
        ("USED", -1, "POINT:USED: -1, expected a whole number of 0 or more"),
        ("RATE", -100, "POINT:RATE: -100, expected a rate of 0 or more [Hz]"),
        ("RATE", float("nan"), "POINT:RATE: nan, expected a finite number"),
    ],
)
def test_point_parameters_ezc3d_trusts(generated, key, value, problem):
    assert refusal(fuzz.set_value(generated, "POINT", key, value)) == f"bad.c3d: cannot read: {problem}"


def test_first_value_of_an_empty_parameter(generated):
    # POINT:SCALE with dimensions (0,): ezc3d reads values[0] of an empty vector
    at = fuzz.find_parameter(generated, "POINT", "SCALE")
    d = at + 2 + 5 + 2 + 1
    out = bytearray(generated)
    # (0,) dimensions and the 4 data bytes moved into the description: same record length
    out[d : d + 1 + 4 + 1] = bytes([1, 0, 3]) + b"abc"
    assert refusal(bytes(out)) == "bad.c3d: cannot read: POINT:SCALE: no value (dimensions 0)"


def test_frames_that_rotation_data_would_run_past(generated):
    data_bytes = len(generated) - (struct.unpack_from("<H", generated, 16)[0] - 1) * 512
    assert refusal(fuzz.set_value(generated, "POINT", "FRAMES", 30000)) == (
        f"bad.c3d: cannot read: POINT:FRAMES says 30000 frames, but the data section holds {data_bytes // 48} "
        "frames of 3 points and 0 analog values per frame"
    )


def test_intact_generated_file_passes_the_checks(generated):
    header = parse_header(generated)
    section = parse_parameters(generated, header)
    found = c3d.check_data_section(section, header, len(generated))
    assert found == {"points": 3, "analogs": 0, "frames": 20, "frame_bytes": 48}
    assert section.get("POINT", "LABELS").value("intel") == ["RASI", "LASI", "SACR"]


# ---------------------------------------------------------------------------- end to end, in a worker


def test_campaign_findings_end_to_end(tmp_path, generated):
    """Each finding through load_trial in a worker process: a one-line error, no crash."""
    rng = np.random.default_rng(3)
    cases = {
        "ff.c3d": fuzz.fill_parameters(generated),
        "two_bytes.c3d": fuzz.random_bytes(generated, rng, 2),
        "labels255.c3d": fuzz.set_dimensions(generated, "POINT", "LABELS", 255),
        "flips.c3d": fuzz.bit_flips(generated, rng, 4),
        "labels7.c3d": fuzz.set_dimension_count(generated, "POINT", "LABELS", 7),
        "chars.c3d": fuzz.set_byte(generated, "POINT", "UNITS", "dims", 0),
        "negdims.c3d": fuzz.set_byte(generated, "POINT", "RATE", "dims", -2),
    }
    with fuzz.Runner("camplace", timeout=30) as runner:
        for name, data in cases.items():
            (tmp_path / name).write_bytes(data)
            out = runner.read(tmp_path / name)
            assert not out.bad, (name, out)
            if out.kind == "error":
                assert out.text.startswith(f"{name}: ")


def _real_cases():
    names = {"gait-raw.c3d", "Eb015pr.c3d", "CB_Static0001.c3d", "MH_Dynamic_BF08.c3d", "Walk1.c3d", "marche281.c3d"}
    return [p for p in REAL if p.name in names]


#: Four bit flips in the first parameter block of VER4C3D.c3d that hang ezc3d 1.7.2 (found
#: by the seeded loop): byte 869, the dimension count of SUBJECTS:DISPLAY_SETS, 2 -> 66.
HANG_FLIPS = {622: (73, 75), 869: (2, 66), 994: (32, 34), 1011: (84, 92)}


@pytest.mark.realdata
@skip_no_data
def test_four_bit_flips_that_hang_ezc3d():
    hits = [p for p in REAL if p.name == "VER4C3D.c3d"]
    if not hits:
        pytest.skip("VER4C3D.c3d not found")
    buf = bytearray(hits[0].read_bytes())
    for at, (was, now) in HANG_FLIPS.items():
        assert buf[at] == was and bin(was ^ now).count("1") == 1
        buf[at] = now
    assert refusal(bytes(buf), "VER4C3D.c3d") == (
        "VER4C3D.c3d: cannot read: SUBJECTS:DISPLAY_SETS (byte 852): 66 dimensions, expected 0 to 7"
    )


@pytest.mark.realdata
@skip_no_data
@pytest.mark.parametrize("path", _real_cases(), ids=lambda p: p.name)
def test_campaign_findings_on_real_files(tmp_path, path):
    """The five findings on real files of several vendors, mutated in a tmp dir."""
    buf = path.read_bytes()
    cases = {
        "ff": fuzz.fill_parameters(buf),
        "labels255": fuzz.set_dimensions(buf, "POINT", "LABELS", 255),
        "labels7": fuzz.set_dimension_count(buf, "POINT", "LABELS", 7),
    }
    for name, data in cases.items():
        refusal(data, f"{name}.c3d")
    rng = np.random.default_rng(11)
    with fuzz.Runner("camplace", timeout=30) as runner:
        for k in range(6):
            mutated = fuzz.random_bytes(buf, rng, 2) if k % 2 else fuzz.bit_flips(buf, rng, 4)
            (tmp_path / f"m{k}.c3d").write_bytes(mutated)
            out = runner.read(tmp_path / f"m{k}.c3d")
            assert not out.bad, (k, out)


# ============================================================================ regular files only


def one_line(path) -> str:
    with pytest.raises(C3DError) as e:
        load_trial(path)
    assert "\n" not in str(e.value)
    return str(e.value)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_fifo_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "x.c3d")
    with fuzz.Runner("camplace", timeout=20) as runner:  # a FIFO opened for reading would block
        out = runner.read(tmp_path / "x.c3d")
    assert (out.kind, out.text) == ("error", "x.c3d: cannot read: is a FIFO (named pipe), not a regular file")
    assert one_line(tmp_path / "x.c3d") == "x.c3d: cannot read: is a FIFO (named pipe), not a regular file"


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero here")
def test_link_to_dev_zero_is_refused(tmp_path):
    (tmp_path / "x.c3d").symlink_to("/dev/zero")
    assert one_line(tmp_path / "x.c3d") == "x.c3d: cannot read: is a character device, not a regular file"


def test_directory_and_link_to_directory(tmp_path):
    (tmp_path / "d.c3d").mkdir()
    (tmp_path / "l.c3d").symlink_to(tmp_path / "d.c3d")
    assert one_line(tmp_path / "d.c3d") == "d.c3d: cannot read: is a directory"
    assert one_line(tmp_path / "l.c3d") == "l.c3d: cannot read: is a directory"


def test_socket_and_dangling_link(tmp_path):
    (tmp_path / "gone.c3d").symlink_to(tmp_path / "nothing")
    assert one_line(tmp_path / "gone.c3d") == "gone.c3d: cannot read: no such file"
    path = tmp_path / "s.c3d"
    if len(str(path)) > 100:
        pytest.skip("socket path too long")
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(path))
        assert stat.S_ISSOCK(os.stat(path).st_mode)
        assert one_line(path) == "s.c3d: cannot read: is a socket, not a regular file"


def test_a_regular_file_is_read_once_and_no_further_than_its_size(tmp_path, generated, monkeypatch):
    path = tmp_path / "g.c3d"
    path.write_bytes(generated)
    asked = []
    real_read = os.read

    def counting_read(fd, n):
        asked.append(n)
        return real_read(fd, n)

    monkeypatch.setattr(os, "read", counting_read)
    with c3d.reading._open_regular(path, "g.c3d") as (fd, buf):
        assert buf == generated
    assert sum(asked) == len(generated)


# ============================================================================ SGI/MIPS


def test_generated_big_endian_file_round_trips(tmp_path):
    rng = np.random.default_rng(5)
    pos = walk(n_frames=30, n_markers=3, seed=5)
    pos[4, 1] = np.nan
    words = np.array([[fourth_word(int(m), 7) for m in row] for row in rng.integers(1, 128, size=(30, 3))], float)
    words[4, 1] = -1.0
    intel = write_c3d(tmp_path / "le.c3d", ["RASI", "LASI", "SACR"], pos, fourth_words=words)
    (tmp_path / "be.c3d").write_bytes(to_sgi_mips(intel.read_bytes()))
    a, b = load_trial(intel), load_trial(tmp_path / "be.c3d")
    assert parse_header((tmp_path / "be.c3d").read_bytes()).processor == "mips"
    assert b.labels == a.labels == ("RASI", "LASI", "SACR")
    np.testing.assert_array_equal(b.positions, a.positions)
    assert not b.valid[4, 1]
    np.testing.assert_array_equal(b.camera_mask, a.camera_mask)
    assert (b.rate, b.units) == (a.rate, a.units)
    info = c3d.trial_info(tmp_path / "be.c3d")
    assert info.format == "SGI/MIPS REAL" and info.mask_kind == "per-sample mask"


@pytest.mark.realdata
@skip_no_data
@pytest.mark.parametrize("key", ["i", "r"])
def test_sgi_mips_real_files_load_like_intel(key):
    mips = [p for p in REAL if p.name == f"Eb015s{key}.c3d"]
    intel = [p for p in REAL if p.name == f"Eb015p{key}.c3d"]
    if not (mips and intel):
        pytest.skip("Eb015 files not found")
    a, b = load_trial(intel[0]), load_trial(mips[0])
    assert b.labels == a.labels and len(b.labels) == 26
    np.testing.assert_array_equal(b.valid, a.valid)
    np.testing.assert_allclose(b.positions, a.positions, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(b.camera_mask, a.camera_mask)
    assert (b.rate, b.units, b.first_frame) == (a.rate, a.units, a.first_frame)


@pytest.mark.realdata
@skip_no_data
@pytest.mark.parametrize("path", REAL, ids=lambda p: p.relative_to(REAL_DATA).as_posix())
def test_own_reader_agrees_with_ezc3d(path):
    """camplace's parameter walker and data reader give the trial ezc3d gives."""
    buf = path.read_bytes()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CamplaceWarning)
        raw_ez = c3d.read_raw(path)
        raw_own = reading.parse_raw(buf, path.name, str(path))
        a, _ = c3d.parse_trial(raw_ez)
        b, _ = c3d.parse_trial(raw_own)
    for field in ("labels", "units", "rate", "scale", "groups", "declares_model_outputs", "manufacturer", "notes"):
        assert getattr(raw_own, field) == getattr(raw_ez, field), field
    assert b.labels == a.labels
    np.testing.assert_array_equal(b.positions, a.positions)
    assert (a.camera_mask is None) == (b.camera_mask is None)


@pytest.mark.realdata
@skip_no_data
def test_every_parameter_of_the_walk_equals_ezc3d():
    """Every parameter of every Intel and DEC file, as walked by camplace, equals ezc3d's."""
    import ezc3d

    compared, differ = 0, []
    for path in REAL:
        buf = path.read_bytes()
        header = parse_header(buf)
        if header.processor == "mips":
            continue
        ez = ezc3d.c3d(str(path))["parameters"]
        for group, params in parse_parameters(buf, header).groups.items():
            for name, p in params.items():
                if (group, name) == ("POINT", "FRAMES"):
                    continue  # ezc3d rewrites it with the frames it read (kyowadengyo: 145, not 152)
                mine, theirs = p.value(header.processor), ez[group][name]["value"]
                if isinstance(theirs, list):
                    same = mine == theirs
                else:
                    theirs = np.asarray(theirs, dtype=float).ravel(order="F")
                    same = theirs.shape == mine.shape and np.allclose(mine, theirs, rtol=1e-6, equal_nan=True)
                compared += 1
                if not same:
                    differ.append((path.name, p.key))
    assert compared > 1500 and not differ, differ[:5]


# ============================================================================ seeded mutation loop


def _loop(tmp_path, files, n_cases, seed):
    results = fuzz.campaign(files, n_cases, seed, tmp_path / "cases", modes=("camplace",), timeout=30)
    bad = [(name, what, out["camplace"]) for name, what, out in results if out["camplace"].bad]
    assert not bad, bad[:5]
    kinds = {out["camplace"].kind for _, _, out in results}
    assert "error" in kinds  # the mutations did damage something
    return results


def test_seeded_mutations_of_a_generated_file(tmp_path):
    path = write_c3d(tmp_path / "gen.c3d", ["RASI", "LASI", "SACR", "RKNE"], walk(n_markers=4))
    mips = tmp_path / "mips.c3d"  # read by camplace alone: its own reader meets the damage
    mips.write_bytes(to_sgi_mips(path.read_bytes()))
    _loop(tmp_path, [path, mips], 40, seed=20)


@pytest.mark.slow
@pytest.mark.realdata
@skip_no_data
def test_seeded_mutations_of_every_real_file(tmp_path):
    _loop(tmp_path, REAL, 1000, seed=21)


def test_a_large_file_that_is_not_c3d_is_not_read_whole(tmp_path, monkeypatch):
    path = tmp_path / "big.c3d"
    with open(path, "wb") as f:
        f.truncate(1 << 30)  # 1 GiB of zeros (sparse): byte 2 is not 0x50
    asked = []
    real_read = os.read
    monkeypatch.setattr(os, "read", lambda fd, n: asked.append(n) or real_read(fd, n))
    assert one_line(path) == "big.c3d: cannot read: not a C3D file (byte 2 is 0x00, expected 0x50)"
    assert sum(asked) <= 1 << 24
