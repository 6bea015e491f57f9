"""A lab engineer's week with camplace, on the bundled files: runs the commands of
docs/lab-week.md, in order, and writes that page with the figures and numbers they give.

    python examples/lab_week.py                     # week/, docs/lab-week.md, docs/images/week/
    python examples/lab_week.py --out /tmp/week --docs /tmp/week/docs --quick

The lab is ``examples/calibration/lab.yaml`` (the room of the bundled walks and stair
climb), its ten cameras are ``examples/calibration/gait-lab.xcp`` (a Vicon calibration
written by ``make_calibration.py``), and the trials are ``examples/trials``: the walk
``walk01`` and the stair climb ``stairs01`` to solve on, the walk ``walk02`` held out.
Every command runs in this process through ``camplace.cli.main``, exactly as the page
shows it (paths under ``week/`` point at ``--out``); ``--quick`` (the test suite's run)
adds ``--frames ::10`` to the commands that read trials and a 60 s budget to the solve,
so the numbers differ from the page's while the page's shape, commands and figures do not.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shutil
import sys
from pathlib import Path

from camplace.cli import main as camplace

ROOT = Path(__file__).resolve().parents[1]
LAB = "examples/calibration/lab.yaml"
XCP = "examples/calibration/gait-lab.xcp"
SOLVE_ON = ("examples/trials/walk01.c3d", "examples/trials/stairs01.c3d")
HELD_OUT = ("examples/trials/walk02.c3d",)
ALL = (*SOLVE_ON, *HELD_OUT)

#: (name, command words): the week's commands, as the page shows them.
STEPS = (
    ("init", ("lab", "init", *ALL, "-o", "week/lab-start.yaml")),
    ("preview", ("preview", "--lab", LAB, *ALL, "-o", "week/preview.png")),
    ("current", ("evaluate", XCP, "--lab", LAB, *SOLVE_ON, "--out", "week/current")),
    (
        "solve",
        ("solve", "--cameras", "10", "--objective", "coverage", "--margin", "0.25", "--lab", LAB, *SOLVE_ON, "--out", "week/recommended"),
    ),
    ("compare", ("compare", XCP, "week/recommended/layout.yaml", "--lab", LAB, *ALL, "--out", "week/compare")),
    ("install", ("layout", "install", "week/recommended/layout.yaml", "--lab", LAB, "-o", "week/install.md")),
)

#: Shown on the page, not run (it serves a page until Ctrl-C).
VIEW = ("view", "week/recommended/layout.yaml", "--lab", LAB, *ALL)

#: (figure on the page, the file a step wrote under week/).
FIGURES = (
    ("preview.png", "preview.png"),
    ("current-map.png", "current/map.png"),
    ("recommended-plan.png", "recommended/plan.png"),
    ("compare-plan.png", "compare/plan.png"),
    ("compare-bars.png", "compare/bars.png"),
)

QUICK_FRAMES = ("--frames", "::10")

#: The file that marks a folder as this script's (so a rerun may clear it).
MARK = ".lab-week"
QUICK_SOLVE = ("--time-limit", "60")


def shown(words) -> str:
    return "camplace " + " ".join(words)


def argv_for(words, out: Path, quick: bool) -> list[str]:
    """The command's words with ``week/`` under ``out``, and the quick run's extras."""
    argv = [os.fspath(out / w[len("week/") :]) if w.startswith("week/") else w for w in words]
    if quick and any(w.endswith(".c3d") for w in words):
        argv += QUICK_FRAMES
    if quick and words[0] == "solve":
        argv += QUICK_SOLVE
    return argv


def run_steps(out: Path, quick: bool = False) -> dict[str, str]:
    """Run every step from the repository's root (the page's paths are relative to it);
    returns each step's standard output.  A step that fails stops the week."""
    texts = {}
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        for name, words in STEPS:
            stdout, stderr = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
                code = camplace(argv_for(words, out, quick))
            if code != 0:
                raise SystemExit(f"lab_week: {shown(words)} exited {code}:\n{stderr.getvalue()}")
            texts[name] = stdout.getvalue()
    finally:
        os.chdir(cwd)
    return texts


