"""The commands layer: each command as a function, the same outputs as the command line,
the same one-line errors, and the command line's documented forms."""

import doctest
import math
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support.c3dfactory import write_c3d

import camplace
from camplace import commands
from camplace.cli import build_parser, main, parse_args
from camplace.commands import MapOptions, ScoreOptions, SolveOptions, TrialSelection, VisibilityOptions
from camplace.commands import options as opts
from camplace.errors import ConfigError
from camplace.model import EvaluationInfo

ROOT = Path(__file__).resolve().parents[1]

LAB_YAML = """
name: test lab
room: {x: [-2.0, 4.0], y: [-2.0, 3.0], z: [0.0, 2.5]}
grid: {cell: 0.05}
volume: {x: [-0.5, 1.8], y: [0.0, 1.0], z: [0.0, 1.5]}
mounting:
  height: [0.3, 2.5]
  spacing: 0.25
cameras:
  - {name: wall1, position: [-2.0, 0.5, 2.2], surface: x_min, keep: true}
  - {name: wall2, position: [4.0, -1.5, 2.2], surface: x_max}
"""


def _walker(path, n_frames=20, offset=0.0):
    t = np.linspace(0, 1, n_frames)
    base = np.stack([1.2 * t + offset, 0.5 + 0 * t, 0.9 + 0.02 * np.sin(6 * t)], axis=1)
    offs = np.array([[0, -0.12, 0.1], [0, 0.12, 0.1], [0.05, -0.1, -0.4], [0.05, 0.1, -0.4], [0.1, -0.1, -0.85]])
    return write_c3d(path, ["LASI", "RASI", "LKNE", "RKNE", "LTOE"], (base[:, None, :] + offs[None]) * 1000.0)


@pytest.fixture
def files(tmp_path):
    lab = tmp_path / "lab.yaml"
    lab.write_text(LAB_YAML)
    return {"trial": _walker(tmp_path / "walk01.c3d"), "lab": lab, "dir": tmp_path}


