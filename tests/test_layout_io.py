import numpy as np
import pytest
import yaml

from camplace.errors import ConfigError
from camplace.io.lab import parse_lab
from camplace.io.layout import dump_layout, load_layout, parse_layout, save_layout
from camplace.model import Camera, Layout, RecordedInfo, SolveInfo
from camplace.optimise import installer_info

LAB = parse_lab({"room": {"x": [-4, 6], "y": [-4, 4], "z": [0, 3]}}, "lab.yaml")


def _layout():
    cams = (
        Camera("cam1", [6.0, 0.5, 2.5], surface="x_max", kept=True, score=0.25, percentile=12.0),
        Camera("cam2", [1.0, -4.0, 2.4], surface="y_min", score=0.125, percentile=3.5),
    )
    info = SolveInfo(
        status="optimal",
        objective=0.375,
        objective_placed=0.125,
        gap=0.0,
        time_s=0.1,
        time_total_s=0.2,
        solver="HIGHS",
        n_candidates=10,
        n_constraints=3,
        n_variables=10,
        n_solves=1,
        separation="azimuth",
        min_separation_deg=45.0,
        min_separation_found=90.0,
        statistic="mean",
        spacing=0.1,
        fov_deg=None,
        layers=("merges",),
        tie_tolerance=1e-6,
        spread={},
        alternatives=(),
        alternative_radius=0.3,
        stable=(),
        notes=(),
        cameras={},
    )
    return Layout(cameras=cams, target=[1.0, 0.3, 1.0], name="recommended", info=info)


def _install(layout, lab=LAB):
    return {c.name: installer_info(c, lab, layout.target) for c in layout.cameras}


def test_layout_round_trip(tmp_path):
    layout = _layout()
    path = save_layout(layout, tmp_path / "layout.yaml", LAB, inputs={"lab": "lab.yaml"}, install=_install(layout))
    back = load_layout(path, LAB)
    assert [c.name for c in back.cameras] == ["cam1", "cam2"]
    for a, b in zip(layout.cameras, back.cameras):
        np.testing.assert_allclose(a.position, b.position)
        assert (a.surface, a.kept) == (b.surface, b.kept)
    np.testing.assert_allclose(back.target, layout.target)
    assert back.name == "recommended" and back.info == RecordedInfo()
    text = path.read_text()
    # installer information is in the file for people
    for key in ("height_m", "pan_deg", "tilt_deg", "from_corner_m", "install", "score", "percentile"):
        assert key in text


def test_minimal_layout_and_lab_file(tmp_path):
    p = tmp_path / "current.yaml"
    p.write_text("cameras:\n  - name: a\n    position: [6, 0, 2.5]\n  - {name: b, position: [-4, 0, 2.5], surface: x_min}\n")
    lay = load_layout(p, LAB)
    assert [c.name for c in lay.cameras] == ["a", "b"] and lay.name == "current"
    labfile = tmp_path / "lab.yaml"
    labfile.write_text("room: {x: [-4, 6], y: [-4, 4], z: [0, 3]}\ncameras:\n  - {name: c1, position: [6, 0, 2.5], surface: x_max}\n")
    assert [c.name for c in load_layout(labfile).cameras] == ["c1"]


