"""Command line: argument parsing, progress, messages and exit codes.  No science here.

Each ``cmd_*`` function turns its arguments into the option dataclasses of
:mod:`camplace.commands.options`, calls the command's ``run_*`` function (which loads,
computes and writes) and prints the summary; it returns an exit code.  One handler
turns camplace's own errors into a one-line message (``camplace: error: ...``) and a
non-zero exit code; Ctrl-C and SIGTERM stop a run with ``interrupted`` and leave the
outputs as they were.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import math
import os
import re
import signal
import sys
import threading
import time
import warnings
from pathlib import Path

from camplace import __version__
from camplace.commands import options
from camplace.commands.manifest import COMMAND_LINE
from camplace.commands.options import parse_frames
from camplace.config import schema
from camplace.config.units import clock_text
from camplace.errors import CamplaceError, CamplaceWarning, ConfigError

EXIT_OK = 0
#: An error in the inputs or in the run: a file that cannot be read, a folder that cannot
#: be written, out of memory (:class:`~camplace.errors.CamplaceError`'s exit code).
EXIT_ERROR = CamplaceError.exit_code
#: A usage error: an unknown flag, a missing argument, a bad option or config value, an
#: impossible request (argparse's own code, and :class:`~camplace.errors.ConfigError`'s).
EXIT_USAGE = ConfigError.exit_code
#: 128 + the signal number, as shells report a process the signal stopped.
EXIT_INTERRUPTED = 128 + signal.SIGINT
EXIT_TERMINATED = 128 + signal.SIGTERM

#: The exit codes, as ``camplace --help`` lists them (README.md shows the same table).
EXIT_CODES = f"""\
exit codes:
  {EXIT_OK:<3}  done
  {EXIT_ERROR:<3}  an error in the inputs or the run: a file that cannot be read, a folder
       that cannot be written, out of memory (one line on stderr)
  {EXIT_USAGE:<3}  a usage error: an unknown flag, a missing argument, a bad option or
       config value, an impossible request (one line on stderr)
  {EXIT_INTERRUPTED:<3}  interrupted by Ctrl-C (the outputs stay as they were)
  {EXIT_TERMINATED:<3}  stopped by SIGTERM (the outputs stay as they were)
"""


# ----------------------------------------------------------------------------- output


def _printable(msg: str, stream) -> str:
    """``msg`` as ``stream`` can encode it: a damaged file's label may hold bytes that are
    no text (kept as surrogates) or characters the terminal's encoding lacks."""
    encoding = getattr(stream, "encoding", None) or "utf-8"
    return msg.encode(encoding, "backslashreplace").decode(encoding, "replace")


def say(msg: str = "") -> None:
    print(_printable(msg, sys.stdout), file=sys.stdout)


def note(msg: str) -> None:
    print(_printable(f"camplace: {msg}", sys.stderr), file=sys.stderr)


class ProgressBar:
    """A one-line progress bar on a terminal: share done, what is being mapped, frames a
    second and the time left (``1:05:10 left``); silent when stderr is piped or --quiet.

    ``say(text)`` prints a line above the bar (the compile notice, a note), keeping the
    bar on its own line.
    """

    def __init__(self, label: str, enabled: bool | None = None, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.label = label
        self.start = time.perf_counter()
        self._last = -1.0
        self._first: tuple[float, int] | None = None
        self._line = ""

    def __call__(self, done: int, total: int, what: str = "") -> None:
        if not self.enabled or total <= 0:
            return
        frac = min(1.0, done / total)
        now = time.perf_counter()
        if self._first is None:
            # the rate is measured from the first report on, so a kernel compile or the
            # reading of the files before it does not skew the time left
            self._first = (now, done)
        if frac < 1.0 and now - self._last < 0.1:
            return
        self._last = now
        width = 30
        bar = "#" * int(frac * width)
        t0, d0 = self._first
        rate = (done - d0) / (now - t0) if now > t0 and done > d0 else 0.0
        speed = f", {_count(rate)} frames/s" if rate > 0 else ""
        eta = f", {clock_text((total - done) / rate, units=False)} left" if rate > 0 and frac < 1 else ""
        self._line = f"\r{self.label} [{bar:<{width}}] {100 * frac:3.0f}% {what[:24]:<24}{speed}{eta}   "
        self.stream.write(self._line)
        self.stream.flush()

    def say(self, text: str) -> None:
        """Print ``text`` on a line of its own (above the bar when it is showing)."""
        if self._line and self.enabled:
            self.stream.write("\r" + " " * (len(self._line) - 1) + "\r")
        self.stream.write(_printable(text, self.stream) + "\n")
        if self._line and self.enabled:
            self.stream.write(self._line)
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._last >= 0:
            self.stream.write("\n")
            self.stream.flush()


def _count(x: float) -> str:
    return f"{x / 1000:.1f}k" if x >= 10_000 else f"{x:.0f}"


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, CamplaceWarning):
        note(f"warning: {message}")
    else:
        note(f"warning: {category.__name__}: {message}")


# ----------------------------------------------------------------------------- options


def _globs(text: str | None) -> tuple[str, ...]:
    return tuple(g.strip() for g in text.split(",") if g.strip()) if text else ()


def parse_weights(text: str | None):
    """``walk*=1,stairs*=2`` -> {glob: weight}; ``1,2,0.5`` -> [1, 2, 0.5]."""
    if not text:
        return None
    items = [t.strip() for t in text.split(",") if t.strip()]
    try:
        if all("=" in t for t in items):
            return {k.strip(): float(v) for k, v in (t.split("=", 1) for t in items)}
        return [float(t) for t in items]
    except ValueError:
        raise ConfigError(
            f"--trial-weights: {text!r} is not understood; expected numbers (1,2,0.5) or glob=weight pairs (walk*=1,stairs*=2)"
        ) from None


_TYPES = {"whole": int, "number": float, "length": float}


