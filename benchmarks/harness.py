"""What the benchmark scripts share: where things are, timing, the common flags, output.

    python benchmarks/NAME.py [--runs N] [--json] ...

Python puts a script's folder first on the import path, so the scripts import this
module (and ``reference_*.py``, ``raster_cases.py``, ... beside it) by name, with no
sys.path edit; nothing in ``benchmarks/`` imports from ``tests/``.

Every script takes ``--json``: its usual text then goes to standard error and standard
output carries one JSON object per result, ``{"benchmark": script, "result": name,
...figures}`` (seconds, counts, ratios; NaN and infinity as null), for a tool to collect.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: The repository.
ROOT = Path(__file__).resolve().parents[1]
#: The real recordings (several vendors' sample files), beside the repository; never copied into it.
REAL = ROOT.parent / "shared" / "data" / "c3d"
#: The example labs.
CONFIGS = ROOT / "configs"
#: The bundled generated trials (``examples/make_trials.py``).
EXAMPLE_TRIALS = tuple(sorted((ROOT / "examples" / "trials").glob("*.c3d")))

#: The CGM2 clinical example's folder under :data:`REAL`.
CGM2 = "cgm2-web-report-uploader/TestFiles/ClinicalGaitExample"
#: The trial most benchmarks use: 49 markers, 344 frames of a clinical gait walk.
GAIT_CGM2 = f"{CGM2}/Gait - CGM2 1.c3d"
#: A Vicon Plug-in Gait walk (``bench_view.py``).
GAIT_PIG = "c3dio/tests/c3d_org_samples/sample_03/gait-pig.c3d"


def script_name() -> str:
    return Path(sys.argv[0]).stem or "benchmark"


def real_trial(name: str = GAIT_CGM2) -> Path:
    """``REAL / name``; exits with a one-line message when it is absent (the real
    recordings are not on every machine)."""
    path = REAL / name
    if not path.is_file():
        raise SystemExit(f"{script_name()}: {path} not found (the real recordings are not on this machine): nothing to measure")
    return path


def median(xs) -> float:
    """The median of ``xs``; NaN when empty."""
    xs = list(xs)
    return statistics.median(xs) if xs else float("nan")


def median_time(fn: Callable[[], Any], runs: int) -> tuple[float, list[float]]:
    """Call ``fn`` ``runs`` times (at least once); (median wall time [s], every time [s])."""
    times = []
    for _ in range(max(1, int(runs))):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), times


def ratio(a: float, b: float) -> float:
    """``a / b``; NaN when ``b`` is zero or either is NaN."""
    a, b = float(a), float(b)
    if b == 0 or math.isnan(a) or math.isnan(b):
        return float("nan")
    return a / b


def load_average() -> str:
    """The load average over 1, 5 and 15 minutes, as text (wall times on a shared machine
    are read with it)."""
    return ", ".join(f"{v:.1f}" for v in os.getloadavg())


def common(runs: int | None = None, runs_help: str | None = None) -> argparse.ArgumentParser:
    """The flags every benchmark takes (an argparse parent): ``--json``, and ``--runs``
    with its default when ``runs`` is given."""
    p = argparse.ArgumentParser(add_help=False)
    if runs is not None:
        p.add_argument("--runs", type=int, default=runs, help=f"{runs_help or 'timed runs (the median is reported)'}; default {runs}")
    p.add_argument(
        "--json", action="store_true", help="one JSON line per result on standard output (the usual text goes to standard error)"
    )
    return p


def parser(description: str, *, runs: int | None = None, runs_help: str | None = None, **kw) -> argparse.ArgumentParser:
    """An argument parser with the common flags (:func:`common`)."""
    return argparse.ArgumentParser(description=description, parents=[common(runs, runs_help)], **kw)


_json_out = None  # standard output, when --json moved the usual text to standard error


def parse(p: argparse.ArgumentParser, argv=None) -> argparse.Namespace:
    """``p.parse_args(argv)``; with ``--json``, the usual text goes to standard error from
    here on and :func:`emit` writes to standard output."""
    global _json_out
    args = p.parse_args(argv)
    if getattr(args, "json", False) and _json_out is None:
        sys.stdout.flush()
        _json_out, sys.stdout = sys.stdout, sys.stderr
    return args


def _plain(v):
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, Path):
        return str(v)
    if hasattr(v, "tolist") and callable(v.tolist):  # numpy arrays and scalars
        return _plain(v.tolist())
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    return str(v)


def emit(name: str, **figures) -> None:
    """One result: a JSON line ``{"benchmark", "result", **figures}`` on standard output
    with ``--json``; nothing otherwise (the script prints its own text)."""
    clash = {"benchmark", "result"} & set(figures)
    if clash:
        raise ValueError(f"emit: {sorted(clash)} name the result; give the figure another name")
    if _json_out is None:
        return
    _json_out.write(json.dumps({"benchmark": script_name(), "result": name, **_plain(figures)}) + "\n")
    _json_out.flush()
