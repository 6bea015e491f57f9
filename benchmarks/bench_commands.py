"""The whole command against its map: ``camplace map``, ``solve --cameras 3``, ``evaluate``
and ``compare`` as processes, stage by stage.

    python benchmarks/bench_commands.py [--runs 1] [--cases example,gait] [--layers merges,all]
                                        [--commands map,solve,evaluate,compare] [--camplace SRC]

Each command runs as its own process (``python -c`` with the stage timers below, then
``camplace.cli.main``), process start included, on

- ``example``: the bundled trials (``examples/trials/*.c3d``) on the default lab;
- ``gait``: ``configs/gait-lab.yaml`` with ``Gait - CGM2 1.c3d`` of the real recordings;

with ``--layers merges`` and with the default layers (``all``).  ``evaluate`` and
``compare`` score the layout the same round's ``solve`` wrote (``compare`` against the
lab's own cameras when it has some, else against itself).

The stage timers wrap camplace's functions where the commands find them (every loaded
``camplace`` module's name bound to the same function), and ``__import__``; a stage's
time is its own, without the stages it calls (``losses`` keeps the visibility runs it
makes, ``figures`` the drawing):

``import`` (imports made while the command runs, and the interpreter before it:
``start``), ``load`` (C3D, lab, layout and map files), ``map`` (``occlusion_map``),
``candidates``, ``placement`` (the solve), ``visibility`` (``visibility``,
``layout_coverage``, ``compare``'s own work), ``losses`` (the report's per-camera losses),
``figures`` (every ``plot_*`` and the PNG encoding), ``report`` (HTML, YAML, JSON),
``npz`` (``save_map``), ``other`` (the rest: option parsing, the results folder).

Printed per command: wall time [s] (the process, measured outside it), each stage, and
``wall / map``, the command's wall time over its own ``map`` stage in the same process
(goal: at most 2).  ``--runs N`` runs every command N times in rounds; the medians are
printed with the load average after each round.  ``--camplace SRC`` runs another
checkout's sources (its ``src``) instead, for a before / after table.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import harness
from harness import median

STAGES = ("start", "import", "load", "map", "candidates", "placement", "visibility", "losses", "figures", "report", "npz", "other")
GOAL = 2.0

# (stage, module, function name): the functions the timers wrap.
TIMED = [
    ("load", "camplace.io.c3d", "load_trial"),
    ("load", "camplace.io.lab", "load_lab"),
    ("load", "camplace.io.mapfile", "load_map"),
    ("load", "camplace.io.calibration", "read_layout"),
    ("map", "camplace.mapping.occlusion", "occlusion_map"),
    ("candidates", "camplace.optimise.candidates", "build_candidates"),
    ("placement", "camplace.optimise.dispatch", "solve"),
    ("visibility", "camplace.visibility.predict", "visibility"),
    ("visibility", "camplace.optimise.coverage", "layout_coverage"),
    ("visibility", "camplace.assess.compare", "compare"),
    ("visibility", "camplace.optimise.evaluate", "evaluate_layout"),
    ("visibility", "camplace.optimise.failure", "layout_failures"),
    ("losses", "camplace.commands.solve", "camera_losses"),
    ("figures", "camplace.render.plots", "plot_*"),
    ("figures", "camplace.render.report", "png_bytes"),
    ("figures", "camplace.commands.compare", "comparison_figures"),
    ("report", "camplace.render.report", "solve_report"),
    ("report", "camplace.render.report", "compare_report"),
    ("report", "camplace.io.layout", "save_layout"),
    ("npz", "camplace.io.mapfile", "save_map"),
]
#: Stages that keep the time of what they call.
ABSORBING = {"losses"}

#: What runs in each command's process: the timers, then the command line.
DRIVER = r"""
import builtins, fnmatch, json, sys, time
T0 = time.perf_counter()
TIMED, ABSORBING, OUT = json.loads(sys.argv[1]), set(json.loads(sys.argv[2])), sys.argv[3]
times, stack = {}, []  # stack: [stage, start, time of the stages inside it]


def enter(stage):
    stack.append([stage, time.perf_counter(), 0.0])


def leave():
    stage, start, inner = stack.pop()
    spent = time.perf_counter() - start
    times[stage] = times.get(stage, 0.0) + spent - inner
    if stack:
        stack[-1][2] += spent


def wrap(fn, stage):
    def timed(*a, **k):
        if stack and stack[-1][0] in ABSORBING:
            return fn(*a, **k)
        enter(stage)
        try:
            return fn(*a, **k)
        finally:
            leave()

    timed.__wrapped__ = fn
    return timed


wrapped = {}  # id(function) -> its timed wrapper
seen = [0]


def install():
    # wrap the timed functions of the camplace modules loaded so far, wherever bound
    mods = [m for n, m in list(sys.modules.items()) if n.startswith("camplace") and m is not None]
    # a module still being imported gains its functions later: count them too
    sig = len(mods) + sum(len(vars(m)) for m in mods)
    if sig == seen[0]:
        return
    seen[0] = sig
    for stage, mod, name in TIMED:
        m = sys.modules.get(mod)
        if m is None:
            continue
        for n, fn in list(vars(m).items()):
            if fnmatch.fnmatchcase(n, name) and callable(fn) and not hasattr(fn, "__wrapped__"):
                wrapped.setdefault(id(fn), (fn, wrap(fn, stage)))
    for m in mods:
        for k, v in list(vars(m).items()):
            hit = wrapped.get(id(v))
            if hit is not None and hit[0] is v:
                setattr(m, k, hit[1])