def _shown(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _help(flag: str, extra: str = "") -> str:
    """An option's help from its schema field: what it is, its unit, choices or range, and
    what leaving it out means (its default, the lab's setting)."""
    f = schema.field(flag, "option")
    said_unit = f.unit and re.search(rf"\b{re.escape(f.unit)}\b", f.doc)
    text = f.doc + (f" [{f.unit}]" if f.unit and not said_unit else "")
    if f.choices:
        text += ": " + ", ".join(f.choices)
    elif schema.check_range(f.check):
        lo, hi, lo_in, hi_in = schema.check_range(f.check)
        text += f", {lo:g} to {hi:g}" if lo_in and hi_in else f", in {f.check}"
    text += f"; {extra}" if extra else ""
    if f.lab:
        lab_default = schema.default(f.lab)
        said = f"the lab's {f.lab}" + ("" if lab_default is None else f", {_shown(lab_default)}")
        said += f", {f.unset}" if f.unset else ""
    elif f.default is not None and not f.required:
        said = _shown(f.default) + (f", {f.unset}" if f.unset else "")
    else:
        said = f.unset
    return (text + (f" (default: {said})" if said else "")).replace("%", "%%")


def _option(p: argparse.ArgumentParser, flag: str, *aliases: str, metavar: str, extra: str = "", **kw) -> None:
    """Add a shared option: its type, choices, default (or required) and help from the
    schema's field for ``flag``; ``kw`` as for ``add_argument``."""
    f = schema.field(flag, "option")
    if f.kind in _TYPES:
        kw.setdefault("type", _TYPES[f.kind])
    if f.choices:
        kw["choices"] = f.choices
    if f.required:
        kw["required"] = True
    else:
        kw.setdefault("default", f.default)
    p.add_argument(flag, *aliases, metavar=metavar, help=_help(flag, extra), **kw)


_HELP_LAYERS = (
    "what the map counts: some of merges,body,facing,obstacles (default: all four; with --map, every layer the file holds); "
    "merges alone is the paper's map"
)


def _add_trial_options(p: argparse.ArgumentParser, *, lab: bool = True) -> None:
    if lab:
        p.add_argument("--lab", metavar="LAB.yaml", help="lab config (default: a room around the recorded movement)")
    p.add_argument("--frames", metavar="START:STOP:STEP", help="frames to use from every trial (Python slice meaning)")
    p.add_argument("--include", metavar="GLOB[,GLOB]", help="use only these markers (label globs)")
    p.add_argument("--exclude", metavar="GLOB[,GLOB]", help="leave these markers out (label globs)")


def _add_map_options(p: argparse.ArgumentParser, *, parallel: bool = True) -> None:
    """The map's options; ``parallel``: ``--jobs`` and ``--scheduler`` too (the commands
    that map trials through :func:`camplace.commands._inputs.map_trials`)."""
    p.add_argument("--trial-weights", metavar="W", help="weights per trial: 1,2,0.5 or walk*=1,stairs*=2")
    p.add_argument("--normalise", action="store_true", help="divide each trial's counts by its frame count")
    p.add_argument("--volume", action="store_true", help="also map the capture volume's surfaces")
    _option(p, "--scale", metavar="SCALE")
    p.add_argument("--layers", metavar="KIND[,KIND]", help=_HELP_LAYERS)
    if parallel:
        _option(p, "--jobs", "-j", metavar="N")
        _option(p, "--scheduler", metavar="ADDRESS")
        _option(p, "--scheduler-timeout", metavar="S")


def _add_solve_options(p: argparse.ArgumentParser, *, keep: bool = True, fov: bool = True, spacing: str = "") -> None:
    if keep:
        p.add_argument("--keep", metavar="NAME[,NAME]", help="lab cameras that stay where they are (with --keep-from: the file's)")
        p.add_argument(
            "--keep-from",
            metavar="FILE",
            help="the lab's current cameras: a calibration (.xcp, .qca.txt, .mcal) or layout file; they replace the lab's "
            "and stay (all, or those --keep names); --cameras counts them",
        )
    p.add_argument("--map", metavar="occlusion.npz", help="reuse a map from 'camplace map' instead of the trials")
    _option(p, "--min-separation", metavar="DEG")
    _option(p, "--separation", metavar="MEASURE")
    _option(p, "--spacing", metavar="M", extra=spacing)
    _option(p, "--statistic", metavar="STAT")
    if keep:
        p.add_argument("--solver", metavar="NAME", help="cvxpy MILP solver (default: HIGHS)")
        _option(p, "--time-limit", metavar="S")
    if fov:
        _option(
            p,
            "--fov",
            metavar="DEG|H,V",
            type=str,
            extra="each position also pays for the marker samples outside it (with --map, give the trials too)",
        )


def _add_coverage_options(p: argparse.ArgumentParser) -> None:
    _option(p, "--objective", metavar="OBJ")
    _option(p, "--min-cameras", metavar="N")
    _option(p, "--stride", metavar="S")
    _option(p, "--margin", metavar="W")
    _option(p, "--expected", metavar="W")
    p.add_argument("--perturb", action="store_true", help="coverage: also solve on the trials shifted by 10 cm each way")
    p.add_argument("--robust", action="store_true", help="coverage: minimise the worst single camera failure first")


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print a machine-readable summary on stdout instead of the table")


def _json(data) -> None:
    """``--json``: plain data on stdout, one JSON document."""
    import json

    say(json.dumps(_plain(data), indent=1))


def _plain(x):
    """``x`` as JSON's plain types: dataclasses as mappings, tuples as lists, NumPy values
    as Python's, paths as text, a number that is not finite as null."""
    import dataclasses
    import math

    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "tolist"):  # a NumPy array or scalar
        return _plain(x.tolist())
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    return x


def _add_out(p: argparse.ArgumentParser, default: str, *, force: bool = False) -> None:
    """``--out DIR`` for a command that writes a set of files, ``-o/--out FILE`` for one
    that writes one file (its folder is made if missing)."""
    if Path(default).suffix:
        p.add_argument(
            "-o",
            "--out",
            default=default,
            metavar="FILE.png",
            help=f"picture to write, its suffix the format; a missing folder is made (default: {default})",
        )
    else:
        p.add_argument("--out", default=default, metavar="DIR", help=f"output folder (default: {default}/)")
    if force:
        p.add_argument("--force", action="store_true", help="replace the results another command wrote in --out (refused by default)")


