"""The README's Python example runs as written (on the bundled example trials)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_example_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    # the README's file names, pointed at files the repo has
    code = code.replace('"configs/gait-lab.yaml"', repr(str(ROOT / "configs" / "gait-lab.yaml")))
    for name in ("walk01.c3d", "walk02.c3d"):
        code = code.replace(f'"{name}"', repr(str(ROOT / "examples" / "trials" / name)))
    code = code.replace('"current.yaml"', repr(str(ROOT / "configs" / "gait-lab.yaml")))
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert (tmp_path / "map.png").is_file() and (tmp_path / "layout.yaml").is_file()
    assert len(namespace["layout"].cameras) == 3
