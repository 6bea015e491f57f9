"""Lab YAML files: the configs load, defaults, units, up axis, round trips, and every
validation message word for word (see docs/config.md)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from camplace.config import schema
from camplace.errors import CamplaceWarning, ConfigError
from camplace.io.lab import dump_lab, load_lab, parse_lab
from camplace.model import AXES, Body, Box, Camera, Lab, Mounting, Obstacle, SegmentSpec, Zone, surface_names

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
ROOM = "room: {x: [-4.0, 6.0], y: [-4.0, 4.0], z: [0.0, 3.0]}\n"
MINIMAL = """\
room:
  x: [-2.0, 8.0]
  y: [-3.0, 5.0]
  z: [0.0, 3.0]
grid:
  cell: 0.01
markers:
  radius: 0.007
"""


def same(a, b) -> bool:
    """Deep equality for the model's dataclasses of arrays (their == cannot compare arrays)."""
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return b is not None and a is not None and np.array_equal(a, b)
    if isinstance(a, (tuple, list)):
        return isinstance(b, (tuple, list)) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return type(a) is type(b) and a == b


def settings_of(lab: Lab) -> Lab:
    """The lab without what is not a setting (where it came from)."""
    return dataclasses.replace(lab, source="", is_default=False)


def error(text: str) -> str:
    with pytest.raises(ConfigError) as info:
        parse_lab(text, "lab.yaml")
    return str(info.value)


# ----------------------------------------------------------------------------- the configs


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_config_loads_without_warnings_and_round_trips(path):
    lab = load_lab(path)  # CamplaceWarning is an error in the test settings
    assert lab.source == str(path)
    again = parse_lab(dump_lab(lab), "dumped")
    assert same(settings_of(again), settings_of(lab))


def test_the_configs_expected_are_there():
    assert {"minimal.yaml", "gait-lab.yaml", "sports-lab.yaml"} <= {p.name for p in CONFIGS.glob("*.yaml")}


def test_gait_lab_is_a_clinical_gait_lab():
    lab = load_lab(CONFIGS / "gait-lab.yaml")
    assert np.allclose(lab.room.size, [10.0, 8.0, 3.0])
    assert lab.volume is not None and np.allclose(lab.volume.size, [6.0, 2.0, 2.0])
    assert 6 <= len(lab.cameras) <= 10
    assert all(2.3 <= c.position[2] <= 2.7 and c.surface for c in lab.cameras)
    assert {z.name for z in lab.mounting.exclude} == {"door", "control-room window"}
    assert lab.mounting.height == (1.8, 2.9)
    assert np.allclose(lab.aim_point(), lab.volume.centre)


def test_sports_lab_has_wall_and_truss_cameras():
    lab = load_lab(CONFIGS / "sports-lab.yaml")
    assert np.allclose(lab.room.size, [20.0, 12.0, 6.0])
    assert "ceiling" in lab.mounting.surfaces and {"x_min", "x_max", "y_min", "y_max"} <= set(lab.mounting.surfaces)
    assert {c.surface for c in lab.cameras} == {"x_min", "x_max", "y_min", "y_max", "ceiling"}
    assert lab.map_volume and lab.separation == "3d"


REAL_WALKS_ALONG_X = [
    "c3dio/tests/c3d_org_samples/sample_03/gait-raw.c3d",
    "c3dio/tests/c3d_org_samples/sample_09/VER4C3D.c3d",
    "c3dio/tests/c3d_org_samples/sample_10/TYPE-3.c3d",
    "c3dio/tests/c3d_org_samples/sample_26/Capture0002.c3d",
    "c3dio/tests/c3d_org_samples/sample_26/Walking_Hybrid_1_1.c3d",
    "c3dio/tests/c3d_org_samples/sample_00/Motion Analysis Corporation/Walk1.c3d",
    "cgm2-web-report-uploader/TestFiles/ClinicalGaitExample/Gait - CGM2 1.c3d",
]


@pytest.mark.realdata
def test_gait_lab_encloses_real_walking_trials(real_data):
    ezc3d = pytest.importorskip("ezc3d")
    lab = load_lab(CONFIGS / "gait-lab.yaml")
    for name in REAL_WALKS_ALONG_X:
        c = ezc3d.c3d(str(real_data / name))
        units = c["parameters"]["POINT"]["UNITS"]["value"][0].strip()
        p = c["data"]["points"][:3].reshape(3, -1).T / {"mm": 1000.0, "cm": 100.0, "m": 1.0}[units]
        p = p[np.all(np.isfinite(p), axis=1) & ~np.all(p == 0, axis=1)]
        # toe markers sit a few cm below z = 0 in real files
        assert lab.room.contains(p, tol=0.1).mean() > 0.99, name
        assert lab.volume.contains(p, tol=0.1).mean() > 0.85, name


# ----------------------------------------------------------------------------- defaults


def test_minimal_file_gives_the_documented_defaults():
    lab = load_lab(CONFIGS / "minimal.yaml")
    expected = Lab(
        room=Box([-2.0, -3.0, 0.0], [8.0, 5.0, 3.0]),
        volume=None,
        up="z",
        cell=0.01,
        marker_radius=0.007,
        radius_overrides=(),
        include=(),
        exclude=(),
        frames=None,
        zero_is_gap=True,
        map_volume=False,
        mounting=Mounting(surfaces=(), height=None, spacing=0.1, exclude=(), setback=0.0),
        cameras=(),
        target=None,
        min_separation_deg=45.0,
        separation="azimuth",
        trial_weights=(),
        normalise=False,
        name="",
        source=str(CONFIGS / "minimal.yaml"),
    )
    assert same(lab, expected)
    assert same(parse_lab(MINIMAL), dataclasses.replace(expected, source="<string>"))


def test_only_the_room_is_required():
    lab = parse_lab(ROOM)
    assert lab.cell == 0.01 and lab.marker_radius == 0.007 and lab.mounting.spacing == 0.1


def test_a_full_file_fills_every_field():
    lab = parse_lab(
        ROOM
        + """\
name: lab A
volume: {x: [-2, 4], y: [-0.7, 1.3], z: [0, 2], map: true}
grid: {cell: 0.02}
markers:
  radius: 0.008
  radius_overrides: {"*TOE": 0.005, "R*": 0.006, "*HEE": 0.0045}
  include: ["*ASI", "C7"]
  exclude: ["*:*"]
  zero_is_gap: false
frames: "100:500:2"
mounting:
  surfaces: [y_max, y_min]
  height: [1.8, 2.9]
  spacing: 0.05
  setback: 0.1
  exclude:
    - {name: door, surface: y_min, x: [2.0, 3.2], z: [null, 2.3]}
    - {name: pillar, x: [0.0, 0.5], y: [3.5, 4.0]}
cameras:
  - {name: cam1, position: [-3.9, 0.3, 2.5], surface: x_min, keep: true}
  - {name: cam2, position: [5.9, 0.3, 2.5]}
target: [1.0, 0.3, 1.0]
separation: {min_deg: 60, measure: 3d}
trials:
  weights: {"walk*": 1.0, "stairs*": 2.5}
  normalise: true
"""
    )
    assert lab.name == "lab A"
    assert same(lab.volume, Box([-2.0, -0.7, 0.0], [4.0, 1.3, 2.0])) and lab.map_volume
    assert lab.cell == 0.02 and lab.marker_radius == 0.008
    assert lab.radius_overrides == (("*TOE", 0.005), ("R*", 0.006), ("*HEE", 0.0045))  # file order
    assert lab.include == ("*ASI", "C7") and lab.exclude == ("*:*",) and lab.zero_is_gap is False
    assert lab.frames == (100, 500, 2)
    m = lab.mounting
    assert (m.surfaces, m.height, m.spacing, m.setback) == (("y_max", "y_min"), (1.8, 2.9), 0.05, 0.1)
    inf = math.inf
    assert same(m.exclude[0], Zone("door", [2.0, -inf, -inf], [3.2, inf, 2.3], surface="y_min"))
    assert same(m.exclude[1], Zone("pillar", [0.0, 3.5, -inf], [0.5, 4.0, inf]))
    assert same(lab.cameras[0], Camera("cam1", [-3.9, 0.3, 2.5], surface="x_min", kept=True))
    assert same(lab.cameras[1], Camera("cam2", [5.9, 0.3, 2.5], surface="", kept=False))
    assert same(lab.target, np.array([1.0, 0.3, 1.0]))
    assert (lab.min_separation_deg, lab.separation) == (60.0, "3d")
    assert lab.trial_weights == (("walk*", 1.0), ("stairs*", 2.5)) and lab.normalise is True
    assert lab.radius_of("RTOE") == 0.005 and lab.radius_of("RKNE") == 0.006 and lab.radius_of("LKNE") == 0.008