class _Parser(argparse.ArgumentParser):
    """argparse with camplace's one error format: the usage, then one line
    ``camplace: error: COMMAND: message`` (exit code 2, as argparse's).  ``commands``:
    the top-level parser's command names."""

    commands: tuple[str, ...] = ()

    def error(self, message: str):
        command = self.prog.partition(" ")[2]
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, _printable(f"camplace: error: {command + ': ' if command else ''}{message}\n", sys.stderr))


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="camplace",
        description="Where to put motion-capture cameras: ray-projection occlusion maps from C3D trials "
        "(Manal & Gardinier, 2006) and camera layouts that avoid them.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"camplace {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar or notes")
    # -q also after the command (``camplace map -q ...``); SUPPRESS keeps the top-level value
    common = _Parser(add_help=False)
    common.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="no progress bar or notes")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    # ``rest``: the list positional that takes positionals given after options
    # (``evaluate current.yaml --lab lab.yaml trials/*.c3d``), see parse_args

    p = sub.add_parser("map", parents=[common], help="occlusion maps of the lab's surfaces (map.png, occlusion.npz)")
    p.add_argument("trials", nargs="+", metavar="TRIAL.c3d")
    _add_trial_options(p)
    _add_map_options(p)
    _add_json(p)
    _add_out(p, "maps", force=True)
    p.set_defaults(func=cmd_map, rest="trials", command_parser=p)

    p = sub.add_parser("solve", parents=[common], help="recommend where K cameras go (layout.yaml, report.html)")
    p.add_argument("trials", nargs="*", metavar="TRIAL.c3d")
    _option(p, "--cameras", "-k", metavar="K")
    _add_trial_options(p)
    _add_map_options(p)
    _add_solve_options(p)
    _option(p, "--alternatives", metavar="N")
    _add_coverage_options(p)
    p.add_argument("--verbose", action="store_true", help="let the MILP solver print its log (default: camplace's own lines only)")
    _add_json(p)
    _add_out(p, "results", force=True)
    p.set_defaults(func=cmd_solve, rest="trials", command_parser=p)

    p = sub.add_parser(
        "evaluate",
        parents=[common],
        help="score a layout you give (a layout file, a lab file's cameras, or a calibration file: .xcp, .qca.txt, .mcal)",
    )
    p.add_argument("layout", metavar="LAYOUT", help="layout or lab YAML file, or a Vicon/Qualisys/OptiTrack calibration file")
    p.add_argument("trials", nargs="*", metavar="TRIAL.c3d")
    _add_trial_options(p)
    _add_map_options(p)
    _add_solve_options(
        p, keep=False, spacing="the patch of map cells each camera's score is taken over, and the candidates its percentile ranks it among"
    )
    _option(p, "--jump-mm", metavar="MM")
    _add_json(p)
    _add_out(p, "evaluation", force=True)
    p.set_defaults(func=cmd_evaluate, rest="trials", command_parser=p)

    p = sub.add_parser(
        "preview",
        parents=[common],
        help="draw a lab config (room, volume, mountable regions, exclusions, cameras), and the trials' movement in it",
    )
    p.add_argument("trials", nargs="*", metavar="TRIAL.c3d", help="trials to draw in the room (optional): the share of samples outside it")
    p.add_argument("--lab", required=True, metavar="LAB.yaml")
    _add_trial_options(p, lab=False)
    _option(p, "--spacing", metavar="M")
    _add_out(p, "preview.png")
    p.set_defaults(func=cmd_preview, rest="trials", command_parser=p)

    p = sub.add_parser(
        "compare", parents=[common], help="layouts side by side: occlusion scores and predicted camera drop-out (report.html)"
    )
    p.add_argument(
        "inputs",
        nargs="+",
        metavar="FILE",
        help="layout files (.yaml: from 'camplace solve', or lab files with cameras; or calibration files: .xcp, .qca.txt, "
        ".mcal), then the trials (.c3d)",
    )
    _add_trial_options(p)
    _add_map_options(p, parallel=False)  # compare maps the trials itself, in this process
    _add_solve_options(p, keep=False, fov=False)
    p.add_argument("--marker", metavar="LABEL", help="marker the bar graph follows (default: the one lost most)")
    # None: not given (the visibility takes the schema's 0, or the margin in pixels)
    _option(p, "--merge-margin-deg", metavar="DEG", default=None)
    _option(p, "--merge-margin-px", metavar="PX")
    _option(p, "--resolution", metavar="PX")
    _option(p, "--fov", metavar="DEG|H,V", type=str)
    _option(p, "--lost", metavar="RULE")
    _option(p, "--jump-mm", metavar="MM")
    _add_json(p)
    _add_out(p, "cmp", force=True)
    p.set_defaults(func=cmd_compare, rest="inputs", command_parser=p)

    p = sub.add_parser("masks", parents=[common], help="observed camera contributions to a marker, from a C3D file's camera mask")
    p.add_argument("trial", metavar="TRIAL.c3d")
    p.add_argument("--marker", metavar="LABEL", help="the marker (default: the one whose camera count changes most)")
    _add_trial_options(p)
    _add_json(p)
    _add_out(p, "masks.png")
    p.set_defaults(func=cmd_masks, rest=None, command_parser=p)

    p = sub.add_parser("explain", parents=[common], help="which markers a camera at a given place loses, and why")
    p.add_argument("trials", nargs="+", metavar="TRIAL.c3d")
    p.add_argument("--at", required=True, metavar="X,Y,Z", help="the camera's position [m] in lab coordinates")
    _option(p, "--fov", metavar="DEG|H,V", type=str)
    _add_trial_options(p)
    _option(p, "--top", metavar="N")
    _add_json(p)
    p.set_defaults(func=cmd_explain, rest="trials", command_parser=p)

    p = sub.add_parser("layout", parents=[common], help="layout files: convert a calibration file into one; the installer's sheet")
    actions = p.add_subparsers(dest="layout_action", metavar="ACTION")
    p.set_defaults(
        func=lambda args, p=p: p.error(f"no action given; expected one of {', '.join(actions.choices)}"), rest=None, command_parser=p
    )
    c = actions.add_parser(
        "convert",
        parents=[common],
        help="a calibration file's cameras (.xcp, .qca.txt, .mcal) as a layout YAML file for compare, evaluate, solve --keep-from",
    )
    c.add_argument("calibration", metavar="CALIB", help="Vicon .xcp, Qualisys .qca.txt or OptiTrack .mcal (recognised by content)")
    c.add_argument("--lab", required=True, metavar="LAB.yaml", help="the lab: its up axis, target and walls")
    c.add_argument(
        "-o",
        "--out",
        required=True,
        metavar="LAYOUT.yaml",
        help="the layout file to write (a new file, or one camplace wrote: it is replaced; a missing folder is made)",
    )
    _add_json(c)
    c.set_defaults(func=cmd_layout_convert, rest=None, command_parser=c)
    c = actions.add_parser(
        "install",
        parents=[common],
        help="the installer's sheet: each camera's wall, corner distance, height, pan and tilt (printed; -o for .csv or .md)",
    )
    c.add_argument("layout", metavar="LAYOUT", help="layout or lab YAML file, or a Vicon/Qualisys/OptiTrack calibration file")
    c.add_argument("--lab", required=True, metavar="LAB.yaml", help="the lab: its walls, floor and target")
    c.add_argument(
        "-o", "--out", metavar="SHEET.csv", help="also write the sheet: .csv (a spreadsheet) or .md (a table); a missing folder is made"
    )
    _add_json(c)
    c.set_defaults(func=cmd_layout_install, rest=None, command_parser=c)
    _add_view_parser(sub, common)
    _add_lab_parser(sub, common)

    p = sub.add_parser("info", parents=[common], help="what camplace sees in a C3D file")
    p.add_argument("trials", nargs="+", metavar="TRIAL.c3d")
    _add_trial_options(p)
    _add_json(p)
    p.set_defaults(func=cmd_info, rest="trials", command_parser=p)
    parser.commands = tuple(sub.choices)
    return parser


def parse_args(parser: argparse.ArgumentParser, argv=None) -> argparse.Namespace:
    """Parse with plain argparse, positionals on both sides of the options.

    argparse fills a command's list positional with the positionals before the first
    option; the ones after it come back unrecognised and join that list here
    (``compare A.yaml B.yaml --lab lab.yaml trials/*.c3d``).  Unknown options are
    errors, as ``parse_args`` makes them.
    """
    args, extras = parser.parse_known_args(argv)
    if extras:
        rest = getattr(args, "rest", None)
        target = getattr(args, "command_parser", parser)
        unknown = [e for e in extras if e.startswith("-") and e != "-"]
        if unknown or rest is None:
            target.error(f"unrecognized arguments: {' '.join(unknown or extras)}")
        getattr(args, rest).extend(extras)
    return args


