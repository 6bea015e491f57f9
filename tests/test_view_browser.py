"""``camplace view`` in a real browser: Debian's headless Chromium driven by Playwright.

The page is loaded from a server on 127.0.0.1, a camera is moved by a click on a
mountable band of the 3-D scene, and the numbers the panel shows are held to those of
``camplace evaluate`` and ``camplace compare`` for the layout the page then saves.  A
screenshot of the scene is left in ``build/test-artefacts/``.

The tests skip (saying why) only when no browser is installed: ``.ci/run`` installs
Debian's ``chromium``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.realdata import REAL_DATA
from view_browser import browser_page, chromium_path, load, served

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples" / "trials").glob("*.c3d"))
GAIT_LAB = ROOT / "configs" / "gait-lab.yaml"
GAIT_TRIAL = REAL_DATA / "c3dio" / "tests" / "c3d_org_samples" / "sample_03" / "gait-pig.c3d"
ARTEFACTS = ROOT / "build" / "test-artefacts"


def _need_browser():
    pytest.importorskip("dash", reason="the 'view' extra is not installed (pip install \".[view]\")")
    pytest.importorskip("playwright.sync_api", reason='Playwright is not installed (pip install ".[test]")')
    path = chromium_path()
    if path is None:
        pytest.skip("no Chromium installed (apt-get install chromium; .ci/run does it)")
    return path


def settle(page, timeout_ms: float = 120_000) -> None:
    """Wait until no Dash callback is in flight, and the page has drawn what came back: a
    redraw arriving later would replace the scene's layout (and a measuring annotation)."""
    page.wait_for_function("() => window.__inflight === 0", timeout=timeout_ms)
    page.wait_for_timeout(300)


def screen_point(page, point, attempts: int = 5) -> tuple[float, float]:
    """Where the lab point (3,) [m] is drawn on the page: a scene annotation placed there
    (Plotly's own projection), measured, and taken away. Tried again when a redraw of
    the scene takes the annotation away before it is measured (a slow machine)."""
    x, y, z = (float(v) for v in point)
    box = None
    for _ in range(attempts):
        settle(page)
        page.evaluate(
            """([x, y, z]) => { const g = document.querySelector('#scene .js-plotly-plot');
            return Plotly.relayout(g, {'scene.annotations': [{x: x, y: y, z: z, text: 'X', showarrow: false}]}); }""",
            [x, y, z],
        )
        try:
            page.wait_for_selector("#scene .annotation-text-g", state="visible", timeout=10_000)
            box = page.locator("#scene .annotation-text-g").first.bounding_box()
        except Exception:  # noqa: BLE001 - playwright's timeout; try again
            box = None
        page.evaluate("() => Plotly.relayout(document.querySelector('#scene .js-plotly-plot'), {'scene.annotations': []})")
        page.wait_for_timeout(300)
        if box is not None:
            break
    assert box is not None, "the annotation was not drawn"
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def click_lab_point(page, point) -> None:
    """Hover, then click, the scene where ``point`` is drawn (the 3-D scene picks on hover)."""
    sx, sy = screen_point(page, point)
    page.mouse.move(sx - 3, sy)
    page.wait_for_timeout(200)
    page.mouse.move(sx, sy)
    page.wait_for_timeout(400)
    page.mouse.down()
    page.wait_for_timeout(60)
    page.mouse.up()


def panel_data(page) -> dict:
    return json.loads(page.locator("#panel-data").text_content())


def wait_status(page, text: str, timeout_ms: float = 180_000) -> str:
    page.wait_for_function("(t) => (document.querySelector('#status') || {}).textContent.includes(t)", arg=text, timeout=timeout_ms)
    return page.locator("#status").text_content()