@pytest.mark.parametrize(
    "text, frames",
    [
        ('"100:500"', (100, 500, None)),
        ('"::2"', (None, None, 2)),
        ('":"', (None, None, None)),
        ('"-200:"', (-200, None, None)),
        ('" 10 : -10 : 3 "', (10, -10, 3)),
        ("1:30", (1, 30, None)),  # unquoted: not YAML 1.1's sexagesimal 90
        ("10:20:2", (10, 20, 2)),
        ("{start: 5, step: 3}", (5, None, 3)),
        ("{}", (None, None, None)),
        ("null", None),
    ],
)
def test_frames_take_python_slice_meaning(text, frames):
    assert parse_lab(ROOM + f"frames: {text}\n").frames == frames


def test_yaml_numbers_are_read_as_people_write_them():
    lab = parse_lab(ROOM + "grid: {cell: 1e-2}\nmarkers: {radius: 7E-3}\nname: 2024-05-01\n")
    assert lab.cell == 0.01 and lab.marker_radius == 0.007 and lab.name == "2024-05-01"
    lab = parse_lab("room: {x: [-010, 010], y: [0x0, 0o10], z: [0, 3_000]}\nunits: mm\n")
    assert same(lab.room, Box([-0.01, 0.0, 0.0], [0.01, 0.008, 3.0]))


def test_yes_no_anchors_and_merge_keys_work():
    lab = parse_lab(
        ROOM
        + """\
cameras:
  - &wall {name: a, position: [1, 3.9, 2.5], surface: y_max, keep: yes}
  - {<<: *wall, name: b, position: [2, 3.9, 2.5]}
"""
    )
    assert [(c.name, c.kept, c.surface) for c in lab.cameras] == [("a", True, "y_max"), ("b", True, "y_max")]


def test_a_mapping_with_tuples_and_numpy_numbers_is_accepted():
    data = {
        "room": {"x": (np.float64(-4), np.int64(6)), "y": (-4, 4), "z": (0, 3)},
        "cameras": ({"name": 7, "position": np.array([0.0, 0.0, 2.5]).tolist(), "keep": np.True_},),
    }
    lab = parse_lab(data, "python")
    assert same(lab.room, Box([-4.0, -4.0, 0.0], [6.0, 4.0, 3.0]))
    assert lab.cameras[0].name == "7" and lab.cameras[0].kept is True and lab.source == "python"
    assert data["cameras"][0]["name"] == 7  # not modified


# ----------------------------------------------------------------------------- units


def test_lengths_in_millimetres_are_converted_to_metres():
    in_m = parse_lab(
        """\
room: {x: [-4, 6], y: [-4, 4], z: [0, 3]}
volume: {x: [-2, 4], y: [-1, 1], z: [0, 2]}
grid: {cell: 0.01}
markers: {radius: 0.007, radius_overrides: {"*TOE": 0.005}}
mounting:
  height: [1.5, 2.5]
  spacing: 0.1
  setback: 0.2
  exclude: [{name: door, surface: y_min, x: [2, 3], z: [null, 2]}]
cameras: [{name: c, position: [1, -3.8, 2.5], surface: y_min}]
target: [1, 0, 1]
separation: {min_deg: 45}
trials: {weights: {"a*": 2}}
"""
    )
    in_mm = parse_lab(
        """\
units: mm
room: {x: [-4000, 6000], y: [-4000, 4000], z: [0, 3000]}
volume: {x: [-2000, 4000], y: [-1000, 1000], z: [0, 2000]}
grid: {cell: 10}
markers: {radius: 7, radius_overrides: {"*TOE": 5}}
mounting:
  height: [1500, 2500]
  spacing: 100
  setback: 200
  exclude: [{name: door, surface: y_min, x: [2000, 3000], z: [null, 2000]}]
cameras: [{name: c, position: [1000, -3800, 2500], surface: y_min}]
target: [1000, 0, 1000]
separation: {min_deg: 45}   # angles are degrees whatever the units
trials: {weights: {"a*": 2}}  # weights have no unit
"""
    )
    assert same(in_mm, in_m)


def test_lengths_in_centimetres_and_defaults_stay_metres():
    lab = parse_lab("units: cm\nroom: {x: [0, 1000], y: [0, 800], z: [0, 300]}\n")
    assert same(lab.room, Box([0.0, 0.0, 0.0], [10.0, 8.0, 3.0]))
    assert (lab.cell, lab.marker_radius, lab.mounting.spacing) == (0.01, 0.007, 0.1)


def test_messages_quote_values_in_the_files_units():
    text = "units: mm\nroom: {x: [0, 10000], y: [0, 8000], z: [0, 3000]}\nmounting: {height: [1800, 3500]}\n"
    assert error(text) == (
        "lab.yaml: mounting.height: [1800, 3500] reaches above the ceiling; expected a band within [0.0, 3000.0] [mm] above the floor"
    )
    assert error("units: mm\nroom: {x: [0, 10000], y: [0, 8000], z: [0, 3000]}\ngrid: {cell: 0}\n") == (
        "lab.yaml: grid.cell: 0 is not positive; expected a positive number [mm]"
    )


# ----------------------------------------------------------------------------- up axis

Y_UP_ROOM = "up: y\nroom: {x: [-4.0, 6.0], y: [0.0, 3.0], z: [-4.0, 4.0]}\n"


def test_y_up_surfaces_are_named_for_the_horizontal_axes():
    assert surface_names("z") == ("floor", "ceiling", "x_min", "x_max", "y_min", "y_max")
    assert surface_names("y") == ("floor", "ceiling", "z_min", "z_max", "x_min", "x_max")
    lab = parse_lab(
        Y_UP_ROOM
        + """\
mounting:
  surfaces: [walls, ceiling]
  height: [1.8, 3.0]
  exclude: [{name: door, surface: z_min, x: [2, 3], y: [null, 2.1]}]
cameras: [{name: c, position: [1.0, 2.5, 3.9], surface: z_max}]
"""
    )
    assert lab.up == "y" and lab.floor_level == 0.0
    assert lab.mounting.surfaces == ("z_min", "z_max", "x_min", "x_max", "ceiling")
    assert [s.name for s in lab.surfaces()] == list(surface_names("y"))


def test_y_up_rejects_the_z_up_wall_names():
    assert error(Y_UP_ROOM + "mounting: {surfaces: [y_min]}") == (
        "lab.yaml: mounting.surfaces[0]: 'y_min' is not a surface of a Y-up room (y is up: its faces are floor "
        "and ceiling); expected one of floor, ceiling, z_min, z_max, x_min, x_max"
    )


def test_y_up_height_band_is_measured_along_y():
    assert error(Y_UP_ROOM + "mounting: {height: [1.8, 3.5]}") == (
        "lab.yaml: mounting.height: [1.8, 3.5] reaches above the ceiling; expected a band within [0.0, 3.0] [m] above the floor"
    )


# ----------------------------------------------------------------------------- round trips


def test_dump_is_commented_yaml_in_metres():
    text = dump_lab(parse_lab("units: mm\nroom: {x: [0, 10000], y: [0, 8000], z: [0, 3000]}\n"))
    assert text.startswith("# camplace lab: lengths in metres")
    assert "  x: [0.0, 10.0]\n" in text and "units" not in text
    assert "  cell: 0.01  # map cell side [m]\n" in text


def test_dump_writes_small_numbers_pyyaml_itself_reads_as_floats():
    yaml = pytest.importorskip("yaml")
    lab = parse_lab(ROOM + "markers: {radius: 1e-5}")
    text = dump_lab(lab)
    assert "radius: 1.0e-05" in text
    assert yaml.safe_load(text)["markers"]["radius"] == 1e-5


def test_default_lab_round_trips():
    lab = Lab(
        room=Box([-3.3, -3.21, -0.07], [6.6, 3.9, 3.0]),
        volume=Box([-0.6, -0.51, -0.07], [3.9, 1.2, 2.0]),
        name="default lab (around the recorded movement)",
        is_default=True,
    )
    assert same(settings_of(parse_lab(dump_lab(lab))), settings_of(lab))