_import = builtins.__import__


def timed_import(name, *a, **k):
    if stack and stack[-1][0] in ABSORBING:
        return _import(name, *a, **k)
    enter("import")
    try:
        return _import(name, *a, **k)
    finally:
        leave()
        if name.startswith("camplace"):
            install()


builtins.__import__ = timed_import
import camplace.cli as cli

try:
    code = cli.main(sys.argv[4:])
finally:
    with open(OUT, "w") as f:
        json.dump({"times": times, "inside": time.perf_counter() - T0}, f)
sys.exit(code or 0)
"""


def run_command(args: list[str], src: Path) -> dict:
    """Run ``camplace ARGS`` with the stage timers; the stages [s] and the wall time."""
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    env = dict(os.environ, PYTHONPATH=str(src))
    t = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-c", DRIVER, json.dumps(TIMED), json.dumps(sorted(ABSORBING)), out, *args],
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t
    if res.returncode != 0:
        raise SystemExit(f"camplace {' '.join(args)}: exit {res.returncode}\n{res.stderr[-3000:]}")
    data = json.loads(Path(out).read_text())
    os.unlink(out)
    stages = {k: float(data["times"].get(k, 0.0)) for k in STAGES if k not in ("start", "other")}
    stages["start"] = wall - data["inside"]
    stages["other"] = wall - sum(stages.values())
    stages["wall"] = wall
    return stages


def cases(which: list[str]) -> dict:
    """name -> (lab arguments, trial paths, lab file or None)."""
    out = {}
    if "example" in which:
        out["example"] = ([], [str(p) for p in harness.EXAMPLE_TRIALS], None)
    if "gait" in which:
        lab = harness.CONFIGS / "gait-lab.yaml"
        out["gait"] = (["--lab", str(lab)], [str(harness.real_trial())], lab)
    return out


def commands_of(lab_args, trials, layers, folder: Path, which) -> list[tuple[str, list[str]]]:
    layer_args = ["--layers", "merges"] if layers == "merges" else []
    solved = folder / "solve"
    cmds = [
        ("map", ["map", "-q", "--force", *lab_args, *layer_args, "--out", str(folder / "map"), *trials]),
        ("solve", ["solve", "-q", "--force", "--cameras", "3", *lab_args, *layer_args, "--out", str(solved), *trials]),
        (
            "evaluate",
            ["evaluate", "-q", "--force", *lab_args, *layer_args, "--out", str(folder / "evaluate"), str(solved / "layout.yaml"), *trials],
        ),
        (
            "compare",
            ["compare", "-q", "--force", *lab_args, *layer_args, "--out", str(folder / "compare"), str(solved / "layout.yaml"), *trials],
        ),
    ]
    return [(n, c) for n, c in cmds if n in which or (n == "solve" and {"evaluate", "compare"} & set(which))]


def main(argv=None) -> int:
    p = harness.parser(__doc__.splitlines()[0], runs=1, runs_help="rounds of every command (medians reported)")
    p.add_argument("--cases", default="example,gait", help="example and/or gait (default both)")
    p.add_argument("--layers", default="merges,all", help="merges and/or all (the default layers); default both")
    p.add_argument("--commands", default="map,solve,evaluate,compare", help="commands to time (default all four)")
    p.add_argument("--camplace", type=Path, default=harness.ROOT, help="the checkout whose src is run (default this one)")
    args = harness.parse(p, argv)
    src = args.camplace.resolve() / "src"
    which = [c.strip() for c in args.commands.split(",") if c.strip()]
    layer_sets = [x.strip() for x in args.layers.split(",") if x.strip()]
    print(f"camplace from {src}; {os.cpu_count()} CPUs; load average at start: {harness.load_average()}")
    results: dict = {}
    with tempfile.TemporaryDirectory(prefix="bench_commands_") as tmp:
        for r in range(args.runs):
            for case, (lab_args, trials, _) in cases([c.strip() for c in args.cases.split(",")]).items():
                for layers in layer_sets:
                    folder = Path(tmp) / f"{case}-{layers}"
                    for name, cmd in commands_of(lab_args, trials, layers, folder, which):
                        st = run_command(cmd, src)
                        if name in which:
                            results.setdefault((case, layers, name), []).append(st)
            print(f"round {r + 1}: load average {harness.load_average()}")
    header = ["case", "layers", "command", "wall", *STAGES, "wall/map"]
    print()
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for (case, layers, name), runs in results.items():
        med = {k: median(s[k] for s in runs) for k in (*STAGES, "wall")}
        ratio = median(harness.ratio(s["wall"], s["map"]) for s in runs)
        cells = [case, layers, name, f"{med['wall']:.2f}", *(f"{med[k]:.2f}" for k in STAGES), f"{ratio:.2f}"]
        print("| " + " | ".join(cells) + " |")
        harness.emit(
            f"{case} {layers} {name}", wall_s=med["wall"], stages_s={k: med[k] for k in STAGES}, wall_over_map=ratio, runs=len(runs)
        )
    worst = max((median(harness.ratio(s["wall"], s["map"]) for s in runs) for runs in results.values()), default=float("nan"))
    print(f"\nload average at end: {harness.load_average()}")
    print(f"  {'PASS' if worst <= GOAL else 'MISS'}  largest wall / map {worst:.2f} <= {GOAL}")
    harness.emit("verdict", largest_wall_over_map=worst, goal=GOAL, passed=worst <= GOAL)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