def _names(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


# ----------------------------------------------------------------------------- the functions


def test_run_map_writes_what_the_command_line_writes(files, capsys):
    cli_out, py_out = files["dir"] / "cli", files["dir"] / "py"
    assert main(["-q", "map", str(files["trial"]), "--out", str(cli_out), "--frames", "::2"]) == 0
    capsys.readouterr()
    r = camplace.run_map([files["trial"]], select=TrialSelection(frames="::2"), out=py_out)
    assert capsys.readouterr() == ("", "")  # the commands layer prints nothing
    assert _names(py_out) == _names(cli_out) == {"map.png", "occlusion.npz", "lab-default.yaml", "manifest.json"}
    assert sorted(p.name for p in r.written) == sorted(_names(py_out))
    assert (py_out / "lab-default.yaml").read_text() == (cli_out / "lab-default.yaml").read_text()
    a, b = camplace.load_map(cli_out / "occlusion.npz"), camplace.load_map(py_out / "occlusion.npz")
    for name in a.surfaces:
        np.testing.assert_array_equal(a[name].counts, b[name].counts)
    assert r.omap.n_cones == a.n_cones == 10 * 5 * 4 and r.lab.is_default and len(r.trials) == 1
    assert r.notes and r.notes[0].startswith("no --lab given: using a default lab around the recorded movement, room x [")


def test_run_map_without_out_writes_nothing(files, monkeypatch):
    monkeypatch.chdir(files["dir"])
    before = _names(files["dir"])
    r = camplace.run_map([files["trial"]], lab=files["lab"], mapping=MapOptions(volume=True))
    assert r.written == () and _names(files["dir"]) == before
    # a lab was given (no default-lab note); the test's few markers fit no body template
    assert r.notes == (
        "walk01: no body template fits its markers, so the body layer is empty; name the segments in the lab "
        "file's body.segments (docs/body.md)",
    )
    assert any(name.startswith("volume.") for name in r.omap.surfaces)


def test_run_solve_writes_what_the_command_line_writes(files, capsys):
    cli_out, py_out = files["dir"] / "cli", files["dir"] / "py"
    argv = ["-q", "solve", "-k", "3", "--lab", str(files["lab"]), str(files["trial"]), "--alternatives", "1", "--out", str(cli_out)]
    assert main(argv) == 0
    capsys.readouterr()
    r = camplace.run_solve([str(files["trial"])], lab=str(files["lab"]), request=SolveOptions(cameras=3, alternatives=1), out=py_out)
    assert capsys.readouterr() == ("", "")
    assert _names(py_out) == _names(cli_out) == {"layout.yaml", "report.html", "map.png", "plan.png", "occlusion.npz", "manifest.json"}
    lab = camplace.load_lab(files["lab"])
    cli_layout, py_layout = camplace.load_layout(cli_out / "layout.yaml", lab), camplace.load_layout(py_out / "layout.yaml", lab)
    np.testing.assert_array_equal(cli_layout.positions, py_layout.positions)
    np.testing.assert_array_equal(r.layout.positions, py_layout.positions)
    assert r.layout.info.status == "optimal" and len(r.layout.info.alternatives) == 1
    assert r.inputs["lab"] == str(files["lab"]) and r.inputs["frames"] == "all" and r.elapsed >= 0
    for text in ("wall1", "Alternatives", "walk01"):
        assert text in (py_out / "report.html").read_text()


def test_run_solve_and_evaluate_on_a_map_file(files):
    maps = files["dir"] / "maps"
    camplace.run_map([files["trial"]], lab=files["lab"], out=maps)
    r = camplace.run_solve(lab=files["lab"], map_file=maps / "occlusion.npz", request=SolveOptions(cameras=2, alternatives=0))
    assert r.trials == () and len(r.layout.cameras) == 2 and r.inputs["map"] == str(maps / "occlusion.npz")
    e = camplace.run_evaluate(files["lab"], lab=files["lab"], map_file=maps / "occlusion.npz", out=files["dir"] / "e")
    assert e.layout.name == "lab" and isinstance(e.layout.info, EvaluationInfo)
    assert e.inputs["layout"] == str(files["lab"])
    assert "report.html" in _names(files["dir"] / "e")
    # objects work as well as files
    lab = camplace.load_lab(files["lab"])
    again = camplace.run_evaluate(e.layout, lab=lab, map_file=r.omap)
    assert again.layout.info.objective == pytest.approx(e.layout.info.objective)


def test_every_command_reads_its_inputs_one_way(files):
    """The lab given (file or Lab), or the default lab around the movement with the note
    that says so (pointing at lab-default.yaml only where a folder is written), and a
    map file, which needs the lab it was made with."""
    from camplace.commands._inputs import default_lab_note, load_inputs
    from camplace.mapping.occlusion import lab_for

    select = TrialSelection()
    made = load_inputs([files["trial"]], None, select)
    assert made.lab.is_default and made.lab == lab_for(list(made.trials))
    assert made.notes == (default_lab_note(made.lab, made.trials),) and made.notes[0].endswith(
        "(see lab-default.yaml in the output folder)"
    )
    view = load_inputs([files["trial"]], None, select, folder=False)
    assert view.notes == (default_lab_note(view.lab, view.trials, folder=False),) and "lab-default.yaml" not in view.notes[0]
    given = load_inputs([files["trial"]], files["lab"], select, MapOptions(volume=True))
    assert given.notes == () and given.lab.map_volume and not given.lab.is_default
    assert load_inputs([files["trial"]], given.lab, select).lab is given.lab
    with pytest.raises(ConfigError, match=r"^--map: give the lab it was made with"):
        load_inputs([files["trial"]], None, select, map_file=files["dir"] / "occlusion.npz")
    with pytest.raises(ConfigError, match=r"^compare: no trials given; expected C3D files$"):
        camplace.run_compare([files["lab"]], [])


def test_run_compare_and_its_notes(files):
    lab0 = camplace.default_lab([camplace.load_trial(files["trial"])])
    (x0, _, _), (x1, y1, _) = lab0.room.lo, lab0.room.hi
    good, wide = files["dir"] / "good.yaml", files["dir"] / "wide.yaml"
    good.write_text(f"layout: good\ncameras:\n  - {{name: g1, position: [{x0}, 0.5, 2.0]}}\n  - {{name: g2, position: [{x1}, 0.5, 2.0]}}\n")
    wide.write_text(
        f"layout: wide\ncameras:\n  - {{name: w1, position: [{x0}, 0.5, 2.0]}}\n  - {{name: w2, position: [0.5, {y1 + 0.3}, 2.0]}}\n"
    )
    r = camplace.run_compare([good, wide], [files["trial"]], out=files["dir"] / "cmp", predict=VisibilityOptions(lost="far"))
    assert [l.name for l in r.comparison.layouts] == ["good", "wide"]
    assert r.lab.is_default and r.notes[0].startswith("no --lab given: using a default lab")
    assert r.notes[1].startswith("the default room was grown to hold the layouts' cameras")
    assert r.summary["lost_rule"] == "far" and r.summary["outputs"]["report"] == str(files["dir"] / "cmp" / "report.html")
    assert _names(files["dir"] / "cmp") == {
        "report.html",
        "comparison.json",
        "bars.png",
        "plan.png",
        "map-good.png",
        "map-wide.png",
        "seeing-good.png",
        "seeing-wide.png",
        "lab-default.yaml",
        "manifest.json",
    }


def test_run_preview_info_masks(files):
    r = camplace.run_preview(files["lab"], out=files["dir"] / "p.png")
    assert r.candidates.n > 0 and r.written == files["dir"] / "p.png" and r.written.read_bytes()[:4] == b"\x89PNG"
    assert camplace.run_preview(files["lab"], spacing=0.5).candidates.n < r.candidates.n
    info = camplace.run_info([files["trial"]], select=TrialSelection(frames=(0, 10, None)))
    assert len(info.infos) == 1 and "walk01" in info.text[0] and "LASI" in info.text[0]


def test_pipeline_solve_shares_the_map_step(files):
    trial = camplace.load_trial(files["trial"])
    lab = camplace.load_lab(files["lab"])
    via_trials = camplace.solve([trial], lab, cameras=2)
    via_map = camplace.solve(camplace.occlusion_map([trial], lab), lab, cameras=2)
    np.testing.assert_array_equal(via_trials.positions, via_map.positions)
    with pytest.raises(ConfigError, match="a lab is needed with a precomputed map"):
        camplace.solve(camplace.occlusion_map([trial], lab), None, cameras=2)


def test_the_package_docstring_example_runs():
    result = doctest.testmod(commands, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


# ----------------------------------------------------------------------------- options


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: SolveOptions(cameras=0), "--cameras: 0 is not allowed; expected a whole number >= 1"),
        (lambda: SolveOptions(cameras=2.5), "--cameras: 2.5 is not allowed; expected a whole number >= 1"),
        (lambda: SolveOptions(cameras=3, alternatives=21), "--alternatives: 21 is not allowed; expected a whole number from 0 to 20"),
        (lambda: SolveOptions(cameras=3, alternatives=-1), "--alternatives: -1 is not allowed; expected a whole number from 0 to 20"),
        (lambda: SolveOptions(cameras=3, time_limit=float("nan")), "--time-limit: nan is not allowed; expected a time >= 0 [s]"),
        (lambda: SolveOptions(cameras=3, time_limit=-0.5), "--time-limit: -0.5 is not allowed; expected a time >= 0 [s]"),
        (lambda: SolveOptions(cameras=3, time_limit="soon"), "--time-limit: 'soon' is not a number; expected a time >= 0 [s]"),
        (lambda: ScoreOptions(spacing=float("inf")), "--spacing: inf is not allowed; expected a candidate spacing > 0 [m]"),
        (lambda: ScoreOptions(spacing=-0.1), "--spacing: -0.1 is not allowed; expected a candidate spacing > 0 [m]"),
        (
            lambda: ScoreOptions(min_separation=float("nan")),
            "--min-separation: nan is not allowed; expected an angle from 0 to 180 [degrees]",
        ),
        (lambda: ScoreOptions(min_separation=181), "--min-separation: 181 is not allowed; expected an angle from 0 to 180 [degrees]"),
        (lambda: ScoreOptions(statistic="median"), "--statistic: 'median' is not allowed; expected one of mean, max, mean+max"),
        (lambda: ScoreOptions(separation="2d"), "--separation: '2d' is not allowed; expected one of azimuth, 3d"),
        (lambda: MapOptions(scale="cubic"), "--scale: 'cubic' is not allowed; expected one of linear, sqrt, log"),
        (lambda: VisibilityOptions(lost="near"), "--lost: 'near' is not allowed; expected one of both, far"),
        (lambda: VisibilityOptions(fov=float("inf")), "--fov: inf is not allowed; expected an angle > 0 and <= 360 [degrees]"),
        (
            lambda: VisibilityOptions(merge_margin_deg=90),
            "--merge-margin-deg: 90 is not allowed; expected an angle >= 0 and < 90 [degrees]",
        ),
        (lambda: VisibilityOptions(resolution=float("nan")), "--resolution: nan is not allowed; expected a number of pixels > 0"),
        (lambda: VisibilityOptions(merge_margin_px=-1), "--merge-margin-px: -1 is not allowed; expected a margin >= 0 [pixels]"),
        (lambda: TrialSelection(frames="1:2:3:4"), "--frames: '1:2:3:4' is not START:STOP:STEP; expected e.g. 0:300:2 or ::5"),
        (
            lambda: TrialSelection(frames=(0, 10, 0)),
            "--frames: (0, 10, 0) is not allowed; expected (start, stop, step), whole numbers or None, step > 0",
        ),
        (lambda: TrialSelection(include=[1]), "--include: [1] is not a list of label globs; expected strings"),
    ],
)
def test_options_refuse_bad_values_in_one_line(make, message):
    with pytest.raises(ConfigError) as exc:
        make()
    assert str(exc.value) == message