finite = st.floats(-50, 50, allow_nan=False, allow_infinity=False)
fraction = st.floats(0, 1)
names = st.text(min_size=1, max_size=12)


@st.composite
def labs(draw) -> Lab:
    up = draw(st.sampled_from(AXES))
    k = AXES.index(up)
    lo = np.array([draw(finite) for _ in AXES])
    hi = lo + np.array([draw(st.floats(0.5, 20)) for _ in AXES])

    def inside(f):
        return lo + np.array(f) * (hi - lo)

    def point():
        return inside([draw(fraction) for _ in AXES])

    volume = None
    if draw(st.booleans()):
        volume = Box(inside([draw(st.floats(0, 0.4)) for _ in AXES]), inside([draw(st.floats(0.6, 1)) for _ in AXES]))
    surfaces = surface_names(up)
    height = None
    if draw(st.booleans()):
        h = float(hi[k] - lo[k])
        height = (draw(st.floats(0, 0.4)) * h, draw(st.floats(0.6, 1)) * h)
    zones = []
    for _ in range(draw(st.integers(0, 3))):
        surface = draw(st.sampled_from(("",) + surfaces))
        z_lo, z_hi = [], []
        for _a in AXES:
            a, b = sorted([draw(finite), draw(finite)])
            z_lo.append(draw(st.sampled_from([a, -math.inf])))
            z_hi.append(draw(st.sampled_from([b, math.inf])))
        if not surface and all(z_lo[i] == -math.inf and z_hi[i] == math.inf for i in range(3)):
            z_lo[0] = 0.0
        zones.append(Zone(draw(names), z_lo, z_hi, surface=surface))
    camera_names = draw(st.lists(names, unique=True, max_size=4))
    cameras = [Camera(n, point(), surface=draw(st.sampled_from(("",) + surfaces)), kept=draw(st.booleans())) for n in camera_names]
    frames = draw(
        st.none() | st.tuples(st.none() | st.integers(-1000, 1000), st.none() | st.integers(-1000, 1000), st.none() | st.integers(1, 9))
    )
    if frames is not None and None not in frames[:2] and (frames[0] >= 0) == (frames[1] >= 0) and frames[1] <= frames[0]:
        frames = (frames[0], None, frames[2])
    radius = st.floats(1e-4, 0.05)
    labels = st.lists(st.text(min_size=1, max_size=6).filter(str.strip), min_size=1, max_size=3)
    segments = tuple(
        SegmentSpec(n, draw(labels), draw(labels), draw(st.floats(1e-3, 0.4))) for n in draw(st.lists(names, unique=True, max_size=3))
    )
    template = draw(st.sampled_from(("auto", "none")))
    facing_deg = draw(st.floats(-180, 89.9))
    hosts = tuple(draw(st.lists(st.tuples(names, st.sampled_from(("none", "thigh", "trunk"))), unique_by=lambda t: t[0], max_size=3)))
    obstacles = []
    for n in draw(st.lists(names, unique=True, max_size=3)):
        a, b = inside([draw(st.floats(0, 0.4)) for _ in AXES]), inside([draw(st.floats(0.6, 1)) for _ in AXES])
        if draw(st.booleans()):
            obstacles.append(Obstacle(n, "box", a, b))
        else:  # a vertical cylinder: its bounding box is centre +- radius across the axis
            centre, r = (a + b) / 2, draw(st.floats(0.01, 0.2)) * float(np.min(hi - lo))
            c_lo, c_hi = centre - r, centre + r
            c_lo[k], c_hi[k] = a[k], b[k]
            obstacles.append(Obstacle(n, "cylinder", c_lo, c_hi, radius=r, axis=k))
    return Lab(
        body=Body(template, segments, facing_deg, hosts),
        obstacles=tuple(obstacles),
        room=Box(lo, hi),
        volume=volume,
        up=up,
        cell=draw(st.floats(0.01, 0.5)),
        marker_radius=draw(radius),
        radius_overrides=tuple(draw(st.lists(st.tuples(names, radius), unique_by=lambda t: t[0], max_size=3))),
        include=tuple(draw(st.lists(names, max_size=3))),
        exclude=tuple(draw(st.lists(names, max_size=3))),
        frames=frames,
        zero_is_gap=draw(st.booleans()),
        map_volume=volume is not None and draw(st.booleans()),
        mounting=Mounting(
            surfaces=tuple(draw(st.lists(st.sampled_from(surfaces), unique=True))),
            height=height,
            spacing=draw(st.floats(1e-3, 1.0)),
            exclude=tuple(zones),
            setback=draw(st.floats(0, 1.0)),
        ),
        cameras=tuple(cameras),
        target=draw(st.none() | st.just(None).map(lambda _: point())),
        min_separation_deg=draw(st.floats(0, 179.9)),
        separation=draw(st.sampled_from(("azimuth", "3d"))),
        trial_weights=tuple(draw(st.lists(st.tuples(names, st.floats(0, 100)), unique_by=lambda t: t[0], max_size=3))),
        normalise=draw(st.booleans()),
        name=draw(st.text(max_size=20)),
    )


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(labs())
def test_dump_then_parse_gives_the_same_lab(lab):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CamplaceWarning)  # odd values are allowed here
        again = parse_lab(dump_lab(lab))
    assert same(settings_of(again), settings_of(lab))


# ----------------------------------------------------------------------------- body and obstacles


def test_body_and_obstacles_are_read_in_the_files_units():
    lab = parse_lab(
        """units: mm
room: {x: [-4000, 6000], y: [-4000, 4000], z: [0, 3000]}
body:
  segments:
    - {name: left shank, from: [LKNE], to: [LANK, LHEE], radius: 50}
obstacles:
  - name: stairs
    box: {x: [1000, 2200], y: [-500, 500], z: [0, 700]}
  - name: pillar
    cylinder: {centre: [4000, 2000], radius: 300, z: [0, 3000]}
""",
        "lab.yaml",
    )
    assert lab.body == Body("auto", (SegmentSpec("left shank", ("LKNE",), ("LANK", "LHEE"), 0.05),))
    stairs, pillar = lab.obstacles
    assert (stairs.name, stairs.kind, stairs.radius) == ("stairs", "box", 0.0)
    assert stairs.lo.tolist() == [1.0, -0.5, 0.0] and stairs.hi.tolist() == [2.2, 0.5, 0.7]
    assert (pillar.name, pillar.kind, pillar.axis) == ("pillar", "cylinder", 2)
    assert pillar.radius == pytest.approx(0.3)
    assert pillar.lo == pytest.approx([3.7, 1.7, 0.0]) and pillar.hi == pytest.approx([4.3, 2.3, 3.0])
    assert pillar.contains([4.0, 2.0, 1.0]) and not pillar.contains([4.29, 2.29, 1.0])  # a corner of the box


def test_a_y_up_cylinder_stands_along_y_with_its_centre_in_x_z():
    lab = parse_lab(
        "up: y\nroom: {x: [-4, 6], y: [0, 3], z: [-4, 4]}\n"
        "obstacles: [{name: pillar, cylinder: {centre: [1.0, -2.0], radius: 0.5, y: [0.0, 2.5]}}]"
    )
    (pillar,) = lab.obstacles
    assert pillar.axis == 1
    assert pillar.lo.tolist() == [0.5, 0.0, -2.5] and pillar.hi.tolist() == [1.5, 2.5, -1.5]
    dumped = dump_lab(lab)
    assert "centre = [x, z]" in dumped and "      y: [0.0, 2.5]" in dumped
    assert parse_lab(dumped) == lab


def test_no_body_section_is_the_auto_template_and_none_is_the_papers_method():
    assert parse_lab(ROOM).body == Body() == Body("auto", ())
    assert parse_lab(ROOM).obstacles == ()
    assert parse_lab(ROOM + "body: {template: none}").body.template == "none"


def test_a_template_name_is_kept_for_the_body_package_to_check():
    from camplace.body import template_names

    names = tuple(template_names())
    if names is None:  # camplace.body has no template list (yet): any name is kept
        assert parse_lab(ROOM + "body: {template: my-template}").body.template == "my-template"
    else:
        assert parse_lab(ROOM + f"body: {{template: {names[0]}}}").body.template == names[0]


