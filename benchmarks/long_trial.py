"""Write a long generated trial: a treadmill walk of the examples' walker, 60 markers.

    python benchmarks/long_trial.py OUT.c3d|OUT.npz [--minutes 10] [--rate 200] [--markers 60]

The walker is the one of ``examples/make_trials.py`` (its ``walk`` and its 39 Plug-in
Gait markers), posed at ``--rate`` frames a second for ``--minutes``; the walk's forward
progression is taken out (a treadmill at 1.3 m/s), so ten minutes stay in a gait lab.
Markers beyond the 39 are technical clusters, four per thigh and shank and the rest on
the feet, pelvis and head, fixed in their segments as real cluster plates are.  Written
in mm, floating point, through the examples' own writer (atomic rename).  Used by
``benchmarks/bench_long.py``; never committed (ten minutes are about 115 MB).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import harness
import numpy as np

REPO = harness.ROOT

#: Technical markers added after the 39 of the examples (segment, offset in its frame [m];
#: y lateral, mirrored on the right side as the examples' markers are).
CLUSTERS = [
    *(
        (f"{side}{seg[:2].upper()}{k + 1}", f"{side}.{seg}", (dx, 0.07, dz))
        for side in "LR"
        for seg, z0 in (("thigh", -0.15), ("shank", -0.12))
        for k, (dx, dz) in enumerate(((0.03, z0), (-0.03, z0), (0.03, z0 - 0.08), (-0.03, z0 - 0.08)))
    ),
    ("LMT5", "L.foot", (0.09, 0.04, -0.06)),
    ("RMT5", "R.foot", (0.09, 0.04, -0.06)),
    ("LCAL", "L.foot", (-0.06, 0.035, -0.055)),
    ("RCAL", "R.foot", (-0.06, 0.035, -0.055)),
    ("SACR", "pelvis", (-0.13, 0.0, 0.07)),
    ("VERT", "head", (0.0, 0.0, 0.12)),
    ("LTHA", "thorax", (0.02, 0.14, -0.12)),
    ("RTHA", "thorax", (0.02, -0.14, -0.12)),
    ("LHAN", "L.forearm", (0.0, 0.04, -0.20)),
    ("RHAN", "R.forearm", (0.0, 0.04, -0.20)),
    ("LSH2", "L.shank", (0.05, 0.02, -0.30)),
    ("RSH2", "R.shank", (0.05, 0.02, -0.30)),
    ("LTH2", "L.thigh", (0.06, 0.02, -0.30)),
    ("RTH2", "R.thigh", (0.06, 0.02, -0.30)),
]


def examples():
    """The examples' generator module (examples/make_trials.py), loaded from its file: a
    script of the examples, run here as a library (its globals are changed for the
    treadmill, so each call loads a fresh copy)."""
    spec = importlib.util.spec_from_file_location("make_trials", REPO / "examples" / "make_trials.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("make_trials", module)
    spec.loader.exec_module(module)
    return module


def walker(rate: float = 200.0, n_markers: int = 60):
    """The examples' generator set up for ``rate`` and ``n_markers``, its walk on a
    treadmill (the belt carries the walker back at the walking speed)."""
    mt = examples()
    extra = n_markers - len(mt.MARKERS)
    if not 0 <= extra <= len(CLUSTERS):
        raise SystemExit(f"--markers: {n_markers}; expected {len(mt.MARKERS)} to {len(mt.MARKERS) + len(CLUSTERS)}")
    mt.RATE = float(rate)  # the walker poses at the module's rate; the writer writes it
    mt.MARKERS = list(mt.MARKERS) + CLUSTERS[:extra]
    mt.MARKER_LABELS = [m[0] for m in mt.MARKERS]
    walk = mt.walk

    def treadmill(mv, n):
        pose = walk(mv, n)
        belt = mv.speed * np.arange(n) / mt.RATE
        for o in pose.origin.values():
            o[:, 0] -= belt
        return pose

    mt.walk = treadmill
    return mt


def _trial(mt, minutes: float, rate: float, seed: int):
    n_frames = int(round(minutes * 60 * rate))
    movement = mt.Walk(speed=1.30, x_start=0.45, y_line=0.50, phase0=0.15)
    return mt.Trial(f"treadmill{minutes:g}min", movement, n_frames, seed=seed, gaps=(("LHEE", n_frames // 3, 7),))


def write_long_trial(path, minutes: float = 10.0, rate: float = 200.0, n_markers: int = 60, seed: int = 10) -> Path:
    """Write the treadmill trial to ``path`` as a C3D file and return it.

    Parameters
    ----------
    path : path
        The C3D file to write.
    minutes : float
        Length of the trial [min].  A C3D header holds at most 65535 frames, and ezc3d
        1.7.2 writes and reads no more: use :func:`write_long_npz` beyond that.
    rate : float
        Frame rate [Hz].
    n_markers : int
        Markers, 39 to 39 + ``len(CLUSTERS)`` (the examples' set, then clusters).
    """
    mt = walker(rate, n_markers)
    return mt.write_c3d(Path(path), _trial(mt, minutes, rate, seed))


def write_long_npz(path, minutes: float = 10.0, rate: float = 200.0, n_markers: int = 60, seed: int = 10) -> Path:
    """The same trial as a NumPy archive: ``labels``, ``positions`` [m] (frames,
    markers, 3) with NaN gaps, ``rate`` [Hz] (see :func:`load_npz`)."""
    mt = walker(rate, n_markers)
    labels, points = mt.build(_trial(mt, minutes, rate, seed))
    n = len(mt.MARKERS)
    path = Path(path)
    np.savez(path, labels=np.array(labels[:n]), positions=points[:, :n] / 1000.0, rate=rate)  # mm -> m, no model output
    return path


def load_npz(path):
    """A :class:`camplace.model.Trial` from :func:`write_long_npz`'s archive."""
    from camplace.model import Trial

    with np.load(path) as z:
        positions, labels, rate = z["positions"], [str(x) for x in z["labels"]], float(z["rate"])
    return Trial(
        name=Path(path).stem,
        labels=labels,
        positions=positions,
        rate=rate,
        frames=np.arange(len(positions)),
        radius=0.007,
        source=str(path),
    )


def main(argv=None) -> int:
    parser = harness.parser(__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=200.0)
    parser.add_argument("--markers", type=int, default=60)
    args = harness.parse(parser, argv)
    write = write_long_npz if args.out.suffix == ".npz" else write_long_trial
    path = write(args.out, args.minutes, args.rate, args.markers)
    print(f"{path}: {args.minutes:g} min at {args.rate:g} Hz, {args.markers} markers")
    harness.emit("trial", path=path, minutes=args.minutes, rate_hz=args.rate, markers=args.markers, bytes=path.stat().st_size)
    return 0


if __name__ == "__main__":
    sys.exit(main())