# ----------------------------------------------------------------------------- conversion


def _selection(args):
    return options.TrialSelection(frames=parse_frames(args.frames), include=_globs(args.include), exclude=_globs(args.exclude))


def _mapping(args):
    return options.MapOptions(
        weights=parse_weights(args.trial_weights),
        normalise=args.normalise or None,
        volume=args.volume,
        scale=args.scale,
        layers=args.layers,
        jobs=getattr(args, "jobs", None),
        scheduler=getattr(args, "scheduler", None),
        scheduler_timeout=getattr(args, "scheduler_timeout", None),
    )


def _score(args, *, fov: bool = True):
    return options.ScoreOptions(
        spacing=args.spacing,
        statistic=args.statistic,
        separation=args.separation,
        min_separation=args.min_separation,
        fov=getattr(args, "fov", None) if fov else None,
        jump_mm=getattr(args, "jump_mm", None),
    )


@contextlib.contextmanager
def _progress(args, label: str = "mapping"):
    bar = ProgressBar(label, enabled=None if not args.quiet else False)
    try:
        yield bar
    finally:
        bar.close()


def _kernel_modules(mapping, *, mapped: bool = True, visibility: bool = False) -> list[str]:
    """The kernel modules a command's first run compiles: the rasteriser when it maps
    trials, the shadow kernel when the map counts body or obstacles, the visibility
    kernels for compare and explain, and for solve and evaluate given trials (their
    report says what each camera loses)."""
    from camplace.model import LAYERS

    layers = mapping.layers if mapping is not None and mapping.layers is not None else LAYERS
    out = []
    if mapped:
        out += ["camplace.mapping.raster._cones", "camplace.mapping.raster._kernel"]
        if set(layers) & {"body", "obstacles"}:
            out.append("camplace.mapping.raster._shadow_kernel")
    if visibility:
        out.append("camplace.visibility._kernel")
    return out


def _compile_notice(args, modules) -> None:
    """Say so before the kernels are compiled (a fresh install's first run)."""
    if args.quiet or not modules:
        return
    from camplace._jit import compile_notice

    text = compile_notice(modules)
    if text:
        note(text)


def _notes(args, notes) -> None:
    if not args.quiet:
        for n in notes:
            note(n)


# ----------------------------------------------------------------------------- commands


def cmd_map(args) -> int:
    from camplace.commands import run_map

    select, mapping = _selection(args), _mapping(args)  # bad options fail before any work
    _compile_notice(args, _kernel_modules(mapping))
    with _progress(args) as bar:
        r = run_map(args.trials, lab=args.lab, select=select, mapping=mapping, out=args.out, progress=bar, force=args.force)
    _notes(args, r.notes)
    if args.json:
        _json(_map_summary(r.omap, r.trials, r.elapsed, r.written))
        return EXIT_OK
    _summarise_map(r.omap, r.trials, r.elapsed, Path(args.out))
    return EXIT_OK


def _surface_figures(omap) -> list[dict]:
    """Per mapped surface: its cells, the share reached by a cone, the largest occlusion
    and where it is [m]."""
    import numpy as np

    rows = []
    for name, smap in omap.surfaces.items():
        occ = smap.occlusion
        r, c = np.unravel_index(int(np.argmax(occ)), occ.shape)
        where = smap.surface.cell_centres(r, c)
        rows.append(
            {
                "surface": name,
                "cells": [int(smap.counts.shape[0]), int(smap.counts.shape[1])],
                "reached_pct": round(100.0 * np.count_nonzero(smap.counts) / smap.counts.size, 3),
                "max_occlusion": float(occ.max()),
                "max_at": [round(float(v), 4) for v in where],
            }
        )
    return rows


def _body_templates(omap) -> list[str]:
    return sorted(set(b for b in omap.body if b))


def _map_summary(omap, trials, elapsed: float, written) -> dict:
    """``map --json``: the figures the table shows, the layers counted and the files written."""
    return {
        "trials": [t.name for t in trials],
        "frames": sum(t.n_frames for t in trials),
        "cones": int(omap.n_cones),
        "elapsed_s": round(elapsed, 3),
        "surfaces": _surface_figures(omap),
        "layers": list(omap.layers),
        "body_templates": _body_templates(omap),
        "outputs": [str(p) for p in written],
    }


def _summarise_map(omap, trials, elapsed: float, out: Path) -> None:
    say(f"{len(trials)} trial(s), {sum(t.n_frames for t in trials)} frames, {omap.n_cones:,} cones, mapped in {elapsed:.1f} s")
    for row in _surface_figures(omap):
        rows, cols = row["cells"]
        where = row["max_at"]
        say(
            f"  {row['surface']:<16} {rows:>5} x {cols:<5} cells, "
            f"{row['reached_pct']:5.1f}% reached, max {row['max_occlusion']:.4g} at ({where[0]:.2f}, {where[1]:.2f}, {where[2]:.2f}) m"
        )
    from camplace.render.plots import busy_layers

    panels = busy_layers(omap)
    extra = f" (the total, and {', '.join(panels)} alone below it)" if panels else ""
    body = _body_templates(omap)
    say(f"layers counted: {', '.join(omap.layers)}" + (f"; body template {', '.join(body)}" if body else ""))
    say(f"wrote {out / 'map.png'}{extra} and {out / 'occlusion.npz'}")


def _say_layout(layout, lab) -> None:
    from camplace.optimise import installer_info

    s = layout.info
    for cam in layout.cameras:
        info = installer_info(cam, lab, layout.target)
        tag = "kept" if cam.kept else "new "
        say(
            f"  {cam.name:<8} {tag} {info['surface']:<8} ({cam.position[0]:6.2f}, {cam.position[1]:6.2f}, {cam.position[2]:5.2f}) m  "
            f"score {cam.score:.4g} (percentile {cam.percentile:.0f})  pan {info['pan_deg']:4.0f}°  tilt {info['tilt_deg']:4.0f}°"
        )
        if cam.has_model or lab.camera.is_set:
            from camplace.visibility.predict import camera_model_text

            say(f"           {camera_model_text(cam, lab)}")
    if s.tiers:
        t = s.tiers
        for tier in t.tiers:
            gaps = ", ".join(f"{g:.0f}" for g in tier.gaps_deg) or "-"
            say(f"  tier {tier.label:<11} {', '.join(tier.cameras) or 'none'}  (azimuth to the next: {gaps}°)")
        say(
            f"  smallest separation {_degrees(s.min_separation_found)} in azimuth within a tier (minimum {s.min_separation_deg:.0f}°); "
            f"lines of sight {_degrees(t.min_sight_found)} (minimum {t.min_sight_deg:.0f}°)"
        )
    else:
        say(f"  smallest separation {_degrees(s.min_separation_found)} ({s.separation}, minimum {s.min_separation_deg:.0f}°)")


