"""Cold start: what the first ``camplace`` run of a fresh install compiles, and how long.

    python benchmarks/bench_cold.py [--src SRC] [--runs 1] [-- solve --cameras 3 ...]

Runs the command (default ``solve --cameras 3`` on the three example trials, a default
lab, into a temporary folder) in a fresh process with an empty ``NUMBA_CACHE_DIR`` (cold:
every kernel compiled), then again with that cache filled (warm: loaded).  For each it
prints the wall and CPU time [s] (CPU time is the steadier figure on a shared machine),
and for the cold run every kernel compiled with its own compile time (numba's
``numba:compile`` events; nested compiles are inside their caller's time) and the
number of type specialisations of each.  ``--src`` runs another checkout's sources
(e.g. ``../main/src``) to compare before and after.  The load average is printed at the
start and the end.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, time
from numba.core import event

compiles = []

starts = {}

class Timer(event.Listener):
    def on_start(self, ev):
        starts[id(ev.data["dispatcher"]), str(ev.data["args"])] = time.perf_counter()

    def on_end(self, ev):
        key = id(ev.data["dispatcher"]), str(ev.data["args"])
        d = ev.data["dispatcher"]
        compiles.append((f"{d.py_func.__module__}.{d.py_func.__name__}", str(ev.data["args"]), time.perf_counter() - starts.pop(key, time.perf_counter())))

event.register("numba:compile", Timer())
from camplace.cli import main
t = time.perf_counter()
code = main(sys.argv[2:])
json.dump({"code": code, "wall": time.perf_counter() - t, "compiles": compiles}, open(sys.argv[1], "w"))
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
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--src", type=Path, default=REPO / "src")
    parser.add_argument("command", nargs="*")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        trials = sorted(str(p) for p in (REPO / "examples" / "trials").glob("*.c3d"))
        argv = args.command or ["-q", "solve", "--cameras", "3", *trials, "--out", str(Path(tmp) / "results")]
        print(f"source {args.src}; load average {os.getloadavg()[0]:.2f}; camplace {' '.join(argv[:4])} ...")
        cache = Path(tmp) / "numba-cache"
        cold = run(argv, args.src, cache)
        warm = run(argv, args.src, cache)
        for name, r in (("cold", cold), ("warm", warm)):
            print(f"{name}: wall {r['process_wall']:.1f} s, CPU {r['cpu']:.1f} s, {len(r['compiles'])} compiles")
        per: dict[str, list] = {}
        for fn, sig, secs in cold["compiles"]:
            per.setdefault(fn, []).append((secs, sig))
        print("cold compiles (top-level time includes the helpers compiled inside it):")
        for fn, items in sorted(per.items(), key=lambda kv: -max(s for s, _ in kv[1])):
            print(f"  {fn:<55} {len(items)} specialisation(s), {max(s for s, _ in items):6.2f} s max")
        print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