def _by_trial(summary: dict) -> list[str]:
    names = {row["trial"] for row in summary["by_trial"]}
    order = [Path(t).stem for t in ALL if Path(t).stem in names]
    rows = ["| layout | trial | role | marker-frames | below 2 cameras | below 3 cameras | transitions |", "|---|---|---|---|---|---|---|"]
    for layout in summary["layouts"]:
        for trial in order:
            r = next(x for x in summary["by_trial"] if x["layout"] == layout["name"] and x["trial"] == trial)
            rows.append(
                f"| {layout['name']} | {trial} | {r['role']} | {r['marker_frames']:,} | {r['below_2']:,} | {r['below_3']:,} | {r['transitions']:,} |"
            )
    return rows


def _first(text: str, start: str) -> str:
    return next((line.strip() for line in text.splitlines() if line.strip().startswith(start)), "")


def page(out: Path, texts: dict[str, str]) -> str:
    """The page docs/lab-week.md, from the steps' outputs."""
    cmds = {name: shown(words) for name, words in STEPS}
    summary = json.loads((out / "compare" / "comparison.json").read_text(encoding="utf-8"))
    table = {row["layout"]: row for row in summary["table"]}
    cur, rec = table["gait-lab"], table["recommended"]
    init = texts["init"].strip().splitlines()
    preview = [line.strip() for line in texts["preview"].splitlines() if line.strip().startswith(("walk", "stairs"))]
    current = texts["current"].splitlines()
    solve = texts["solve"].splitlines()
    install = (out / "install.md").read_text(encoding="utf-8").rstrip()

    def block(lines) -> str:
        return "```text\n" + "\n".join(lines) + "\n```"

    lines = [
        '# A lab\'s week with camplace: from "describe my room" to "install these cameras"',
        "",
        "<!-- Written by examples/lab_week.py: edit the script, not this page. -->",
        "",
        "A clinical gait lab with ten Vicon cameras wants to know whether its cameras are where they",
        "should be, and where they should go if not. Everything below runs on the files in this",
        "repository, in this order, from its root: the lab's room `examples/calibration/lab.yaml`, its",
        "ten cameras `examples/calibration/gait-lab.xcp` (a Vicon calibration; camplace reads Qualisys",
        "and OptiTrack files the same way), and three recordings in `examples/trials`: the walk `walk01`",
        "and the stair climb `stairs01` to solve on, and the walk `walk02` held back to check the",
        "answer on. Every figure and number on this page is what `python examples/lab_week.py` wrote;",
        "the test suite runs the same script (on every tenth frame) and checks that the page, its",
        "commands and its figures are what it makes. Words in *italics* are in the",
        "[glossary](../README.md#words).",
        "",
        "## Monday: describe the room",
        "",
        "`lab init` writes a starter lab file from the recordings alone: a room around the movement,",
        "the vertical axis the markers show, a mounting band, and comments on what to measure.",
        "",
        "```bash",
        cmds["init"],
        "```",
        "",
        block(init[:3]),
        "",
        "The lab measured its room with a tape and wrote `examples/calibration/lab.yaml` from that",
        "start: walls, the capture volume, the band where brackets can go (2.0 to 3.0 m) and the",
        "rule that adjacent cameras are at least 30° apart round the walkway. `preview` draws it",
        "with the recordings inside it, and says how much of each is outside the room:",
        "",
        "```bash",
        cmds["preview"],
        "```",
        "",
        block(preview),
        "",
        "![The lab's surfaces with the movement of the three trials](images/week/preview.png)",
        "",
        "## Tuesday: score the cameras you have",
        "",
        "`evaluate` reads the calibration file as it is (each camera's position, rotation and lens)",
        "and scores it on the trials: the *occlusion score* of each camera, and how many *marker-frames*",
        "would be seen by fewer than two cameras, so not reconstructed at all.",
        "",
        "```bash",
        cmds["current"],
        "```",
        "",
        block([current[0], _first(texts["current"], "smallest separation"), _first(texts["current"], "one camera failing")]),
        "",
        "![The occlusion map with the lab's ten cameras](images/week/current-map.png)",
        "",
        "## Wednesday: ask where ten cameras should go",
        "",
        "The *coverage* objective with a margin (`--objective coverage --margin 0.25`) is the one the",
        "measurements in [compare.md](compare.md#held-out-trials-solved-on-and-checked-on) support: it",
        "minimises the marker-frames seen by fewer than two cameras, plus a quarter of those seen by",
        "exactly two, so that one lost camera does not break the reconstruction. It is solved on",
        "`walk01` and `stairs01` only.",
        "",
        "```bash",
        cmds["solve"],
        "```",
        "",
        block(solve[:2]),
        "",
        "![Plan view of the recommended cameras](images/week/recommended-plan.png)",
        "",
        "## Thursday: check on a trial it was not solved on, and compare",
        "",
        "`compare` predicts the drop-out of both layouts, frame by frame, on all three trials. The",
        "recommended layout's file records the trials it was solved on, so `compare` labels `walk02`",
        "*checked on* (held out) for it; the lab's own cameras were solved on nothing, so every trial",
        "is a check for them.",
        "",
        "```bash",
        cmds["compare"],
        "```",
        "",
        *_by_trial(summary),
        "",
        f"Over the three trials the lab's cameras leave {cur['marker_frames_below_2']:,} marker-frames below two cameras and "
        f"{cur['marker_frames_below_3']:,} below three; the recommended ones {rec['marker_frames_below_2']:,} and "
        f"{rec['marker_frames_below_3']:,}. The figures are predictions of camplace's model (merges, the body, the skin,",
        "the lens), which explains most but not all of what real cameras lose (see",
        "[validation.md](validation.md)); a layout that holds up on the held-out walk is the one to",
        "trust.",
        "",
        "![Both layouts from above](images/week/compare-plan.png)",
        "",
        f"The marker both layouts lose most is {summary['marker']}; how many cameras see it, frame by frame:",
        "",
        "![Cameras seeing the marker lost most, frame by frame, both layouts](images/week/compare-bars.png)",
        "",
        "## Friday: move a camera by hand, then hand the installer the list",
        "",
        "Before anyone climbs a ladder, `view` opens the lab in 3-D in the browser: drag a camera",
        "along its wall (a door in the way, a cable run) and the figures above change at once",
        '([view.md](view.md); `pip install ".[view]"`).',
        "",
        "```bash",
        shown(VIEW),
        "```",
        "",
        "The installer's sheet says where each camera goes and how to aim it, in tape-measure terms",
        "(`-o install.csv` for a spreadsheet):",
        "",
        "```bash",
        cmds["install"],
        "```",
        "",
        install,
        "",
        "Each results folder (`week/current`, `week/recommended`, `week/compare`) holds a",
        "`manifest.json`: the command, its arguments, the camplace version and every input with its",
        "SHA-256, so the layout on the wall can be traced to the run that made it.",
        "",
    ]
    return "\n".join(lines)


