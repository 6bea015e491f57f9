"""Long trials: peak memory against trial length, and the time of a 10-minute trial.

    python benchmarks/bench_long.py [--minutes 1,2,10] [--layers merges] [--cell 0.01] [--c3d 1,2]

For each length, a fresh process maps a treadmill trial of that many minutes at 200 Hz
with 60 markers (``benchmarks/long_trial.py``, held as a NumPy archive in a temporary
folder: a C3D header holds at most 65535 frames) on a default lab (1 cm cells, or
``--cell``: coarser cells leave the cones and their memory as they are and take the
kernel's time down with the rows), and reports

- the resident memory after the trial is in memory (imports, kernels and the trial's
  positions: 60 markers x 3 x 8 bytes x 200 Hz = 17 MB a minute),
- the peak resident memory while mapping (``VmHWM`` reset after loading, Linux), and
  the peak of the whole process,
- the mapping time and the cones counted.

``--c3d`` also runs ``camplace -q map`` on C3D files of those lengths (at most 5 min)
and reports the command's peak RSS (``ru_maxrss`` of the child), reading included.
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


def _child(npz: str, layers: str, cell: str, body: str) -> int:
    """The measuring process (``bench_long.py --child ...``): maps one archived trial and
    prints its figures as one JSON line."""
    from long_trial import load_npz

    from camplace.mapping.occlusion import occlusion_map
    from camplace.mapping.room import default_lab

    def status(key):
        for line in open("/proc/self/status"):
            if line.startswith(key):
                return int(line.split()[1]) / 1024  # MB

    trial = load_npz(npz)
    lab = default_lab([trial], cell=float(cell))
    if body == "none":  # the passes over the samples without the body layer's kernel
        from dataclasses import replace

        from camplace.model import Body

        lab = replace(lab, body=Body(template="none"))
    occlusion_map(
        trial.__class__(
            name="warm", labels=trial.labels, positions=trial.positions[:2], rate=trial.rate, frames=trial.frames[:2], radius=trial.radius
        ),
        lab,
        layers=layers,
    )  # kernels loaded
    loaded = status("VmRSS:")
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")  # resets VmHWM to the current RSS
    t = time.perf_counter()
    omap = occlusion_map(trial, lab, layers=layers)
    elapsed = time.perf_counter() - t
    print(
        json.dumps(
            {
                "frames": trial.n_frames,
                "loaded_mb": loaded,
                "mapping_peak_mb": status("VmHWM:"),
                "seconds": elapsed,
                "cones": omap.n_cones,
                "cells": sum(s.counts.size for s in omap.surfaces.values()),
            }
        )
    )
    return 0


def main() -> int:
    import harness
    from long_trial import write_long_npz, write_long_trial

    parser = harness.parser(__doc__.splitlines()[0])
    parser.add_argument("--minutes", default="1,2,10")
    parser.add_argument("--layers", default="merges")
    parser.add_argument("--c3d", default="")
    parser.add_argument("--cell", type=float, default=0.01, help="map cell [m] (default 0.01)")
    parser.add_argument(
        "--body",
        default="auto",
        help="the lab's body template; with --layers body and --body none "
        "only the passes over the samples run (room check, segments plan, path), not a kernel",
    )
    args = harness.parse(parser)

    print(f"load average {os.getloadavg()[0]:.2f}; layers {args.layers}; cells of {args.cell:g} m")
    with tempfile.TemporaryDirectory() as tmp:
        for m in [float(x) for x in args.minutes.split(",") if x]:
            path = write_long_npz(Path(tmp) / f"t{m:g}.npz", m)
            before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            out = subprocess.run(
                [sys.executable, __file__, "--child", str(path), args.layers, str(args.cell), args.body],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            r = json.loads(out.strip().splitlines()[-1])
            path.unlink()
            print(
                f"  {m:4g} min ({r['frames']:,} frames): after loading {r['loaded_mb']:.0f} MB, peak while mapping "
                f"{r['mapping_peak_mb']:.0f} MB (+{r['mapping_peak_mb'] - r['loaded_mb']:.0f} MB), "
                f"{r['cones'] / 1e6:.0f} M cones in {r['seconds']:.1f} s ({r['cones'] / max(r['seconds'], 1e-9) / 1e6:.2f} M cones/s)"
            )
            harness.emit(f"map {m:g} min", minutes=m, layers=args.layers, cell_m=args.cell, **r)
            del before
        for m in [float(x) for x in args.c3d.split(",") if x]:
            path = write_long_trial(Path(tmp) / f"t{m:g}.c3d", m)
            code = (
                "import resource, sys; from camplace.cli import main; rc = main(sys.argv[1:]); "
                "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
            )
            t = time.perf_counter()
            out = subprocess.run(
                [sys.executable, "-c", code, "-q", "map", "--layers", args.layers, str(path), "--out", str(Path(tmp) / "maps")],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            took = time.perf_counter() - t
            print(f"  camplace map {m:g} min C3D: peak RSS {int(out.split()[-1]) / 1024:.0f} MB, {took:.1f} s with reading and writing")
            harness.emit(f"camplace map {m:g} min C3D", minutes=m, peak_rss_mb=int(out.split()[-1]) / 1024, seconds=took)
            path.unlink()
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(_child(*sys.argv[2:6]) if sys.argv[1:2] == ["--child"] else main())