def target_on_band(session) -> tuple[str, object]:
    """(camera, point on the wall): a mountable candidate on a wall the starting view
    shows, at least 1 m from every camera and away from the selected camera's spot."""
    import numpy as np

    from camplace.app.scene import hidden_walls
    from camplace.app.ui import EYE

    cands = session.figures.candidates
    hidden = hidden_walls(EYE, session.lab, cands.surface_names)
    cams = session.current.positions
    best = None
    for i in range(cands.n):
        surf = cands.surface_of(i)
        if surf in hidden:
            continue
        d = float(np.linalg.norm(cams - cands.position[i], axis=1).min())
        if d >= 1.0 and (best is None or d > best[0]):
            best = (d, i)
    assert best is not None, "no candidate on a visible wall"
    i = best[1]
    face = session.lab.room.face(cands.surface_of(i), session.lab.up)
    on_wall = cands.position[i] - session.lab.mounting.setback * face.inward  # the candidate's foot on the wall
    name = next(c.name for c in session.current.cameras if not c.kept)
    return name, on_wall


def move_check_and_save(page, session, tmp_path: Path, trials, lab, shot: str):
    """Select a camera, click a band, wait for the move, save the layout; returns
    (camera, saved path, panel data)."""
    import numpy as np

    name, point = target_on_band(session)
    if session.selected != name:
        page.locator(f"#camera label:has-text('{name}')").first.click()
        wait_status(page, f"selected {name}")
    before = session.camera(name).position.copy()
    click_lab_point(page, point)
    status = wait_status(page, f"moved {name}")
    after = session.camera(name).position
    assert not np.allclose(before, after), status
    assert np.linalg.norm(after - point) < 0.25, f"moved to {after}, clicked {point}"
    page.wait_for_function(
        "(n) => document.querySelector('#panel-data') && "
        "JSON.parse(document.querySelector('#panel-data').textContent).layout.cameras.some("
        f"c => c.name === n && Math.abs(c.position[0] - {float(after[0]):f}) < 1e-3)",
        arg=name,
        timeout=180_000,
    )
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTEFACTS / shot))
    saved = tmp_path / "moved.yaml"
    page.fill("#save-path", str(saved))
    page.click("#save")
    wait_status(page, "wrote")
    assert saved.is_file()
    return name, before, saved, panel_data(page)


def assert_panel_matches_commands(page, data: dict, saved: Path, trials, lab, fov=None, map_file=None):
    """The panel's figures equal ``camplace evaluate``'s and ``camplace compare``'s for
    the saved layout, in the data and in the text shown (``map_file``: as with ``--map``,
    else both commands map the trials again)."""
    from camplace.commands import VisibilityOptions, run_compare, run_evaluate

    ev = run_evaluate(saved, trials, lab=lab, map_file=map_file)
    # the bar chart's marker is the one the panel follows (compare's default is the one lost most)
    cmp = run_compare([saved], trials, lab=lab, map_file=map_file, predict=VisibilityOptions(fov=fov, marker=data["marker"]))
    solver = ev.layout.info
    table = data["table"]
    assert table["occlusion_score"] == round(solver.objective, 6)
    assert table["min_separation_deg"] == round(solver.min_separation_found, 1)
    assert table["separation_violations"] == len(solver.violations)
    by_name = {c.name: c for c in ev.layout.cameras}
    for cam in data["layout"]["cameras"]:
        assert cam["score"] == round(by_name[cam["name"]].score, 6), cam["name"]
        assert cam["percentile"] == round(by_name[cam["name"]].percentile, 1), cam["name"]
    # the predicted drop-out: compare's table row and per-camera figures, all of them
    row = dict(cmp.summary["table"][0])
    mine = dict(table)
    for d in (row, mine):
        d.pop("layout")
    assert mine == row
    ref = {c["name"]: c for c in cmp.summary["layouts"][0]["cameras"]}
    for cam in data["layout"]["cameras"]:
        for key in ("frames_losing_a_marker_pct", "lost_samples", "lost_samples_pct", "transitions", "position"):
            assert cam[key] == ref[cam["name"]][key], (cam["name"], key)
    assert data["layout"]["totals"] == cmp.summary["layouts"][0]["totals"]
    # and what a person reads
    assert page.locator("#total-score").text_content() == f"{solver.objective:.4f}"
    assert page.locator("#below-2").text_content() == str(row["marker_frames_below_2"])
    assert page.locator("#below-3").text_content() == str(row["marker_frames_below_3"])
    assert page.locator("#min-sep").text_content() == f"{solver.min_separation_found:.1f}°"
    for cam in data["layout"]["cameras"]:
        cell = page.locator(f"#camera-table tr[data-camera='{cam['name']}'] td.drop").text_content()
        assert cell == f"{ref[cam['name']]['frames_losing_a_marker_pct']:.1f}"