LIST = "expected a list of cameras, each with name and position"
ROOM_OF = "outside the room of lab.yaml"


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"cameras": []}, f"l.yaml: cameras: [] is empty; {LIST}"),
        ({}, f"l.yaml: cameras: missing; {LIST}"),
        ({"cameras": {"name": "a"}}, f"l.yaml: cameras: {{'name': 'a'}} is a mapping; {LIST}"),
        ({"cams": []}, "l.yaml: cams: unknown key (did you mean 'cameras'?); expected one of layout, target, cameras"),
        ({"cameras": [{"name": "a"}]}, "l.yaml: cameras[0].position: missing; expected the camera centre, position: [x, y, z] [m]"),
        ({"cameras": [{"position": [1, 0, 1]}]}, "l.yaml: cameras[0].name: missing; expected a name for the camera, e.g. name: cam1"),
        ({"cameras": [{"name": "a", "position": [1, 2]}]}, "l.yaml: cameras[0].position: [1, 2] has 2 values; expected [x, y, z] [m]"),
        ({"cameras": [{"name": "a", "position": [1, "x", 2]}]}, "l.yaml: cameras[0].position[1]: 'x' is a string; expected a number [m]"),
        (
            {"cameras": [{"name": "a", "position": [9, 0, 1]}]},
            f"l.yaml: cameras[0].position: [9, 0, 1] is {ROOM_OF} (x: [-4.0, 6.0]); expected a point inside the room",
        ),
        (
            {"cameras": [{"name": "a", "position": [1, 0, 1]}, {"name": "a", "position": [2, 0, 1]}]},
            "l.yaml: cameras[1].name: 'a' is already the name of cameras[0]; expected a unique name",
        ),
        (
            {"cameras": [{"name": "a", "position": [1, 0, 1], "zoom": 2}]},
            "l.yaml: cameras[0].zoom: unknown key; expected one of name, position, surface, keep, aim, roll, fov, focal_px, sensor_px, max_range, residual_mm, ray_error_deg",
        ),
        (
            {"cameras": [{"name": "a", "position": [1, 0, 1], "keep": "yes"}]},
            "l.yaml: cameras[0].keep: 'yes' is a string; expected true or false",
        ),
        # the campaign's tracebacks: a surface the lab does not have, a target that is a word
        (
            {"cameras": [{"name": "a", "position": [1, 0, 3], "surface": "z_max"}]},
            "l.yaml: cameras[0].surface: 'z_max' is not a surface of a Z-up room (z is up: its faces are floor and ceiling); expected one of floor, ceiling, x_min, x_max, y_min, y_max",
        ),
        (
            {"cameras": [{"name": "a", "position": [1, 0, 1], "surface": 3}]},
            "l.yaml: cameras[0].surface: 3 is a number; expected one of floor, ceiling, x_min, x_max, y_min, y_max",
        ),
        (
            {"target": "centre", "cameras": [{"name": "a", "position": [1, 0, 1]}]},
            "l.yaml: target: 'centre' is a string; expected [x, y, z] [m]",
        ),
        (
            {"target": [0, 0, 9], "cameras": [{"name": "a", "position": [1, 0, 1]}]},
            f"l.yaml: target: [0, 0, 9] is {ROOM_OF} (z: [0.0, 3.0]); expected a point inside the room",
        ),
        (
            {"layout": ["a"], "cameras": [{"name": "a", "position": [1, 0, 1]}]},
            "l.yaml: layout: ['a'] is a list; expected a name for the layout (a string; quote it)",
        ),
    ],
)
def test_layout_errors(doc, message):
    with pytest.raises(ConfigError) as exc:
        parse_layout(doc, "l.yaml", LAB)
    assert str(exc.value) == message


def test_dump_is_plain_yaml():
    import yaml

    doc = yaml.safe_load(dump_layout(_layout(), LAB))
    assert doc["solver"]["status"] == "optimal"
    assert doc["cameras"][0]["position"] == [6.0, 0.5, 2.5]


def test_missing_layout_file_names_what_was_expected(tmp_path):
    with pytest.raises(ConfigError) as exc:
        load_layout(tmp_path / "current.yaml")
    assert (
        str(exc.value) == f"{tmp_path / 'current.yaml'}: no such file; expected the path of a layout YAML file (or a lab file with cameras)"
    )


def test_layout_errors_are_the_lab_readers_one_line_shape():
    for bad in ({"cameras": [{"name": "a", "position": [1, 0, 3], "surface": "z_max"}]}, {"target": "centre", "cameras": []}):
        with pytest.raises(ConfigError) as exc:
            parse_layout(bad, "l.yaml", LAB)
        assert "\n" not in str(exc.value) and str(exc.value).startswith("l.yaml: ")


def test_without_a_lab_any_surface_name_of_any_lab_is_accepted():
    lay = parse_layout({"cameras": [{"name": "a", "position": [1, 0, 3], "surface": "z_max"}]}, "l.yaml")
    assert lay.cameras[0].surface == "z_max"
    with pytest.raises(ConfigError) as exc:
        parse_layout({"cameras": [{"name": "a", "position": [1, 0, 3], "surface": "north"}]}, "l.yaml")
    assert str(exc.value) == (
        "l.yaml: cameras[0].surface: 'north' is not a surface name; "
        "expected one of floor, ceiling, x_min, x_max, y_min, y_max, z_min, z_max"
    )


def test_y_up_lab_checks_the_layouts_surfaces_against_its_own_names():
    lab = parse_lab("up: y\nroom: {x: [-4, 6], y: [0, 3], z: [-4, 4]}\n", "ylab.yaml")
    ok = parse_layout({"cameras": [{"name": "a", "position": [1, 2.5, 4], "surface": "z_max"}]}, "l.yaml", lab)
    assert ok.cameras[0].surface == "z_max"
    with pytest.raises(ConfigError, match=r"^l.yaml: cameras\[0\].surface: 'y_max' is not a surface of a Y-up room"):
        parse_layout({"cameras": [{"name": "a", "position": [1, 2.5, 4], "surface": "y_max"}]}, "l.yaml", lab)


