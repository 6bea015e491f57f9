"""The config schema: one table of fields that the readers, the model, dump_lab and
docs/config.md follow."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pytest

from camplace.config import schema, validate
from camplace.config.validate import check_option
from camplace.io.lab import dump_lab, parse_lab
from camplace.model import Camera, Lab, Mounting, Zone

DOCS = Path(__file__).resolve().parents[1] / "docs" / "config.md"
ROOM = {"room": {"x": [0, 10], "y": [0, 8], "z": [0, 3]}}


# ----------------------------------------------------------------------------- the table


def test_accessors():
    assert schema.default("grid.cell") == 0.01
    assert schema.default("markers.radius") == 0.007
    assert schema.default("separation.min_deg") == 45.0
    assert schema.default("mounting.spacing") == 0.1
    assert schema.default("separation.measure") == "azimuth"
    assert schema.choices("separation.measure") == ("azimuth", "3d")
    assert schema.choices("--statistic") == ("mean", "max", "mean+max")
    assert schema.choices("--scale") == ("linear", "sqrt", "log")
    assert schema.choices("--lost") == ("both", "far")
    assert schema.choices("--separation") == schema.choices("separation.measure")
    assert schema.keys("") == (
        "name",
        "units",
        "up",
        "room",
        "volume",
        "grid",
        "markers",
        "frames",
        "mounting",
        "camera",
        "cameras",
        "target",
        "separation",
        "trials",
        "body",
        "obstacles",
        "scheduler",
        "scheduler_timeout",
    )
    assert schema.keys("cameras[]") == (
        "name",
        "position",
        "surface",
        "keep",
        "aim",
        "roll",
        "fov",
        "focal_px",
        "sensor_px",
        "max_range",
        "residual_mm",
        "ray_error_deg",
    )
    assert schema.keys("camera") == ("fov", "focal_px", "sensor_px", "max_range", "ray_error_px", "resolution_px")
    assert schema.required("cameras[]") == ("name", "position")
    assert schema.field("cameras", "layout").required and not schema.field("cameras").required
    with pytest.raises(KeyError, match="required"):
        schema.default("room.x")
    with pytest.raises(KeyError, match="not a key"):
        schema.field("grid.size")
    with pytest.raises(KeyError, match="not a choice"):
        schema.choices("grid.cell")


def test_keys_are_unique_and_their_sections_declared():
    for table in (schema.LAB_FIELDS, schema.LAYOUT_FIELDS, schema.OPTION_FIELDS):
        keys = [f.key for f in table]
        assert len(keys) == len(set(keys))
        declared = {f.key for f in table} | {f.key + "[]" for f in table if f.kind == "list"} | {""}
        for f in table:
            if not f.key.startswith("-"):
                assert f.parent in declared, f.key


def test_every_field_is_well_formed():
    kinds = {
        "section",
        "list",
        "string",
        "choice",
        "bool",
        "length",
        "number",
        "whole",
        "span",
        "point",
        "bounds",
        "frames",
        "globs",
        "glob-lengths",
        "glob-weights",
        "marker-segments",
        "surface",
        "surfaces",
        "info",
        "pair",
        "labels",
        "aim",
        "angles",
        "pixels",
    }
    for f in schema.LAB_FIELDS + schema.LAYOUT_FIELDS + schema.OPTION_FIELDS:
        assert f.kind in kinds, f.key
        assert f.doc and "\n" not in f.doc, f.key
        assert f.unit in ("", "length", "m", "degrees", "cells", "s", "pixels"), f.key
        assert f.check in ("", "positive", "non-negative") or schema.check_range(f.check), f.key
        assert bool(f.choices) == (f.kind == "choice"), f.key
        if f.kind == "choice" and f.default is not None:
            assert f.default in f.choices, f.key
        if f.required:
            assert f.missing or f.kind == "section" and f.key in ("room",), f.key


def test_the_model_defaults_are_the_schemas():
    lab = Lab(room=None)  # type: ignore[arg-type]  # only the defaults are looked at
    for f in schema.LAB_FIELDS:
        if not f.attr or f.required:
            continue
        value = lab
        for part in f.attr.split("."):
            value = getattr(value, part)
        assert value == f.default or (value is None and f.default is None), f.key
    cam = Camera("c", [0, 0, 0])
    assert (cam.surface, cam.kept) == (schema.default("cameras[].surface"), schema.default("cameras[].keep"))
    assert Zone("z", [0, 0, 0], [1, 1, 1]).surface == schema.default("mounting.exclude[].surface")
    assert Mounting().spacing == schema.default("mounting.spacing")


def test_every_lab_attribute_that_is_a_setting_has_a_field():
    attrs = {f.attr.split(".")[0] for f in schema.LAB_FIELDS if f.attr} | {"room", "volume", "source", "is_default"}
    assert {f.name for f in dataclasses.fields(Lab)} == attrs
    mounting = {f.attr.split(".")[1] for f in schema.LAB_FIELDS if f.attr.startswith("mounting.")}
    assert {f.name for f in dataclasses.fields(Mounting)} == mounting


def test_every_key_is_read_and_written():
    # A lab with every key away from its default: dump writes each key and reads it back.
    text = """\