def test_view_example_click_moves_a_camera_and_the_panel_equals_evaluate(tmp_path):
    """The bundled example, default lab, the three cameras solve recommends."""
    exe = _need_browser()
    from camplace.app.session import open_session
    from camplace.commands.view import run_view

    trials = [str(p) for p in EXAMPLES]
    session = open_session(run_view((), trials))
    lab = session.lab
    with served(session) as url, browser_page(exe) as page:
        asked = load(page, url)
        # everything the page loads comes from the local server (the installed packages)
        foreign = [u for u in asked if not u.startswith(url) and not u.startswith("data:")]
        assert not foreign, foreign
        name, before, saved, data = move_check_and_save(page, session, tmp_path, trials, lab, "view-example.png")
        # the example's three trials take minutes to map on a busy machine: evaluate and
        # compare are given the view's map (as --map); the real-trial test maps again
        assert_panel_matches_commands(page, data, saved, session.figures.trials, lab, map_file=session.figures.omap)
        # undo puts the camera back, and the panel follows
        page.click("#undo")
        wait_status(page, "undone")
        assert session.camera(name).position.tolist() == before.tolist()
        page.wait_for_function(
            "([n, x]) => JSON.parse(document.querySelector('#panel-data').textContent).layout.cameras.some("
            "c => c.name === n && Math.abs(c.position[0] - x) < 1e-3)",
            arg=[name, float(before[0])],
            timeout=180_000,
        )


@pytest.mark.realdata
def test_view_real_gait_trial_with_the_gait_lab(tmp_path):
    """A real Vicon Plug-in Gait walk in the clinical gait lab of configs/: its eight
    cameras, the body template, the obstacles; a camera moved by a click."""
    exe = _need_browser()
    if not GAIT_TRIAL.is_file():
        pytest.skip(f"real recording not found: {GAIT_TRIAL}")
    from camplace.app.session import open_session
    from camplace.commands.view import run_view

    session = open_session(run_view((), [str(GAIT_TRIAL)], lab=str(GAIT_LAB)))
    with served(session) as url, browser_page(exe) as page:
        load(page, url)
        _, _, saved, data = move_check_and_save(page, session, tmp_path, [str(GAIT_TRIAL)], str(GAIT_LAB), "view-gait-lab.png")
        assert_panel_matches_commands(page, data, saved, [str(GAIT_TRIAL)], str(GAIT_LAB))
        # arrow keys nudge the selected camera by the candidate spacing
        name = session.selected
        start = session.camera(name).position.copy()
        import numpy as np

        page.evaluate("() => document.activeElement && document.activeElement.blur()")  # off the file-name field
        page.keyboard.press("ArrowUp")
        page.wait_for_function(
            "() => /moved|no candidate/.test(document.querySelector('#status').textContent)"
            " && !document.querySelector('#status').textContent.includes('wrote')",
            timeout=180_000,
        )
        if "no candidate" in page.locator("#status").text_content():  # at the top of the band: down instead
            page.keyboard.press("ArrowDown")
        status = wait_status(page, f"moved {name}")

        assert abs(np.linalg.norm(session.camera(name).position - start) - session.spacing) < 1e-6, status
