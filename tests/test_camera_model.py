"""The camera model in lab and layout files: aim (a point or pan/tilt), roll, field of
view (angles or a lens in pixels), range, residual; the lab-wide ``camera:`` default;
round trips (rotation included) and the one-line errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from camplace.errors import ConfigError
from camplace.io.lab import dump_lab, parse_lab
from camplace.io.layout import check_layout, dump_layout, load_layout, parse_layout, save_layout
from camplace.model import (
    Camera,
    CameraModel,
    Layout,
    fov_from_lens,
    look_rotation,
    pan_tilt_rotation,
    rotation_angles,
)

ROOM = "room: {x: [-4.0, 6.0], y: [-4.0, 4.0], z: [0.0, 3.0]}\n"
LAB = parse_lab(ROOM, "lab.yaml")
YLAB = parse_lab("up: y\nroom: {x: [-4.0, 6.0], y: [0.0, 3.0], z: [-4.0, 4.0]}\n", "ylab.yaml")


def same_camera(a: Camera, b: Camera, atol: float = 1e-12) -> bool:
    """Equal cameras, the rotation to ``atol`` (it goes through pan, tilt and roll)."""
    for name in ("name", "surface", "kept", "fov_deg", "max_range", "roll_deg"):
        if getattr(a, name) != getattr(b, name):
            return False
    for name in ("position", "aim", "rotation"):
        x, y = getattr(a, name), getattr(b, name)
        if (x is None) != (y is None) or (x is not None and not np.allclose(x, y, rtol=0, atol=atol)):
            return False
    return a.residual_mm == b.residual_mm or (math.isnan(a.residual_mm) and math.isnan(b.residual_mm))


# ----------------------------------------------------------------------------- geometry


def _orthonormal(r):
    return np.allclose(r.T @ r, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(r), 1.0)


@pytest.mark.parametrize("up", ["x", "y", "z"])
def test_roll_zero_keeps_the_image_rows_level_and_upright(up):
    k = "xyz".index(up)
    for pan, tilt in [(0, 0), (37, -25), (-120, 60), (90, -89.9), (180, 10)]:
        r = pan_tilt_rotation(pan, tilt, 0.0, up)
        assert _orthonormal(r)
        right, down, axis = r.T
        assert abs(right[k]) < 1e-12  # image rows parallel to the floor
        assert down[k] <= 1e-12  # image down points down (or level, looking straight up/down)
        assert math.isclose(math.degrees(math.asin(axis[k])), tilt, abs_tol=1e-9)


def test_pan_and_tilt_are_the_reports_convention():
    from camplace.optimise import installer_info

    cam = Camera("c", [5.0, -3.0, 2.5])
    target = np.array([1.0, 0.5, 1.0])
    info = installer_info(cam, LAB, target)
    r = pan_tilt_rotation(info["pan_deg"], info["tilt_deg"], 0.0, "z")
    d = (target - cam.position) / np.linalg.norm(target - cam.position)
    np.testing.assert_allclose(r[:, 2], d, atol=1e-12)
    np.testing.assert_allclose(look_rotation(cam.position, target, "z"), r, atol=1e-12)


def test_positive_roll_turns_the_camera_clockwise_seen_from_behind():
    level = pan_tilt_rotation(0.0, 0.0, 0.0)  # looking along +x, Z up: right is -y, down is -z
    np.testing.assert_allclose(level, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-15)
    rolled = pan_tilt_rotation(0.0, 0.0, 90.0)
    # turned a quarter clockwise (seen from behind): the image's right now points down
    np.testing.assert_allclose(rolled[:, 0], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(rolled[:, 2], level[:, 2], atol=1e-15)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-179.9, 179.9),
    st.floats(-89.9, 89.9),
    st.floats(-179.9, 179.9),
    st.sampled_from("xyz"),
)
def test_rotation_angles_invert_pan_tilt_rotation(pan, tilt, roll, up):
    r = pan_tilt_rotation(pan, tilt, roll, up)
    back = rotation_angles(r, up)
    np.testing.assert_allclose(pan_tilt_rotation(*back, up=up), r, atol=1e-12)
    assert math.isclose(back[1], tilt, abs_tol=1e-9)


def test_a_calibrations_rotation_of_any_kind_round_trips_through_the_angles():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        q *= np.sign(np.linalg.det(q))  # a proper rotation
        np.testing.assert_allclose(pan_tilt_rotation(*rotation_angles(q)), q, atol=1e-12)


def test_fov_from_lens():
    h, v = fov_from_lens((1000.0, 1000.0), (2000.0, 1000.0))
    assert math.isclose(h, 90.0) and math.isclose(v, 2 * math.degrees(math.atan(0.5)))


def test_camera_orientation_precedence():
    target = np.array([1.0, 0.0, 1.0])
    r = pan_tilt_rotation(10, -5, 3)
    cam = Camera("c", [4.0, 0, 2], aim=[0.0, 2.0, 0.0], rotation=r, roll_deg=40.0)
    np.testing.assert_array_equal(cam.orientation(target), r)  # the rotation wins
    aimed = Camera("c", [4.0, 0, 2], aim=[0.0, 2.0, 0.0], roll_deg=7.0)
    np.testing.assert_allclose(aimed.orientation(target), look_rotation([4, 0, 2], [0, 2, 0], "z", 7.0))
    plain = Camera("c", [4.0, 0, 2])
    np.testing.assert_allclose(plain.optical_axis(target), (target - plain.position) / np.linalg.norm(target - plain.position), atol=1e-15)
    with pytest.raises(ValueError, match="no rotation, aim or target"):
        plain.orientation()
    assert not plain.has_model and aimed.has_model and Camera("c", [0, 0, 0], max_range=3).has_model


# ----------------------------------------------------------------------------- reading


def test_lab_file_camera_model_keys():
    lab = parse_lab(
        ROOM
        + """\