def write_week(out: Path, docs: Path, quick: bool = False) -> Path:
    """Run the week into ``out``; write the page and its figures under ``docs``."""
    texts = run_steps(out, quick)
    images = docs / "images" / "week"
    images.mkdir(parents=True, exist_ok=True)
    for name, made in FIGURES:
        shutil.copyfile(out / made, images / name)
    path = docs / "lab-week.md"
    path.write_text(page(out, texts), encoding="utf-8")
    return path


def cli(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="week", help="where the commands write (default: week/)")
    p.add_argument("--docs", default=os.fspath(ROOT / "docs"), help="where the page and its figures go (default: docs/)")
    p.add_argument("--quick", action="store_true", help="every tenth frame and a 60 s solve (the test suite's run)")
    args = p.parse_args(argv)
    out = Path(args.out).resolve()
    mark = out / MARK
    if out.exists() and not mark.exists() and any(out.iterdir()):
        p.error(f"--out: {out} is not empty and not a folder this script made; expected a new folder")
    if mark.exists():
        shutil.rmtree(out)  # the week's own folder from an earlier run: each run starts clean
    out.mkdir(parents=True, exist_ok=True)
    mark.write_text("made by examples/lab_week.py\n")
    path = write_week(out, Path(args.docs).resolve(), args.quick)
    print(f"wrote {path} and its figures; the commands' outputs are in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(cli())
