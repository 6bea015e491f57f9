"""Benchmark ``camplace view``'s update after a camera move.

    python benchmarks/bench_view.py [--runs 9] [--lab configs/gait-lab.yaml] [--browser] [TRIAL.c3d ...]

Default: the real Vicon Plug-in Gait walk ``gait-pig.c3d`` in the clinical gait lab of
``configs/`` (eight cameras, body template, obstacles) when ``../shared/data/c3d`` is
there, else the bundled example trials in a default lab.

Times, over ``--runs`` moves of one camera to random candidate positions (median, min):

- ``update``: what the app computes after a move: the session's move, the panel's
  figures (:meth:`ViewSession.comparison` and :func:`panel_figures`: one camera's
  visibility test, the scores, ``Comparison.summary()``);
- ``baseline``: the same figures from scratch, :func:`camplace.assess.compare.compare` on
  the whole edited layout (what ``camplace compare`` runs, the map given), and the
  ratio of the two;
- with ``--browser``: the round trip in headless Chromium (Debian's, via Playwright):
  a press of the nudge button until the panel shows the moved camera's figures (server,
  JSON, the browser's redraw of the scene with software WebGL and of the panel).

The load average is printed at the start and the end: on a shared machine wall times
depend on the other processes.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import harness
import numpy as np
from harness import median

GAIT = harness.REAL / harness.GAIT_PIG


def _stats(xs) -> str:
    ms = [1000 * x for x in xs]
    return f"median {median(ms):7.1f} ms  min {min(ms):7.1f} ms  (n={len(ms)})"


def main(argv=None) -> int:
    ap = harness.parser(__doc__.split("\n\n")[0], runs=9, runs_help="camera moves (and browser round trips) to time")
    ap.add_argument("trials", nargs="*")
    ap.add_argument("--lab")
    ap.add_argument("--browser", action="store_true")
    ap.add_argument("--seed", type=int, default=1)
    a = harness.parse(ap, argv)
    trials, lab = a.trials, a.lab
    if not trials:
        if GAIT.is_file():
            trials, lab = [str(GAIT)], lab or str(harness.CONFIGS / "gait-lab.yaml")
        else:
            trials = [str(p) for p in harness.EXAMPLE_TRIALS]
    print(
        f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; trials {', '.join(Path(t).name for t in trials)}; "
        f"lab {lab or 'default'}"
    )

    from camplace.app.session import open_session, panel_figures
    from camplace.assess.compare import compare
    from camplace.commands.view import run_view

    t0 = time.perf_counter()
    s = open_session(run_view((), trials, lab=lab))
    print(
        f"loaded and mapped in {time.perf_counter() - t0:.1f} s: {len(s.current.cameras)} cameras, "
        f"{sum(t.n_frames for t in s.figures.trials)} frames, {s.figures.candidates.n} candidates"
    )
    panel_figures(s.comparison())  # compile and cache the starting layout
    rng = np.random.default_rng(a.seed)
    cands = s.figures.candidates
    movable = [c.name for c in s.current.cameras if not c.kept] or [s.current.cameras[0].name]
    update, baseline = [], []
    for _ in range(a.runs):
        s.select(movable[int(rng.integers(len(movable)))])
        t = time.perf_counter()
        s.move_to(cands.position[int(rng.integers(cands.n))])
        figs = panel_figures(s.comparison())
        update.append(time.perf_counter() - t)
        t = time.perf_counter()
        ref = compare([s.current], list(s.figures.trials), s.lab, omap=s.figures.omap, segments=list(s.figures.segments))
        ref_figs = ref.summary()
        baseline.append(time.perf_counter() - t)
        assert figs["table"] == ref_figs["table"][0], "the update's figures differ from compare()'s"
    print(f"update   {_stats(update)}")
    print(f"baseline {_stats(baseline)}  (compare() on the whole layout)")
    print(f"ratio    {median(baseline) / median(update):.1f} x faster than the baseline")
    harness.emit("update", median_s=median(update), min_s=min(update), times_s=update)
    harness.emit("baseline", median_s=median(baseline), min_s=min(baseline), times_s=baseline)
    harness.emit("ratio baseline / update", ratio=harness.ratio(median(baseline), median(update)))
    if a.browser:
        from view_browser import browser_page, chromium_path, load, served

        s.reset()  # the cameras where they started, the first movable one selected before the page is made
        s.select(movable[0])
        with served(s) as url, browser_page(chromium_path()) as page:
            load(page, url)
            trips, reached = [], []
            for k in range(a.runs):
                # each move from a page at rest: the scene's redraw of the previous move (its
                # own callback, after the panel) done, so a press is not queued behind it
                time.sleep(1.0)
                page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
                direction = ("left", "right")[k % 2]
                before = s.camera().position.copy()
                t = time.perf_counter()
                page.click(f"#nudge-{direction}")
                for _ in range(20000):  # until the session moved, then until the panel shows it
                    if not np.allclose(s.camera().position, before):
                        break
                    time.sleep(0.001)
                reached.append(time.perf_counter() - t)
                x = float(s.camera().position[0])
                y = float(s.camera().position[1])
                page.wait_for_function(
                    "([n, x, y]) => JSON.parse(document.querySelector('#panel-data').textContent).layout.cameras.some("
                    "c => c.name === n && Math.abs(c.position[0] - x) < 1e-3 && Math.abs(c.position[1] - y) < 1e-3)",
                    arg=[movable[0], x, y],
                    timeout=180_000,
                    polling=5,
                )
                trips.append(time.perf_counter() - t)
            print(f"browser  {_stats(trips)}  (nudge press -> panel shows it, headless Chromium, software WebGL)")
            print(f"  of which press -> move on the server {_stats(reached)}")
            harness.emit(
                "browser round trip", median_s=median(trips), min_s=min(trips), times_s=trips, press_to_server_median_s=median(reached)
            )
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
