"""The README's Python examples run as written (on the bundled example trials)."""

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _examples() -> list[str]:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    out = []
    for code in blocks:
        # the README's file names, pointed at files the repo has
        code = code.replace('"configs/gait-lab.yaml"', repr(str(ROOT / "configs" / "gait-lab.yaml")))
        for name in ("walk01.c3d", "walk02.c3d"):
            code = code.replace(f'"{name}"', repr(str(ROOT / "examples" / "trials" / name)))
        code = code.replace('"current.yaml"', repr(str(ROOT / "configs" / "gait-lab.yaml")))
        out.append(code)
    return out


def test_readme_python_example_runs(tmp_path, monkeypatch):
    code = _examples()[0]
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert (tmp_path / "map.png").is_file() and (tmp_path / "layout.yaml").is_file()
    assert len(namespace["layout"].cameras) == 3


def test_readme_results_folder_from_python(tmp_path, monkeypatch, capsys):
    """The commands-layer example writes the same folders as the command line."""
    code = _examples()[1]
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert {p.name for p in (tmp_path / "results").iterdir()} == {
        "layout.yaml",
        "report.html",
        "map.png",
        "plan.png",
        "occlusion.npz",
        "manifest.json",
    }
    result = namespace["result"]
    assert len(result.layout.cameras) == 3 and len(result.layout.info.alternatives) == 2
    assert capsys.readouterr().out.startswith(
        "optimal ['map.png', 'plan.png', 'occlusion.npz', 'layout.yaml', 'report.html', 'manifest.json']"
    )
    cmp = tmp_path / "cmp"
    assert {"report.html", "comparison.json", "bars.png", "plan.png", "map-gait-lab.png", "map-recommended.png"} <= {
        p.name for p in cmp.iterdir()
    }
    summary = json.loads((cmp / "comparison.json").read_text())
    assert [r["layout"] for r in summary["table"]] == [r["layout"] for r in namespace["cmp"].summary["table"]]
