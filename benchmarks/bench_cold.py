"""Cold start: what the first ``camplace`` run of a fresh install compiles, and how long.

    python benchmarks/bench_cold.py [--src SRC] [--baseline SRC] [--runs 1] [--signatures] [-- solve --cameras 3 ...]

Runs the command (default ``solve --cameras 3`` on the three example trials, a default
lab, into a temporary folder) in a fresh process with an empty ``NUMBA_CACHE_DIR`` (cold:
every kernel compiled), then again with that cache filled (warm: it must compile
nothing, and says how many kernels it loaded from the cache).  For each it prints the
median wall and CPU time [s] of ``--runs`` runs (CPU time is the steadier figure on a
shared machine); for the last cold run, the first-compile time of each kernel module
(its top-level compiles, helpers inside), and every function compiled with the number
of its type specialisations, its own compile time (nested compiles, numba's
``numba:compile`` events inside it, taken out) and its time with its helpers.
The compile CPU time is the cold run's CPU time less the warm run's (what the command
itself does costs the same in both).  ``--baseline`` runs another checkout's sources (a
copy of ``main``'s ``src``) alternately in the same invocation and prints the ratios of
the cold wall, cold CPU and compile CPU times.  The load average
is printed at the start, after each cold/warm pair and at the end.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import harness
from harness import median as _median

_CHILD = r"""
import json, sys, time
from numba.core import event

compiles = []  # (kernel, signature, inclusive s, exclusive s, outermost caller's module)
stack = []  # [module, start, seconds spent in nested compiles]


class Timer(event.Listener):
    def on_start(self, ev):
        stack.append([ev.data["dispatcher"].py_func.__module__, time.perf_counter(), 0.0])

    def on_end(self, ev):
        module, start, nested = stack.pop()
        took = time.perf_counter() - start
        if stack:
            stack[-1][2] += took  # a helper compiled inside its caller: the caller's own time excludes it
        d = ev.data["dispatcher"]
        top = stack[0][0] if stack else module
        compiles.append((f"{d.py_func.__module__}.{d.py_func.__name__}", str(ev.data["args"]), took, took - nested, top,
                         len(stack)))


event.register("numba:compile", Timer())
from camplace.cli import main
t = time.perf_counter()
code = main(sys.argv[2:])
wall = time.perf_counter() - t
from numba.core.registry import CPUDispatcher
hits = 0
for name, mod in list(sys.modules.items()):
    if name.startswith("camplace"):
        for v in list(vars(mod).values()):
            if isinstance(v, CPUDispatcher):
                hits += sum(v._cache_hits.values())
json.dump({"code": code, "wall": wall, "compiles": compiles, "cache_hits": hits}, open(sys.argv[1], "w"))
"""


def run(argv, src: Path, cache: Path) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(src))
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", _CHILD, out, *argv], env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    result = json.load(open(out))
    os.unlink(out)
    result["process_wall"] = wall
    result["cpu"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return result


def main() -> int:
    parser = harness.parser(__doc__.splitlines()[0], runs=1)
    parser.add_argument("--src", type=Path, default=harness.ROOT / "src")
    parser.add_argument("--baseline", type=Path, help="another checkout's sources, run alternately in the same invocation")
    parser.add_argument("--signatures", action="store_true", help="print every specialisation's argument types")
    parser.add_argument("command", nargs="*")
    args = harness.parse(parser)
    sources = [("this", args.src)] + ([("baseline", args.baseline)] if args.baseline else [])
    with tempfile.TemporaryDirectory() as tmp:
        trials = [str(p) for p in harness.EXAMPLE_TRIALS]
        argv = args.command or ["-q", "solve", "--cameras", "3", *trials, "--out", str(Path(tmp) / "results")]
        print(f"load average {os.getloadavg()[0]:.2f}; camplace {' '.join(argv[:6])} ...; {args.runs} run(s) per source")
        results: dict[str, list] = {name: [] for name, _ in sources}
        for k in range(args.runs):
            for name, src in sources:  # alternated, so a change of load falls on both
                cache = Path(tmp) / f"numba-cache-{name}-{k}"
                cold = run(argv, src, cache)
                warm = run(argv, src, cache)
                results[name].append((cold, warm, os.getloadavg()[0]))
        for name, src in sources:
            rs = results[name]
            print(f"\n{name} ({src}), load averages after each pair: {', '.join(f'{l:.1f}' for _, _, l in rs)}")
            for label, idx in (("cold", 0), ("warm", 1)):
                wall = _median([r[idx]["process_wall"] for r in rs])
                cpu = _median([r[idx]["cpu"] for r in rs])
                n = _median([len(r[idx]["compiles"]) for r in rs])
                hits = _median([r[idx]["cache_hits"] for r in rs])
                print(f"  {label}: wall {wall:.1f} s, CPU {cpu:.1f} s (medians), {n:g} compiles, {hits:g} loaded from the cache")
                harness.emit(f"{name} {label}", source=src, runs=len(rs), wall_s=wall, cpu_s=cpu, compiles=n, cache_hits=hits)
            cold = rs[-1][0]
            stages: dict[str, float] = {}
            for fn, sig, incl, excl, top, depth in cold["compiles"]:
                if depth == 0:
                    stages[top] = stages.get(top, 0.0) + incl
            print("  first compile by kernel module (top-level compiles, helpers inside; last run):")
            for mod, secs in sorted(stages.items(), key=lambda kv: -kv[1]):
                print(f"    {mod:<40} {secs:7.1f} s")
            per: dict[str, list] = {}
            for fn, sig, incl, excl, top, depth in cold["compiles"]:
                per.setdefault(fn, []).append((incl, excl, sig))
            print("  every function compiled: specialisations, own time (helpers compiled inside it excluded), time with its helpers:")
            for fn, items in sorted(per.items(), key=lambda kv: -sum(e for _, e, _ in kv[1])):
                own = sum(e for _, e, _ in items)
                if own < 0.05 and not args.signatures:
                    continue
                print(f"    {fn:<58} {len(items)} x, own {own:6.1f} s, with helpers {sum(i for i, _, _ in items):6.1f} s")
                if args.signatures or len(items) > 1:
                    for incl, excl, sig in items:
                        print(f"        {excl:6.1f} s  {sig[:200]}")
        for name, _ in sources:
            # What the kernels' first compile costs: the cold run's CPU time less the warm
            # run's (the command's own work, the same in both), per pair, then the median.
            compile_cpu = _median([c["cpu"] - w["cpu"] for c, w, _ in results[name]])
            print(f"\n{name}: compile CPU (cold less warm, median) {compile_cpu:.1f} s")
            harness.emit(f"{name} compile", cpu_s=compile_cpu)
        if args.baseline:
            print()
            for label, figure in (
                ("cold wall", lambda c, w: c["process_wall"]),
                ("cold CPU", lambda c, w: c["cpu"]),
                ("compile CPU (cold less warm)", lambda c, w: c["cpu"] - w["cpu"]),
            ):
                a = _median([figure(c, w) for c, w, _ in results["this"]])
                b = _median([figure(c, w) for c, w, _ in results["baseline"]])
                print(f"{label}, this / baseline: {a / b:.2f}")
                harness.emit(f"{label} ratio", this_over_baseline=harness.ratio(a, b))
        print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