def _degrees(x) -> str:
    """An angle for the console: ``52°``; ``n/a`` where there is none (one camera: no pair)."""
    return f"{x:.0f}°" if x is not None and math.isfinite(x) else "n/a"


def cmd_solve(args) -> int:
    import numpy as np

    from camplace.commands import run_solve
    from camplace.optimise.milp import takes_time_limit

    # the default budget only where the solver can take one (an explicit one is checked)
    given = args.time_limit != schema.default("--time-limit")
    request = options.SolveOptions(
        cameras=args.cameras,
        keep=_globs(args.keep),
        solver=args.solver,
        time_limit=args.time_limit if given or takes_time_limit(args.solver) else None,
        alternatives=args.alternatives,
        objective=args.objective,
        min_cameras=args.min_cameras,
        stride=args.stride,
        margin=args.margin,
        expected=args.expected,
        perturb=args.perturb,
        robust=args.robust,
        verbose=args.verbose,
    )
    select, mapping, score = _selection(args), _mapping(args), _score(args)
    # the report's per-camera losses run the visibility kernels on the trials
    _compile_notice(args, _kernel_modules(mapping, mapped=args.map is None, visibility=bool(args.trials)))
    with _progress(args) as bar:
        r = run_solve(
            args.trials,
            request=request,
            lab=args.lab,
            map_file=args.map,
            select=select,
            mapping=mapping,
            score=score,
            out=args.out,
            progress=bar,
            force=args.force,
            keep_from=args.keep_from,
        )
    _notes(args, r.notes)
    if args.json:
        from camplace.commands.evaluate import solve_summary

        _json(solve_summary(r) | {"outputs": [str(p) for p in r.written]})
        return EXIT_OK
    layout, out = r.layout, Path(args.out)
    s = layout.info
    if s.objective_kind == "coverage":
        full = s.full
        n = s.min_cameras
        say(
            f"{len(layout.cameras)} cameras, coverage objective: {s.status}, {s.uncovered:.6g} marker-frames below {n} cameras "
            f"(bound {s.bound:.6g}, gap {s.gap:.3g}; best of {s.local_search_restarts} local searches {s.local_search_best:.6g}), "
            f"{s.n_candidates:,} candidates, solved in {r.elapsed:.1f} s"
        )
        say(
            f"  on every frame: {full.below} of {full.marker_frames} marker-frames below {n} cameras, "
            f"{full.exactly} at exactly {n}, {full.transitions} transitions"
        )
        if s.robust:
            say(
                f"  robust: worst single camera failure {s.robust.worst_failure:.6g} marker-frames below {n} (bound {s.bound:.6g}, "
                f"gap {s.gap:.3g}); on every frame: " + _failure_words(*_worst(s.robust.failure), n)
            )
    else:
        say(
            f"{len(layout.cameras)} cameras: {s.status}, objective {s.objective:.6g}, gap {s.gap:.3g}, "
            f"{s.n_candidates:,} candidates, solved in {r.elapsed:.1f} s"
        )
    _say_layout(layout, r.lab)
    for i, alt in enumerate(s.alternatives, 1):
        rel = f"+{100 * alt.relative:.2f}%" if np.isfinite(alt.relative) else f"{alt.cost:.4g} (the optimum costs 0)"
        say(f"  alternative {i}: cost {rel}, moves {', '.join(alt.moved) or '-'}")
    say(f"wrote {out / 'layout.yaml'}, {out / 'report.html'}, map.png, plan.png, occlusion.npz")
    return EXIT_OK


def cmd_evaluate(args) -> int:
    from camplace.commands import run_evaluate

    select, mapping, score = _selection(args), _mapping(args), _score(args)
    # the report's per-camera losses run the visibility kernels on the trials
    _compile_notice(args, _kernel_modules(mapping, mapped=args.map is None, visibility=bool(args.trials)))
    with _progress(args) as bar:
        r = run_evaluate(
            args.layout,
            args.trials,
            lab=args.lab,
            map_file=args.map,
            select=select,
            mapping=mapping,
            score=score,
            out=args.out,
            progress=bar,
            force=args.force,
        )
    _notes(args, r.notes)
    if args.json:
        import json

        from camplace.commands.evaluate import evaluate_summary

        say(json.dumps(evaluate_summary(r) | {"outputs": [str(p) for p in r.written]}, indent=1))
        return EXIT_OK
    layout = r.layout
    s = layout.info
    say(f"{layout.name}: {len(layout.cameras)} cameras, summed occlusion score {s.objective:.6g}")
    _say_layout(layout, r.lab)
    if s.failure:
        say("  one camera failing: " + _failure_words(*_worst(s.failure), s.failure.min_cameras))
    if s.jumps is not None:
        say("  trajectory jumps: " + _jump_words(s.jumps))
    for v in s.violations:
        rule = f", {v.rule}" if v.rule in ("within a tier", "lines of sight") else ""
        say(f"  too close: {v.cameras[0]} and {v.cameras[1]} are {v.deg:.0f}° apart (minimum {v.min_deg:.0f}°{rule})")
    if r.agreement is not None:
        _say_agreement(r.agreement)
    say(f"wrote {Path(args.out) / 'report.html'}")
    return EXIT_OK


def _say_agreement(agreement) -> None:
    def f(x):
        return "   -" if x != x else f"{x:4.2f}"

    say(f"predicted against observed drop-out (camera mask of {', '.join(agreement.trials)}; cameras matched {agreement.rule}):")
    say(f"  {'camera':<10} mask  observed lost  predicted lost  recall  precision  (chance: recall precision)")
    for c in agreement.cameras:
        absent = "" if c.in_mask else "  never set in the mask"
        say(
            f"  {c.camera:<10} {c.mask_camera:>4}  {c.observed:>13,}  {c.predicted:>14,}  {f(c.recall):>6}  {f(c.precision):>9}"
            f"  ({f(c.chance_recall)} {f(c.chance_precision)}){absent}"
        )
    if agreement.unmatched:
        say(f"  not matched to the mask: {', '.join(agreement.unmatched)}")


def cmd_preview(args) -> int:
    from camplace.commands import run_preview

    r = run_preview(args.lab, trials=args.trials, select=_selection(args), spacing=args.spacing, out=args.out)
    lab, cands = r.lab, r.candidates
    say(
        f"{args.lab}: room {lab.room.size[0]:.2f} x {lab.room.size[1]:.2f} x {lab.room.size[2]:.2f} m, "
        f"{cands.n:,} candidate positions at {cands.spacing:.2f} m, {len(lab.mounting.exclude)} exclusion zone(s), "
        f"{len(lab.cameras)} camera(s); wrote {args.out} in {r.elapsed:.2f} s"
    )
    for fit in r.fits:
        say(f"  {fit.text()}")
    from camplace.commands.info import camera_models_text

    models = camera_models_text(lab)
    if models:
        say(models)
    return EXIT_OK


