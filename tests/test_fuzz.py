"""Hostile input through the command line: the promise of the README, checked from outside.

Bad input gives one line ``camplace: error: <message>`` naming the file, the key or the
value, and a non-zero exit; never a traceback, a crash, a hang or unbounded memory; nothing
the user had is overwritten or lost.

- The default run takes a small seeded set of mutations of the repository's generated files
  (examples/trials, configs), every layout, special-file and bad-flag case, all through
  one driver process (see ``benchmarks/fuzzing.py``); ``-m slow`` adds many more seeds, mutated
  copies of the real recordings in ../shared/data/c3d when they are there, and the rest
  of the interrupted runs.
- The harness is itself tested on a stand-in ``main`` that segfaults, aborts, hangs, runs
  out of memory or raises, so a crash is known to be caught and named.
- Interrupted runs: ``camplace solve`` into a folder holding a previous complete set and a
  user's own file, stopped with SIGINT, SIGTERM and SIGKILL early, while it writes and late.

Every failure message shows the case (mutator, seed, source, command), its outcome and the
last lines of its standard error; ``python benchmarks/fuzz_campaign.py --case MUTATOR
SEED SOURCE`` rebuilds and reruns one case.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import fuzzing
import numpy as np
import pytest
import yaml
from support.realdata import REAL_DATA, real_c3d_files

REPO = Path(__file__).resolve().parents[1]
TRIALS = sorted((REPO / "examples" / "trials").glob("*.c3d"))


def test_the_example_inputs_are_there():
    # the fuzz cases are built from these: a missing file must fail, not skip
    assert [p.name for p in TRIALS] == ["stairs01.c3d", "walk01.c3d", "walk02.c3d"], TRIALS
    assert fuzzing.read_inputs().keys() >= {"walk01.c3d", "minimal.yaml", "gait-lab.yaml", "sports-lab.yaml"}


# ============================================================================ the harness itself


def _misbehaving(tmp_path, whats, timeout=3.0):
    cases = [fuzzing.Case("self-test", 0, [w, "x.c3d"], files={"x.c3d": b"data"}, names=("x.c3d",), timeout=timeout) for w in whats]
    return fuzzing.run_cases(cases, tmp_path / "work", driver_main="fuzzing:misbehave")


def test_harness_survives_and_names_crashes(tmp_path):
    whats = ["ok", "segv", "clean", "abort", "hang", "alloc", "raise", "two-errors", "unnamed", "write-input", "clean"]
    t0 = time.monotonic()
    results = _misbehaving(tmp_path, whats)
    got = [(r.case.argv[0], r.outcome) for r in results]
    assert got == [
        ("ok", "ok"),
        ("segv", "signal"),
        ("clean", "error"),
        ("abort", "signal"),
        ("hang", "timeout"),
        ("alloc", "memory"),
        ("raise", "traceback"),
        ("two-errors", "messy-error"),
        ("unnamed", "unnamed-error"),
        ("write-input", "input-changed"),
        ("clean", "error"),
    ]
    assert "SIGSEGV" in results[1].detail and "SIGABRT" in results[3].detail
    assert "RuntimeError: boom" in results[6].stderr
    # the hang costs its timeout, not the rest of the batch
    assert time.monotonic() - t0 < 40


def test_harness_gives_no_stdin(tmp_path):
    # a case reading standard input must see end-of-file at once, never wait for a terminal
    [r] = _misbehaving(tmp_path, ["stdin"], timeout=5.0)
    assert r.outcome == "error" and "stdin gave 0 bytes" in r.stderr, r.report()


@pytest.mark.parametrize(
    "stderr, rc, must_fail, outcome",
    [
        ("camplace: error: x.c3d: truncated\n", 1, False, "error"),
        ("camplace: warning: gaps\ncamplace: error: x.c3d: truncated\n", 1, False, "error"),
        ("camplace: error: truncated\n", 1, False, "unnamed-error"),
        ("usage: camplace info [-h]\ncamplace info: error: argument --frames: expected one argument\n", 2, False, "usage-error"),
        ("Traceback (most recent call last):\n  File x\nValueError: x.c3d\n", 1, False, "traceback"),
        ("x.c3d: bad\n", 1, False, "messy-error"),
        ("camplace: error: x.c3d: MemoryError\n", 1, False, "memory"),
        ("", 0, False, "ok"),
        ("", 0, True, "accepted-bad-input"),
        ("camplace: warning: RuntimeWarning: overflow encountered in multiply\n", 0, False, "messy-error"),
    ],
)
def test_classify(stderr, rc, must_fail, outcome):
    case = fuzzing.Case("t", 0, ["info", "x.c3d"], names=("x.c3d",), must_fail=must_fail)
    assert fuzzing.classify(case, rc, stderr)[0] == outcome


# ============================================================================ the mutators


def test_parameter_walk_finds_the_example_parameters():
    data = (REPO / "examples" / "trials" / "walk01.c3d").read_bytes()
    params = {(p.group, p.name): p for p in fuzzing.walk_parameters(data)}
    assert {("POINT", "LABELS"), ("POINT", "RATE"), ("POINT", "USED"), ("POINT", "UNITS")} <= params.keys()
    labels = params[("POINT", "LABELS")]
    assert data[labels.type_at] == 0xFF  # char (-1)
    assert labels.ndims == 2 and data[labels.dims_at + 1] == 40  # 39 markers and LKneeAngles


@pytest.mark.parametrize("name", list(fuzzing.C3D_MUTATORS))
def test_c3d_mutators_are_seeded_pure_and_change_the_file(name):
    data = (REPO / "examples" / "trials" / "walk02.c3d").read_bytes()
    before = bytes(data)
    mutate = fuzzing.C3D_MUTATORS[name]
    outs = [mutate(np.random.default_rng(seed), data) for seed in range(8)]
    assert data == before  # the input is left alone
    assert outs == [mutate(np.random.default_rng(seed), data) for seed in range(8)]  # same seed, same bytes
    assert sum(o != data for o in outs) >= 6, f"{name} left the file as it was for most seeds"


def test_c3d_targeted_mutators_hit_their_bytes():
    data = (REPO / "examples" / "trials" / "walk01.c3d").read_bytes()
    start, end = fuzzing.param_section(data)
    ff = fuzzing.c3d_params_ff(np.random.default_rng(0), data)
    assert ff[start + 4 : end] == b"\xff" * (end - start - 4) and ff[: start + 4] == data[: start + 4] and ff[end:] == data[end:]
    labels = {(p.group, p.name): p for p in fuzzing.walk_parameters(data)}[("POINT", "LABELS")]
    hits = 0
    for seed in range(20):
        out = fuzzing.c3d_labels_dims_255(np.random.default_rng(seed), data)
        hits += out[labels.dims_at : labels.dims_at + 2] == b"\xff\xff"
        out = fuzzing.c3d_labels_ndims_7(np.random.default_rng(seed), data)
        hits += out[labels.ndims_at] == 7
    assert hits >= 10  # POINT:LABELS is picked about half of the time
    flips = fuzzing.c3d_param_bitflips(np.random.default_rng(3), data)
    diff = [i for i in range(len(data)) if flips[i] != data[i]]
    assert diff and all(start <= i < start + 512 for i in diff)


@pytest.mark.parametrize("name", list(fuzzing.YAML_MUTATORS))
def test_yaml_mutators_are_seeded_and_pure(name):
    data = (REPO / "configs" / "gait-lab.yaml").read_bytes()
    outs = [fuzzing.yaml_mutate(name, np.random.default_rng(s), data) for s in range(6)]
    assert outs == [fuzzing.yaml_mutate(name, np.random.default_rng(s), data) for s in range(6)]
    assert any(o[0] != data for o in outs)


def test_yaml_mutators_reach_the_promised_values():
    data = (REPO / "configs" / "minimal.yaml").read_bytes()
    cells = {yaml.safe_load(fuzzing.yaml_grid_cell(np.random.default_rng(s), data)[0])["grid"]["cell"] for s in range(40)}
    assert {1e-300, 1e-6, 1e300} <= cells
    deep, _ = fuzzing.yaml_deep_nesting(np.random.default_rng(1), data)
    assert max(deep.count(b"["), deep.count(b"{")) >= 100
    starts = {fuzzing.yaml_utf16(np.random.default_rng(s), data)[0][:2] for s in range(20)}
    assert b"\xfe\xff" in starts and (b"\xff\xfe" in starts or b"\xfe\xff" in starts)


# ============================================================================ the default fuzz set

DEFAULT_CASES = fuzzing.default_cases(per_mutator=2)


@pytest.fixture(scope="module")
def default_results(request, tmp_path_factory):
    # one batch through one driver: a crash costs a driver restart, not a pytest worker;
    # only the cases selected (-k) are run
    wanted = sorted(
        {
            item.callspec.params["index"]
            for item in request.session.items
            if getattr(item, "originalname", None) == "test_hostile_input_keeps_the_promise"
        }
    )
    results = fuzzing.run_cases([DEFAULT_CASES[i] for i in wanted], tmp_path_factory.mktemp("fuzz"))
    assert len(results) == len(wanted)
    return dict(zip(wanted, results))


def _case_id(c: fuzzing.Case) -> str:
    return f"{c.mutator}-{c.seed}-" + re.sub(r"[^A-Za-z0-9]+", "_", Path(c.source.split(" as ")[0]).stem + c.source.partition(" as ")[2])


@pytest.mark.parametrize("index", range(len(DEFAULT_CASES)), ids=[_case_id(c) for c in DEFAULT_CASES])
def test_hostile_input_keeps_the_promise(default_results, index):
    r = default_results[index]
    if not r.accepted:
        pytest.fail(r.report(), pytrace=False)


def test_default_set_covers_every_mutator():
    mutators = {c.mutator for c in DEFAULT_CASES}
    assert set(fuzzing.C3D_MUTATORS) | set(fuzzing.YAML_MUTATORS) <= mutators
    assert {
        "layout-surface-z_max",
        "layout-target-centre",
        "layout-readme-form",
        "special-fifo-c3d",
        "special-zero-link-lab-yaml",
        "special-dir-c3d",
        "flag-alternatives-huge",
        "flag-spacing-tiny",
        "flag-frames-step0",
        "flag-cameras-negative",
        "flag-out-preview-unsupported",
        "flag-out-masks-unsupported",
        "layout-aliases-5000",
        "layout-cameras-300",
        "out-fifo-convert",
        "out-proc-solve",
        "sched-closed",
        "sched-silent",
        "sched-garbage-0",
        "sched-lab-key",
    } <= mutators
    assert set(fuzzing.CAL_MUTATORS) <= mutators
    assert {c.source for c in DEFAULT_CASES if c.mutator in fuzzing.CAL_MUTATORS} == set(fuzzing.CALIBRATION_FILES)


@pytest.mark.parametrize("name", list(fuzzing.CAL_MUTATORS))
def test_calibration_mutators_are_seeded_pure_and_change_every_vendors_file(name):
    files = fuzzing.read_calibrations()
    mutate = fuzzing.CAL_MUTATORS[name]
    for src in fuzzing.CALIBRATION_FILES:
        data = files[src]
        outs = [mutate(np.random.default_rng(seed), data) for seed in range(6)]
        assert outs == [mutate(np.random.default_rng(seed), data) for seed in range(6)], src
        assert sum(o != data for o in outs) >= 5, f"{name} left {src} as it was for most seeds"


# ============================================================================ the slow, larger set


def _slow_cases(n_seeds: int, real: dict[str, bytes]) -> list[fuzzing.Case]:
    inputs = fuzzing.read_inputs()
    trials = {k: v for k, v in inputs.items() if k.endswith(".c3d")} | real
    cases = []
    for mutator in fuzzing.C3D_MUTATORS:
        for name, data in trials.items():
            for seed in range(100, 100 + n_seeds):
                cases.append(fuzzing.c3d_case(mutator, seed, name, data))
    if not real:
        for mutator in fuzzing.YAML_MUTATORS:
            for name in ("minimal.yaml", "gait-lab.yaml", "sports-lab.yaml"):
                for seed in range(100, 100 + 2 * n_seeds):
                    cases.append(fuzzing.yaml_case(mutator, seed, name, inputs[name]))
            for seed in range(100, 100 + n_seeds):
                cases.append(fuzzing.yaml_case(mutator, seed, "layout", fuzzing.FAST_LAYOUT, role="layout"))
        cases += fuzzing.cal_default_cases(2 * n_seeds, 100)
        cases += [c for c in fuzzing.scheduler_cases(seeds=range(100, 100 + 4 * n_seeds)) if c.mutator.startswith("sched-garbage")]
    return cases


def _assert_all_kept(results):
    bad = [r for r in results if not r.accepted]
    if bad:
        pytest.fail(f"{len(bad)} of {len(results)} cases break the promise:\n\n" + "\n\n".join(r.report() for r in bad[:25]), pytrace=False)


@pytest.mark.slow
def test_many_seeds_keep_the_promise(tmp_path):
    _assert_all_kept(fuzzing.run_cases(_slow_cases(4, {}), tmp_path))


@pytest.mark.slow
@pytest.mark.realdata
def test_mutated_real_recordings_keep_the_promise(tmp_path):
    files = real_c3d_files()
    if not files:
        pytest.skip(f"real recordings not found at {REAL_DATA}")
    # the mutated copies live in tmp_path only: never in the repository
    real = {str(p.relative_to(REAL_DATA)): p.read_bytes() for p in files}
    _assert_all_kept(fuzzing.run_cases(_slow_cases(1, real), tmp_path))


# ============================================================================ interrupted runs

SOLVE = ["solve", *map(str, TRIALS), "--frames", "::4", "-q"]
USER_FILE = "my-notes.txt"
USER_TEXT = b"the lab's own notes: not camplace's, must survive every run\n"
_TIME = re.compile(rb"\d+\.\d+|\d{4}-\d\d-\d\d \d\d:\d\d")


def _camplace(args, cwd, **kw):
    env = dict(os.environ, NUMBA_NUM_THREADS="1", MPLBACKEND="Agg")
    return subprocess.Popen(
        [sys.executable, "-m", "camplace", *args],
        cwd=cwd,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        **kw,
    )


def _run(args, cwd) -> float:
    t0 = time.monotonic()
    p = _camplace(args, cwd)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err.decode(errors="replace")
    return time.monotonic() - t0


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _same_run(name: str, got: bytes, ref: bytes) -> bool:
    """``got`` is the file ``ref`` of an uninterrupted run with the same arguments: equal,
    but for solver times and the date written into the report and layout."""
    if name.endswith(".npz"):
        import io

        a, b = np.load(io.BytesIO(got), allow_pickle=False), np.load(io.BytesIO(ref), allow_pickle=False)
        return sorted(a.files) == sorted(b.files) and all(np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f") for k in a.files)
    return got == ref or _TIME.sub(b"T", got) == _TIME.sub(b"T", ref)


@pytest.fixture(scope="module")
def solve_sets(tmp_path_factory):
    """The old set (``--cameras 3``) and the new one (``--cameras 4``), each made by an
    uninterrupted run, and how long the new run takes [s]."""
    base = tmp_path_factory.mktemp("solve-sets")
    _run(SOLVE + ["--cameras", "3", "--out", "old"], base)
    seconds = _run(SOLVE + ["--cameras", "4", "--out", "new"], base)
    old, new = _files(base / "old"), _files(base / "new")
    assert old.keys() == new.keys() and old["layout.yaml"] != new["layout.yaml"]
    return old, new, seconds


def _state(folder: Path, old: dict, new: dict) -> str:
    """``old``, ``new`` or a description of the mix of camplace's files the folder holds
    (the user's file and leftovers apart)."""
    # names of neither set are leftovers, judged by _leftovers
    files = {k: v for k, v in _files(folder).items() if k in old or k in new}
    if files == old:
        return "old"
    if files.keys() != new.keys():
        return f"files {sorted(files)}; expected {sorted(new)}"
    mixed = [n for n in new if not _same_run(n, files[n], new[n])]
    if mixed:
        return f"a mix: {mixed} not from the new run, the rest from it"
    # and from ONE new run: the solve time in layout.yaml is the one in report.html
    doc = yaml.safe_load(files["layout.yaml"])
    t = (doc.get("solver") or {}).get("time_s")
    if t is not None and f"{t:.2f}".encode() not in files["report.html"]:
        return f"layout.yaml (solve time {t:.2f} s) and report.html are from different runs"
    return "new"


def _prepare(tmp_path: Path, old: dict) -> Path:
    work = tmp_path / "work"
    out = work / "results"
    out.mkdir(parents=True)
    for name, data in old.items():
        (out / name).write_bytes(data)
    (out / USER_FILE).write_bytes(USER_TEXT)
    return work


def _leftovers(work: Path, old: dict) -> list[str]:
    """Names in the results folder or beside it that belong to neither set nor the user."""
    out = work / "results"
    extra = [p.name for p in out.iterdir() if p.name not in old and p.name != USER_FILE] if out.is_dir() else []
    beside = [p.name for p in work.iterdir() if p.name != "results"]
    return sorted(extra) + [f"../{n}" for n in sorted(beside)]


def _watch_until_written(work: Path, proc, limit: float) -> None:
    """Return as soon as anything in or beside the results folder changes (the run has
    started writing), or the process ends, or ``limit`` seconds pass."""

    def snapshot():
        items = {}
        for folder in (work, work / "results"):
            with os.scandir(folder) as it:
                for e in it:
                    try:
                        items[(folder.name, e.name)] = e.stat(follow_symlinks=False).st_mtime_ns
                    except FileNotFoundError:
                        pass
        return items

    first = snapshot()
    t_end = time.monotonic() + limit
    while time.monotonic() < t_end and proc.poll() is None:
        try:
            if snapshot() != first:
                return
        except FileNotFoundError:  # the folder itself being swapped
            return
        time.sleep(0.001)


def _interrupt(tmp_path, solve_sets, sig: signal.Signals, when: str):
    old, new, seconds = solve_sets
    work = _prepare(tmp_path, old)
    proc = _camplace(SOLVE + ["--cameras", "4", "--out", "results"], work)
    if when == "early":
        time.sleep(0.5)
    elif when == "late":
        time.sleep(0.9 * seconds)
    else:  # "writing": the moment the first output appears
        _watch_until_written(work, proc, 3 * seconds + 30)
    finished_first = proc.poll() is not None
    if not finished_first:
        proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    stderr = err.decode(errors="replace")
    where = f"{sig.name} {when} (after {seconds:.1f} s runs); exit {proc.returncode}; stderr: {stderr.strip()[-600:]}"
    if sig != signal.SIGKILL and not finished_first:
        assert proc.returncode != 0, where
        assert "Traceback" not in stderr, where
    return work, old, new, where


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("when", ["writing", pytest.param("early", marks=pytest.mark.slow), pytest.param("late", marks=pytest.mark.slow)])
def test_interrupted_solve_leaves_one_complete_set(tmp_path, solve_sets, sig, when):
    work, old, new, where = _interrupt(tmp_path, solve_sets, sig, when)
    state = _state(work / "results", old, new)
    assert state in ("old", "new"), f"{state}; {where}"
    assert (work / "results" / USER_FILE).read_bytes() == USER_TEXT, where
    assert _leftovers(work, old) == [], where


@pytest.mark.slow
@pytest.mark.parametrize("when", ["early", "writing", "late"])
def test_killed_solve_leaves_one_complete_set_and_the_next_run_cleans_up(tmp_path, solve_sets, when):
    work, old, new, where = _interrupt(tmp_path, solve_sets, signal.SIGKILL, when)
    # SIGKILL cannot be caught: temporary files may stay until the next run, never a mix
    state = _state(work / "results", old, new)
    assert state in ("old", "new"), f"{state}; {where}"
    assert (work / "results" / USER_FILE).read_bytes() == USER_TEXT, where
    _run(SOLVE + ["--cameras", "4", "--out", "results"], work)
    assert _state(work / "results", old, new) == "new", where
    assert (work / "results" / USER_FILE).read_bytes() == USER_TEXT, where
    assert _leftovers(work, old) == [], f"the next run left them: {where}"


@pytest.mark.slow
def test_uninterrupted_solve_keeps_the_users_file(tmp_path, solve_sets):
    # the reference for the interrupted runs: a complete run replaces camplace's set only
    old, new, _ = solve_sets
    work = _prepare(tmp_path, old)
    _run(SOLVE + ["--cameras", "4", "--out", "results"], work)
    assert _state(work / "results", old, new) == "new"
    assert (work / "results" / USER_FILE).read_bytes() == USER_TEXT
    assert _leftovers(work, old) == []