def test_option_defaults_are_the_schemas():
    from camplace.config import schema

    assert MapOptions().scale == schema.default("--scale") and ScoreOptions().statistic == schema.default("--statistic")
    assert VisibilityOptions().lost == schema.default("--lost")
    options = SolveOptions(cameras=1)
    assert (options.alternatives, options.stride, options.margin, options.expected) == tuple(
        schema.default(flag) for flag in ("--alternatives", "--stride", "--margin", "--expected")
    )
    assert TrialSelection(frames="100", include="LASI, R*").frames == (None, 100, None)
    assert TrialSelection(include="LASI, R*").include == ("LASI", "R*")


def test_the_parsers_defaults_choices_and_help_are_the_schemas():
    from camplace.config import schema

    seen = set()
    for name, p in _subparsers().items():
        for a in p._actions:
            flag = next((o for o in a.option_strings if o.startswith("--")), None)
            try:
                f = schema.field(flag, "option")
            except KeyError:
                continue
            seen.add(flag)
            if name == "view" and flag == "--cameras":  # view's -k: how many cameras to start from
                continue
            assert tuple(a.choices or ()) == f.choices, (name, flag)
            assert a.required == f.required, (name, flag)
            if flag == "--merge-margin-deg":  # None: not given, so that --merge-margin-px can be
                assert a.default is None
            else:
                assert a.default == (None if f.required else f.default), (name, flag)
                assert a.help.startswith(f.doc), (name, flag)
            if flag == "--fov":  # one number or two: options.parse_fov reads the text
                assert a.type is str, (name, flag)
            elif f.kind in ("whole", "number", "length"):
                assert a.type is (int if f.kind == "whole" else float), (name, flag)
            if f.lab:
                assert f"(default: the lab's {f.lab}" in a.help, (name, flag)
    assert seen == {f.key for f in schema.OPTION_FIELDS}
    helps = {a.dest: a.help for a in _subparsers()["solve"]._actions}
    assert "0 to 20 (default: 3)" in helps["alternatives"]
    assert "(default: the lab's separation.min_deg, 45)" in helps["min_separation"]
    assert "(default: the lab's mounting.spacing, 0.1)" in helps["spacing"]
    assert "mean, max, mean+max (default: mean)" in helps["statistic"]
    from camplace.optimise.milp import DEFAULT_SOLVER

    assert f"(default: {DEFAULT_SOLVER})" in helps["solver"]


