"""Command line: argument parsing, progress, messages and exit codes.  No science here.

Each command is a function returning an exit code; one handler turns camplace's own
errors into a one-line message (``camplace: error: ...``) and a non-zero exit code.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
import warnings
from pathlib import Path

from . import __version__
from .errors import CamplaceError, CamplaceWarning, ConfigError

EXIT_OK = 0
EXIT_INTERRUPTED = 130


# ----------------------------------------------------------------------------- output


def say(msg: str = "") -> None:
    print(msg, file=sys.stdout)


def note(msg: str) -> None:
    print(f"camplace: {msg}", file=sys.stderr)


class ProgressBar:
    """A one-line progress bar on a terminal; silent when stderr is piped or --quiet."""

    def __init__(self, label: str, enabled: bool | None = None, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = (self.stream.isatty() if enabled is None else enabled)
        self.label = label
        self.start = time.perf_counter()
        self._last = -1.0

    def __call__(self, done: int, total: int, what: str = "") -> None:
        if not self.enabled or total <= 0:
            return
        frac = min(1.0, done / total)
        now = time.perf_counter()
        if frac < 1.0 and now - self._last < 0.1:
            return
        self._last = now
        width = 30
        bar = "#" * int(frac * width)
        elapsed = now - self.start
        eta = f", {elapsed / frac - elapsed:4.0f} s left" if 0 < frac < 1 else ""
        self.stream.write(f"\r{self.label} [{bar:<{width}}] {100 * frac:3.0f}% {what[:24]:<24}{eta}   ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._last >= 0:
            self.stream.write("\n")
            self.stream.flush()


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, CamplaceWarning):
        note(f"warning: {message}")
    else:
        note(f"warning: {category.__name__}: {message}")


# ----------------------------------------------------------------------------- options


def parse_frames(text: str | None):
    """``START:STOP:STEP`` (Python slice meaning, any part may be empty) -> triple."""
    if text is None:
        return None
    parts = text.split(":")
    if not 1 <= len(parts) <= 3:
        raise ConfigError(f"--frames: {text!r} is not START:STOP:STEP; expected e.g. 0:300:2 or ::5")
    try:
        values = [int(p) if p.strip() else None for p in parts]
    except ValueError:
        raise ConfigError(f"--frames: {text!r} is not START:STOP:STEP; expected integers, e.g. 0:300:2") from None
    if len(values) == 1:  # a single number means "the first N frames"
        values = [None, values[0], None]
    values += [None] * (3 - len(values))
    if values[2] is not None and values[2] <= 0:
        raise ConfigError(f"--frames: step {values[2]} must be a positive integer")
    return tuple(values)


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


def _add_trial_options(p: argparse.ArgumentParser, *, lab: bool = True) -> None:
    if lab:
        p.add_argument("--lab", metavar="LAB.yaml", help="lab config (default: a room around the recorded movement)")
    p.add_argument("--frames", metavar="START:STOP:STEP", help="frames to use from every trial (Python slice meaning)")
    p.add_argument("--include", metavar="GLOB[,GLOB]", help="use only these markers (label globs)")
    p.add_argument("--exclude", metavar="GLOB[,GLOB]", help="leave these markers out (label globs)")


def _add_map_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--trial-weights", metavar="W", help="weights per trial: 1,2,0.5 or walk*=1,stairs*=2")
    p.add_argument("--normalise", action="store_true", help="divide each trial's counts by its frame count")
    p.add_argument("--volume", action="store_true", help="also map the capture volume's surfaces")
    p.add_argument("--scale", choices=("linear", "sqrt", "log"), default="linear", help="gray scale of the picture (default: linear, as in the paper)")


def _add_solve_options(p: argparse.ArgumentParser, *, keep: bool = True) -> None:
    if keep:
        p.add_argument("--keep", metavar="NAME[,NAME]", help="lab cameras that stay where they are")
    p.add_argument("--map", metavar="occlusion.npz", help="reuse a map from 'camplace map' instead of the trials")
    p.add_argument("--min-separation", type=float, metavar="DEG", help="minimum angle between adjacent cameras (default: the lab's, 45)")
    p.add_argument("--separation", choices=("azimuth", "3d"), help="how separation is measured (default: the lab's, azimuth)")
    p.add_argument("--spacing", type=float, metavar="M", help="candidate grid spacing [m] (default: the lab's, 0.1)")
    p.add_argument("--statistic", choices=("mean", "max", "mean+max"), default="mean", help="candidate cost over its map patch (default: mean)")
    if keep:
        p.add_argument("--solver", metavar="NAME", help="cvxpy MILP solver (default: HIGHS)")
        p.add_argument("--time-limit", type=float, metavar="S", help="solver time budget [s]")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="camplace",
        description="Where to put motion-capture cameras: ray-projection occlusion maps from C3D trials "
        "(Manal & Gardinier, 2006) and camera layouts that avoid them.",
    )
    parser.add_argument("--version", action="version", version=f"camplace {__version__}")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar or notes")
    # -q also after the command (``camplace map -q ...``); SUPPRESS keeps the top-level value
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="no progress bar or notes")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("map", parents=[common], help="occlusion maps of the lab's surfaces (map.png, occlusion.npz)")
    p.add_argument("trials", nargs="+", metavar="TRIAL.c3d")
    _add_trial_options(p)
    _add_map_options(p)
    p.add_argument("--out", default="maps", metavar="DIR", help="output folder (default: maps/)")
    p.set_defaults(func=cmd_map)

    p = sub.add_parser("solve", parents=[common], help="recommend where K cameras go (layout.yaml, report.html)")
    p.add_argument("trials", nargs="*", metavar="TRIAL.c3d")
    p.add_argument("--cameras", "-k", type=int, required=True, metavar="K", help="total number of cameras, kept ones included")
    _add_trial_options(p)
    _add_map_options(p)
    _add_solve_options(p)
    p.add_argument("--alternatives", type=int, default=3, metavar="N", help="also report the N next best distinct layouts (default 3)")
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (default: results/)")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("evaluate", parents=[common], help="score a layout you give (a layout file, or a lab file's cameras)")
    p.add_argument("layout", metavar="LAYOUT.yaml")
    p.add_argument("trials", nargs="*", metavar="TRIAL.c3d")
    _add_trial_options(p)
    _add_map_options(p)
    _add_solve_options(p, keep=False)
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (default: results/)")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("preview", parents=[common], help="draw a lab config (room, volume, mountable regions, exclusions, cameras)")
    p.add_argument("--lab", required=True, metavar="LAB.yaml")
    p.add_argument("--spacing", type=float, metavar="M", help="candidate spacing [m] (default: the lab's)")
    p.add_argument("--out", default="preview.png", metavar="FILE.png", help="picture to write (default: preview.png)")
    p.set_defaults(func=cmd_preview)

    p = sub.add_parser("compare", parents=[common], help="layouts side by side: occlusion scores and predicted camera drop-out (report.html)")
    p.add_argument(
        "inputs", nargs="+", metavar="FILE",
        help="layout files (.yaml: from 'camplace solve', or lab files with cameras), then the trials (.c3d)",
    )
    _add_trial_options(p)
    _add_map_options(p)
    _add_solve_options(p, keep=False)
    p.add_argument("--marker", metavar="LABEL", help="marker the bar graph follows (default: the one lost most)")
    p.add_argument("--merge-margin-deg", type=float, metavar="DEG", help="blobs closer than this also merge [degrees] (default 0)")
    p.add_argument("--merge-margin-px", type=float, metavar="PX", help="the merge margin in pixels (needs --resolution and --fov)")
    p.add_argument("--resolution", type=float, metavar="PX", help="camera image width across its field of view [pixels]")
    p.add_argument("--fov", type=float, metavar="DEG", help="cameras' field of view [degrees], aimed at the target (default: unlimited)")
    p.add_argument(
        "--lost", choices=("both", "far"), default="both",
        help="markers lost when two merge: both (default) or only the farther one (optimistic)",
    )
    p.add_argument("--json", action="store_true", help="print a machine-readable summary on stdout instead of the table")
    p.add_argument("--out", default="cmp", metavar="DIR", help="output folder (default: cmp/)")
    p.set_defaults(func=cmd_compare)
    p.__class__ = _IntermixedParser  # layouts, then options, then trials: positionals on both sides

    p = sub.add_parser("masks", parents=[common], help="observed camera contributions to a marker, from a C3D file's camera mask")
    p.add_argument("trial", metavar="TRIAL.c3d")
    p.add_argument("--marker", metavar="LABEL", help="the marker (default: the one whose camera count changes most)")
    _add_trial_options(p)
    p.add_argument("--json", action="store_true", help="print a machine-readable summary on stdout")
    p.add_argument("--out", default="masks.png", metavar="FILE.png", help="picture to write (default: masks.png)")
    p.set_defaults(func=cmd_masks)

    p = sub.add_parser("info", parents=[common], help="what camplace sees in a C3D file")
    p.add_argument("trials", nargs="+", metavar="TRIAL.c3d")
    _add_trial_options(p)
    p.set_defaults(func=cmd_info)
    return parser


# ----------------------------------------------------------------------------- commands


def _lab_or_none(args):
    if not getattr(args, "lab", None):
        return None
    from .io.lab import load_lab

    return load_lab(args.lab)


def _load(args, quiet: bool):
    """Lab (given or default) and trials, as the options say."""
    from .pipeline import default_lab, load_trials

    frames = parse_frames(args.frames)
    include, exclude = _globs(args.include), _globs(args.exclude)
    lab = _lab_or_none(args)
    if getattr(args, "volume", False) and lab is not None and lab.volume is None:
        raise ConfigError(f"--volume: {args.lab} has no capture volume; add a 'volume:' box to map its surfaces")
    trials = load_trials(args.trials, lab, frames=frames, include=include, exclude=exclude)
    if lab is None:
        lab = default_lab(trials)
        if not quiet:
            r = lab.room
            note(
                "no --lab given: using a default lab around the recorded movement, room "
                + " ".join(f"{a} [{lo:.2f}, {hi:.2f}]" for a, lo, hi in zip("xyz", r.lo, r.hi))
                + " m (see lab-default.yaml in the output folder)"
            )
    return lab, trials


def cmd_map(args) -> int:
    from dataclasses import replace

    from .io.mapfile import save_map
    from .pipeline import occlusion_map
    from .plots import plot_map

    weights = parse_weights(args.trial_weights)  # bad options fail before any work
    lab, trials = _load(args, args.quiet)
    if args.volume:
        lab = replace(lab, map_volume=True)
    out = Path(args.out)
    t0 = time.perf_counter()
    bar = ProgressBar("mapping", enabled=None if not args.quiet else False)
    try:
        omap = occlusion_map(trials, lab, weights=weights, normalise=args.normalise or None, progress=bar)
    finally:
        bar.close()
    elapsed = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    save_map(omap, out / "occlusion.npz")
    plot_map(omap, out / "map.png", scale=args.scale)
    if lab.is_default:
        _write_lab(lab, out / "lab-default.yaml")
    _summarise_map(omap, trials, elapsed, out)
    return EXIT_OK


def _write_lab(lab, path: Path) -> None:
    from .io.atomic import write_text
    from .io.lab import dump_lab

    write_text(path, "# camplace default lab, derived from the recorded movement: edit and pass with --lab\n" + dump_lab(lab))


def _summarise_map(omap, trials, elapsed: float, out: Path) -> None:
    import numpy as np

    say(f"{len(trials)} trial(s), {sum(t.n_frames for t in trials)} frames, {omap.n_cones:,} cones, mapped in {elapsed:.1f} s")
    for name, smap in omap.surfaces.items():
        occ = smap.occlusion
        r, c = np.unravel_index(int(np.argmax(occ)), occ.shape)
        where = smap.surface.cell_centres(r, c)
        covered = np.count_nonzero(smap.counts) / smap.counts.size
        say(
            f"  {name:<16} {smap.counts.shape[0]:>5} x {smap.counts.shape[1]:<5} cells, "
            f"{100 * covered:5.1f}% reached, max {occ.max():.4g} at ({where[0]:.2f}, {where[1]:.2f}, {where[2]:.2f}) m"
        )
    say(f"wrote {out / 'map.png'} and {out / 'occlusion.npz'}")


def _map_for(args, *, need_trials: bool = True):
    """The lab, the occlusion map (computed, or read with --map) and the trials."""
    from dataclasses import replace

    from .pipeline import check_map_matches, occlusion_map

    weights = parse_weights(args.trial_weights)
    if args.map:
        from .io.mapfile import load_map

        if not args.lab:
            raise ConfigError("--map: give the lab it was made with (--lab LAB.yaml); a map holds no mounting rules")
        from .io.lab import load_lab

        lab = load_lab(args.lab)
        omap = load_map(args.map)
        check_map_matches(omap, lab, args.map)
        return lab, omap, []
    if not args.trials:
        raise ConfigError("no trials given; expected C3D files (or --map occlusion.npz)")
    lab, trials = _load(args, args.quiet)
    if args.volume:
        lab = replace(lab, map_volume=True)
    bar = ProgressBar("mapping", enabled=None if not args.quiet else False)
    try:
        omap = occlusion_map(trials, lab, weights=weights, normalise=args.normalise or None, progress=bar)
    finally:
        bar.close()
    return lab, omap, trials


def _inputs(args, lab, omap) -> dict:
    inputs = {
        "lab": lab.source or "default lab around the recorded movement",
        "trials": ", ".join(t[1] or t[0] for t in omap.trials),
        "frames": args.frames or "all",
        "markers": f"include {args.include or 'all'}; exclude {args.exclude or 'none'}",
        "map cell [m]": next(iter(omap.surfaces.values())).surface.cell,
        "cones": f"{omap.n_cones:,}",
        "normalised": omap.normalised,
        "camplace": __version__,
    }
    if args.map:
        inputs["map"] = args.map
    return inputs


def _write_solve_outputs(out: Path, omap, lab, layout, inputs: dict, title: str, scale: str) -> None:
    from .io.atomic import write_text
    from .io.layout import save_layout
    from .io.mapfile import save_map
    from .optimise import build_candidates
    from .plots import plot_map, plot_top_view
    from .report import png_bytes, solve_report

    out.mkdir(parents=True, exist_ok=True)
    cands = build_candidates(omap, lab, layout.solver.get("spacing"), statistic=layout.solver.get("statistic", "mean"))
    cand_surfaces = [cands.surface_of(i) for i in range(cands.n)]
    figs = {
        "map": png_bytes(
            plot_map(omap, cameras=layout.cameras, candidates=(cands.position, cand_surfaces), zones=lab.mounting.exclude, scale=scale)
        ),
        "plan": png_bytes(plot_top_view(lab, [layout], target=layout.target)),
    }
    from .io.atomic import write_bytes

    write_bytes(out / "map.png", figs["map"])
    write_bytes(out / "plan.png", figs["plan"])
    save_map(omap, out / "occlusion.npz")
    save_layout(layout, out / "layout.yaml", lab, inputs)
    write_text(out / "report.html", solve_report(omap, lab, layout, figures=figs, inputs=inputs, title=title))
    if lab.is_default:
        _write_lab(lab, out / "lab-default.yaml")


def _say_layout(layout, lab) -> None:
    from .optimise import installer_info

    s = layout.solver
    for cam in layout.cameras:
        info = installer_info(cam, lab, layout.target)
        tag = "kept" if cam.kept else "new "
        say(
            f"  {cam.name:<8} {tag} {info['surface']:<8} ({cam.position[0]:6.2f}, {cam.position[1]:6.2f}, {cam.position[2]:5.2f}) m  "
            f"score {cam.score:.4g} (percentile {cam.percentile:.0f})  pan {info['pan_deg']:4.0f}°  tilt {info['tilt_deg']:4.0f}°"
        )
    if "min_separation_found" in s:
        say(f"  smallest separation {s['min_separation_found']:.0f}° ({s['separation']}, minimum {s['min_separation_deg']:.0f}°)")


def cmd_solve(args) -> int:
    import numpy as np

    from .optimise import solve_layout

    if args.cameras < 1:
        raise ConfigError(f"--cameras: {args.cameras} is not allowed; expected a whole number >= 1")
    if args.alternatives < 0:
        raise ConfigError(f"--alternatives: {args.alternatives} is not allowed; expected a whole number >= 0")
    lab, omap, trials = _map_for(args)
    t0 = time.perf_counter()
    layout = solve_layout(
        omap, lab, args.cameras, keep=_globs(args.keep), min_separation_deg=args.min_separation,
        separation=args.separation, spacing=args.spacing, statistic=args.statistic, solver=args.solver,
        time_limit=args.time_limit, alternatives=args.alternatives,
    )
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    _write_solve_outputs(out, omap, lab, layout, _inputs(args, lab, omap), "camplace: recommended camera layout", args.scale)
    s = layout.solver
    say(
        f"{len(layout.cameras)} cameras: {s['status']}, objective {s['objective']:.6g}, gap {s['gap']:.3g}, "
        f"{s['n_candidates']:,} candidates, solved in {elapsed:.1f} s"
    )
    _say_layout(layout, lab)
    for i, alt in enumerate(s.get("alternatives", []), 1):
        rel = f"+{100 * alt['relative']:.2f}%" if np.isfinite(alt["relative"]) else f"{alt['cost']:.4g} (the optimum costs 0)"
        say(f"  alternative {i}: cost {rel}, moves {', '.join(alt['moved']) or '-'}")
    say(f"wrote {out / 'layout.yaml'}, {out / 'report.html'}, map.png, plan.png, occlusion.npz")
    return EXIT_OK


def cmd_evaluate(args) -> int:
    from .io.layout import load_layout
    from .optimise import evaluate_layout

    lab, omap, trials = _map_for(args)
    layout = evaluate_layout(
        load_layout(args.layout, lab), omap, lab, spacing=args.spacing, statistic=args.statistic,
        separation=args.separation, min_separation_deg=args.min_separation,
    )
    out = Path(args.out)
    _write_solve_outputs(out, omap, lab, layout, _inputs(args, lab, omap) | {"layout": args.layout}, f"camplace: layout {layout.name}", args.scale)
    s = layout.solver
    say(f"{layout.name}: {len(layout.cameras)} cameras, summed occlusion score {s['objective']:.6g}")
    _say_layout(layout, lab)
    for v in s.get("violations", []):
        say(f"  too close: {v['cameras'][0]} and {v['cameras'][1]} are {v['deg']:.0f}° apart (minimum {s['min_separation_deg']:.0f}°)")
    say(f"wrote {out / 'report.html'}")
    return EXIT_OK


def cmd_preview(args) -> int:
    from dataclasses import replace

    import numpy as np

    from .io.lab import load_lab
    from .model import OcclusionMap, SurfaceMap
    from .optimise import build_candidates
    from .plots import plot_map

    t0 = time.perf_counter()
    lab = load_lab(args.lab)
    coarse = replace(lab, cell=max(lab.cell, 0.05), map_volume=False)
    surfaces = coarse.surfaces()
    blank = OcclusionMap(
        surfaces={s.name: SurfaceMap(s, np.zeros(s.shape, np.int64), np.zeros(s.shape)) for s in surfaces},
        trials=(), marker_radius=lab.marker_radius, n_cones=0, up=lab.up, room=lab.room, volume=lab.volume,
    )
    cands = build_candidates(blank, coarse, args.spacing)
    plot_map(
        # every camera the lab lists is an existing one: drawn solid
        blank, args.out, cameras=[replace(c, kept=True) for c in lab.cameras], candidates=(cands.position, [cands.surface_of(i) for i in range(cands.n)]),
        zones=lab.mounting.exclude, title=f"lab preview: {lab.name or args.lab}",
    )
    say(
        f"{args.lab}: room {lab.room.size[0]:.2f} x {lab.room.size[1]:.2f} x {lab.room.size[2]:.2f} m, "
        f"{cands.n:,} candidate positions at {cands.spacing:.2f} m, {len(lab.mounting.exclude)} exclusion zone(s), "
        f"{len(lab.cameras)} camera(s); wrote {args.out} in {time.perf_counter() - t0:.2f} s"
    )
    return EXIT_OK


class _IntermixedParser(argparse.ArgumentParser):
    """A subcommand parser whose positionals may come before and after its options
    (``compare A.yaml B.yaml --lab lab.yaml trials/*.c3d``)."""

    def parse_known_args(self, args=None, namespace=None):
        if getattr(self, "_intermixing", False):
            return super().parse_known_args(args, namespace)
        self._intermixing = True
        try:
            return self.parse_known_intermixed_args(args, namespace)
        finally:
            self._intermixing = False


def _split_compare_inputs(inputs) -> tuple[list[str], list[str]]:
    layouts, trials = [], []
    for item in inputs:
        suffix = Path(item).suffix.lower()
        if suffix in (".yaml", ".yml"):
            layouts.append(item)
        elif suffix == ".c3d":
            trials.append(item)
        else:
            raise ConfigError(f"{item}: neither a layout (.yaml) nor a trial (.c3d); expected layout files, then C3D files")
    if not layouts:
        raise ConfigError("compare: no layout given; expected layout files (from 'camplace solve', or lab files with cameras) before the trials")
    if not trials:
        raise ConfigError("compare: no trials given; expected C3D files after the layouts")
    return layouts, trials


def _compare_table(comparison) -> list[str]:
    rows = comparison.headline()
    width = max(8, max(len(r["layout"]) for r in rows))
    lines = [
        f"{'layout':<{width}}  cams  occlusion  min sep  lose>=1 marker  marker-frames  transitions  longest",
        f"{'':<{width}}        score      [deg]    mean / worst     seen by <2                 <2 [frames]",
    ]
    for r in rows:
        def pct(x):
            return "   -" if x is None else f"{x:5.1f}"

        score = "-" if r["occlusion_score"] is None else f"{r['occlusion_score']:.4g}"
        sep = "-" if r["min_separation_deg"] is None else f"{r['min_separation_deg']:.0f}"
        lines.append(
            f"{r['layout']:<{width}}  {r['cameras']:>4}  {score:>9}  {sep:>7}  {pct(r['frames_losing_a_marker_pct_mean'])}% / "
            f"{pct(r['frames_losing_a_marker_pct_max'])}%  {r['marker_frames_below_2']:>13}  {r['transitions']:>11}  "
            f"{r['longest_unreconstructed']:>7}"
        )
    return lines


def cmd_compare(args) -> int:
    import json

    from .comparison import compare, comparison_figures, file_stem
    from .io.atomic import write_bytes, write_text
    from .pipeline import load_trials
    from .report import compare_report

    weights = parse_weights(args.trial_weights)  # bad options fail before any work
    layout_paths, trial_paths = _split_compare_inputs(args.inputs)
    frames = parse_frames(args.frames)
    lab = omap = None
    if args.lab:
        from .io.lab import load_lab

        lab = load_lab(args.lab)
        if args.volume:
            from dataclasses import replace

            if lab.volume is None:
                raise ConfigError(f"--volume: {args.lab} has no capture volume; add a 'volume:' box to map its surfaces")
            lab = replace(lab, map_volume=True)
    if args.map:
        from .io.mapfile import load_map

        if lab is None:
            raise ConfigError("--map: give the lab it was made with (--lab LAB.yaml); a map holds no mounting rules")
        omap = load_map(args.map)
    trials = load_trials(trial_paths, lab, frames=frames, include=_globs(args.include), exclude=_globs(args.exclude))
    bar = ProgressBar("mapping", enabled=None if not args.quiet else False)
    t0 = time.perf_counter()
    try:
        comparison = compare(
            layout_paths, trials, lab, omap=omap, marker=args.marker, merge_margin_deg=args.merge_margin_deg,
            merge_margin_px=args.merge_margin_px, resolution_px=args.resolution, fov_deg=args.fov, lost=args.lost,
            spacing=args.spacing, statistic=args.statistic, separation=args.separation,
            min_separation_deg=args.min_separation, weights=weights, normalise=args.normalise or None, progress=bar,
        )
    finally:
        bar.close()
    elapsed = time.perf_counter() - t0
    lab = comparison.lab
    if lab.is_default and not args.quiet:
        r = lab.room
        note(
            "no --lab given: using a default lab around the recorded movement, room "
            + " ".join(f"{a} [{lo:.2f}, {hi:.2f}]" for a, lo, hi in zip("xyz", r.lo, r.hi))
            + " m (see lab-default.yaml in the output folder)"
        )
    if not args.quiet:
        for n in comparison.notes:
            note(n)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figs = comparison_figures(comparison, scale=args.scale)
    written = {"report": str(out / "report.html"), "summary": str(out / "comparison.json")}
    for key, png in figs.items():
        kind, _, name = key.partition(":")
        path = out / (f"{kind}-{file_stem(name)}.png" if name else f"{kind}.png")
        write_bytes(path, png)
        written[key] = str(path)
    inputs = {
        "layouts": ", ".join(layout_paths),
        "lab": args.lab or "default lab around the recorded movement",
        "trials": ", ".join(trial_paths),
        "frames": args.frames or "all",
        "markers": f"include {args.include or 'all'}; exclude {args.exclude or 'none'}",
        "merge margin [°]": f"{comparison.visibility[0].merge_margin_deg:.4g}",
        "field of view [°]": args.fov if args.fov is not None else "unlimited",
        "merged pairs lose": "both markers" if args.lost == "both" else "the farther marker only",
        "map": args.map or f"computed from the trials ({comparison.omap.n_cones:,} cones)",
        "camplace": __version__,
    }
    write_text(out / "report.html", compare_report(comparison, figures=figs, inputs=inputs))
    summary = comparison.summary() | {"outputs": written}
    write_text(out / "comparison.json", json.dumps(summary, indent=1) + "\n")
    if lab.is_default:
        _write_lab(lab, out / "lab-default.yaml")
    if args.json:
        say(json.dumps(summary, indent=1))
        return EXIT_OK
    vis = comparison.visibility[0]
    say(
        f"{len(comparison.layouts)} layouts, {len(trials)} trial(s), {vis.n_frames} frames, {vis.n_markers} markers; "
        f"mapped and predicted in {elapsed:.1f} s"
    )
    for line in _compare_table(comparison):
        say(line)
    for layout, v in zip(comparison.layouts, comparison.visibility):
        loss = v.camera_loss_percent()
        say(f"  {layout.name}: " + ", ".join(f"{c} {x:.0f}%" for c, x in zip(v.cameras, loss)) + " of frames losing >= 1 marker")
    m = comparison.marker
    how = "" if args.marker else " (the marker lost most)"
    say(f"bar graph for {m}{how}; wrote {out / 'report.html'}, comparison.json and {len(figs)} figures")
    return EXIT_OK


def cmd_masks(args) -> int:
    import json

    import numpy as np

    from .comparison import observed_contributions
    from .plots import plot_observed_bars

    lab = _lab_or_none(args)
    frames = parse_frames(args.frames)
    contrib = observed_contributions(args.trial, args.marker, lab, frames=frames, include=_globs(args.include), exclude=_globs(args.exclude))
    plot_observed_bars(contrib, path=args.out)
    s = contrib.summary()
    if args.json:
        say(json.dumps(s | {"output": args.out}, indent=1))
        return EXIT_OK
    how = "" if args.marker else " (its camera count changes most)"
    say(f"{contrib.trial}: {contrib.marker}{how}, {s['frames']} frames in the data, cameras {', '.join(map(str, contrib.cameras))} in the mask")
    for cam in s["cameras"]:
        pct = "-" if cam["contributed_pct"] is None else f"{cam['contributed_pct']:.1f}%"
        say(f"  camera {cam['camera']}: contributed in {pct} of the frames, {cam['transitions']} drop-in/out transitions")
    n = contrib.n_contributing[contrib.valid]
    mean = f"{np.mean(n):.2f}" if n.size else "-"
    say(f"  cameras per frame: mean {mean}; {s['frames_below_2']} frames below 2; the count changes {s['count_changes']} times")
    say(f"wrote {args.out}")
    return EXIT_OK


def cmd_info(args) -> int:
    from .io.c3d import format_info, trial_info

    lab = _lab_or_none(args)
    frames = parse_frames(args.frames)
    for i, path in enumerate(args.trials):
        if i:
            say()
        say(format_info(trial_info(path, lab, frames=frames)))
    return EXIT_OK


# ----------------------------------------------------------------------------- entry


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_OK
    with warnings.catch_warnings():
        warnings.simplefilter("default", CamplaceWarning)
        warnings.showwarning = _show_warning
        try:
            return args.func(args)
        except CamplaceError as exc:
            note(f"error: {exc}")
            return exc.exit_code
        except KeyboardInterrupt:
            note("interrupted")
            return EXIT_INTERRUPTED
        except OSError as exc:  # a folder we cannot write, a disk full...
            note(f"error: {exc.filename or ''}: {exc.strerror or exc}".replace(": :", ":"))
            return 1


if __name__ == "__main__":  # pragma: no cover
    with contextlib.suppress(BrokenPipeError):
        sys.exit(main())