name: every key
units: m
up: y
room: {x: [0, 10], y: [0, 3], z: [0, 8]}
volume: {x: [1, 9], y: [0, 2], z: [1, 7], map: true}
grid: {cell: 0.05, shadow_cell: 0.15, max_cells: 123456789}
markers: {radius: 0.008, radius_overrides: {"*TOE": 0.005}, include: ["*ASI"], exclude: [C7], zero_is_gap: false}
frames: "10:500:2"
mounting:
  surfaces: [x_min, ceiling]
  height: [1.5, 3.0]
  spacing: 0.2
  setback: 0.1
  tiers: [[1.5, 2.2], [2.2, 3.0], ceiling]
  exclude: [{name: door, surface: x_min, x: [null, 1], y: [1, 2], z: [0, 2]}]
camera: {fov: [56, 42], max_range: 14, ray_error_px: 0.35, resolution_px: 1920}
cameras:
  - {name: c, position: [0.1, 2.5, 4], surface: x_min, keep: true, aim: [5, 1, 4], roll: 2.5, fov: [60, 45],
     max_range: 11, residual_mm: 0.25, ray_error_deg: 0.004}
  - {name: d, position: [9.9, 2.5, 4], aim: {pan: 170, tilt: -25}, roll: -4, focal_px: [1100, 1100], sensor_px: [1280, 1024]}
target: [5, 1, 4]
separation: {min_deg: 60, min_sight_deg: 20, measure: 3d, objective: coverage, min_cameras: 3}
trials: {weights: {"a*": 2}, normalise: true}
body:
  template: none
  facing_deg: 7.5
  hosts: {C7: trunk, RTHI: none}
  segments: [{name: trunk, from: [C7], to: [LASI, RASI], radius: 0.15}]
obstacles:
  - {name: stairs, box: {x: [1, 2.2], y: [0, 0.7], z: [1, 2]}}
  - {name: pillar, cylinder: {centre: [8.1, 6.3], radius: 0.3, y: [0, 3]}}
