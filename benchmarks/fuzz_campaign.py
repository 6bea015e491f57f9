"""Hostile-input campaign: many seeded mutations of C3D, lab, layout and calibration files,
bad flags, special files and outputs in odd places, run through camplace's command line in separate driver processes.

    python benchmarks/fuzz_campaign.py                       # the repo's generated files only
    python benchmarks/fuzz_campaign.py --real ../shared/data/c3d -n 100
    python benchmarks/fuzz_campaign.py --case c3d-params-ff 3 walk01.c3d --workdir /tmp/case
    python benchmarks/fuzz_campaign.py -n 2 --view 2000            # and malformed view requests

Prints a table of mutator x outcome counts, the total and the wall time, then each distinct
failure once (grouped by mutator, outcome and the last line of standard error, numbers
left out) with a command that reproduces it.  The mutators, the harness and the outcome
classes are in ``benchmarks/fuzzing.py``.  Real files (``--real``) are read where they are and
their mutated copies written in a temporary folder, never in the repository.
"""

from __future__ import annotations

import json
import re
import sys
import tempfile
import time
from pathlib import Path

import fuzzing  # benchmarks/fuzzing.py: mutators and harness
import harness


def real_files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.suffix.lower() == ".c3d" and p.is_file()}


def build(n: int, seed0: int, real: dict[str, bytes], n_yaml: int) -> list[fuzzing.Case]:
    """``n`` cases per C3D mutator (sources taken in turn), ``n_yaml`` per YAML mutator and role."""
    inputs = fuzzing.read_inputs()
    trials = {k: v for k, v in inputs.items() if k.endswith(".c3d")} | real
    names = list(trials)
    cases = []
    for i, mutator in enumerate(fuzzing.C3D_MUTATORS):
        for k in range(n):
            src = names[(i + k) % len(names)]
            cases.append(fuzzing.c3d_case(mutator, seed0 + k, src, trials[src]))
    labs = [k for k in inputs if k.endswith(".yaml")]
    for i, mutator in enumerate(fuzzing.YAML_MUTATORS):
        for k in range(n_yaml):
            src = labs[(i + k) % len(labs)]
            cases.append(fuzzing.yaml_case(mutator, seed0 + k, src, inputs[src], role="lab"))
        for k in range(max(1, n_yaml // 3)):
            cases.append(fuzzing.yaml_case(mutator, seed0 + k, "layout", fuzzing.FAST_LAYOUT, role="layout"))
    calibrations = fuzzing.read_calibrations()
    for mutator in fuzzing.CAL_MUTATORS:
        for src in fuzzing.CALIBRATION_FILES:
            for k in range(n_yaml):
                cases.append(fuzzing.cal_case(mutator, seed0 + k, src, calibrations[src], calibrations["lab.yaml"]))
    extra = fuzzing.layout_cases() + fuzzing.special_file_cases() + fuzzing.flag_cases() + fuzzing.output_cases()
    return cases + extra + fuzzing.scheduler_cases(seeds=range(seed0, seed0 + max(1, n_yaml)))


def signature(r: fuzzing.Result) -> tuple[str, str, str]:
    """What makes two failures the same: mutator, outcome and the exception (for a
    traceback) or the last stderr line, with file names, paths and numbers left out."""
    lines = [ln.strip() for ln in r.stderr.strip().splitlines() if ln.strip()]
    excs = [ln for ln in lines if re.match(r"^[A-Za-z_][\w.]*(Error|Exception|Interrupt)\b", ln)]
    last = (excs[-1] if excs else lines[-1] if lines else r.detail) if r.outcome != "timeout" else r.detail
    named = set(r.case.files) | {a for a in r.case.argv if Path(a).suffix in (".c3d", ".yaml", ".png", ".npz")}
    for name in sorted(named, key=len, reverse=True):
        last = last.replace(name, "FILE")
    last = re.sub(r"/[^\s:'\"]+", "PATH", last)
    last = re.sub(r"\d+(\.\d+)?(e[-+]?\d+)?", "N", last)
    last = re.sub(r"N\.? ?[KMGTPE]iB", "N bytes", last)
    last = re.sub(r"\(supported formats: .*", "", last)
    return (r.case.mutator.split("-m-")[0], r.outcome, last[:120])


def reproducer(r: fuzzing.Result, real: str | None) -> str:
    real_opt = f" --real {real}" if real else ""
    return (
        f"python benchmarks/fuzz_campaign.py{real_opt} --case {r.case.mutator} {r.case.seed} '{r.case.source}'"
        f"   # or: cd {r.folder} && camplace {' '.join(r.case.argv)}"
    )


def one_case(mutator: str, seed: int, source: str, real: dict[str, bytes]) -> fuzzing.Case:
    inputs = fuzzing.read_inputs() | real
    if mutator in fuzzing.C3D_MUTATORS:
        return fuzzing.c3d_case(mutator, seed, source, inputs[source])
    if mutator in fuzzing.YAML_MUTATORS:
        name, _, role = source.partition(" as ")
        data = fuzzing.FAST_LAYOUT if name == "layout" else inputs[name]
        return fuzzing.yaml_case(mutator, seed, name, data, role=role or "lab")
    if mutator in fuzzing.CAL_MUTATORS:
        calibrations = fuzzing.read_calibrations()
        return fuzzing.cal_case(mutator, seed, source, calibrations[source], calibrations["lab.yaml"])
    for case in (
        fuzzing.layout_cases()
        + fuzzing.special_file_cases()
        + fuzzing.flag_cases()
        + fuzzing.output_cases()
        + fuzzing.scheduler_cases(seeds=(seed,))
    ):
        if case.mutator == mutator:
            return case
    raise SystemExit(f"unknown mutator {mutator!r}")


def report(results: list[fuzzing.Result], wall: float | None, real: str | None) -> dict:
    """Print the table and each distinct failure once; the failures grouped."""
    print(fuzzing.format_table(results, wall))
    for mutator, row in fuzzing.summarise(results).items():
        harness.emit(mutator, cases=sum(row.values()), **row)
    harness.emit("total", cases=len(results), breaking=sum(not r.accepted for r in results), wall_s=wall)
    groups: dict[tuple, list[fuzzing.Result]] = {}
    for r in results:
        if not r.accepted:
            groups.setdefault(signature(r), []).append(r)
    if groups:
        print(f"\n{len(groups)} distinct failures:")
    for (mutator, outcome, last), rs in sorted(groups.items()):
        print(f"\n- [{outcome}] {mutator} x{len(rs)}: {last}\n  {reproducer(rs[0], real)}")
    return groups


def main(argv=None) -> int:
    ap = harness.parser(__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, default=30, help="cases per C3D mutator (default 30)")
    ap.add_argument("--yaml", type=int, default=None, help="cases per YAML mutator (default: n)")
    ap.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    ap.add_argument("--real", metavar="DIR", help="also mutate copies of the real C3D files in DIR")
    ap.add_argument("--timeout", type=float, default=fuzzing.DEFAULT_TIMEOUT, help="per case [s]")
    ap.add_argument("--memory-gb", type=float, default=4.0, help="address-space limit of the driver [GB]")
    ap.add_argument("--workdir", help="keep the case folders here (default: a temporary folder)")
    ap.add_argument("--save", metavar="FILE", help="write every result to this file (JSON)")
    ap.add_argument("--from-json", metavar="FILE", help="print the table and failures of a saved run (--save) again")
    ap.add_argument("--view", type=int, default=0, metavar="N", help="also send N malformed requests to a camplace view (default 0)")
    ap.add_argument(
        "--src", metavar="SRC", help="run another checkout's camplace sources (e.g. a copy of an older src), for before/after figures"
    )
    ap.add_argument("--case", nargs=3, metavar=("MUTATOR", "SEED", "SOURCE"), help="rebuild and run one case")
    args = harness.parse(ap, argv)

    if args.from_json:
        saved = json.loads(Path(args.from_json).read_text())
        results = [
            fuzzing.Result(
                fuzzing.Case(d["mutator"], d["seed"], d["argv"], source=d["source"]),
                d["outcome"],
                d["rc"],
                d["seconds"],
                "\n".join(d["stderr_tail"]),
                d["detail"],
                d["folder"],
            )
            for d in saved
        ]
        report(results, None, args.real)
        return 0
    if args.src:
        fuzzing.SRC = Path(args.src).resolve()
    real = real_files(Path(args.real)) if args.real else {}
    if args.real and not real:
        raise SystemExit(f"{args.real}: no .c3d files there")
    if args.case:
        cases = [one_case(args.case[0], int(args.case[1]), args.case[2], real)]
    else:
        cases = build(args.n, args.seed, real, args.yaml if args.yaml is not None else args.n)
    for c in cases:
        c.timeout = min(c.timeout, args.timeout)
    workdir = Path(args.workdir or tempfile.mkdtemp(prefix="camplace-fuzz-"))
    print(f"{len(cases)} cases in {workdir}", file=sys.stderr, flush=True)

    def progress(done, total, r):
        if done % 100 == 0 or done == total:
            print(f"  {done}/{total} cases, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    results = fuzzing.run_cases(cases, workdir, memory=int(args.memory_gb * 1024**3), progress=progress)
    wall = time.perf_counter() - t0
    groups = report(results, wall, args.real)
    if len(cases) == 1:
        print("\n" + results[0].report(30))
    if args.save:
        Path(args.save).write_text(
            json.dumps(
                [
                    {
                        "mutator": r.case.mutator,
                        "seed": r.case.seed,
                        "source": r.case.source,
                        "argv": r.case.argv,
                        "outcome": r.outcome,
                        "rc": r.rc,
                        "seconds": round(r.seconds, 3),
                        "detail": r.detail,
                        "stderr_tail": r.stderr.strip().splitlines()[-5:],
                        "folder": r.folder,
                    }
                    for r in results
                ],
                indent=1,
            )
        )
    broken = view_requests(args.view, args.seed, workdir / "view") if args.view else False
    return 0 if not groups and not broken else 1


def view_requests(n: int, seed: int, folder: Path) -> bool:
    """``n`` malformed requests to a ``camplace view``; whether it broke the promise (a
    traceback in its log, or no longer serving)."""
    t0 = time.perf_counter()
    run = fuzzing.run_view_requests(n, seed, folder)
    wall = time.perf_counter() - t0
    print(
        f"\nview: {n} malformed requests, statuses {dict(sorted(run.statuses.items()))}, still serving: {run.served_after}, "
        f"exit {run.rc}, {len(run.tracebacks)} traceback line(s), {wall:.0f} s"
    )
    harness.emit("view-requests", requests=n, served_after=run.served_after, tracebacks=len(run.tracebacks), wall_s=wall)
    return bool(run.tracebacks) or not run.served_after or run.rc != 0


if __name__ == "__main__":
    sys.exit(main())