def test_frames_text_round_trips():
    for text in ("0:300:2", "::5", "100", "10:", "5:50"):
        assert opts.parse_frames(opts.frames_text(opts.parse_frames(text))) == opts.parse_frames(text)
    assert opts.frames_text(None) == "all"


def test_a_spacing_too_fine_for_the_room_is_refused_before_work(files, capsys):
    code = main(
        ["-q", "solve", "-k", "3", "--lab", str(files["lab"]), str(files["trial"]), "--spacing", "0.001", "--out", str(files["dir"] / "r")]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    area = 2 * (6.0 + 5.0) * 2.2  # four walls inside the 0.3-2.5 m band
    assert err.startswith(f"camplace: error: --spacing: 0.001 m would make about {area / 1e-6:,.0f} candidate positions on {area:.0f} m²")
    assert f"expected a spacing of at least {math.sqrt(area / opts.MAX_CANDIDATES):.3f} m" in err
    assert not (files["dir"] / "r").exists()


# ----------------------------------------------------------------------------- the command line


def _subparsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sub.choices


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["solve", "-k", "3", "{trial}", "--alternatives", "50"],
            "--alternatives: 50 is not allowed; expected a whole number from 0 to 20",
        ),
        (["solve", "-k", "3", "{trial}", "--spacing", "nan"], "--spacing: nan is not allowed; expected a candidate spacing > 0 [m]"),
        (["solve", "-k", "3", "{trial}", "--time-limit", "inf"], "--time-limit: inf is not allowed; expected a time >= 0 [s]"),
        (
            ["solve", "-k", "3", "{trial}", "--min-separation", "-5"],
            "--min-separation: -5.0 is not allowed; expected an angle from 0 to 180 [degrees]",
        ),
        (["solve", "-k", "0", "{trial}"], "--cameras: 0 is not allowed; expected a whole number >= 1"),
        (["preview", "--lab", "{lab}", "--spacing", "0"], "--spacing: 0.0 is not allowed; expected a candidate spacing > 0 [m]"),
    ],
)
def test_numbers_out_of_range_are_one_line_errors(files, capsys, argv, message):
    argv = [a.format(trial=files["trial"], lab=files["lab"]) for a in argv] + ["--out", str(files["dir"] / "o")]
    if argv[0] == "preview":
        argv[-1] += ".png"
    assert main(argv) == 2
    assert capsys.readouterr().err == f"camplace: error: {message}\n"
    assert not (files["dir"] / "o").exists()