scheduler: tcp://10.0.0.5:8786
scheduler_timeout: 2.5
"""
    lab = parse_lab(text, "every.yaml")
    dumped = dump_lab(lab)
    for f in schema.LAB_FIELDS:
        if f.key != "units" and not f.key.startswith("frames."):
            assert re.search(rf"^\s*-?\s*{re.escape(f.name)}:", dumped, re.M), f.key
    again = parse_lab(dumped, "dumped")
    assert dump_lab(again) == dumped
    for f in schema.LAB_FIELDS:
        if f.attr and not f.required and f.kind not in ("list", "section"):
            value = lab
            for part in f.attr.split("."):
                value = getattr(value, part)
            assert str(value) != str(f.default), f"{f.key} was left at its default in this test"


def test_importing_the_schema_imports_nothing_heavy():
    code = "import sys, camplace.config.schema; print(sorted(m for m in ('numpy', 'yaml') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# ----------------------------------------------------------------------------- docs/config.md


def _doc_rows() -> list[tuple[str, list[str], str, str]]:
    """(file, keys, type, default) of every row of a key table in docs/config.md."""
    rows, file, in_keys = [], "lab", False
    for line in DOCS.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            title = line[3:].strip()
            file = {"Layout files": "layout", "Shared command-line options": "option"}.get(title, "lab")
        if not line.startswith("|"):
            in_keys = False
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] == "key":
            in_keys = True
            continue
        if not in_keys or set(cells[0]) <= {"-"}:
            continue
        keys = [k.replace("[i]", "[]") for k in re.findall(r"`([^`]+)`", cells[0])]
        rows.append((file, keys, cells[1], cells[2]))
    return rows


def _shown_default(f: schema.Field) -> str:
    d = f.default
    if d is schema.REQUIRED:
        return "required"
    if d is None:
        return "none"
    if isinstance(d, bool):
        return f"`{'true' if d else 'false'}`"
    if isinstance(d, str):
        return f"`{d}`" if d else '`""`'
    if isinstance(d, float):
        return f"`{d!r}`"
    if isinstance(d, int):
        return f"`{d}`"
    if d == ():
        return "`{}`" if f.kind.startswith("glob-") or f.kind == "marker-segments" else "`[]`"
    if isinstance(d, tuple) and all(isinstance(x, float) for x in d):
        return "`[" + ", ".join(f"{x!r}" for x in d) + "]`"
    raise AssertionError(f"{f.key}: no way to show {d!r}")


_UNIT_WORDS = {"length": "length", "m": "[m]", "degrees": "[degrees]", "cells": "cells", "s": "[s]", "pixels": "[pixels]"}
_CHECK_WORDS = {"positive": "positive", "non-negative": "≥ 0"}


def test_docs_document_every_field_and_no_other():
    rows = _doc_rows()
    documented = {(file, key) for file, keys, _, _ in rows for key in keys}
    for file, table in (("lab", schema.LAB_FIELDS), ("layout", schema.LAYOUT_FIELDS), ("option", schema.OPTION_FIELDS)):
        for f in table:
            if f.kind == "section" and (file, f.key) not in documented:
                # a section is documented by its heading
                assert f"\n### {f.key}\n" in DOCS.read_text(encoding="utf-8"), f.key
                continue
            assert (file, f.key) in documented, f"{file} key {f.key} is not in docs/config.md"
    for file, keys, _, _ in rows:
        for key in keys:
            assert key in schema._INDEX[file], f"docs/config.md documents {key!r}, which the {file} schema does not have"


def test_docs_give_each_fields_default_choices_unit_and_check():
    for file, keys, kind_text, default_text in _doc_rows():
        for key in keys:
            f = schema.field(key, file)
            assert default_text.startswith(_shown_default(f)), f"{key}: docs say default {default_text!r}"
            for choice in f.choices:
                assert f"`{choice}`" in kind_text, f"{key}: choice {choice} not in {kind_text!r}"
            if f.unit:
                assert _UNIT_WORDS[f.unit] in kind_text, f"{key}: unit {f.unit} not in {kind_text!r}"
            if f.check:
                assert _CHECK_WORDS.get(f.check, f.check) in kind_text, f"{key}: {f.check} not in {kind_text!r}"


def test_the_docs_limits_are_the_schemas():
    text = " ".join(DOCS.read_text(encoding="utf-8").split())
    assert f"{schema.MAX_CANDIDATES:,} candidate positions" in text
    assert f"more than {schema.MAX_FILE_BYTES // 1_000_000} MB" in text
    assert f"nested more than {schema.MAX_DEPTH} levels deep" in text
    assert f"above about {schema.WARN_CELLS // 1_000_000} million cells" in text
    assert f"`{schema.default('grid.max_cells')}`" in text
    assert f"at most {schema.MAX_OBSTACLES:,} obstacles and {schema.MAX_SEGMENTS:,} body segments" in text


# ----------------------------------------------------------------------------- command-line options


@pytest.mark.parametrize(
    "flag, value, message",
    [
        ("--alternatives", 1000, "--alternatives: 1000 is not allowed; expected a whole number from 0 to 20"),
        ("--alternatives", -1, "--alternatives: -1 is not allowed; expected a whole number from 0 to 20"),
        ("--alternatives", 2.5, "--alternatives: 2.5 is not allowed; expected a whole number from 0 to 20"),
        ("--alternatives", None, "--alternatives: None is not allowed; expected a whole number from 0 to 20"),
        ("--cameras", 0, "--cameras: 0 is not allowed; expected a whole number >= 1"),
        ("--spacing", 0.0, "--spacing: 0.0 is not allowed; expected a candidate spacing > 0 [m]"),
        ("--spacing", "wide", "--spacing: 'wide' is not a number; expected a candidate spacing > 0 [m]"),
        ("--spacing", True, "--spacing: True is not allowed; expected a candidate spacing > 0 [m]"),
        ("--spacing", float("nan"), "--spacing: nan is not allowed; expected a candidate spacing > 0 [m]"),
        ("--min-separation", 180.5, "--min-separation: 180.5 is not allowed; expected an angle from 0 to 180 [degrees]"),
        ("--fov", 0, "--fov: 0 is not allowed; expected an angle > 0 and <= 360 [degrees]"),
        ("--merge-margin-deg", 90, "--merge-margin-deg: 90 is not allowed; expected an angle >= 0 and < 90 [degrees]"),
        ("--merge-margin-px", -0.5, "--merge-margin-px: -0.5 is not allowed; expected a margin >= 0 [pixels]"),
        ("--time-limit", -1, "--time-limit: -1 is not allowed; expected a time >= 0 [s]"),
        ("--scale", "loud", "--scale: 'loud' is not allowed; expected one of linear, sqrt, log"),
        ("--lost", "near", "--lost: 'near' is not allowed; expected one of both, far"),
    ],
)
def test_check_option_messages(flag, value, message):
    from camplace.errors import ConfigError

    with pytest.raises(ConfigError) as info:
        check_option(flag, value)
    assert str(info.value) == message


def test_check_option_passes_good_values_and_the_limits():
    assert check_option("--alternatives", 0) == 0
    assert check_option("--alternatives", schema.MAX_ALTERNATIVES) == schema.MAX_ALTERNATIVES
    assert check_option("--min-separation", 0.0) == 0.0 and check_option("--min-separation", 180) == 180.0
    assert check_option("--fov", 360) == 360.0 and check_option("--spacing", "0.25") == 0.25
    assert check_option("--spacing", None) is None and check_option("--separation", None) is None
    for f in schema.OPTION_FIELDS:
        if f.default is not None and not f.required:
            assert check_option(f.key, f.default) == f.default


def test_the_lab_keys_range_is_the_schemas():
    # separation.min_deg is read by its field: the check [0, 180) says the words
    with pytest.raises(Exception) as info:
        parse_lab({**ROOM, "separation": {"min_deg": 180}}, "lab.yaml")
    assert str(info.value) == (
        "lab.yaml: separation.min_deg: 180 is outside [0, 180); expected an angle [degrees], at least 0 and below 180"
    )


def test_the_validator_imports_nothing_heavy():
    code = "import sys, camplace.config.validate; print(sorted(m for m in ('numpy', 'yaml') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_schemas_docstring_examples_run():
    import doctest

    result = doctest.testmod(schema, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 5 and result.failed == 0
    result = doctest.testmod(validate, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 2 and result.failed == 0
