"""The worked example (docs/lab-week.md) is what examples/lab_week.py makes: the test runs
the script on every tenth frame and checks that the committed page has the same sections,
commands, tables and figures as the page the run writes, and that the run's folders hold
what the page says (manifests, held-out labels, the installer's sheet)."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest
from support.generated import masked

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "lab-week.md"

pytest.importorskip("ezc3d")


def _script():
    spec = importlib.util.spec_from_file_location("lab_week", ROOT / "examples" / "lab_week.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def week(tmp_path_factory):
    root = tmp_path_factory.mktemp("week")
    mod = _script()
    page = mod.write_week(root / "week", root / "docs", quick=True)
    return mod, root / "week", page


def _shape(text: str) -> list[str]:
    """The page's skeleton: headings, the commands of its bash blocks, its figures and
    its tables' header rows, numbers masked (a table's body and the outputs shown come
    from the run)."""
    out, fence = [], None
    for line in text.splitlines():
        if line.startswith("```"):
            fence = None if fence else line[3:] or "plain"
        elif fence == "bash" or (fence is None and line.startswith(("#", "![", "| layout |", "| camera |"))):
            out.append(masked(line))
    return out


def test_the_committed_page_is_the_scripts_page(week):
    _, _, page = week
    assert _shape(page.read_text()) == _shape(PAGE.read_text())


def test_every_figure_on_the_page_is_made_by_the_run_and_committed(week):
    _, _, page = week
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", PAGE.read_text())
    assert len(figures) == 5
    for rel in figures:
        made, committed = page.parent / rel, PAGE.parent / rel
        assert made.read_bytes()[:4] == b"\x89PNG", rel
        assert committed.read_bytes()[:4] == b"\x89PNG", rel


def test_the_pages_commands_are_the_ones_it_runs(week):
    mod, _, _ = week
    blocks = re.findall(r"```bash\n(.*?)\n```", PAGE.read_text(), re.S)
    assert blocks == [mod.shown(words) for _, words in mod.STEPS[:5]] + [mod.shown(mod.VIEW), mod.shown(mod.STEPS[5][1])]


def test_the_run_is_traceable_and_tells_held_out_trials_apart(week):
    _, out, _ = week
    for folder, command in (("current", "evaluate"), ("recommended", "solve"), ("compare", "compare")):
        m = json.loads((out / folder / "manifest.json").read_text())
        assert m["command"] == command and all(i["sha256"] for i in m["inputs"] if i["path"].endswith(".c3d"))
    summary = json.loads((out / "compare" / "comparison.json").read_text())
    roles = {(r["layout"], r["trial"]): r["role"] for r in summary["by_trial"]}
    assert roles[("recommended", "walk01")] == roles[("recommended", "stairs01")] == "solved on"
    assert roles[("recommended", "walk02")] == roles[("gait-lab", "walk01")] == "checked on"
    sheet = (out / "install.md").read_text().splitlines()
    assert len(sheet) == 2 + 10 and sheet[0].startswith("| camera |")
