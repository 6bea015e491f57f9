"""Read a calibration file whatever its vendor: detect, read, settle the convention, convert.

The steps, each done once for all three formats:

1. read at most :data:`~camplace.config.schema.MAX_FILE_BYTES` of a regular file;
2. decode it (UTF-8, or UTF-16 with a byte-order mark that fits the text);
3. parse it as XML with document type and entity declarations refused;
4. recognise the vendor by the root element (never by the file's suffix);
5. let the vendor module pull out raw numbers (:class:`~.common.RawCamera`);
6. convert units (Vicon and QTM millimetres, Motive metres) and rotate the file's up axis
   into the lab's (:func:`~.common.up_rotation`);
7. settle which way the rotations go and which way the cameras look on the data
   (:func:`decide_convention`): every motion-capture camera looks into the capture volume;
8. keep the active marker cameras, leave out reference video and inactive cameras (and
   cameras without a usable calibration) with a note each.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence

import numpy as np

from camplace.config import schema
from camplace.errors import CamplaceWarning, ConfigError
from camplace.io.calibration import optitrack, qualisys, vicon
from camplace.io.calibration.common import (
    CONVENTIONS,
    MARKER,
    UNITS,
    CalibratedCamera,
    Calibration,
    CalibrationError,
    RawCamera,
    VendorData,
    Where,
    check_physical,
    decode,
    local,
    parse_xml,
    up_rotation,
)
from camplace.io.yamlfile import read_bounded

__all__ = ["load_calibration", "parse_calibration", "decide_convention", "LOOK_LIMIT_DEG"]

#: A camera looks into the volume when its optical axis is within this angle of the
#: direction to the volume's centre [degrees].  Wide on purpose: the centre of the camera
#: positions sits at camera height while cameras tilt down towards the floor.
LOOK_LIMIT_DEG = 80.0

#: Two readings are told apart when the second makes a quarter of the cameras fewer look
#: into the volume, or lowers the mean cosine between optical axes and the directions to
#: the centre by more than this.
CLOSE_COSINE = 0.2

_KINDS = "a Vicon .xcp (root <Cameras>), a Qualisys calibration (<calibration>) or an OptiTrack .mcal (<calibrationProfile>)"


def load_calibration(
    path,
    *,
    up: str = "z",
    units: str | None = None,
    convention: str | None = None,
    target: Sequence[float] | None = None,
    source_up: str | None = None,
) -> Calibration:
    """Read a Vicon ``.xcp``, Qualisys ``.qca.txt`` / XML or OptiTrack ``.mcal`` file.

    The format is recognised by its content, not its suffix.  Every decision (format,
    units, axes, the reading of the rotations and why, each camera left out and why) is a
    line of :attr:`Calibration.notes`; doubtful ones are also a
    :class:`~camplace.errors.CamplaceWarning`.

    Parameters
    ----------
    path : str or os.PathLike
        The calibration file (a regular file of at most ``schema.MAX_FILE_BYTES``).
    up : {"x", "y", "z"}
        The lab's up axis; the file's own (Z for Vicon and QTM, Y for Motive) is rotated
        into it by a quarter turn that keeps the third axis (:func:`~.common.up_rotation`).
    units : {"m", "cm", "mm"}, optional
        The unit of the file's positions, when it is not the vendor's usual one
        (millimetres for Vicon and QTM, metres for Motive).
    convention : str, optional
        A key of :data:`~.common.CONVENTIONS` to use instead of deciding on the data.
    target : (3,) array_like, optional
        The capture volume's centre [m] in lab coordinates (e.g. the centroid of a
        trial's markers); by default the centroid of the camera positions.
    source_up : {"x", "y", "z"}, optional
        The file's up axis, when it is not the vendor's usual one.

    Returns
    -------
    Calibration
        Positions [m] and rotations (camera to lab, OpenCV camera frame) in lab axes.

    Raises
    ------
    CalibrationError
        One line naming the file (and the camera): not a regular file, too big, not a
        calibration (a C3D, a YAML file, other XML), malformed XML, a wrong byte-order mark,
        a missing or non-numeric attribute, NaN, a zero focal length, duplicate camera ids,
        no camera left, or cameras that mostly look away from the volume under every reading.
    """
    source = os.fspath(path)
    try:
        data = read_bounded(source, "a calibration file")
    except ConfigError as e:
        raise CalibrationError(str(e)) from None
    return parse_calibration(data, source, up=up, units=units, convention=convention, target=target, source_up=source_up)


def parse_calibration(
    data: bytes | str,
    source: str = "<calibration>",
    *,
    up: str = "z",
    units: str | None = None,
    convention: str | None = None,
    target: Sequence[float] | None = None,
    source_up: str | None = None,
) -> Calibration:
    """:func:`load_calibration` from the file's bytes (or text); ``source`` names it in messages."""
    _check_choice(up, "xyz", "up", source)
    if source_up is not None:
        _check_choice(source_up, "xyz", "source_up", source)
    if units is not None:
        _check_choice(units, tuple(UNITS), "units", source)
    if convention is not None:
        _check_choice(convention, tuple(CONVENTIONS), "convention", source)
    text = data if isinstance(data, str) else decode(data, source)
    root = parse_xml(text, source)
    vendor = _vendor(root, source)
    raw = vendor.read(root, source)
    return _assemble(raw, source, up=up, units=units or raw.units, convention=convention, target=target, source_up=source_up or raw.up)