def _split_inputs(inputs) -> tuple[list[str], list[str]]:
    """Layout files (YAML, or a calibration recognised by content) and C3D trials, as
    given to ``compare`` and ``view``."""
    layouts, trials = [], []
    for item in inputs:
        suffix = Path(item).suffix.lower()
        if suffix in (".yaml", ".yml"):
            layouts.append(item)
        elif suffix == ".c3d":
            trials.append(item)
        else:
            from camplace.io.calibration import sniff

            # by content: a calibration (.xcp, .qca.txt, .mcal, or renamed) or a C3D file
            kind = sniff(item) if Path(item).is_file() else None
            if kind == "calibration":
                layouts.append(item)
            elif kind == "c3d":
                trials.append(item)
            else:
                raise ConfigError(f"{item}: neither a layout (.yaml) nor a trial (.c3d); expected layout files, then C3D files")
    return layouts, trials


def _split_compare_inputs(inputs) -> tuple[list[str], list[str]]:
    layouts, trials = _split_inputs(inputs)
    if not layouts:
        raise ConfigError(
            "compare: no layout given; expected layout files (from 'camplace solve', or lab files with cameras) before the trials"
        )
    if not trials:
        raise ConfigError("compare: no trials given; expected C3D files after the layouts")
    return layouts, trials


def _worst(f) -> tuple:
    """What :func:`_failure_words` says of a :class:`~camplace.model.FailureFigures`."""
    return f.worst, f.below, f.worst_below, f.worst_loss


def _jump_words(j) -> str:
    """The predicted trajectory jumps (:class:`~camplace.model.JumpFigures`) in words."""
    if not j.transitions:
        head = "no change of camera set with 2 or more cameras on both sides"
    else:
        others = ", ".join(f"{mm:g} mm: {n}" for mm, n in j.above if mm != j.threshold_mm)
        head = (
            f"{j.transitions} changes of camera set, median {j.median_mm:.2f} mm, 95% {j.p95_mm:.2f} mm, largest {j.max_mm:.2f} mm; "
            f"{j.above_threshold} above {j.threshold_mm:g} mm ({others})"
        )
    return head + f"; {j.unreconstructed} to or from fewer than 2 cameras"


def _failure_words(worst, below, worst_below, worst_loss, n: int) -> str:
    """The worst single camera failure (:class:`~camplace.model.FailureFigures`) in words."""
    if worst is None:
        return f"no camera's failure loses a marker-frame ({below} below {n} cameras with all working)"
    return f"worst {worst}, {worst_below} marker-frames below {n} without it (+{worst_loss} on {below} with all working)"


def _jump_head(rows) -> str:
    mm = rows[0].get("jump_mm") if rows else None
    return "" if mm is None else f"{mm:g} mm"


def _compare_table(comparison) -> list[str]:
    rows = comparison.headline()
    width = max(8, max(len(r["layout"]) for r in rows))
    lines = [
        f"{'layout':<{width}}  cams  occlusion  min sep  lose>=1 marker  marker-frames  marker-frames  transitions  jumps     longest  "
        "samples lost [%]",
        f"{'':<{width}}        score      [deg]    mean / worst     seen by <2     seen by <3               >{_jump_head(rows):<7}  <2 [frames]  "
        "merged hidden body obstacle outside facing",
    ]
    for r in rows:

        def pct(x):
            return "   -" if x is None else f"{x:5.1f}"

        def share(x):
            return "-" if x is None else f"{x:.1f}"

        score = "-" if r["occlusion_score"] is None else f"{r['occlusion_score']:.4g}"
        sep = _degrees(r["min_separation_deg"]).rstrip("°")
        lost = r["lost_samples_pct"]
        lines.append(
            f"{r['layout']:<{width}}  {r['cameras']:>4}  {score:>9}  {sep:>7}  {pct(r['frames_losing_a_marker_pct_mean'])}% / "
            f"{pct(r['frames_losing_a_marker_pct_max'])}%  {r['marker_frames_below_2']:>13}  {r['marker_frames_below_3']:>13}  "
            f"{r['transitions']:>11}  {'-' if r['jumps_above'] is None else r['jumps_above']:>8}  {r['longest_unreconstructed']:>7}  "
            f"{share(lost['merged']):>6} {share(lost['hidden']):>6} {share(lost['body']):>4} {share(lost['obstacle']):>8} "
            f"{share(lost['outside']):>7} {share(lost.get('facing')):>6}"
        )
    return lines


def cmd_compare(args) -> int:
    import json

    from camplace.commands import run_compare

    # compare's --fov is the visibility prediction's (comparison.compare scores layouts on the map and the lab's camera model)
    select, mapping, score = _selection(args), _mapping(args), _score(args, fov=False)  # bad options fail before any work
    predict = options.VisibilityOptions(
        marker=args.marker,
        merge_margin_deg=args.merge_margin_deg,
        merge_margin_px=args.merge_margin_px,
        resolution=args.resolution,
        fov=args.fov,
        lost=args.lost,
        jump_mm=args.jump_mm,
    )
    layout_paths, trial_paths = _split_compare_inputs(args.inputs)
    _compile_notice(args, _kernel_modules(mapping, mapped=args.map is None, visibility=True))
    with _progress(args) as bar:
        r = run_compare(
            layout_paths,
            trial_paths,
            lab=args.lab,
            map_file=args.map,
            select=select,
            mapping=mapping,
            score=score,
            predict=predict,
            out=args.out,
            progress=bar,
            force=args.force,
        )
    _notes(args, r.notes)
    if args.json:
        say(json.dumps(r.summary, indent=1))
        return EXIT_OK
    comparison = r.comparison
    vis = comparison.visibility[0]
    say(
        f"{len(comparison.layouts)} layouts, {len(r.trials)} trial(s), {vis.n_frames} frames, {vis.n_markers} markers; "
        f"mapped and predicted in {r.elapsed:.1f} s"
    )
    for line in _compare_table(comparison):
        say(line)
    n_min = comparison.min_cameras
    for f in r.summary.get("failures", []):
        say(f"  {f['layout']}: one camera failing: " + _failure_words(f["worst"], f["below"], f["worst_below"], f["worst_loss"], n_min))
    for layout, v in zip(comparison.layouts, comparison.visibility):
        loss = v.camera_loss_percent()
        say(f"  {layout.name}: " + ", ".join(f"{c} {x:.0f}%" for c, x in zip(v.cameras, loss)) + " of frames losing >= 1 marker")
    how = "" if args.marker else " (the marker lost most)"
    n_figs = sum(1 for p in r.written if p.suffix == ".png")
    say(f"bar graph for {comparison.marker}{how}; wrote {Path(args.out) / 'report.html'}, comparison.json and {n_figs} figures")
    return EXIT_OK