@pytest.mark.parametrize("command", ["preview", "masks"])
@pytest.mark.parametrize(
    "out, expected",
    [
        (
            "x.unknownext",
            "--out: {dir}/x.unknownext: '.unknownext' is not a picture type matplotlib writes; expected one of .png, .pdf, .svg (or ",
        ),
        ("noext", "--out: {dir}/noext: no suffix is not a picture type matplotlib writes; expected one of .png, .pdf, .svg"),
        (
            "afile/x.png",
            "--out: {dir}/afile/x.png: {dir}/afile is a file, not a folder; expected a picture file in a folder",
        ),
        (".", "--out: {dir} is a folder; expected a picture file name such as {dir}/picture.png"),
    ],
)
def test_a_picture_out_that_cannot_be_written_is_one_line(files, capsys, monkeypatch, command, out, expected):
    (files["dir"] / "afile").write_text("not a folder")
    path = str(files["dir"] / out) if out != "." else str(files["dir"])
    argv = ["preview", "--lab", str(files["lab"])] if command == "preview" else ["masks", str(files["trial"])]
    code = main([*argv, "--out", path])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("camplace: error: " + expected.format(dir=files["dir"]))


def test_positionals_on_both_sides_of_the_options(files, capsys):
    out = files["dir"] / "e"
    # the README's own form: the layout, then options, then the trials
    assert main(["-q", "evaluate", str(files["lab"]), "--lab", str(files["lab"]), str(files["trial"]), "--out", str(out)]) == 0
    assert "lab: 2 cameras, summed occlusion score" in capsys.readouterr().out
    other = _walker(files["dir"] / "walk02.c3d", n_frames=8)
    args = parse_args(build_parser(), ["map", str(files["trial"]), "--lab", "x.yaml", str(other), "--frames", "::2"])
    assert args.trials == [str(files["trial"]), str(other)] and args.frames == "::2"
    args = parse_args(build_parser(), ["info", "a.c3d", "-q", "b.c3d"])
    assert args.trials == ["a.c3d", "b.c3d"] and args.quiet


@pytest.mark.parametrize(
    "argv, message",
    [
        (["map", "a.c3d", "--frmes", "::2"], "unrecognized arguments: --frmes"),
        (["preview", "--lab", "l.yaml", "a.c3d", "--trails", "b.c3d"], "unrecognized arguments: --trails"),
        (["masks", "a.c3d", "b.c3d"], "unrecognized arguments: b.c3d"),
    ],
)
def test_unknown_arguments_are_still_errors(capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"camplace: error: {argv[0]}: {message}" in err and "Traceback" not in err


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    lines = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.splitlines():
            for part in line.split("&&"):
                part = part.split("#")[0].strip()
                if part.startswith("camplace "):
                    lines.append(part)
    return lines


def test_every_documented_command_line_parses():
    lines = _readme_commands()
    assert len(lines) >= 8
    parser = build_parser()
    for line in lines:
        argv = shlex.split(line)[1:]
        args = parse_args(parser, argv)  # SystemExit here would fail the test
        assert args.command == argv[0], line
        positionals = [a for a in argv[1:] if not a.startswith("-")]
        if args.rest:  # every positional the line gives lands in the command's lists
            got = getattr(args, args.rest) + ([args.layout] if args.command == "evaluate" else [])
            assert {p for p in got} <= set(positionals), line


def test_help_is_still_fast_and_light():
    code = "import sys, camplace.cli as c; c.build_parser(); print(sorted(m for m in ('numpy', 'numba', 'scipy', 'matplotlib', 'yaml') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