def _check_choice(value, choices, name: str, source: str) -> None:
    if value not in choices:
        raise CalibrationError(f"{source}: {name}={value!r} is not one of {', '.join(map(repr, choices))}; expected one of them")


def _vendor(root, source: str):
    if vicon.detect(root):
        return vicon
    if optitrack.detect(root):
        return optitrack
    if qualisys.find(root) is not None:
        return qualisys
    raise CalibrationError(f"{source}: is XML with root element <{local(root.tag)}>, not a calibration; expected {_KINDS}")


# ----------------------------------------------------------------------------- assembling


def _assemble(raw: VendorData, source: str, *, up: str, units: str, convention: str | None, target, source_up: str) -> Calibration:
    notes = [
        f"format: {raw.what}; positions in {units}, {source_up.upper()} up"
        + ("" if source_up == up else f", rotated into the lab's {up.upper()} up ({_axes_note(source_up, up)})")
    ]
    notes += raw.notes
    doubts = list(raw.warnings)
    if not raw.cameras:
        raise CalibrationError(f"{source}: holds no camera; expected {raw.what} with at least one camera")
    if len(raw.cameras) > schema.MAX_CAMERAS:
        raise CalibrationError(f"{source}: holds {len(raw.cameras):,} cameras; expected at most {schema.MAX_CAMERAS} (schema.MAX_CAMERAS)")
    for cam in raw.cameras:  # before any arithmetic on their numbers
        check_physical(cam, units, Where(source))
    _unique_ids(raw.cameras, source)
    _unique_names(raw.cameras)

    used, spare = [], []
    for cam in raw.cameras:
        if not cam.usable:
            notes.append(f"camera {cam.name} ({cam.id}) left out: {cam.why}")
        elif cam.kind != MARKER:
            notes.append(f"camera {cam.name} ({cam.id}) left out: a reference video camera (tracks no markers)")
            spare.append(cam)
        elif not cam.active:
            notes.append(f"camera {cam.name} ({cam.id}) left out: inactive in the calibration")
            spare.append(cam)
        else:
            used.append(cam)
    if not used:
        raise CalibrationError(
            f"{source}: no camera left to use ({len(raw.cameras)} read: "
            f"{_why_left_out(raw.cameras)}); expected at least one active, calibrated marker camera"
        )

    turn = up_rotation(source_up, up)
    scale = 1.0 / UNITS[units]
    positions = np.array([turn @ c.position for c in used]) * scale
    matrices = np.array([c.rotation for c in used])
    reference, about = _reference(positions, target, source)
    chosen, lines, doubt = decide_convention(
        positions, matrices, turn, reference, raw.preferred, names=[c.name for c in used], forced=convention, about=about, source=source
    )
    notes += lines
    doubts += doubt
    _check_spread(positions, units, source, doubts)

    cameras = tuple(_calibrated(c, raw.vendor, turn, scale, chosen) for c in used)
    left_out = tuple(_calibrated(c, raw.vendor, turn, scale, chosen) for c in spare)
    notes += [f"warning: {d}" for d in doubts]
    for message in doubts:
        warnings.warn(message, CamplaceWarning, stacklevel=4)
    return Calibration(cameras, raw.vendor, source, chosen, up, left_out, tuple(notes))


