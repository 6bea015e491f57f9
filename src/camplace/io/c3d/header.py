"""The C3D header and the data section, bytes -> numbers (no file is opened here).

:func:`parse_header` reads the 512-byte header (and the processor type in the parameter
section's preamble); :func:`read_point_block` reads coordinates and fourth words of the
data section; :func:`decode_fourth_word` splits a fourth word into residual, camera mask
and validity.  Intel (little-endian IEEE), DEC (VAX floats, little-endian integers) and
SGI/MIPS (big-endian IEEE floats and integers) are read alike.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from camplace.errors import C3DError

__all__ = ["BLOCK", "Header", "parse_header", "frames_in_file", "read_point_block", "decode_fourth_word", "numbers"]

BLOCK = 512  # [bytes] C3D block size

_PROCESSORS = {84: "intel", 85: "dec", 86: "mips"}
PROCESSOR_NAMES = {"intel": "Intel", "dec": "DEC (VAX)", "mips": "SGI/MIPS"}


@dataclass(frozen=True)
class Header:
    """What the 512-byte C3D header (and the parameter-section preamble) says.

    ``first_frame``/``last_frame`` are 1-based, as stored.  ``scale`` < 0 means the data
    are 32-bit floats (REAL), > 0 16-bit integers times ``scale``.  ``analog_per_frame``
    is the number of analog values stored after the points of each frame.
    """

    processor: str
    n_points: int
    analog_per_frame: int
    first_frame: int
    last_frame: int
    scale: float
    data_start: int  # block number, 1-based
    rate: float
    param_block: int

    @property
    def is_float(self) -> bool:
        return self.scale < 0

    @property
    def n_frames(self) -> int:
        return max(0, self.last_frame - self.first_frame + 1)

    @property
    def value_size(self) -> int:
        return 4 if self.is_float else 2

    def frame_bytes(self, n_points: int | None = None) -> int:
        n = self.n_points if n_points is None else n_points
        return (4 * n + self.analog_per_frame) * self.value_size


def _dec_to_float(raw: bytes) -> np.ndarray:
    """DEC (VAX F-floating) 32-bit floats -> float64.

    The two 16-bit halves are swapped relative to IEEE and the exponent bias is 128 with
    the hidden bit at 0.5, so the same bit pattern read as IEEE is 4 times too large.
    """
    half = np.frombuffer(raw, dtype="<u2").reshape(-1, 2).astype(np.uint32)
    bits = (half[:, 0] << 16) | half[:, 1]
    exponent = ((bits >> 23) & 0xFF).astype(np.int64)
    mantissa = (bits & 0x7FFFFF).astype(np.float64)
    value = np.ldexp(1.0 + mantissa / 2.0**23, exponent - 129)
    value = np.where(bits >> 31, -value, value)
    return np.where(exponent == 0, 0.0, value)


def numbers(raw: bytes, processor: str, is_float: bool) -> np.ndarray:
    """Stored numbers (16-bit integers or 32-bit floats) -> float64."""
    if is_float:
        if processor == "dec":
            return _dec_to_float(raw)
        return np.frombuffer(raw, dtype="<f4" if processor == "intel" else ">f4").astype(np.float64)
    return np.frombuffer(raw, dtype="<i2" if processor != "mips" else ">i2").astype(np.float64)


def parse_header(buf: bytes, name: str = "file") -> Header:
    """Parse the C3D header of ``buf`` (the whole file, or at least its first blocks).

    Raises :class:`C3DError` naming ``name`` when ``buf`` is not a C3D file.
    """
    if len(buf) == 0:
        raise C3DError(f"{name}: cannot read: file is empty")
    if len(buf) < BLOCK:
        raise C3DError(f"{name}: cannot read: not a C3D file ({len(buf)} bytes, shorter than the 512-byte header)")
    if buf[1] != 0x50:
        raise C3DError(f"{name}: cannot read: not a C3D file (byte 2 is 0x{buf[1]:02X}, expected 0x50)")
    param_block = buf[0]
    if param_block < 2:
        raise C3DError(f"{name}: cannot read: not a C3D file (parameter section at block {param_block})")
    offset = (param_block - 1) * BLOCK
    if len(buf) < offset + 4:
        raise C3DError(f"{name}: cannot read: file is truncated (no parameter section at block {param_block})")
    code = buf[offset + 3]
    if code not in _PROCESSORS:
        raise C3DError(f"{name}: cannot read: not a C3D file (unknown processor type {code} in the parameter section)")
    processor = _PROCESSORS[code]
    words = struct.unpack((">" if processor == "mips" else "<") + "12H", buf[:24])
    scale, rate = numbers(buf[12:16] + buf[20:24], processor, True)
    return Header(
        processor=processor,
        n_points=words[1],
        analog_per_frame=words[2],
        first_frame=words[3],
        last_frame=words[4],
        scale=float(scale),
        data_start=words[8],
        rate=float(rate),
        param_block=param_block,
    )


def frames_in_file(buf: bytes, header: Header, n_points: int | None = None) -> int:
    """Number of whole frames the data section of ``buf`` holds."""
    size = header.frame_bytes(n_points)
    start = (header.data_start - 1) * BLOCK
    if size <= 0 or header.data_start < 1:
        return 0
    return max(0, (len(buf) - start) // size)


def read_point_block(buf: bytes, header: Header, n_frames: int, n_points: int | None = None):
    """Coordinates and fourth words of the first ``n_frames`` frames, straight from bytes.

    Returns
    -------
    xyz : (n_frames, n_points, 3) ndarray
        Coordinates in file units (integers already multiplied by ``scale``); invalid
        samples are left as stored.
    word : (n_frames, n_points) ndarray
        The fourth word as stored (an integer for INT files, a float for REAL files):
        decode it with :func:`decode_fourth_word`.
    """
    n_points = header.n_points if n_points is None else n_points
    frame_values = header.frame_bytes(n_points) // header.value_size
    start = (header.data_start - 1) * BLOCK
    raw = memoryview(buf)[start : start + n_frames * header.frame_bytes(n_points)]  # no copy of the section
    values = numbers(raw, header.processor, header.is_float).reshape(n_frames, frame_values)
    points = values[:, : 4 * n_points].reshape(n_frames, n_points, 4)
    xyz = points[..., :3] if header.is_float else points[..., :3] * header.scale
    return xyz, points[..., 3].copy()


def decode_fourth_word(word, scale: float):
    """Decode C3D fourth words into residual, camera mask and validity.

    Parameters
    ----------
    word : array_like
        Fourth words as stored: 16-bit integers (INT files) or floats (REAL files, whose
        integer value holds the same 16 bits).  Float values from 32768 to 65535 are read
        as the unsigned form of the same 16 bits (Qualisys writes 65535.0 for 0xFFFF, an
        invalid sample).  Values outside -32768 .. 65535 are not fourth words at all
        (Biogesta writes 1.7e38 everywhere): they are valid when positive, with mask 0
        and residual NaN.  NaN and infinities are invalid.
    scale : float
        ``POINT:SCALE``; the residual unit is ``|scale|``.

    Returns
    -------
    residual : ndarray of float
        Residual in file units (``POINT:UNITS``, e.g. mm): low byte times ``|scale|``;
        NaN where invalid or not a fourth word.
    mask : ndarray of uint8
        Cameras that saw the sample (bit 0 = camera 1 ... bit 6 = camera 7): the high
        byte; 0 where invalid.
    valid : ndarray of bool
        The sample is valid (word not negative).

    Examples
    --------
    >>> r, m, v = decode_fourth_word([0x0A05, -1, 0x7F00], 0.1)
    >>> r.round(3).tolist(), m.tolist(), v.tolist()
    ([0.5, nan, 0.0], [10, 0, 127], [True, False, True])
    """
    w = np.asarray(word, dtype=np.float64)
    finite = np.isfinite(w)
    rounded = np.where(finite, np.round(w), 0.0)
    is_word = finite & (rounded >= -32768) & (rounded <= 65535)
    w16 = np.where(is_word, rounded, 0.0).astype(np.int64)
    w16 = np.where(w16 > 32767, w16 - 65536, w16)  # unsigned form of the same 16 bits
    valid = np.where(is_word, w16 >= 0, finite & (w > 0))
    good = is_word & valid
    mask = np.where(good, (w16 >> 8) & 0x7F, 0).astype(np.uint8)
    residual = np.where(good, (w16 & 0xFF) * abs(float(scale)), np.nan)
    return residual, mask, valid
