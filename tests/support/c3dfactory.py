"""Build small C3D files with ezc3d for tests (no third-party data in the repo)."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

BLOCK = 512


def write_c3d(
    path,
    labels,
    positions,
    *,
    rate: float = 100.0,
    units: str = "mm",
    residuals=None,
    groups: dict | None = None,
    labels2=None,
    parameters: dict | None = None,
    first_frame: int | None = None,
    fourth_words=None,
) -> Path:
    """Write ``positions`` (n_frames, n_markers, 3), in ``units``, to a C3D file.

    NaN positions are written as gaps.  ``groups`` adds POINT parameters such as
    ``{"ANGLES": ["LKneeAngles"]}``.  ``residuals`` (n_frames, n_markers) overrides the
    residual written for each sample (negative = invalid).  ``labels2`` writes the labels
    past the first 255 into POINT:LABELS2.

    ``parameters`` adds whole groups, ``{"MANUFACTURER": {"COMPANY": ["Qualisys"]}}``
    (ezc3d 1.7.2 aborts the process when writing COMPANY "Vicon" without a TRIAL group).
    ``first_frame`` (1-based) is written into the header.  ``fourth_words``
    (n_frames, n_markers) overwrites the stored fourth word of every sample with these
    raw values (the file is REAL, so each is stored as a float32), bypassing ezc3d,
    which swaps the residual and camera-mask bytes.
    """
    import ezc3d

    positions = np.asarray(positions, dtype=float)
    n_frames, n_markers, _ = positions.shape
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [float(rate)]
    labels = list(labels)
    if labels2 is None and len(labels) > 255:
        labels, labels2 = labels[:255], labels[255:]
    c["parameters"]["POINT"]["LABELS"]["value"] = labels
    if labels2:
        c.add_parameter("POINT", "LABELS2", list(labels2))
    c.add_parameter("POINT", "UNITS", [units])
    for name, values in (groups or {}).items():
        c.add_parameter("POINT", name, list(values))
    for group, params in (parameters or {}).items():
        for name, values in params.items():
            c.add_parameter(group, name, list(values))
    pts = np.ones((4, n_markers, n_frames))
    pts[:3] = np.transpose(positions, (2, 1, 0))
    c["data"]["points"] = pts
    if residuals is not None:
        res = np.asarray(residuals, dtype=float).T[None]
        c["data"]["meta_points"] = {"residuals": res, "camera_masks": np.zeros((7, n_markers, n_frames), dtype=bool)}
    path = Path(path)
    c.write(str(path))
    if first_frame is not None:
        patch_first_frame(path, first_frame, n_frames)
    if fourth_words is not None:
        patch_fourth_words(path, fourth_words)
    return path


def _layout(buf: bytes) -> tuple[int, int, int]:
    """(data offset [bytes], points per frame, analog values per frame) of an Intel REAL file."""
    words = struct.unpack("<12H", buf[:24])
    return (words[8] - 1) * BLOCK, words[1], words[2]


def patch_first_frame(path, first_frame: int, n_frames: int) -> None:
    """Set the header's first and last frame (1-based) of a file ezc3d wrote."""
    buf = bytearray(Path(path).read_bytes())
    struct.pack_into("<HH", buf, 6, first_frame, first_frame + n_frames - 1)
    Path(path).write_bytes(bytes(buf))


def patch_fourth_words(path, words) -> None:
    """Overwrite the fourth word of every point sample with ``words`` (n_frames, n_points)."""
    buf = bytearray(Path(path).read_bytes())
    start, n_points, n_analog = _layout(buf)
    words = np.asarray(words, dtype="<f4")
    frame = (4 * n_points + n_analog) * 4
    for f in range(words.shape[0]):
        for j in range(n_points):
            struct.pack_into("<f", buf, start + f * frame + (4 * j + 3) * 4, float(words[f, j]))
    Path(path).write_bytes(bytes(buf))


def fourth_word(mask: int, residual_byte: int) -> int:
    """The C3D-spec fourth word: camera mask in the high byte, residual in the low byte."""
    return (mask & 0x7F) << 8 | (residual_byte & 0xFF)


def _swap(buf: bytearray, at: int, size: int) -> None:
    buf[at : at + size] = buf[at : at + size][::-1]


def to_sgi_mips(buf: bytes) -> bytes:
    """The same file as SGI/MIPS (processor type 86): every 16-bit word and 32-bit float
    of an Intel file ezc3d wrote, in big-endian order.

    Walks the parameter records itself (name length, group id, name, offset to next;
    for parameters type, dimensions, data, description) so that the conversion does not
    depend on camplace's reader.
    """
    out = bytearray(buf)
    start = (buf[0] - 1) * BLOCK
    assert buf[start + 3] == 84, "expected an Intel file"
    words = struct.unpack("<12H", buf[:24])
    # header: words 2-6, float scale (bytes 12-15), words 9-10, float rate (20-23), the rest words
    for at in (2, 4, 6, 8, 10, 16, 18):
        _swap(out, at, 2)
    for at in (12, 20):
        _swap(out, at, 4)
    for at in range(24, BLOCK, 2):
        _swap(out, at, 2)
    out[start + 3] = 86
    pos = start + 4
    while True:
        n_name = struct.unpack("b", buf[pos : pos + 1])[0]
        if n_name == 0:
            break
        gid = struct.unpack("b", buf[pos + 1 : pos + 2])[0]
        p = pos + 2 + abs(n_name)
        step = struct.unpack("<H", buf[p : p + 2])[0]
        _swap(out, p, 2)
        nxt = p + step
        p += 2
        if gid > 0:
            kind, n_dims = struct.unpack("bB", buf[p : p + 2])
            dims = buf[p + 2 : p + 2 + n_dims]
            p += 2 + n_dims
            count = int(np.prod(list(dims))) if n_dims else 1
            size = abs(kind)
            if size in (2, 4):
                for k in range(count):
                    _swap(out, p + k * size, size)
            p += count * size
        if step == 0:
            break
        pos = nxt
    # data: frames of (4 points + analogs) values, each value reversed
    data = (words[8] - 1) * BLOCK
    size = 4 if struct.unpack("<f", buf[12:16])[0] < 0 else 2
    for at in range(data, len(buf) - size + 1, size):
        _swap(out, at, size)
    return bytes(out)