def cmd_masks(args) -> int:
    import json

    import numpy as np

    from camplace.commands import run_masks

    r = run_masks(args.trial, marker=args.marker, lab=args.lab, select=_selection(args), out=args.out)
    s, contrib = r.summary, r.contributions
    if args.json:
        say(json.dumps(s | {"output": args.out}, indent=1))
        return EXIT_OK
    how = "" if args.marker else " (its camera count changes most)"
    say(
        f"{contrib.trial}: {contrib.marker}{how}, {s['frames']} frames in the data, cameras {', '.join(map(str, contrib.cameras))} in the mask"
    )
    for cam in s["cameras"]:
        pct = "-" if cam["contributed_pct"] is None else f"{cam['contributed_pct']:.1f}%"
        say(f"  camera {cam['camera']}: contributed in {pct} of the frames, {cam['transitions']} drop-in/out transitions")
    n = contrib.n_contributing[contrib.valid]
    mean = f"{np.mean(n):.2f}" if n.size else "-"
    say(f"  cameras per frame: mean {mean}; {s['frames_below_2']} frames below 2; the count changes {s['count_changes']} times")
    say(f"wrote {args.out}")
    return EXIT_OK


def cmd_explain(args) -> int:
    import json

    from camplace.assess.explain import CAUSE_WORDS
    from camplace.commands import run_explain

    options.check_option("--top", args.top)
    r = run_explain(args.trials, at=args.at, lab=args.lab, select=_selection(args), fov=args.fov)
    _notes(args, r.notes)
    if args.json:
        say(json.dumps(r.summary, indent=1))
        return EXIT_OK
    e = r.explanation
    where = ", ".join(f"{x:.2f}" for x in e.position)
    view = f", field of view {e.fov_deg:g}° aimed at the target" if e.fov_deg is not None else ""
    share = f"{100.0 * e.lost / e.samples:.1f}%" if e.samples else "-"
    say(f"camera at ({where}) m{view}: loses {e.lost:,} of {e.samples:,} marker samples ({share}) in {len(r.trials)} trial(s)")
    causes = [c for c in e.causes if e.causes[c]]
    if causes:
        say("  by cause: " + ", ".join(f"{CAUSE_WORDS.get(c, c)} {e.causes[c]:,}" for c in causes))
    worst = e.worst(args.top)
    if worst:
        say(f"  {'marker':<10} {'lost':>6}  " + "  ".join(f"{c:>8}" for c in causes) + "  worst occluder")
        for m in worst:
            cells = "  ".join(f"{m.cause_pct(c):7.1f}%" for c in causes)
            blame = f"{m.occluders[0][0]} ({100.0 * m.occluders[0][1] / m.frames:.0f}%)" if m.occluders else "-"
            say(f"  {m.label:<10} {m.lost_pct:5.1f}%  {cells}  {blame}")
    for name, kind, n in e.occluders[:5]:
        say(f"  {kind} {name}: hides {n:,} samples by itself")
    return EXIT_OK


def cmd_layout_install(args) -> int:
    from camplace.commands.install import run_layout_install

    r = run_layout_install(args.layout, lab=args.lab, out=args.out)
    if args.json:
        _json({"layout": str(args.layout), "cameras": list(r.rows), "problems": list(r.problems), "output": r.written})
        return EXIT_OK
    say(f"{args.layout}: {len(r.rows)} cameras in {r.lab.source or 'the lab'} (heights above the floor, pan from straight out)")
    for row in r.rows:
        say(f"  {row['text']}")
    if r.written is not None:
        say(f"wrote {r.written}")
    return EXIT_OK


def cmd_layout_convert(args) -> int:
    import math

    from camplace.commands.convert import run_layout_convert
    from camplace.model import rotation_angles

    r = run_layout_convert(args.calibration, lab=args.lab, out=args.out)
    _notes(args, r.notes)
    cal = r.calibration
    if args.json:
        from camplace.commands.evaluate import cameras_summary

        cams = cameras_summary(r.layout)
        for row, cam in zip(cams, r.layout.cameras):
            pan, tilt, roll = rotation_angles(cam.rotation, r.lab.up)
            row.update(pan_deg=round(float(pan), 2), tilt_deg=round(float(tilt), 2), roll_deg=round(float(roll), 2))
        _json(
            {
                "calibration": str(args.calibration),
                "vendor": cal.vendor,
                "convention": cal.convention,
                "cameras": cams,
                "notes": list(r.notes),
                "output": str(r.written),
            }
        )
        return EXIT_OK
    say(f"{args.calibration}: {len(r.layout.cameras)} cameras ({cal.vendor}, rotations read as {cal.convention})")
    for cam in r.layout.cameras:
        pan, tilt, roll = rotation_angles(cam.rotation, r.lab.up)
        res = f", residual {cam.residual_mm:.3g} mm" if math.isfinite(cam.residual_mm) else ""
        say(
            f"  {cam.name:<8} {cam.surface:<8} ({cam.position[0]:6.2f}, {cam.position[1]:6.2f}, {cam.position[2]:5.2f}) m  "
            f"pan {pan:4.0f}°  tilt {tilt:4.0f}°  roll {roll:4.0f}°  fov {cam.fov_deg[0]:.0f} x {cam.fov_deg[1]:.0f}°{res}"
        )
    say(f"wrote {r.written}")
    return EXIT_OK


def _info_summary(info) -> dict:
    """``info --json``: one file's facts, as the text shows them (file, frames, rate,
    units, markers with their gaps, the movement and its up axis, the camera mask, the
    body), with the frame count as ``frames``."""
    return {"file": info.source or info.name, "frames": info.n_frames, "markers_count": info.n_markers} | _plain(info)


def cmd_info(args) -> int:
    from camplace.commands import run_info

    r = run_info(args.trials, lab=args.lab, select=_selection(args))
    if args.json:
        _json({"files": [_info_summary(i) for i in r.infos]})
        return EXIT_OK
    for i, text in enumerate(r.text):
        if i:
            say()
        say(text)
    return EXIT_OK


# ----------------------------------------------------------------------------- lab


def _add_lab_parser(sub, common) -> None:
    p = sub.add_parser("lab", parents=[common], help="lab files: start one from your trials")
    actions = p.add_subparsers(dest="lab_action", metavar="ACTION")
    p.set_defaults(func=lambda args, p=p: p.print_help() or EXIT_OK, rest=None, command_parser=p)
    c = actions.add_parser(
        "init",
        parents=[common],
        help="a commented starter lab file around the trials' movement (the lab map and solve use without --lab)",
    )
    c.add_argument("trials", nargs="+", metavar="TRIAL.c3d")
    _add_trial_options(c, lab=False)
    c.add_argument("-o", "--out", required=True, metavar="LAB.yaml", help="the lab file to write (its folder is made if missing)")
    c.add_argument("--force", action="store_true", help="replace LAB.yaml if it exists")
    c.set_defaults(func=cmd_lab_init, rest="trials", command_parser=c)


