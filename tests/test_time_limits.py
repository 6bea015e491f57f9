"""Limits kept: every solve stops within 2 s of its time limit, whatever the objective;
SIGTERM stops ``camplace solve`` mid-solve within about 2 s with exit 143; the solvers
print nothing unless asked (``--verbose``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from camplace.errors import ConfigError
from camplace.optimise import Candidates, place
from camplace.optimise import coverage as cv
from camplace.optimise import robust as rb
from camplace.optimise import search as sr

ROOT = Path(__file__).resolve().parents[1]
TRIAL = ROOT / "examples" / "trials" / "walk01.c3d"
LIMIT = 1.5  # [s]
SLACK = 2.0  # [s] past the limit


def _directions(az, el):
    az, el = np.radians(az), np.radians(el)
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)


@pytest.fixture(scope="module")
def hard():
    """2,000 candidates and 3,000 marker-frame rows: more than any of the solves can
    finish in 1.5 s."""
    rng = np.random.default_rng(0)
    n, p = 2000, 3000
    cands = Candidates.from_directions(_directions(rng.uniform(0, 360, n), rng.uniform(-10, 60, n)), rng.random(n))
    seen = rng.random((p, n)) < rng.choice([0.5, 0.3, 0.15], p)[:, None]
    weight = rng.integers(1, 4, p).astype(float)
    return cands, seen, weight


TIERS = ((-4.0, 0.7), (0.7, 2.0), (2.0, 10.0))

CASES = {
    "summed 3-D": lambda c, s, w: place(c, 8, measure="3d", min_separation_deg=45, time_limit=LIMIT),
    "summed, tiers": lambda c, s, w: place(c, 14, min_separation_deg=60, height_tiers=TIERS, min_sight_deg=15, time_limit=LIMIT),
    "summed, alternatives": lambda c, s, w: place(c, 6, measure="3d", min_separation_deg=40, alternatives=5, time_limit=LIMIT),
    "coverage": lambda c, s, w: cv.place_coverage(
        c, sr.merge_rows(s, w, np.zeros(len(w), int), 6, 3, 0.0), 6, measure="3d", min_separation_deg=30, time_limit=LIMIT
    ),
    "coverage + margin": lambda c, s, w: cv.place_coverage(
        c, sr.merge_rows(s, w, np.zeros(len(w), int), 6, 3, 0.25), 6, measure="3d", min_separation_deg=30, time_limit=LIMIT
    ),
    "robust": lambda c, s, w: rb.place_robust(c, s, w, 6, min_cameras=2, measure="3d", min_separation_deg=30, time_limit=LIMIT),
}


@pytest.mark.parametrize("case", list(CASES))
def test_every_solve_stops_within_two_seconds_of_its_limit(hard, case):
    CASES["summed 3-D"](*hard)  # imports and compiled kernels out of the timing
    t0 = time.perf_counter()
    result = CASES[case](*hard)
    elapsed = time.perf_counter() - t0
    assert elapsed <= LIMIT + SLACK, f"{case}: {elapsed:.2f} s for a limit of {LIMIT} s (load {os.getloadavg()})"
    assert result.status in ("optimal", "time_limit", "local search")
    gap = getattr(result, "gap", getattr(result, "worst_gap", np.nan))
    if result.status == "time_limit":
        assert np.isnan(gap) or gap >= 0  # the best found, with its gap


def _camplace(args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    return subprocess.Popen(
        [sys.executable, "-m", "camplace", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, **kw
    )


_SOLVER_WORDS = ("HiGHS", "MIP has", "CVXPY", "Solving report", "Running")


def test_a_quiet_solve_prints_only_camplaces_lines(tmp_path):
    args = ["-q", "solve", "-k", "6", "--objective", "coverage", "--robust", "--frames", "0:30", "--alternatives", "0"]
    p = _camplace([*args, "--time-limit", "4", str(TRIAL), "--out", str(tmp_path / "r")])
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert out.splitlines()[0].startswith("6 cameras, coverage objective")
    for word in _SOLVER_WORDS:
        assert word not in out and word not in err, (word, out, err)


@pytest.mark.parametrize("how", [["--robust"], ["--margin", "0.25"]], ids=["robust", "margin"])
def test_sigterm_stops_a_solve_inside_the_milp_with_no_time_limit(tmp_path, how):
    # --verbose: HiGHS's log says when the MILP has started; SIGTERM then.  --time-limit 0:
    # no limit at all, so nothing but the signal can end the solve (scipy's HiGHS for the
    # robust programme, cvxpy's for the margin one)
    args = ["-q", "solve", "-k", "6", "--objective", "coverage", *how, "--verbose", "--frames", "0:30", "--alternatives", "0"]
    p = _camplace([*args, "--time-limit", "0", str(TRIAL), "--out", str(tmp_path / "r")])
    started = False
    for line in p.stdout:
        if line.startswith("MIP has"):
            started = True
            break
    assert started, "the solver printed no log with --verbose"
    time.sleep(0.3)
    t0 = time.perf_counter()
    p.send_signal(signal.SIGTERM)
    code = p.wait(timeout=30)
    elapsed = time.perf_counter() - t0
    err = p.stderr.read()
    assert code == 143, err[-500:]
    assert elapsed <= 2.5, f"{elapsed:.2f} s after SIGTERM (load {os.getloadavg()})"
    assert "camplace: interrupted" in err and "terminate called" not in err


def test_a_time_limit_of_zero_means_none():
    from camplace.commands.options import SolveOptions

    assert SolveOptions(cameras=3, time_limit=0).time_limit is None
    assert SolveOptions(cameras=3, time_limit=0.0).time_limit is None
    assert SolveOptions(cameras=3, time_limit=5).time_limit == 5.0
    with pytest.raises(ConfigError, match="expected a time >= 0"):
        SolveOptions(cameras=3, time_limit=-1)