def test_a_written_layout_on_the_wall_reads_back_despite_rounding(tmp_path):
    # positions are written to 0.1 mm: a camera on a wall at x = 6.00006 m rounds to 6.0001
    lab = parse_lab({"room": {"x": [-4, 6.00006], "y": [-4, 4], "z": [0, 3]}}, "lab.yaml")
    cam = Camera("c", [6.00006, 0.0, 2.5], surface="x_max")
    path = save_layout(Layout(cameras=(cam,)), tmp_path / "layout.yaml")
    assert "6.0001" in path.read_text()
    assert load_layout(path, lab).cameras[0].name == "c"


def test_informational_keys_are_read_back_and_ignored(tmp_path):
    path = save_layout(_layout(), tmp_path / "layout.yaml", LAB, inputs={"lab": "lab.yaml"}, install=_install(_layout()))
    text = path.read_text()
    assert "solver:" in text and "install:" in text
    assert [c.name for c in load_layout(path, LAB).cameras] == ["cam1", "cam2"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "no settings (empty, or only comments); expected a mapping with a cameras: list"),
        ("- a\n", "the top level is a list (['a']); expected a mapping with a cameras: list (a layout file) or a room: (a lab file)"),
        (
            "cameras: [\n",
            "line 2, column 1: not valid YAML (expected the node content, but found '<stream end>'); expected a YAML mapping with a cameras: list",
        ),
    ],
)
def test_layout_file_problems(tmp_path, text, message):
    path = tmp_path / "l.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_layout(path, LAB)
    assert str(exc.value) == f"{path}: {message}"


def test_check_layout_against_a_lab_found_later():
    from camplace.io.layout import check_layout

    lay = parse_layout({"cameras": [{"name": "a", "position": [1, 0, 3], "surface": "z_max"}]}, "l.yaml")
    with pytest.raises(ConfigError) as exc:
        check_layout(lay, LAB, "l.yaml")
    assert str(exc.value).startswith("l.yaml: cameras[0].surface: 'z_max' is not a surface of a Z-up room")
    good = parse_layout({"cameras": [{"name": "a", "position": [1, 0, 3], "surface": "ceiling"}]}, "l.yaml")
    assert check_layout(good, LAB, "l.yaml") is good


def test_compare_without_a_lab_checks_layout_surfaces_against_the_default_lab(tmp_path):
    """A layout read before its lab is known (``compare`` without ``--lab``) is checked
    once the default lab is made: a Y-up wall name in a Z-up room is a one-line error."""
    from pathlib import Path

    import camplace
    from camplace.assess.compare import compare

    trial = camplace.load_trial(Path(__file__).parents[1] / "examples" / "trials" / "walk01.c3d")
    p = tmp_path / "current.yaml"
    p.write_text("cameras:\n  - {name: a, position: [0, 0, 2.5], surface: z_max}\n")
    with pytest.raises(ConfigError, match=r"current.yaml: cameras\[0\].surface: 'z_max' is not a surface of a Z-up room"):
        compare([p], [trial])


def test_the_solver_block_reads_back_into_a_record(tmp_path):
    # what a coverage solve writes (and what older files hold) reads back as the trials solved on
    p = tmp_path / "old.yaml"
    p.write_text(
        "cameras:\n  - {name: a, position: [6, 0, 2.5]}\n"
        "solver: {objective_kind: coverage, status: optimal, solved_on: [walk01, walk02], unknown_key: 1}\n"
    )
    back = load_layout(p, LAB)
    assert back.info == RecordedInfo(solved_on=("walk01", "walk02"))
    assert back.info.to_dict() == {"solved_on": ["walk01", "walk02"]}
    assert RecordedInfo.from_dict(None) == RecordedInfo() and RecordedInfo.from_dict({"solved_on": "walk01"}) == RecordedInfo()
    again = yaml.safe_load(dump_layout(back))
    assert again["solver"] == {"solved_on": ["walk01", "walk02"]}


def test_the_record_gives_the_keys_in_their_order():
    info = _layout().info
    keys = list(info.to_dict())
    assert keys[:4] == ["status", "objective", "objective_placed", "gap"] and keys[-1] == "cameras"
    doc = yaml.safe_load(dump_layout(_layout(), LAB))
    assert list(doc["solver"]) == [k for k in keys if k not in ("cameras", "alternatives")]
    assert "height_m" not in doc["cameras"][0]  # the installer rows only when the caller gives them