def test_an_unknown_template_lists_the_built_in_ones():
    from camplace.body import template_names

    names = tuple(template_names())
    message = error(ROOM + "body: {template: no-such-set}")
    assert message.startswith("lab.yaml: body.template: 'no-such-set' is not a template")
    assert message.endswith(f"; expected auto, none or one of: {', '.join(names)}")


def test_the_template_check_follows_the_body_packages_list(monkeypatch):
    # a stand-in for camplace.body's template list: the reader asks it for each lab
    from camplace.io.lab import reading

    monkeypatch.setattr(reading, "template_names", lambda: ("plug-in-gait-lower", "plug-in-gait-full", "helen-hayes"))
    assert parse_lab(ROOM + "body: {template: helen-hayes}").body.template == "helen-hayes"
    assert parse_lab(ROOM + "body: {template: none}").body.template == "none"
    assert error(ROOM + "body: {template: helen-hayess}") == (
        "lab.yaml: body.template: 'helen-hayess' is not a template (did you mean 'helen-hayes'?); expected auto, "
        "none or one of: plug-in-gait-lower, plug-in-gait-full, helen-hayes"
    )
    assert error(ROOM + "body: {template: ''}") == (
        "lab.yaml: body.template: '' is empty; expected auto, none or one of: plug-in-gait-lower, plug-in-gait-full, helen-hayes"
    )


def test_a_template_name_of_the_wrong_type_is_refused():
    from camplace.body import template_names

    expected = f"expected auto, none or one of: {', '.join(template_names())}"
    assert error(ROOM + "body: {template: 3}") == f"lab.yaml: body.template: 3 is a number; {expected}"
    assert parse_lab(ROOM + "body: {template: helen-hayes}").body.template == "helen-hayes"


def test_the_docs_body_and_obstacle_examples_load():
    text = (Path(__file__).resolve().parents[1] / "docs" / "config.md").read_text(encoding="utf-8")
    blocks = [b.split("```", 1)[0] for b in text.split("```yaml\n")[1:]]
    body = next(b for b in blocks if b.startswith("body:"))
    obstacles = next(b for b in blocks if b.startswith("obstacles:"))
    lab = parse_lab(ROOM + body + obstacles)
    assert [s.name for s in lab.body.segments] == ["left shank", "walking frame"]
    assert [o.name for o in lab.obstacles] == ["stairs", "pillar"]


def test_a_lab_with_body_and_obstacles_round_trips_exactly():
    lab = parse_lab(
        ROOM + "body: {template: none, segments: [{name: t, from: [C7], to: [LASI, RASI], radius: 0.15}]}\n"
        "obstacles: [{name: bars, box: {x: [0.1, 3.3], y: [-0.7, 0.7], z: [0, 1.1]}},"
        " {name: pillar, cylinder: {centre: [4.1, -2.7], radius: 0.33, z: [0, 3]}}]"
    )
    assert parse_lab(dump_lab(lab)) == lab


# ----------------------------------------------------------------------------- files


def test_missing_file(tmp_path):
    path = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError) as info:
        load_lab(path)
    assert str(info.value) == f"{path}: no such file; expected the path of a lab YAML file"


