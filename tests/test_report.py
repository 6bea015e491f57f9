"""The HTML reports: rendered from the package's templates, escaped, well formed."""

from __future__ import annotations

import base64
import subprocess
import sys
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from camplace.model import Box, Camera, Lab, Layout, Mounting, Trial

HOSTILE = "<script>alert(1)</script> & \"co\" 'x'"
ESCAPED = "&lt;script&gt;alert(1)&lt;/script&gt; &amp;"

#: Elements that have no end tag in HTML.
VOID = {"meta", "img", "br", "hr", "link", "input"}


class Page(HTMLParser):
    """Parses a report, checking that every element is closed in order, and collects its
    tables (rows of cell texts), images and text."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.tags: list[str] = []
        self.tables: list[list[list[str]]] = []
        self.images: list[dict] = []
        self.text: list[str] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.images.append(dict(attrs))
        if tag not in VOID:
            self.stack.append(tag)
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
            return
        self.stack.pop()
        if tag in ("td", "th"):
            self.tables[-1][-1].append(" ".join("".join(self._cell).split()))
            self._cell = None

    def handle_data(self, data):
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)


def parse(text: str) -> Page:
    page = Page()
    page.feed(text)
    page.close()
    assert page.errors == [] and page.stack == []
    assert text.lstrip().lower().startswith("<!doctype html>")
    for table in page.tables:
        assert len(table) >= 1
        assert {len(row) for row in table} == {len(table[0])}, "every row has as many cells as the heading"
    return page


def check_images(page: Page, figures: dict) -> None:
    assert len(page.images) == len(figures)
    shown = {base64.b64decode(img["src"].removeprefix("data:image/png;base64,")) for img in page.images}
    assert all(img["src"].startswith("data:image/png;base64,") for img in page.images)
    assert shown == set(figures.values())


def check_escaped(text: str, page: Page) -> None:
    assert "<script" not in text.lower() and "script" not in page.tags
    assert ESCAPED in text
    assert HOSTILE in "".join(page.text)  # the reader sees the name as it was written


# ----------------------------------------------------------------------------- inputs

ROOM = Box([-2.0, -2.0, 0.0], [4.0, 3.0, 2.5])


def _walker(name: str) -> Trial:
    t = np.linspace(0.0, 1.0, 12)
    pos = np.zeros((12, 4, 3))
    for m, (y, z) in enumerate([(0.4, 1.0), (0.6, 1.0), (0.4, 0.1), (0.6, 0.1)]):
        pos[:, m] = np.column_stack([1.2 * t + 0.1 * m, np.full(12, y), np.full(12, z)])
    return Trial(
        name=name,
        labels=("LASI", "R<&>", "LHEE", "RHEE"),
        positions=pos,
        rate=100.0,
        frames=np.arange(12),
        radius=0.012,
        source=f"/data/{name}.c3d",
    )


@pytest.fixture(scope="module")
def hostile():
    from camplace.mapping.occlusion import occlusion_map
    from camplace.optimise import solve_layout

    lab = Lab(
        room=ROOM,
        cell=0.1,
        name=HOSTILE,
        mounting=Mounting(spacing=0.5),
        cameras=(Camera("c1", [-1.95, 0.5, 2.0], "x_min", kept=True), Camera(HOSTILE, [3.95, 0.5, 2.0], "x_max")),
    )
    trial = _walker(HOSTILE)
    omap = occlusion_map([trial], lab)
    layout = replace(solve_layout(omap, lab, 3, alternatives=1), name=HOSTILE)
    return lab, trial, omap, layout


FIGURES = {"map": b"\x89PNG map bytes", "plan": b"\x89PNG plan bytes"}


# ----------------------------------------------------------------------------- solve


def test_solve_report_escapes_names_and_is_well_formed(hostile):
    from camplace.render.report import solve_report

    lab, trial, omap, layout = hostile
    inputs = {"lab": HOSTILE, "trials": trial.source}
    text = solve_report(omap, lab, layout, figures=FIGURES, inputs=inputs, title=f"layout {HOSTILE}")
    page = parse(text)
    check_escaped(text, page)
    check_images(page, FIGURES)
    assert [h for h in page.tables[0][0]][:3] == ["camera", "", "surface"]
    cameras, solver, alternatives, trials, given = page.tables
    assert [row[0] for row in cameras[1:]] == [c.name for c in layout.cameras]
    assert len(alternatives) == 1 + len(layout.info.alternatives)
    assert dict(solver[1:])["status"] == layout.info.status
    assert trials[1][:3] == [HOSTILE, trial.source, "12"]
    assert dict(given[1:])["lab"] == HOSTILE
    # the layout's own numbers, formatted as before: 4 decimals for scores, dash for NaN
    assert cameras[1][8] == f"{layout.cameras[0].score:.4f}"


def test_solve_report_leaves_out_missing_figures_and_sections(hostile):
    from camplace.render.report import solve_report

    lab, trial, omap, layout = hostile
    bare = replace(layout, info=replace(layout.info, status="evaluated", objective=float("nan"), alternatives=()))
    text = solve_report(omap, lab, bare, figures={}, inputs={})
    page = parse(text)
    assert page.images == [] and "Alternatives" not in text and "Plan view" not in text
    assert "objective –" in " ".join("".join(page.text).split())


# ----------------------------------------------------------------------------- compare


def test_compare_report_escapes_names_and_is_well_formed(hostile):
    from camplace.assess.compare import compare
    from camplace.render.report import compare_report

    lab, trial, omap, layout = hostile
    existing = Layout(cameras=lab.cameras, name="lab & <b>co</b>")
    c = compare([existing, layout], [trial], lab=lab, omap=omap, marker="R<&>")
    figures = {"plan": b"plan", "bars": b"bars", f"map:{HOSTILE}": b"map", f"seeing:{HOSTILE}": b"seeing"}
    text = compare_report(c, figures=figures, inputs={"trials": HOSTILE})
    page = parse(text)
    check_escaped(text, page)
    check_images(page, figures)
    assert "lab &amp; &lt;b&gt;co&lt;/b&gt;" in text and "<b>co</b>" not in text
    assert "R&lt;&amp;&gt;: which camera sees it" in text
    side = page.tables[0]
    assert [row[0] for row in side[1:]] == ["lab & <b>co</b>", HOSTILE]
    assert side[0][-1] == "R<&>: frames < 2 / transitions"
    # per layout: a camera table and a marker table with one column per camera
    for k, lay in enumerate(c.layouts):
        cams, markers = page.tables[1 + 2 * k], page.tables[2 + 2 * k]
        assert [row[0] for row in cams[1:]] == [cam.name for cam in lay.cameras]
        assert len(markers[0]) == 2 + len(lay.cameras) + 8  # ... frames < 2, of which body / obstacle, frames < 3, ...
        assert [row[0] for row in markers[1:]] == list(trial.labels)
    assert f"Layout {HOSTILE}" in "".join(page.text)


# ----------------------------------------------------------------------------- packaging


def test_templates_ship_with_the_package():
    from importlib.resources import files

    templates = files("camplace") / "render" / "templates"
    names = {p.name for p in templates.iterdir()}
    assert {"_base.html.j2", "_macros.html.j2", "solve.html.j2", "compare.html.j2"} <= names


def test_only_report_imports_jinja2_and_only_when_used():
    src = Path(__file__).resolve().parents[1] / "src" / "camplace"
    importers = sorted(
        str(p.relative_to(src)) for p in src.rglob("*.py") if "import jinja2" in p.read_text() or "from jinja2" in p.read_text()
    )
    assert importers == ["render/report.py"]
    code = "import sys, camplace, camplace.render.report; print('jinja2' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
