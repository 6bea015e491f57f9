"""Committed generated files against a fresh run of their script, on any CPU.

A script's floating-point maths may differ in the last bit from one CPU to another (the
vector code numpy picks), so a regenerated file need not match the committed one byte
for byte.  These checks read both and compare what they hold: the text with its numbers
masked exactly, the numbers to the digits written, and the values camplace reads from
them within a tolerance far above floating-point error and far below anything that
matters (a micrometre, a millionth of a rotation, a thousandth of a pixel).
"""

from __future__ import annotations

import re

import numpy as np

#: A decimal number in a text (sign, digits, fraction, exponent).
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def masked(text: str) -> str:
    """``text`` with every number replaced by ``#``."""
    return NUMBER.sub("#", text)


def _decimals(word: str) -> int:
    mantissa, _, exponent = word.lower().partition("e")
    shown = len(mantissa.partition(".")[2])
    return shown - int(exponent or 0)


def assert_same_text(new: str, old: str, name: str) -> None:
    """The same text but for the numbers' last digits: equal once the numbers are masked,
    and each number equal to one unit in the last decimal written (or to 1e-9 relative)."""
    assert masked(new) == masked(old), f"{name}: the text differs (numbers aside)"
    a, b = NUMBER.findall(new), NUMBER.findall(old)
    for k, (x, y) in enumerate(zip(a, b)):
        fx, fy = float(x), float(y)
        tol = max(1e-9 * max(abs(fx), abs(fy)), 1.01 * 10.0 ** -max(_decimals(x), _decimals(y)))
        assert abs(fx - fy) <= tol, f"{name}: number {k + 1} is {x}, was {y}"


def assert_same_calibration(new: bytes, old: bytes, name: str) -> None:
    """Two calibration files hold the same cameras: the text (numbers aside, byte-order
    mark included), and the cameras as camplace's reader returns them."""
    from camplace.io.calibration import parse_calibration
    from camplace.io.calibration.common import decode

    assert new[:2] == old[:2], f"{name}: the first bytes (a byte-order mark) differ"
    assert_same_text(decode(new, name), decode(old, name), name)
    got, want = parse_calibration(new, name), parse_calibration(old, name)
    assert (got.vendor, got.convention, got.up) == (want.vendor, want.convention, want.up), name
    assert [masked(n) for n in got.notes] == [masked(n) for n in want.notes], name
    for new_cams, old_cams in ((got.cameras, want.cameras), (got.left_out, want.left_out)):
        assert [(c.name, c.id, c.kind, c.active) for c in new_cams] == [(c.name, c.id, c.kind, c.active) for c in old_cams], name
        for c, w in zip(new_cams, old_cams):
            where = f"{name}: {c.name}"
            np.testing.assert_allclose(c.position, w.position, rtol=0, atol=1e-6, err_msg=where)  # 1 µm
            np.testing.assert_allclose(c.rotation, w.rotation, rtol=0, atol=1e-5, err_msg=where)
            np.testing.assert_allclose(c.focal_px, w.focal_px, rtol=1e-6, atol=1e-3, err_msg=where)
            np.testing.assert_allclose(c.principal_point, w.principal_point, rtol=0, atol=1e-3, err_msg=where)
            np.testing.assert_array_equal(c.sensor_px, w.sensor_px, err_msg=where)
            np.testing.assert_allclose(
                [c.pixel_aspect, c.residual_mm, c.residual_px],
                [w.pixel_aspect, w.residual_mm, w.residual_px],
                rtol=1e-6,
                atol=1e-6,
                err_msg=where,
            )


def read_c3d(path):
    """Labels, points (n_frames, n_points, 3) in file units, residuals and parameters of a
    C3D file, as ezc3d reads them."""
    import ezc3d

    c = ezc3d.c3d(str(path))
    xyz = np.transpose(c["data"]["points"][:3], (2, 1, 0))
    residuals = c["data"]["meta_points"]["residuals"][0].T
    return c["parameters"]["POINT"]["LABELS"]["value"], xyz, residuals, c["parameters"]


def _parameters(params) -> dict:
    """{(group, parameter): value}; the EZC3D group (the writing library's version) left out."""
    return {
        (g, p): v["value"]
        for g, group in params.items()
        if isinstance(group, dict) and g != "EZC3D"
        for p, v in group.items()
        if isinstance(v, dict) and "value" in v
    }


def assert_same_c3d(new, old, name: str) -> None:
    """Two C3D files hold the same trial: labels, the residual words exactly, points to a
    micrometre (file units: mm), every parameter (numbers to 1e-6 relative) but ezc3d's
    own."""
    labels_new, xyz_new, res_new, params_new = read_c3d(new)
    labels_old, xyz_old, res_old, params_old = read_c3d(old)
    assert labels_new == labels_old, name
    np.testing.assert_array_equal(res_new, res_old, err_msg=name)
    np.testing.assert_allclose(xyz_new, xyz_old, rtol=0, atol=1e-3, equal_nan=True, err_msg=name)
    a, b = _parameters(params_new), _parameters(params_old)
    assert a.keys() == b.keys(), f"{name}: parameters {sorted(set(a) ^ set(b))}"
    for key, value in b.items():
        got = a[key]
        if isinstance(value, np.ndarray) and value.dtype.kind in "fiu":
            np.testing.assert_allclose(got, value, rtol=1e-6, atol=1e-9, err_msg=f"{name}: {key}")
        else:
            assert got == value or (isinstance(got, np.ndarray) and np.array_equal(got, value)), f"{name}: {key}"