camera: {fov: [60, 45], max_range: 12}
cameras:
  - {name: a, position: [-3.9, 0.3, 2.5], aim: [1, 0, 1], roll: 3, fov: [70, 50]}
  - {name: b, position: [5.9, 0.3, 2.5], aim: {pan: 180, tilt: -30}, focal_px: [1000, 800], sensor_px: [1280, 1024],
     max_range: 9, residual_mm: 0.4}
  - {name: c, position: [1, 3.9, 2.5], roll: -2}
  - {name: d, position: [1, -3.9, 2.5]}
""",
        "lab.yaml",
    )
    assert lab.camera == CameraModel(fov_deg=(60.0, 45.0), max_range=12.0)
    a, b, c, d = lab.cameras
    np.testing.assert_array_equal(a.aim, [1, 0, 1])
    assert a.roll_deg == 3.0 and a.rotation is None and a.fov_deg == (70.0, 50.0) and a.max_range is None
    assert b.aim is None and b.max_range == 9.0 and b.residual_mm == 0.4
    np.testing.assert_allclose(b.rotation, pan_tilt_rotation(180, -30, 0, "z"))
    np.testing.assert_allclose(b.fov_deg, [2 * math.degrees(math.atan(0.64)), 2 * math.degrees(math.atan(0.64))])
    assert c.roll_deg == -2.0 and c.aim is None and c.rotation is None
    assert not d.has_model and math.isnan(d.residual_mm)


def test_lengths_in_the_files_unit():
    lab = parse_lab(
        "units: mm\nroom: {x: [0, 10000], y: [0, 8000], z: [0, 3000]}\ncamera: {max_range: 12000}\n"
        "cameras: [{name: a, position: [100, 100, 2500], aim: [5000, 4000, 1000], max_range: 9000}]\n",
        "mm.yaml",
    )
    assert lab.camera.max_range == 12.0
    np.testing.assert_allclose(lab.cameras[0].aim, [5.0, 4.0, 1.0])
    assert lab.cameras[0].max_range == 9.0


def test_pan_tilt_is_read_with_the_labs_up_axis():
    doc = {"cameras": [{"name": "a", "position": [1, 1, 1], "aim": {"pan": 90, "tilt": 0}}]}
    z = parse_layout(doc, "l.yaml", LAB).cameras[0]
    y = parse_layout(doc, "l.yaml", YLAB).cameras[0]
    none = parse_layout(doc, "l.yaml").cameras[0]
    np.testing.assert_allclose(z.rotation[:, 2], [0, 1, 0], atol=1e-15)  # Z up: pan 90 is +y
    np.testing.assert_allclose(y.rotation[:, 2], [1, 0, 0], atol=1e-15)  # Y up: from z towards x
    np.testing.assert_allclose(none.rotation, z.rotation)  # without a lab: Z up, as the default lab


# ----------------------------------------------------------------------------- round trips


def _model_cameras():
    return (
        Camera(
            "cal1",
            [5.9, -3.9, 2.7],
            surface="x_max",
            kept=True,
            rotation=pan_tilt_rotation(143.2, -31.7, 2.25),
            fov_deg=(61.3, 49.9),
            max_range=11.5,
            residual_mm=0.31,
        ),
        Camera(
            "cal2",
            [-3.9, 3.9, 2.7],
            rotation=look_rotation([-3.9, 3.9, 2.7], [0.4, -0.2, 0.9], "z", -4.5),
            fov_deg=tuple(fov_from_lens((1650.0, 1650.0), (2048.0, 1088.0))),
        ),
        Camera("aimed", [0.5, -3.9, 2.5], aim=[0.5, 1.0, 0.8], roll_deg=1.5, max_range=8.0),
        Camera("rolled", [0.5, 3.9, 2.5], roll_deg=-3.0),
        Camera("down", [1.0, 0.0, 3.0], rotation=pan_tilt_rotation(0.0, -90.0, 33.0)),
        Camera("plain", [-3.9, -3.9, 2.5]),
    )


def test_lab_file_round_trip_keeps_every_cameras_model():
    lab = parse_lab(ROOM, "lab.yaml")
    from dataclasses import replace

    lab = replace(lab, cameras=_model_cameras(), camera=CameraModel(fov_deg=(56.0, 46.0), max_range=12.0))
    text = dump_lab(lab)
    back = parse_lab(text, "dumped")
    assert back.camera == lab.camera
    for a, b in zip(lab.cameras, back.cameras, strict=True):
        assert same_camera(a, b), a.name
    assert dump_lab(back) == text  # written, read and written again: the same text


@pytest.mark.parametrize("lab", [LAB, YLAB, None], ids=["z-up", "y-up", "no lab"])
def test_layout_file_round_trip_keeps_every_cameras_model(tmp_path, lab):
    cams = _model_cameras()
    if lab is YLAB:  # the same cameras in a Y-up room: (x, y, z) -> (x, z, y) with y the height
        cams = tuple(
            Camera(
                c.name,
                c.position[[0, 2, 1]],
                rotation=None if c.rotation is None else pan_tilt_rotation(*rotation_angles(c.rotation, "z"), up="y"),
                aim=None if c.aim is None else c.aim[[0, 2, 1]],
                roll_deg=c.roll_deg,
                fov_deg=c.fov_deg,
                max_range=c.max_range,
                residual_mm=c.residual_mm,
            )
            for c in cams
        )
    layout = Layout(cams, target=[1.0, 0.0, 1.0] if lab is not YLAB else [1.0, 1.0, 0.0], name="cal")
    path = save_layout(layout, tmp_path / "l.yaml", lab)
    back = load_layout(path, lab)
    for a, b in zip(layout.cameras, back.cameras, strict=True):
        assert same_camera(a, b), a.name
    again = tmp_path / "again.yaml"
    save_layout(back, again, lab)
    assert again.read_text() == path.read_text()


def test_a_lab_file_read_as_a_layout_keeps_its_cameras_models(tmp_path):
    p = tmp_path / "lab.yaml"
    p.write_text(ROOM + "cameras: [{name: a, position: [5.9, 0, 2.5], aim: {pan: 180, tilt: -20}, roll: 5, fov: [60, 50]}]\n")
    cam = load_layout(p).cameras[0]
    np.testing.assert_allclose(cam.rotation, pan_tilt_rotation(180, -20, 5))
    assert cam.fov_deg == (60.0, 50.0)


def test_check_layout_accepts_the_model_it_was_read_with():
    doc = {"cameras": [{"name": "a", "position": [1, 1, 1], "aim": {"pan": 10, "tilt": -5}, "fov": [50, 40], "max_range": 7}]}
    layout = parse_layout(doc, "l.yaml")
    assert check_layout(layout, LAB, "l.yaml") is layout


def test_the_dumped_layout_is_plain_yaml_with_the_model():
    import yaml

    text = dump_layout(Layout(_model_cameras()[:1]), LAB)
    entry = yaml.safe_load(text)["cameras"][0]
    assert set(entry["aim"]) == {"pan", "tilt"} and entry["fov"] == [61.3, 49.9]
    assert entry["max_range"] == 11.5 and entry["residual_mm"] == 0.31 and "roll" in entry


# ----------------------------------------------------------------------------- errors

C = ROOM + "cameras:\n  - {name: a, position: [1, 1, 2.5], "

ERRORS = [
    (C + "aim: [1, 1]}", "lab.yaml: cameras[0].aim: [1, 1] has 2 values; expected [x, y, z] [m]"),
    (
        C + "aim: [1, 1, 2.5]}",
        "lab.yaml: cameras[0].aim: [1, 1, 2.5] is the camera's own position; expected a point the camera looks at, away from it",
    ),
    (
        C + "aim: north}",
        "lab.yaml: cameras[0].aim: 'north' is a string; expected a point [x, y, z] [m] the camera looks at, or {pan: DEG, tilt: DEG}",
    ),
    (
        C + "aim: {pan: 10}}",
        "lab.yaml: cameras[0].aim.tilt: missing; expected {pan: DEG, tilt: DEG} (pan about the up axis from the first horizontal axis, tilt above the horizontal)",
    ),
    (
        C + "aim: {pan: 10, tilt: 5, yaw: 3}}",
        "lab.yaml: cameras[0].aim.yaw: unknown key 'yaw'; expected {pan: DEG, tilt: DEG} (pan about the up axis from the first horizontal axis, tilt above the horizontal)",
    ),
    (
        C + "aim: {pan: 10, tilt: -95}}",
        "lab.yaml: cameras[0].aim.tilt: -95 is outside [-90, 90]; expected an angle in [-90, 90] [degrees], negative looking down",
    ),
    (C + "aim: {pan: .nan, tilt: 0}}", "lab.yaml: cameras[0].aim.pan: .nan is not finite; expected an angle [degrees]"),
    (C + "roll: left}", "lab.yaml: cameras[0].roll: 'left' is a string; expected an angle [degrees] about the optical axis"),
    (
        C + "fov: [200, 40]}",
        "lab.yaml: cameras[0].fov[0]: 200 is outside (0, 180); expected [h, v]: the full horizontal and vertical field of view, each in (0, 180) [degrees]",
    ),
    (
        C + "fov: 60}",
        "lab.yaml: cameras[0].fov: 60 is a number; expected [h, v]: the full horizontal and vertical field of view, each in (0, 180) [degrees]",
    ),
    (
        C + "fov: [60, 0]}",
        "lab.yaml: cameras[0].fov[1]: 0 is outside (0, 180); expected [h, v]: the full horizontal and vertical field of view, each in (0, 180) [degrees]",
    ),
    (
        C + "fov: [60, 40], focal_px: [1000, 1000]}",
        "lab.yaml: cameras[0].focal_px: given with fov; expected the field of view as fov: [h, v] or as focal_px with sensor_px, not both",
    ),
    (
        C + "focal_px: [1000, 1000]}",
        "lab.yaml: cameras[0].sensor_px: missing (needed with focal_px); expected focal_px: [fx, fy] and sensor_px: [w, h], both in pixels (or fov: [h, v] [degrees])",
    ),
    (
        C + "focal_px: [1000, -1], sensor_px: [1280, 1024]}",
        "lab.yaml: cameras[0].focal_px[1]: -1 is not positive; expected [fx, fy]: the focal lengths in pixels, each > 0",
    ),
    (
        C + "focal_px: [1000, 1000], sensor_px: [1280]}",
        "lab.yaml: cameras[0].sensor_px: [1280] has 1 value; expected [w, h]: the sensor's width and height in pixels, each > 0",
    ),
    (C + "max_range: 0}", "lab.yaml: cameras[0].max_range: 0 is not positive; expected a positive number [m]"),
    (C + "residual_mm: -0.2}", "lab.yaml: cameras[0].residual_mm: -0.2 is negative; expected a residual [mm] >= 0"),
    (
        C + "lens: wide}",
        "lab.yaml: cameras[0].lens: unknown key; expected one of name, position, surface, keep, aim, roll, fov, focal_px, sensor_px, max_range, residual_mm, ray_error_deg",
    ),
    (
        ROOM + "camera: {fov: [60, 180]}",
        "lab.yaml: camera.fov[1]: 180 is outside (0, 180); expected [h, v]: the full horizontal and vertical field of view, each in (0, 180) [degrees], or none (every direction)",
    ),
    (ROOM + "camera: {max_range: -3}", "lab.yaml: camera.max_range: -3 is not positive; expected a positive number [m]"),
    (
        ROOM + "camera: {aim: [0, 0, 1]}",
        "lab.yaml: camera.aim: unknown key; expected one of fov, focal_px, sensor_px, max_range, ray_error_px, resolution_px",
    ),
    (
        ROOM + "camera: 60",
        "lab.yaml: camera: 60 is a number; expected a mapping with keys fov, focal_px, sensor_px, max_range, ray_error_px, resolution_px",
    ),
]


@pytest.mark.parametrize("text, message", ERRORS, ids=[m.split(": ", 2)[1] + m[-12:] for _, m in ERRORS])
def test_camera_model_errors(text, message):
    with pytest.raises(ConfigError) as info:
        parse_lab(text, "lab.yaml")
    assert str(info.value) == message
    assert "\n" not in message


def test_layout_errors_name_the_layout_file_and_metres():
    doc = {"cameras": [{"name": "a", "position": [1, 1, 1], "max_range": "far"}]}
    with pytest.raises(ConfigError) as info:
        parse_layout(doc, "current.yaml", LAB)
    assert str(info.value) == "current.yaml: cameras[0].max_range: 'far' is a string; expected a positive number [m]"


# ----------------------------------------------------------------------------- from a calibration


@pytest.mark.parametrize("vendor", ["vicon", "qualisys", "optitrack"])
def test_a_calibrations_cameras_round_trip_through_a_layout_file(tmp_path, vendor):
    from support import calibfactory as cf

    from camplace.io.calibration import load_calibration

    known = cf.ring(6)
    text = {"vicon": cf.vicon_xcp, "qualisys": cf.qualisys_qca, "optitrack": cf.optitrack_mcal}[vendor](known)
    path = tmp_path / {"vicon": "lab.xcp", "qualisys": "lab.qca.txt", "optitrack": "lab.mcal"}[vendor]
    path.write_text(text)
    cal = load_calibration(path)
    lab = parse_lab("room: {x: [-5, 5], y: [-4, 4], z: [0, 3.5]}\n", "lab.yaml")
    cams = tuple(Camera(c.name, c.position, rotation=c.rotation, fov_deg=c.fov_deg, residual_mm=c.residual_mm) for c in cal.cameras)
    back = load_layout(save_layout(Layout(cams, name="cal"), tmp_path / "current.yaml", lab), lab)
    for a, b, k in zip(cams, back.cameras, known, strict=True):
        np.testing.assert_allclose(b.rotation, a.rotation, atol=1e-9)
        np.testing.assert_allclose(b.rotation, k.rotation, atol=1e-6)  # the camera the file was made from
        assert b.fov_deg == pytest.approx(a.fov_deg, abs=1e-9)
    # the factory's roll (its image x axis turned about the optical axis from level) is ours
    import yaml

    doc = yaml.safe_load((tmp_path / "current.yaml").read_text())
    for entry, k in zip(doc["cameras"], known):
        level = cf.look_at(k.position, k.position + k.rotation[:, 2], 0.0)
        roll = math.degrees(math.atan2(k.rotation[:, 0] @ level[:, 1], k.rotation[:, 0] @ level[:, 0]))
        assert entry["roll"] == pytest.approx(roll, abs=1e-6)