def cmd_lab_init(args) -> int:
    from camplace.commands import run_lab_init
    from camplace.mapping.room import DEFAULT_WALL_MARGIN

    r = run_lab_init(args.trials, select=_selection(args), out=args.out, force=args.force)
    lab = r.lab
    say(
        f"room {' x '.join(f'{x:.2f}' for x in lab.room.size)} m (the movement plus {DEFAULT_WALL_MARGIN:g} m each side), "
        f"up {lab.up}, from {len(r.trials)} trial(s): "
        + ", ".join(t.name for t in r.trials[:6])
        + (f" and {len(r.trials) - 6} more" if len(r.trials) > 6 else "")
    )
    for line in r.notes[1:]:  # the up axis and why, the body template; the room's is in the file
        say(f"  {line}")
    say(f"wrote {r.written}: measure your lab and edit it, then check it with camplace preview --lab {r.written} TRIALS")
    return EXIT_OK


# ----------------------------------------------------------------------------- view


def _add_view_parser(sub, common) -> None:
    p = sub.add_parser(
        "view",
        parents=[common],
        help="the lab in 3-D in the browser: move a camera and see at once what it costs on the trials",
    )
    p.add_argument(
        "inputs",
        nargs="+",
        metavar="FILE",
        help="layout files to edit (.yaml, optional: default the lab's cameras), then the trials (.c3d)",
    )
    _add_trial_options(p)
    _add_map_options(p)
    _add_solve_options(p, keep=False, fov=False)
    _option(p, "--fov", metavar="DEG|H,V", type=str)
    _option(p, "--merge-margin-deg", metavar="DEG", default=None)
    _option(p, "--lost", metavar="RULE")
    p.add_argument(
        "--cameras",
        "-k",
        type=int,
        default=3,
        metavar="K",
        help="with no layout and no lab cameras, start from the K cameras 'solve' recommends (default 3)",
    )
    p.add_argument("--port", type=int, default=0, metavar="N", help="port on 127.0.0.1 (default: a free one, printed)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser; just print the address")
    p.set_defaults(func=cmd_view, rest="inputs", command_parser=p)


def cmd_view(args) -> int:
    from camplace.app import require

    require()  # before any work: the one-line message naming the extra
    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port: {args.port} is not a port; expected 0 (a free one) to 65535")
    from camplace.app import build_app, listen, serve
    from camplace.app.session import open_session
    from camplace.commands.view import run_view

    try:  # the port first: a busy one is said before the minutes of work
        sock = listen("127.0.0.1", args.port)
    except OSError as exc:
        raise ConfigError(
            f"--port: cannot listen on 127.0.0.1:{args.port} ({exc.strerror or exc}); expected a free port, or --port 0 for any free one"
        ) from None

    try:
        select, mapping, score = _selection(args), _mapping(args), _score(args, fov=False)
        predict = options.VisibilityOptions(merge_margin_deg=args.merge_margin_deg, fov=args.fov, lost=args.lost)
        layouts, trials = _split_inputs(args.inputs)
        if not trials:
            raise ConfigError("view: no trials given; expected C3D files after the layouts")
        with _progress(args) as bar:
            session = open_session(
                run_view(
                    layouts,
                    trials,
                    lab=args.lab,
                    map_file=args.map,
                    select=select,
                    mapping=mapping,
                    score=score,
                    predict=predict,
                    cameras=args.cameras,
                    progress=bar,
                )
            )
        _notes(args, session.notes)
        app = build_app(session, scale=mapping.scale)

        def ready(url: str) -> None:
            say(f"camplace view: {url} (Ctrl-C stops it)")
            sys.stdout.flush()
            if not args.no_browser:
                import webbrowser

                webbrowser.open(url)

        try:
            serve(app, "127.0.0.1", args.port, on_ready=ready, sock=sock)
        except KeyboardInterrupt:  # the server itself stops on Ctrl-C; this is one between requests
            pass
    finally:
        sock.close()  # served or not: closing it again is harmless
    say("camplace view: stopped")
    return EXIT_OK


# ----------------------------------------------------------------------------- entry


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the run stops, outputs stay as they were."""


def _on_sigterm(signum, frame):
    raise _Terminated()


@contextlib.contextmanager
def _sigterm_as_interrupt():
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old if old is not None else signal.SIG_DFL)


def _stdout_closed() -> int:
    """The reader of stdout went away (``camplace info FILE | head -1``): nothing more to
    say, and nothing to say about it.  stdout points at the null device from here on, so
    the interpreter's own flush at exit finds no broken pipe either."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout is no file (a test's capture)
        pass
    return EXIT_OK


def main(argv=None) -> int:
    parser = build_parser()
    args = parse_args(parser, argv)
    if args.command is None:
        parser.error(f"no command given; expected one of {', '.join(parser.commands)}")
    # the results folders' manifests record the command line, for this run only
    token = COMMAND_LINE.set(("camplace", *(sys.argv[1:] if argv is None else argv)))
    try:
        code = _run(args)
    finally:
        COMMAND_LINE.reset(token)
    if argv is None:
        _leave_abandoned_solves(code)
    return code


def _leave_abandoned_solves(code: int) -> None:
    """The process ends at once after a signal, or with a MILP solve left running on its
    thread (abandoned past its time limit): the interpreter's own exit would wait for, or
    be aborted by, C++ threads still at work (a solver's or a kernel's: SIGABRT,
    "terminate called without an active exception", in place of exit 143).  Everything
    the command writes is committed or rolled back by then.  Only when ``main`` is the
    process's entry (``argv`` None)."""
    milp = sys.modules.get("camplace.optimise.milp")
    left = milp is not None and milp.solves_left()
    if code not in (EXIT_INTERRUPTED, EXIT_TERMINATED) and not left:
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def _run(args) -> int:
    with warnings.catch_warnings(), _sigterm_as_interrupt():
        warnings.simplefilter("default", CamplaceWarning)
        warnings.showwarning = _show_warning
        try:
            code = args.func(args)
            sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
            return code
        except BrokenPipeError:
            return _stdout_closed()
        except CamplaceError as exc:
            note(f"error: {exc}")
            return exc.exit_code
        except KeyboardInterrupt as exc:
            note("interrupted")
            return EXIT_TERMINATED if isinstance(exc, _Terminated) else EXIT_INTERRUPTED
        except OSError as exc:  # a folder we cannot write, a disk full...
            if exc.errno == errno.EPIPE:
                return _stdout_closed()
            note(f"error: {exc.filename or ''}: {exc.strerror or exc}".replace(": :", ":"))
            return EXIT_ERROR
        except MemoryError as exc:  # the sizes are checked first; this is the machine's own limit
            detail = f" ({exc})" if str(exc) else ""
            note(f"error: out of memory{detail}; expected a smaller job: fewer frames (--frames ::N), a larger grid.cell or a smaller room")
            return EXIT_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
