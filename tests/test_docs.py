"""The user docs say only what camplace does: every command and flag they show exists in
that command's ``--help``, every lab or layout key they show is in the schema, every
command of the README's workflow is one the worked example runs, and the README's other
example commands run on the bundled files."""

from __future__ import annotations

import glob
import os
import re
import shlex
from pathlib import Path

import pytest
import yaml

from camplace.cli import build_parser, main
from camplace.config import schema

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = [README, ROOT / "examples" / "README.md", ROOT / "benchmarks" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
USER_DOCS = [p for p in DOCS if p.name != "design-notes.md"]


def _ids(paths):
    return [os.fspath(p.relative_to(ROOT)) for p in paths]


def _blocks(text: str):
    """(language, lines) of each fenced block, fences read in order."""
    lang, lines = None, []
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            if lang is None:
                lang, lines = line.strip()[3:].strip() or "plain", []
            else:
                yield lang, lines
                lang = None
        elif lang is not None:
            lines.append(line)


def _command_lines(text: str) -> list[str]:
    """The ``camplace ...`` command lines a page shows: in its shell blocks (continued
    lines joined, comments dropped) and in its inline code."""
    out = []
    for lang, lines in _blocks(text):
        if lang not in ("bash", "sh", "shell", "console", "plain"):
            continue
        for line in "\n".join(lines).replace("\\\n", " ").splitlines():
            line = line.strip().removeprefix("$ ")
            for part in re.split(r"\s*(?:&&|\|)\s*", line):
                # a plain block may be output: only what reads as a command
                plain_ok = lang != "plain" or len(part.split()) > 1 and (part.split()[1],) in PARSERS
                if part.startswith("camplace ") and plain_ok:
                    out.append(re.sub(r"\s+#.*$", "", part))
    for span in re.findall(r"`(camplace [^`]+)`", text):
        out.append(span)
    return out


def _parsers():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    found = {(): parser}
    for name, p in sub.choices.items():
        found[(name,)] = p
        for a in p._actions:
            if a.__class__.__name__ == "_SubParsersAction":
                for action, q in a.choices.items():
                    found[(name, action)] = q
    return found


PARSERS = _parsers()


def _problems(line: str) -> list[str]:
    try:
        words = shlex.split(line)
    except ValueError:
        words = line.split()
    words = words[1:]
    globals_ = PARSERS[()]._option_string_actions
    while words and words[0] in globals_:
        words = words[1:]
    if not words:
        return []
    key = (words[0],)
    if key not in PARSERS:
        return [f"{line!r}: no command {words[0]!r}"]
    rest = words[1:]
    if rest and (words[0], rest[0]) in PARSERS:
        key, rest = (words[0], rest[0]), rest[1:]
    p = PARSERS[key]
    bad = []
    for w in rest:
        if w.startswith("-") and w != "-" and not re.fullmatch(r"-[0-9.,]+", w) and w not in ("...", "-..."):
            flag = w.split("=", 1)[0]
            if flag not in p._option_string_actions and flag not in globals_:
                bad.append(f"{line!r}: 'camplace {' '.join(key)}' has no option {flag}")
    return bad


@pytest.mark.parametrize("path", DOCS, ids=_ids(DOCS))
def test_every_command_and_flag_shown_exists(path):
    lines = _command_lines(path.read_text(encoding="utf-8"))
    problems = [p for line in lines for p in _problems(line)]
    assert not problems, "\n".join(problems)


def test_the_check_finds_a_flag_that_does_not_exist():
    assert _problems("camplace evaluate a.yaml --cameras 3") and _problems("camplace solve --no-such-flag")
    assert _problems("camplace frobnicate x") and not _problems("camplace layout install a.yaml --lab l.yaml -o x.csv")


# ----------------------------------------------------------------------------- config keys

SECTIONS = {k for k in schema._INDEX["lab"] if "." not in k and "[" not in k} | {
    k for k in schema._INDEX["layout"] if "." not in k and "[" not in k
}


def _known(key: str) -> bool:
    keys = schema._INDEX["lab"].keys() | schema._INDEX["layout"].keys()
    if key in keys:
        return True
    head, _, tail = key.partition(".")
    return bool(tail) and f"{head}[].{tail}" in keys


def _free_form(key: str) -> bool:
    """A key whose value is a mapping of the user's own names (globs, markers)."""
    for file in ("lab", "layout"):
        if key in schema._INDEX[file]:
            f = schema.field(key, file)
            return f.kind not in ("section",) and not f.kind.startswith("list")
    return False


def _walk(data, prefix: str = ""):
    if isinstance(data, dict):
        for k, v in data.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            yield key
            if not _free_form(key):
                yield from _walk(v, key)
    elif isinstance(data, list):
        for item in data:
            yield from _walk(item, f"{prefix}[]")


def _yaml_keys(text: str) -> list[str]:
    out = []
    for lang, lines in _blocks(text):
        if lang not in ("yaml", "yml"):
            continue
        try:
            data = yaml.safe_load("\n".join(lines))
        except yaml.YAMLError:
            continue
        if isinstance(data, dict) and set(data) & SECTIONS:
            out += list(_walk(data))
    return out


def _inline_keys(text: str) -> list[str]:
    keys = re.findall(r"`([a-z_]+(?:\[\])?(?:\.[a-z_]+(?:\[\])?)+)`", text)
    files = (".yaml", ".yml", ".png", ".npz", ".json", ".md", ".c3d", ".csv", ".html", ".py", ".txt", ".xcp", ".mcal")
    surfaces = {f"volume.{s}" for s in ("floor", "ceiling", "x_min", "x_max", "y_min", "y_max", "z_min", "z_max")}
    return [k for k in keys if k.split(".")[0].removesuffix("[]") in SECTIONS and not k.endswith(files) and k not in surfaces]


@pytest.mark.parametrize("path", USER_DOCS, ids=_ids(USER_DOCS))
def test_every_config_key_shown_is_in_the_schema(path):
    text = path.read_text(encoding="utf-8")
    unknown = sorted({k for k in _yaml_keys(text) + _inline_keys(text) if not _known(k)})
    assert not unknown, f"{path.name} shows keys the schema does not have: {unknown}"


def test_the_key_check_finds_a_key_that_does_not_exist():
    assert not _known("camera.fov_deg") and _known("camera.fov") and _known("cameras.fov") and _known("mounting.exclude[].x")
    assert _yaml_keys("```yaml\nroom: {x: [0, 1]}\nmounting: {hieght: [1, 2]}\n```\n") == ["room", "room.x", "mounting", "mounting.hieght"]


# ----------------------------------------------------------------------------- the README runs


def _readme_blocks() -> list[list[str]]:
    blocks = re.findall(r"```bash\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    return [[re.sub(r"\s+#.*$", "", line) for line in b.splitlines() if line.startswith("camplace ")] for b in blocks]


def test_the_readme_workflow_is_the_worked_example():
    """The README's numbered workflow is the worked example's commands, in its order (the
    worked example's test runs them: tests/test_lab_week.py)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("lab_week", ROOT / "examples" / "lab_week.py")
    week = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(week)
    shown = [week.shown(words) for _, words in week.STEPS]
    shown.insert(5, week.shown(week.VIEW))
    workflow = next(b for b in _readme_blocks() if b and b[0].startswith("camplace lab init"))
    assert workflow == shown


def test_the_readmes_other_commands_run_on_the_bundled_files(tmp_path, monkeypatch, capsys):
    """Every other ``camplace`` command of the README (the quick start's solve, the list
    after the workflow) runs on the bundled files, on every tenth frame; ``view`` (a
    server) is left to its own tests."""
    for name in ("examples", "configs"):
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)
    lines = [line for block in _readme_blocks() for line in block if not block[0].startswith("camplace lab init")]
    quick = [line for line in re.findall(r"pip install \. && (camplace [^\n`]+)", README.read_text())]
    ran = 0
    for line in quick + lines:
        words = [w for token in shlex.split(line)[1:] for w in (sorted(glob.glob(token)) if "*" in token else [token])]
        if words[0] == "view":
            continue
        if any(w.endswith(".c3d") for w in words):
            words += ["--frames", "::10"]
        code = main(["-q", *words])
        assert code == 0, f"{line}: exit {code}\n{capsys.readouterr().err}"
        ran += 1
    assert ran >= 7