def test_folder_instead_of_file(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_lab(tmp_path)
    assert str(info.value) == f"{tmp_path}: is a folder; expected the path of a lab YAML file"


def test_not_utf8(tmp_path):
    path = tmp_path / "lab.yaml"
    path.write_bytes(b"room: \xff\n")
    with pytest.raises(ConfigError) as info:
        load_lab(path)
    assert str(info.value) == f"{path}: byte 6 is not UTF-8 text; expected a UTF-8 YAML file"


def test_malformed_yaml_names_the_line(tmp_path):
    path = tmp_path / "lab.yaml"
    path.write_text("room:\n  x: [0, 1]\n  y: [0, 1\n  z: [0, 1]\n")
    with pytest.raises(ConfigError) as info:
        load_lab(path)
    assert str(info.value) == (
        f"{path}: line 4, column 4: not valid YAML (expected ',' or ']', but got ':'); expected a YAML mapping of lab settings"
    )


def test_a_file_loads_and_names_itself(tmp_path):
    path = tmp_path / "lab.yaml"
    path.write_text("\ufeff" + ROOM)  # a byte-order mark is fine
    assert load_lab(str(path)).source == str(path)


# ----------------------------------------------------------------------------- every error

ERRORS = [
    # the document
    ("", "lab.yaml: no settings (empty, or only comments); expected a mapping with at least room: x, y, z"),
    ("# only\n# comments\n", "lab.yaml: no settings (empty, or only comments); expected a mapping with at least room: x, y, z"),
    ("- room\n", "lab.yaml: the top level is a list (['room']); expected a mapping of lab settings (room, grid, markers, ...)"),
    ("configs/lab.yaml", "lab.yaml: the text 'configs/lab.yaml' looks like a file name; expected YAML text (use load_lab to read a file)"),
    ("room: {x: [0, 1]}\nroom: {x: [0, 2]}\n", "lab.yaml: line 2: duplicate key 'room'; expected each key once in a mapping"),
    (
        "room: [\n",
        "lab.yaml: line 2, column 1: not valid YAML (expected the node content, but found '<stream end>'); expected a YAML mapping of lab settings",
    ),
    # keys
    (
        ROOM + "rooms: 1",
        "lab.yaml: rooms: unknown key (did you mean 'room'?); expected one of name, units, up, room, volume, grid, markers, frames, mounting, camera, cameras, target, separation, trials, body, obstacles, scheduler, scheduler_timeout",
    ),
    (
        ROOM + "markers: {raduis: 0.007}",
        "lab.yaml: markers.raduis: unknown key (did you mean 'radius'?); expected one of radius, radius_overrides, include, exclude, zero_is_gap",
    ),
    (
        ROOM + "cell: 0.01",
        "lab.yaml: cell: unknown key (did you mean grid.cell?); expected one of name, units, up, room, volume, grid, markers, frames, mounting, camera, cameras, target, separation, trials, body, obstacles, scheduler, scheduler_timeout",
    ),
    (
        ROOM + "exclude: [C7]",
        "lab.yaml: exclude: unknown key (did you mean markers.exclude or mounting.exclude?); expected one of name, units, up, room, volume, grid, markers, frames, mounting, camera, cameras, target, separation, trials, body, obstacles, scheduler, scheduler_timeout",
    ),
    (
        ROOM + "colour: red",
        "lab.yaml: colour: unknown key; expected one of name, units, up, room, volume, grid, markers, frames, mounting, camera, cameras, target, separation, trials, body, obstacles, scheduler, scheduler_timeout",
    ),
    (
        ROOM + "trials: {normalize: true}",
        "lab.yaml: trials.normalize: unknown key (did you mean 'normalise'?); expected one of weights, normalise",
    ),
    (
        ROOM + "cameras: [{name: a, position: [0, 0, 1], kept: true}]",
        "lab.yaml: cameras[0].kept: unknown key (did you mean 'keep'?); expected one of name, position, surface, keep, aim, roll, fov, focal_px, sensor_px, max_range, residual_mm, ray_error_deg",
    ),
    ("grid: {cell: 0.01}", "lab.yaml: room: missing; expected the laboratory volume, a mapping with x, y, z: [low, high] [m]"),
    ("room: {x: [0, 1], y: [0, 1]}", "lab.yaml: room.z: missing; expected [low, high] [m]"),
    # types
    (ROOM + "grid: {cell: 1 cm}", "lab.yaml: grid.cell: '1 cm' is a string; expected a positive number [m]"),
    (ROOM + "grid: {cell: '0.01'}", "lab.yaml: grid.cell: '0.01' is a string; expected a positive number [m]"),
    (ROOM + "grid: {cell: true}", "lab.yaml: grid.cell: true is a boolean; expected a positive number [m]"),
    (ROOM + "grid: {cell: }", "lab.yaml: grid.cell: null is empty; expected a positive number [m]"),
    (ROOM + "grid: {cell: [0.01]}", "lab.yaml: grid.cell: [0.01] is a list; expected a positive number [m]"),
    (ROOM + "grid: 0.01", "lab.yaml: grid: 0.01 is a number; expected a mapping with keys cell, shadow_cell, max_cells"),
    (
        ROOM + "markers: [radius]",
        "lab.yaml: markers: ['radius'] is a list; expected a mapping with keys radius, radius_overrides, include, exclude, zero_is_gap",
    ),
    ("room: {x: 5, y: [0, 1], z: [0, 1]}", "lab.yaml: room.x: 5 is a number; expected [low, high] [m] with low < high"),
    ("room: {x: [5], y: [0, 1], z: [0, 1]}", "lab.yaml: room.x: [5] has 1 value; expected [low, high] [m] with low < high"),
    ("room: {x: [0, 1, 2], y: [0, 1], z: [0, 1]}", "lab.yaml: room.x: [0, 1, 2] has 3 values; expected [low, high] [m] with low < high"),
    ("room: {x: [0, ten], y: [0, 1], z: [0, 1]}", "lab.yaml: room.x[1]: 'ten' is a string; expected a number [m]"),
    ("room: {x: [0, false], y: [0, 1], z: [0, 1]}", "lab.yaml: room.x[1]: false is a boolean; expected a number [m]"),
    ("room: {x: [0, .inf], y: [0, 1], z: [0, 1]}", "lab.yaml: room.x[1]: .inf is not finite; expected a number [m]"),
    ("room: {x: [.nan, 1], y: [0, 1], z: [0, 1]}", "lab.yaml: room.x[0]: .nan is not finite; expected a number [m]"),
    (ROOM + "name: [a]", "lab.yaml: name: ['a'] is a list; expected a label for the lab (a string; quote it)"),
    (ROOM + "volume: {x: [-2, 4], y: [0, 1], z: [0, 2], map: 1}", "lab.yaml: volume.map: 1 is a number; expected true or false"),
    (ROOM + "markers: {zero_is_gap: maybe}", "lab.yaml: markers.zero_is_gap: 'maybe' is a string; expected true or false"),
    (
        ROOM + "markers: {include: RASI}",
        "lab.yaml: markers.include: 'RASI' is a string; expected a list of label globs, e.g. ['*ASI', 'C7']",
    ),
    (ROOM + "markers: {include: [RASI, 3.5]}", "lab.yaml: markers.include[1]: 3.5 is a number; expected a label glob (a string; quote it)"),
    (ROOM + "markers: {exclude: ['']}", "lab.yaml: markers.exclude[0]: '' is empty; expected a label glob"),
    (
        ROOM + "markers: {radius_overrides: [RTOE]}",
        "lab.yaml: markers.radius_overrides: ['RTOE'] is a list; expected a mapping of label glob: radius [m]",
    ),
    (
        ROOM + "markers: {radius_overrides: {1: 0.01}}",
        "lab.yaml: markers.radius_overrides: the key 1 is a number; expected a glob (a non-empty string; quote globs that start with *)",
    ),
    (ROOM + "cameras: {name: a}", "lab.yaml: cameras: {'name': 'a'} is a mapping; expected a list of cameras, each with name and position"),
    (
        ROOM + "cameras: [cam1]",
        "lab.yaml: cameras[0]: 'cam1' is a string; expected a mapping with keys name, position, surface, keep, aim, roll, fov, focal_px, sensor_px, max_range, residual_mm, ray_error_deg",
    ),
    (ROOM + "cameras: [{name: a, position: [0, 0, 1], keep: 1}]", "lab.yaml: cameras[0].keep: 1 is a number; expected true or false"),
    (
        ROOM + "mounting: {surfaces: x_min}",
        "lab.yaml: mounting.surfaces: 'x_min' is a string; expected a list of surface names (floor, ceiling, x_min, x_max, y_min, y_max, walls)",
    ),
    (
        ROOM + "mounting: {exclude: {name: door}}",
        "lab.yaml: mounting.exclude: {'name': 'door'} is a mapping; expected a list of zones, each with name and x, y, z bounds",
    ),
    (
        ROOM + "trials: {weights: {'walk*': heavy}}",
        "lab.yaml: trials.weights['walk*']: 'heavy' is a string; expected a weight (a number >= 0)",
    ),
    (
        ROOM + "trials: {weights: [walk]}",
        "lab.yaml: trials.weights: ['walk'] is a list; expected a mapping of label glob: weight (a number >= 0)",
    ),
    (ROOM + "trials: {normalise: 'yes'}", "lab.yaml: trials.normalise: 'yes' is a string; expected true or false"),
    # body
    (
        ROOM + "body: {templat: auto}",
        "lab.yaml: body.templat: unknown key (did you mean 'template'?); expected one of template, facing_deg, hosts, segments",
    ),
    (ROOM + "body: auto", "lab.yaml: body: 'auto' is a string; expected a mapping with keys template, facing_deg, hosts, segments"),
    (
        ROOM + "body: {segments: {name: a}}",
        "lab.yaml: body.segments: {'name': 'a'} is a mapping; expected a list of segments, each with name, from, to, radius",
    ),
    (
        ROOM + "body: {segments: [{name: a, from: [LKNE], to: [LANK]}]}",
        "lab.yaml: body.segments[0].radius: missing; expected the segment's radius, e.g. radius: 0.05 [m]",
    ),
    (
        ROOM + "body: {segments: [{from: [LKNE], to: [LANK], radius: 0.05}]}",
        "lab.yaml: body.segments[0].name: missing; expected a name for the segment, e.g. name: left shank",
    ),
    (
        ROOM + "body: {segments: [{name: a, to: [LANK], radius: 0.05}]}",
        "lab.yaml: body.segments[0].from: missing; expected the labels placing one end, e.g. from: [LKNE]",
    ),
    (
        ROOM + "body: {segments: [{name: a, from: [], to: [LANK], radius: 0.05}]}",
        "lab.yaml: body.segments[0].from: [] is empty; expected a non-empty list of marker labels, e.g. [LKNE]",
    ),
    (
        ROOM + "body: {segments: [{name: a, from: LKNE, to: [LANK], radius: 0.05}]}",
        "lab.yaml: body.segments[0].from: 'LKNE' is a string; expected a non-empty list of marker labels, e.g. [LKNE]",
    ),
    (
        ROOM + "body: {segments: [{name: a, from: [LKNE], to: [LANK, 3], radius: 0.05}]}",
        "lab.yaml: body.segments[0].to[1]: 3 is a number; expected a marker label (a string; quote it)",
    ),
    (
        ROOM + "body: {segments: [{name: a, from: [LKNE], to: [''], radius: 0.05}]}",
        "lab.yaml: body.segments[0].to[0]: '' is empty; expected a marker label",
    ),
    (
        ROOM + "body: {segments: [{name: a, from: [LKNE], to: [LANK], radius: 0}]}",
        "lab.yaml: body.segments[0].radius: 0 is not positive; expected a positive number [m]",
    ),
    (
        ROOM + "body: {segments: [{name: a, from: [LKNE], to: [LANK], radius: -0.1}]}",
        "lab.yaml: body.segments[0].radius: -0.1 is not positive; expected a positive number [m]",
    ),
    (
        ROOM + "body: {segments: [{name: a, from: [LKNE], to: [LANK], radius: 0.05}, {name: a, from: [RKNE], to: [RANK], radius: 0.05}]}",
        "lab.yaml: body.segments[1].name: 'a' is already the name of body.segments[0]; expected a unique name",
    ),
    (
        ROOM + "body: {segments: [{name: a, form: [LKNE], to: [LANK], radius: 0.05}]}",
        "lab.yaml: body.segments[0].form: unknown key (did you mean 'from'?); expected one of name, from, to, radius",
    ),
    # obstacles
    (
        ROOM + "obstacles: {name: stairs}",
        "lab.yaml: obstacles: {'name': 'stairs'} is a mapping; expected a list of obstacles, each with name and a box or a cylinder",
    ),
    (
        ROOM + "obstacles: [{box: {x: [1, 2], y: [0, 1], z: [0, 1]}}]",
        "lab.yaml: obstacles[0].name: missing; expected a name for the obstacle, e.g. name: stairs",
    ),
    (
        ROOM + "obstacles: [{name: stairs}]",
        "lab.yaml: obstacles[0]: obstacle 'stairs' has neither box nor cylinder; expected exactly one of box: {x, y, z} or cylinder: {centre, radius, z}",
    ),
    (
        ROOM + "obstacles: [{name: stairs, box: {x: [1, 2], y: [0, 1], z: [0, 1]}, cylinder: {centre: [0, 0], radius: 1, z: [0, 1]}}]",
        "lab.yaml: obstacles[0]: obstacle 'stairs' has both box and cylinder; expected exactly one of box: {x, y, z} or cylinder: {centre, radius, z}",
    ),
    (
        ROOM + "obstacles: [{name: stairs, bx: {x: [1, 2], y: [0, 1]}}]",
        "lab.yaml: obstacles[0].bx: unknown key (did you mean 'box'?); expected one of name, box, cylinder",
    ),
    (
        ROOM + "obstacles: [{name: stairs, box: {x: [2, 1], y: [0, 1], z: [0, 1]}}]",
        "lab.yaml: obstacles[0].box.x: [2, 1] is inverted; expected [low, high] with low < high",
    ),
    (
        ROOM + "obstacles: [{name: stairs, box: {x: [1, 1], y: [0, 1], z: [0, 1]}}]",
        "lab.yaml: obstacles[0].box.x: [1, 1] is empty; expected [low, high] with low < high",
    ),
    (ROOM + "obstacles: [{name: stairs, box: {x: [1, 2], y: [0, 1]}}]", "lab.yaml: obstacles[0].box.z: missing; expected [low, high] [m]"),
    (
        ROOM + "obstacles: [{name: stairs, box: [1, 2]}]",
        "lab.yaml: obstacles[0].box: [1, 2] is a list; expected a mapping with keys x, y, z",
    ),
    (
        ROOM + "obstacles: [{name: s, box: {x: [1, 2], y: [0, 1], z: [0, 1]}}, {name: s, box: {x: [1, 2], y: [0, 1], z: [0, 1]}}]",
        "lab.yaml: obstacles[1].name: 's' is already the name of obstacles[0]; expected a unique name",
    ),
    (
        ROOM + "obstacles: [{name: pillar, cylinder: {centre: [0, 0], radius: 0, z: [0, 3]}}]",
        "lab.yaml: obstacles[0].cylinder.radius: 0 is not positive; expected a positive number [m]",
    ),
    (
        ROOM + "obstacles: [{name: pillar, cylinder: {centre: [0, 0], z: [0, 3]}}]",
        "lab.yaml: obstacles[0].cylinder.radius: missing; expected the cylinder's radius [m]",
    ),
    (
        ROOM + "obstacles: [{name: pillar, cylinder: {centre: [0, 0], radius: 0.3}}]",
        "lab.yaml: obstacles[0].cylinder.z: missing; expected the cylinder's extent along the up axis, z: [low, high] [m]",
    ),
    (
        ROOM + "obstacles: [{name: pillar, cylinder: {centre: [0, 0], radius: 0.3, x: [0, 3]}}]",
        "lab.yaml: obstacles[0].cylinder.x: x is not the up axis (up: z); the cylinder is vertical; expected its extent along the up axis as z: [low, high] [m], and centre: [x, y]",
    ),
    (
        "up: y\nroom: {x: [-4, 6], y: [0, 3], z: [-4, 4]}\nobstacles: [{name: pillar, cylinder: {centre: [0, 0], radius: 0.3, z: [0, 3]}}]",
        "lab.yaml: obstacles[0].cylinder.z: z is not the up axis (up: y); the cylinder is vertical; expected its extent along the up axis as y: [low, high] [m], and centre: [x, z]",
    ),
    (
        ROOM + "obstacles: [{name: pillar, cylinder: {centre: [0, 0, 1], radius: 0.3, z: [0, 3]}}]",
        "lab.yaml: obstacles[0].cylinder.centre: [0, 0, 1] has 3 values; expected [x, y] [m], the two horizontal coordinates of its axis",
    ),
    (
        ROOM + "obstacles: [{name: pillar, cylinder: {centre: [0, 0], radius: 0.3, z: [3, 0]}}]",
        "lab.yaml: obstacles[0].cylinder.z: [3, 0] is inverted; expected [low, high] with low < high",
    ),
    (
        ROOM + "obstacles: [{name: pillar, cylinder: {center: [0, 0], radius: 0.3, z: [0, 3]}}]",
        "lab.yaml: obstacles[0].cylinder.center: unknown key (did you mean 'centre'?); expected one of centre, radius, x, y, z",
    ),
    (
        ROOM + "obstacles: [{name: stairs, box: {x: [10, 12], y: [0, 1], z: [0, 1]}}]",
        "lab.yaml: obstacles[0].box: obstacle 'stairs' is outside the room (x: [10.0, 12.0], the room's x: [-4.0, 6.0]); expected an obstacle inside the room",
    ),
    (
        ROOM + "obstacles: [{name: stairs, box: {x: [1, 2], y: [0, 1], z: [3, 4]}}]",
        "lab.yaml: obstacles[0].box: obstacle 'stairs' is outside the room (z: [3.0, 4.0], the room's z: [0.0, 3.0]); expected an obstacle inside the room",
    ),
    (
        ROOM + "obstacles: [{name: pillar, cylinder: {centre: [6.5, 0], radius: 0.3, z: [0, 3]}}]",
        "lab.yaml: obstacles[0].cylinder: obstacle 'pillar' is outside the room (x: [6.2, 6.8], the room's x: [-4.0, 6.0]); expected an obstacle inside the room",
    ),
    (
        "units: mm\nroom: {x: [-4000, 6000], y: [-4000, 4000], z: [0, 3000]}\nobstacles: [{name: stairs, box: {x: [7000, 8000], y: [0, 1], z: [0, 1]}}]",
        "lab.yaml: obstacles[0].box: obstacle 'stairs' is outside the room (x: [7000.0, 8000.0], the room's x: [-4000.0, 6000.0]); expected an obstacle inside the room",
    ),
    # choices
    (ROOM + "units: meters", "lab.yaml: units: 'meters' is not recognised; expected one of mm, cm, m"),
    (ROOM + "up: Z", "lab.yaml: up: 'Z' is not recognised; expected one of x, y, z"),
    (ROOM + "up: xy", "lab.yaml: up: 'xy' is not recognised; expected one of x, y, z"),
    (ROOM + "up: ''", "lab.yaml: up: '' is not recognised; expected one of x, y, z"),
    (ROOM + "separation: {measure: 2d}", "lab.yaml: separation.measure: '2d' is not recognised; expected one of azimuth, 3d"),
    # boxes
    (
        "room: {x: [8.0, -2.0], y: [-3.0, 5.0], z: [0.0, 3.0]}",
        "lab.yaml: room.x: [8.0, -2.0] is inverted; expected [low, high] with low < high",
    ),
    ("room: {x: [1, 1], y: [0, 1], z: [0, 1]}", "lab.yaml: room.x: [1, 1] is empty; expected [low, high] with low < high"),
    (ROOM + "volume: {x: [4, -2], y: [0, 1], z: [0, 2]}", "lab.yaml: volume.x: [4, -2] is inverted; expected [low, high] with low < high"),
    (
        ROOM + "volume: {x: [-5.0, 4.0], y: [0, 1], z: [0, 2]}",
        "lab.yaml: volume.x: [-5.0, 4.0] reaches outside the room (x: [-4.0, 6.0]); expected a capture volume inside the room",
    ),
    (
        ROOM + "volume: {x: [-2, 4], y: [0, 1], z: [0, 3.5]}",
        "lab.yaml: volume.z: [0, 3.5] reaches outside the room (z: [0.0, 3.0]); expected a capture volume inside the room",
    ),
    # positive lengths
    (ROOM + "grid: {cell: 0}", "lab.yaml: grid.cell: 0 is not positive; expected a positive number [m]"),
    (ROOM + "grid: {cell: -0.01}", "lab.yaml: grid.cell: -0.01 is not positive; expected a positive number [m]"),
    (ROOM + "markers: {radius: -0.007}", "lab.yaml: markers.radius: -0.007 is not positive; expected a positive number [m]"),
    (
        ROOM + "markers: {radius_overrides: {'*TOE': 0}}",
        "lab.yaml: markers.radius_overrides['*TOE']: 0 is not positive; expected a positive number [m]",
    ),
    (ROOM + "mounting: {spacing: 0}", "lab.yaml: mounting.spacing: 0 is not positive; expected a positive number [m]"),
    (ROOM + "mounting: {setback: -0.1}", "lab.yaml: mounting.setback: -0.1 is negative; expected a non-negative number [m]"),
    # points in the room
    (
        ROOM + "cameras: [{name: cam3, position: [12.0, 0.0, 2.5]}]",
        "lab.yaml: cameras[0].position: [12.0, 0.0, 2.5] puts 'cam3' outside the room (x: [-4.0, 6.0]); expected a point inside the room",
    ),
    (
        ROOM + "cameras: [{name: cam3, position: [1.0, 0.0]}]",
        "lab.yaml: cameras[0].position: [1.0, 0.0] has 2 values; expected [x, y, z] [m]",
    ),
    (ROOM + "cameras: [{name: cam3}]", "lab.yaml: cameras[0].position: missing; expected the camera centre, position: [x, y, z] [m]"),
    (ROOM + "cameras: [{position: [1, 1, 1]}]", "lab.yaml: cameras[0].name: missing; expected a name for the camera, e.g. name: cam1"),
    (
        ROOM + "cameras: [{name: a, position: [1, 1, 1]}, {name: a, position: [2, 1, 1]}]",
        "lab.yaml: cameras[1].name: 'a' is already the name of cameras[0]; expected a unique name",
    ),
    (
        ROOM + "target: [0, 0, 4]",
        "lab.yaml: target: [0, 0, 4] puts the target outside the room (z: [0.0, 3.0]); expected a point inside the room",
    ),
    # surfaces
    (
        ROOM + "mounting: {surfaces: [x_min, north]}",
        "lab.yaml: mounting.surfaces[1]: 'north' is not a surface of a Z-up room; expected one of floor, ceiling, x_min, x_max, y_min, y_max",
    ),
    (
        ROOM + "mounting: {surfaces: [z_max]}",
        "lab.yaml: mounting.surfaces[0]: 'z_max' is not a surface of a Z-up room (z is up: its faces are floor and ceiling); expected one of floor, ceiling, x_min, x_max, y_min, y_max",
    ),
    (ROOM + "mounting: {surfaces: [walls, x_min]}", "lab.yaml: mounting.surfaces[1]: 'x_min' is listed twice; expected each surface once"),
    (
        ROOM + "mounting: {surfaces: [3]}",
        "lab.yaml: mounting.surfaces[0]: 3 is a number; expected one of floor, ceiling, x_min, x_max, y_min, y_max",
    ),
    (
        ROOM + "cameras: [{name: a, position: [1, 1, 1], surface: north}]",
        "lab.yaml: cameras[0].surface: 'north' is not a surface of a Z-up room; expected one of floor, ceiling, x_min, x_max, y_min, y_max",
    ),
    (
        ROOM + "mounting: {exclude: [{name: door, surface: walls}]}",
        "lab.yaml: mounting.exclude[0].surface: 'walls' is not a surface of a Z-up room ('walls' is only a shorthand in mounting.surfaces); expected one of floor, ceiling, x_min, x_max, y_min, y_max",
    ),
    # height band
    (
        ROOM + "mounting: {height: [1.8, 3.5]}",
        "lab.yaml: mounting.height: [1.8, 3.5] reaches above the ceiling; expected a band within [0.0, 3.0] [m] above the floor",
    ),
    (
        ROOM + "mounting: {height: [-0.5, 2.0]}",
        "lab.yaml: mounting.height: [-0.5, 2.0] starts below the floor; expected a band within [0.0, 3.0] [m] above the floor",
    ),
    (ROOM + "mounting: {height: [2.0, 1.8]}", "lab.yaml: mounting.height: [2.0, 1.8] is inverted; expected [low, high] with low < high"),
    # exclusion zones
    (
        ROOM + "mounting: {exclude: [{x: [0, 1]}]}",
        "lab.yaml: mounting.exclude[0].name: missing; expected a name for the zone, e.g. name: door",
    ),
    (
        ROOM + "mounting: {exclude: [{name: door}]}",
        "lab.yaml: mounting.exclude[0]: zone 'door' has no bounds and no surface, so it excludes every camera position; expected at least one of x, y, z or surface",
    ),
    (
        ROOM + "mounting: {exclude: [{name: door, x: [2, 1]}]}",
        "lab.yaml: mounting.exclude[0].x: [2, 1] is inverted; expected [low, high] with low <= high",
    ),
    (
        ROOM + "mounting: {exclude: [{name: door, x: [1, 2, 3]}]}",
        "lab.yaml: mounting.exclude[0].x: [1, 2, 3] has 3 values; expected [low, high] [m], null for an open side",
    ),
    (
        ROOM + "mounting: {exclude: [{name: door, x: [a, 2]}]}",
        "lab.yaml: mounting.exclude[0].x[0]: 'a' is a string; expected a number [m] or null",
    ),
    # frames
    (
        ROOM + "frames: abc",
        "lab.yaml: frames: 'abc' is not a frame range; expected 'START:STOP:STEP' with whole numbers (Python slice; any part may be empty), e.g. '100:500' or '::2'",
    ),
    (
        ROOM + "frames: '100'",
        "lab.yaml: frames: '100' is not a frame range; expected 'START:STOP:STEP' with whole numbers (Python slice; any part may be empty), e.g. '100:500' or '::2'",
    ),
    (
        ROOM + "frames: '1:2:3:4'",
        "lab.yaml: frames: '1:2:3:4' is not a frame range; expected 'START:STOP:STEP' with whole numbers (Python slice; any part may be empty), e.g. '100:500' or '::2'",
    ),
    (
        ROOM + "frames: '1.5:10'",
        "lab.yaml: frames: '1.5:10' is not a frame range; expected 'START:STOP:STEP' with whole numbers (Python slice; any part may be empty), e.g. '100:500' or '::2'",
    ),
    (ROOM + "frames: '::0'", "lab.yaml: frames: '::0' has step 0; expected a positive step (frames are read forwards)"),
    (ROOM + "frames: '::-1'", "lab.yaml: frames: '::-1' has step -1; expected a positive step (frames are read forwards)"),
    (ROOM + "frames: '500:100'", "lab.yaml: frames: '500:100' selects no frames; expected STOP after START"),
    (ROOM + "frames: '-10:-20'", "lab.yaml: frames: '-10:-20' selects no frames; expected STOP after START"),
    (
        ROOM + "frames: 100",
        "lab.yaml: frames: 100 is a number; expected 'START:STOP:STEP' with whole numbers (Python slice; any part may be empty), e.g. '100:500' or '::2', or a mapping with start, stop, step",
    ),
    (ROOM + "frames: {start: 1.5}", "lab.yaml: frames.start: 1.5 is not a whole number; expected a whole number or null"),
    (ROOM + "frames: {stop: a}", "lab.yaml: frames.stop: 'a' is a string; expected a whole number or null"),
    (ROOM + "frames: {step: 0}", "lab.yaml: frames.step: 0 is not positive; expected a positive whole number or null"),
    (ROOM + "frames: {start: 10, stop: 5}", "lab.yaml: frames: start 10, stop 5 selects no frames; expected STOP after START"),
    (ROOM + "frames: {begin: 10}", "lab.yaml: frames.begin: unknown key; expected one of start, stop, step"),
    # angles and weights
    (
        ROOM + "separation: {min_deg: 200}",
        "lab.yaml: separation.min_deg: 200 is outside [0, 180); expected an angle [degrees], at least 0 and below 180",
    ),
    (
        ROOM + "separation: {min_deg: -1}",
        "lab.yaml: separation.min_deg: -1 is outside [0, 180); expected an angle [degrees], at least 0 and below 180",
    ),
    (
        ROOM + "separation: {min_deg: 45 deg}",
        "lab.yaml: separation.min_deg: '45 deg' is a string; expected an angle [degrees], at least 0 and below 180",
    ),
    (ROOM + "trials: {weights: {'walk*': -1}}", "lab.yaml: trials.weights['walk*']: -1 is negative; expected a weight (a number >= 0)"),
]


@pytest.mark.parametrize("text, message", ERRORS, ids=[m.split(": ", 2)[1][:40] for _, m in ERRORS])
def test_validation_error_messages(text, message):
    assert error(text) == message


def test_every_error_is_one_line():
    assert all("\n" not in m for _, m in ERRORS)


def test_errors_are_config_errors_with_exit_code_2():
    with pytest.raises(ConfigError) as info:
        parse_lab("room: 1")
    assert isinstance(info.value, ValueError) and info.value.exit_code == 2
    assert str(info.value) == "<string>: room: 1 is a number; expected a mapping with keys x, y, z"


# ----------------------------------------------------------------------------- warnings

WARNINGS = [
    (
        ROOM + "grid: {cell: 0.001}",
        "lab.yaml: grid.cell: 0.001 m makes 268,000,000 map cells on the room's surfaces (about 25.7 GB for the map's "
        "layers at their peak); more than about 50,000,000 may not fit in memory: use a larger cell",
    ),
    (
        "room: {x: [0, 100], y: [0, 80], z: [0, 20]}\nvolume: {x: [0, 50], y: [0, 50], z: [0, 10], map: true}",
        "lab.yaml: grid.cell: the default 0.01 m makes 302,000,000 map cells on the room's and the capture volume's "
        "surfaces (about 29.0 GB for the map's layers at their peak); more than about 50,000,000 may not fit "
        "in memory: use a larger cell",
    ),
    (
        ROOM + "markers: {radius: 7}",
        "lab.yaml: markers.radius: 7 m is larger than any motion-capture marker; give the radius (not the diameter) "
        "in m, or set units: mm if the file is in millimetres",
    ),
    (
        ROOM + "markers: {radius_overrides: {'*TOE': 0.5}}",
        "lab.yaml: markers.radius_overrides['*TOE']: 0.5 m is larger than any motion-capture marker; give the radius "
        "(not the diameter) in m, or set units: mm if the file is in millimetres",
    ),
    (
        "room: {x: [0, 1000], y: [0, 8], z: [0, 3]}\ngrid: {cell: 1}\nmounting: {spacing: 1}",
        "lab.yaml: room.x: spans 1000.0 m, more than any laboratory; check the values, or set units: mm (or cm) if "
        "the file is not in metres",
    ),
    (
        ROOM + "mounting: {spacing: 0.005}",
        "lab.yaml: mounting.spacing: 0.005 m is finer than the map cell (0.01 m); candidates closer than one cell "
        "share it: use a spacing of at least grid.cell",
    ),
    (
        ROOM + "grid: {cell: 0.2}",
        "lab.yaml: mounting.spacing: the default 0.1 m is finer than the map cell (0.2 m); candidates closer than "
        "one cell share it: use a spacing of at least grid.cell",
    ),
    (
        ROOM + "mounting: {surfaces: [walls, ceiling], height: [1.8, 2.9]}",
        "lab.yaml: mounting.height: [1.8, 2.9] leaves out the ceiling (3.0 m above the floor); the ceiling gets no "
        "candidates: widen the band to 3.0 or drop ceiling from mounting.surfaces",
    ),
    (
        ROOM + "mounting: {surfaces: [floor], height: [0.5, 2.9]}",
        "lab.yaml: mounting.height: [0.5, 2.9] leaves out the floor (0.0 m above the floor); the floor gets no "
        "candidates: widen the band to 0.0 or drop floor from mounting.surfaces",
    ),
    (
        ROOM + "mounting: {exclude: [{name: door, x: [20, 21]}]}",
        "lab.yaml: mounting.exclude[0]: zone 'door' does not touch the room; it excludes nothing: check its bounds and surface",
    ),
    (
        ROOM + "mounting: {exclude: [{name: door, surface: y_min, y: [3, 4]}]}",
        "lab.yaml: mounting.exclude[0]: zone 'door' does not touch the y_min surface; it excludes nothing: check its bounds and surface",
    ),
    (
        ROOM + "cameras: [{name: cam1, position: [1, 1, 2.5], surface: x_min}]",
        "lab.yaml: cameras[0].surface: 'cam1' is 5.0 m from the x_min surface it is mounted on; check its position and surface",
    ),
    (
        ROOM + "obstacles: [{name: stairs, box: {x: [-5, 2.2], y: [0, 1], z: [0, 0.7]}}]",
        "lab.yaml: obstacles[0].box: obstacle 'stairs' reaches outside the room (x: [-5.0, 2.2], the room's x: "
        "[-4.0, 6.0]); only its part inside the room hides markers: check its extent",
    ),
    (
        ROOM + "obstacles: [{name: pillar, cylinder: {centre: [5.9, 0], radius: 0.3, z: [0, 3]}}]",
        "lab.yaml: obstacles[0].cylinder: obstacle 'pillar' reaches outside the room (x: [5.6, 6.2], the room's x: "
        "[-4.0, 6.0]); only its part inside the room hides markers: check its extent",
    ),
    (
        ROOM + "obstacles: [{name: stairs, box: {x: [1, 2.2], y: [0, 1], z: [0, 3]}}]\ncameras: [{name: cam1, position: [1.5, 0.5, 2.5]}]",
        "lab.yaml: cameras[0].position: camera 'cam1' is inside obstacle 'stairs'; move the camera or check the obstacle's extent",
    ),
    (
        ROOM + "body: {segments: [{name: trunk, from: [C7], to: [LASI, RASI], radius: 5}]}",
        "lab.yaml: body.segments[0].radius: 5 m is larger than any body segment; give the radius (not the diameter) "
        "in m, or set units: mm if the file is in millimetres",
    ),
]


@pytest.mark.parametrize("text, message", WARNINGS, ids=[m.split(": ", 2)[1] for _, m in WARNINGS])
def test_odd_but_valid_values_warn(text, message, monkeypatch):
    monkeypatch.setattr("camplace.model.lab.memory_budget", lambda: (float("inf"), ""))  # warnings, whatever the machine
    with pytest.warns(CamplaceWarning) as record:
        lab = parse_lab(text, "lab.yaml")
    assert isinstance(lab, Lab)
    assert [str(w.message) for w in record] == [message]


def test_the_cell_warning_threshold():
    # 10 x 8 x 3 m: 268 m2 of surfaces; at 2.3 mm that is just over the limit, at 2.4 mm under
    assert schema.WARN_CELLS == 50_000_000
    with pytest.warns(CamplaceWarning, match="may not fit in memory"):
        parse_lab(ROOM + "grid: {cell: 0.0023}")
    parse_lab(ROOM + "grid: {cell: 0.0024}")


def test_a_camera_on_its_wall_behind_the_setback_does_not_warn():
    parse_lab(ROOM + "mounting: {setback: 0.3}\ncameras: [{name: c, position: [-3.2, 0, 2.5], surface: x_min}]")


# ----------------------------------------------------------------------------- import cost


def test_importing_the_reader_does_not_import_yaml():
    code = "import sys, camplace.io.lab; print('yaml' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_a_room_in_millimetres_without_units_asks_for_units_mm(tmp_path):
    path = tmp_path / "lab.yaml"
    path.write_text("room: {x: [-4000, 6000], y: [-3000, 5000], z: [0, 3000]}\n")
    with pytest.raises(ConfigError) as e:
        load_lab(path)
    text = str(e.value)
    assert "\n" not in text and text.startswith(f"{path}: room.x: ")
    assert "did you mean `units: mm`? (then the room is 10 x 8 x 3 m)" in text
    assert "map cells" not in text  # before the map-size check
    with_units = tmp_path / "mm.yaml"
    with_units.write_text("units: mm\n" + path.read_text())
    assert np.allclose(load_lab(with_units).room.size, [10.0, 8.0, 3.0])


def test_a_room_in_metres_under_units_mm_asks_for_metres():
    with pytest.raises(ConfigError, match=r"<string>: room\.z: .*did you mean `units: m` \(or no `units` key\)\?"):
        parse_lab("units: mm\nroom: {x: [-4, 6], y: [-3, 5], z: [0, 3]}\n")


def test_a_big_room_that_is_no_unit_slip_is_not_called_one():
    # 500 km a side is no room in metres and none in millimetres (500 m): not a unit slip
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CamplaceWarning)
            parse_lab("room: {x: [0, 500000], y: [0, 500000], z: [0, 3]}\n")
    except ConfigError as e:
        assert "did you mean" not in str(e)


def test_a_camera_in_millimetres_in_a_lab_in_metres_says_so():
    text = "room: {x: [-4, 6], y: [-3, 5], z: [0, 3]}\ncameras:\n  - {name: c1, position: [-3900, 300, 2500]}\n"
    with pytest.raises(ConfigError, match=r"cameras\[0\]\.position: .*did you write it in mm\? \(-3\.9, 0\.3, 2\.5 m is inside\)"):
        parse_lab(text)