def _axes_note(source_up: str, up: str) -> str:
    turn = up_rotation(source_up, up)
    parts = []
    for i, axis in enumerate("xyz"):
        j = int(np.flatnonzero(np.abs(turn[:, i]) > 0.5)[0])
        parts.append(f"{axis} -> {'-' if turn[j, i] < 0 else ''}{'xyz'[j]}")
    return ", ".join(parts)


def _why_left_out(cameras: list[RawCamera]) -> str:
    reasons = []
    for cam in cameras[:5]:
        why = cam.why if not cam.usable else ("a reference video camera" if cam.kind != MARKER else "inactive")
        reasons.append(f"{cam.name} {why}")
    return ", ".join(reasons) + (", ..." if len(cameras) > 5 else "")


def _unique_ids(cameras: list[RawCamera], source: str) -> None:
    seen: dict[str, str] = {}
    for cam in cameras:
        if cam.id in seen:
            raise CalibrationError(f"{source}: camera {cam.name}: id {cam.id} is also camera {seen[cam.id]}'s; expected each camera once")
        seen[cam.id] = cam.name


def _unique_names(cameras: list[RawCamera]) -> None:
    # Names come from user-editable fields (Vicon NAME/USERID, Motive CameraID): make them unique.
    taken: set[str] = set()
    for cam in cameras:
        if cam.name in taken:
            cam.name = f"{cam.name}_{cam.id}"
        taken.add(cam.name)


