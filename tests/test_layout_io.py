import numpy as np
import pytest

from camplace.errors import ConfigError
from camplace.io.lab import parse_lab
from camplace.io.layout import dump_layout, load_layout, parse_layout, save_layout
from camplace.model import Camera, Layout

LAB = parse_lab({"room": {"x": [-4, 6], "y": [-4, 4], "z": [0, 3]}}, "lab.yaml")


def _layout():
    cams = (
        Camera("cam1", [6.0, 0.5, 2.5], surface="x_max", kept=True, score=0.25, percentile=12.0),
        Camera("cam2", [1.0, -4.0, 2.4], surface="y_min", score=0.125, percentile=3.5),
    )
    return Layout(cameras=cams, target=[1.0, 0.3, 1.0], name="recommended", solver={"status": "optimal", "objective": 0.375, "gap": 0.0})


def test_layout_round_trip(tmp_path):
    layout = _layout()
    path = save_layout(layout, tmp_path / "layout.yaml", LAB, inputs={"lab": "lab.yaml"})
    back = load_layout(path, LAB)
    assert [c.name for c in back.cameras] == ["cam1", "cam2"]
    for a, b in zip(layout.cameras, back.cameras):
        np.testing.assert_allclose(a.position, b.position)
        assert (a.surface, a.kept) == (b.surface, b.kept)
    np.testing.assert_allclose(back.target, layout.target)
    assert back.name == "recommended"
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


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"cameras": []}, "l.yaml: cameras: not a list of cameras; expected a list of {name, position}"),
        ({}, "l.yaml: cameras: missing; expected a list of {name, position}"),
        ({"cams": []}, "l.yaml: cams: unknown key; expected one of layout, target, cameras, solver, alternatives, inputs"),
        ({"cameras": [{"name": "a"}]}, "l.yaml: cameras[0].position: None is not a point; expected [x, y, z] [m]"),
        ({"cameras": [{"name": "a", "position": [1, 2]}]}, "l.yaml: cameras[0].position: [1, 2] is not a point; expected [x, y, z] [m]"),
        ({"cameras": [{"name": "a", "position": [9, 0, 1]}]}, "l.yaml: cameras[0].position: [9, 0, 1] is outside the room of lab.yaml; expected a point inside it"),
        ({"cameras": [{"name": "a", "position": [1, 0, 1]}, {"name": "a", "position": [2, 0, 1]}]}, "l.yaml: cameras[1].name: 'a' is used twice; expected unique camera names"),
        ({"cameras": [{"name": "a", "position": [1, 0, 1], "zoom": 2}]}, "l.yaml: cameras[0].zoom: unknown key; expected one of name, position, surface, keep"),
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
    assert str(exc.value) == f"{tmp_path / 'current.yaml'}: no such file; expected the path of a layout YAML file (or a lab file with cameras)"