def _reference(positions: np.ndarray, target, source: str) -> tuple[np.ndarray | None, str]:
    if target is not None:
        point = np.asarray(target, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise CalibrationError(f"{source}: target={target!r} is not a point; expected 3 finite coordinates [m]")
        return point, "the given volume centre"
    if len(positions) < 2 or np.ptp(positions, axis=0).max() < 1e-6:
        return None, "the centre of the cameras"
    return positions.mean(axis=0), "the centre of the camera positions"


def _check_spread(positions: np.ndarray, units: str, source: str, doubts: list[str]) -> None:
    if len(positions) < 2:
        return
    span = float(np.linalg.norm(np.ptp(positions, axis=0)))
    if not 0.5 <= span <= 100.0:
        doubts.append(
            f"{source}: the cameras span {span:.3g} m with positions read in {units}; "
            f"expected a few metres (if the file is in other units, give units=)"
        )


def _frame(matrix: np.ndarray, convention: str) -> np.ndarray:
    """Camera to file-world rotation, OpenCV camera frame (looking along +z), of a file matrix."""
    camera_to_world, look = CONVENTIONS[convention]
    rotation = matrix if camera_to_world else matrix.T
    # Looking along -z: turn the frame 180° about its x axis so the optical axis is +z
    # (OpenGL -> OpenCV); the frame stays right-handed.
    return rotation * np.array([1.0, look, look])


def _axes(matrices: np.ndarray, turn: np.ndarray, convention: str) -> np.ndarray:
    return np.array([turn @ _frame(m, convention)[:, 2] for m in matrices])


def decide_convention(
    positions: np.ndarray,
    matrices: np.ndarray,
    turn: np.ndarray,
    reference: np.ndarray | None,
    preferred: Sequence[str],
    *,
    names: Sequence[str],
    forced: str | None = None,
    about: str = "the centre of the camera positions",
    source: str = "<calibration>",
) -> tuple[str, list[str], list[str]]:
    """Which reading of the file's rotations makes the cameras look into the volume.

    Parameters
    ----------
    positions : (n, 3) ndarray
        Camera centres [m] in lab axes.
    matrices : (n, 3, 3) ndarray
        The rotation matrices as written in the file (file axes).
    turn : (3, 3) ndarray
        File axes -> lab axes.
    reference : (3,) ndarray or None
        The volume's centre [m] in lab axes (None: cannot be known, e.g. one camera).
    preferred : sequence of str
        The vendor's conventions, most likely first: the choice when the data cannot decide.
    names : sequence of str
        The cameras' names, for messages.
    forced : str, optional
        A convention to use whatever the data says (still checked).

    Returns
    -------
    convention, notes, warnings
        The key of :data:`~.common.CONVENTIONS` chosen, the lines that explain it, and the
        doubts to warn about.

    Raises
    ------
    CalibrationError
        When most cameras look away from the volume under every reading.
    """
    n = len(positions)
    limit = math.cos(math.radians(LOOK_LIMIT_DEG))
    if reference is None:
        chosen = forced or preferred[0]
        why = "given" if forced else "the vendor's usual reading"
        return (
            chosen,
            [f"convention: {_describe(chosen)} ({why}; with a single camera position the data cannot decide)"],
            (
                []
                if forced
                else [
                    f"{source}: the data cannot decide which way the rotations go (one camera position); "
                    f"used {chosen}, the vendor's usual reading"
                ]
            ),
        )
    towards = reference - positions
    distance = np.linalg.norm(towards, axis=1)
    towards = np.divide(towards, distance[:, None], out=np.zeros_like(towards), where=distance[:, None] > 1e-9)
    cosines = {c: np.einsum("ij,ij->i", _axes(matrices, turn, c), towards) for c in CONVENTIONS}
    inside = {c: int(np.count_nonzero(cos > limit)) for c, cos in cosines.items()}
    rank = {c: i for i, c in enumerate(preferred)}
    order = sorted(CONVENTIONS, key=lambda c: (-inside[c], rank.get(c, len(rank))))
    best = order[0]
    chosen = forced or best
    lines, doubts = [], []
    score = f"{inside[chosen]} of {n} cameras look within {LOOK_LIMIT_DEG:g}° of {about}"
    if forced:
        lines.append(f"convention: {_describe(chosen)} (given): {score}")
    else:
        axes = {c: _axes(matrices, turn, c) for c in CONVENTIONS}
        rivals = [c for c in order[1:] if not np.allclose(axes[c], axes[best], atol=1e-6)]
        runner = rivals[0] if rivals else None
        lines.append(
            f"convention: {_describe(best)}, decided on the data: {score}"
            + (f", {inside[runner]} under the next best reading ({runner})" if runner else " (every reading gives the same optical axes)")
        )
        mean = {c: float(np.mean(cos)) for c, cos in cosines.items()}
        rival = next((c for c in rivals if inside[c] >= inside[best] - n / 4 and mean[c] > mean[best] - CLOSE_COSINE), None)
        if rival is not None:
            doubts.append(
                f"{source}: the data cannot decide which way the rotations go ({inside[best]} of {n} "
                f"cameras look into the volume as {best}, {inside[rival]} as {rival}); used {best}, "
                + ("under which more look in" if inside[best] > inside[rival] else "the vendor's usual reading")
                + " (give convention= to choose)"
            )
    if 2 * inside[chosen] <= n:  # not even a majority looks in
        if not forced:
            raise CalibrationError(
                f"{source}: the cameras mostly look away from the capture volume under every reading of the "
                f"rotations (at best {inside[best]} of {n} look within {LOOK_LIMIT_DEG:g}° of {about}, as {best}); "
                f"expected cameras that look into the volume (is the file from this lab? give target= or convention=)"
            )
        doubts.append(f"{source}: with the given convention {chosen} only {inside[chosen]} of {n} cameras look into the volume")
    away = [f"{names[i]} ({math.degrees(math.acos(max(-1.0, min(1.0, c)))):.0f}°)" for i, c in enumerate(cosines[chosen]) if not c > limit]
    if away and 2 * inside[chosen] > n:
        doubts.append(
            f"{source}: camera{'s' if len(away) > 1 else ''} {', '.join(away)} look{'' if len(away) > 1 else 's'} "
            f"away from {about} (more than {LOOK_LIMIT_DEG:g}° off)"
        )
    return chosen, lines, doubts


def _describe(convention: str) -> str:
    camera_to_world, look = CONVENTIONS[convention]
    way = "camera to lab" if camera_to_world else "lab to camera"
    return f"{convention} (the file's rotations map {way}; the camera looks along its {'+' if look > 0 else '-'}z axis)"


def _calibrated(cam: RawCamera, vendor: str, turn: np.ndarray, scale: float, convention: str) -> CalibratedCamera:
    fx, fy = cam.focal_px
    return CalibratedCamera(
        name=cam.name,
        id=cam.id,
        vendor=vendor,
        position=turn @ cam.position * scale,
        rotation=turn @ _frame(cam.rotation, convention),
        focal_px=cam.focal_px,
        sensor_px=cam.sensor_px,
        principal_point=cam.principal_point,
        pixel_aspect=fx / fy,
        residual_mm=cam.residual_mm,
        residual_px=cam.residual_px,
        kind=cam.kind,
        active=cam.active,
    )
