"""A results folder is never a mix: a run replaces the previous set of outputs as a unit.

The unit tests drive :class:`camplace.io.atomic.OutputSet` directly; the others run
``camplace`` in a subprocess, stop it with SIGINT, SIGTERM or SIGKILL at several points
(a child script wraps one step of the run so that it blocks there and says so), and
check the folder: the previous set complete and byte-identical (or, once the swap is
done, the new set complete), the user's own files kept, no temporary files.
"""

import errno
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from support.c3dfactory import write_c3d

from camplace.cli import main
from camplace.errors import ConfigError
from camplace.io import atomic
from camplace.io.atomic import OutputSet, clear_stale, output_set

ROOT = Path(__file__).resolve().parents[1]


def _walker(path, n_frames=20, offset=0.0):
    import numpy as np

    t = np.linspace(0, 1, n_frames)
    base = np.stack([1.2 * t + offset, 0.5 + 0 * t, 0.9 + 0.02 * np.sin(6 * t)], axis=1)
    offs = np.array([[0, -0.12, 0.1], [0, 0.12, 0.1], [0.05, -0.1, -0.4], [0.05, 0.1, -0.4], [0.1, -0.1, -0.85]])
    return write_c3d(path, ["LASI", "RASI", "LKNE", "RKNE", "LTOE"], (base[:, None, :] + offs[None]) * 1000.0)


def _snapshot(folder: Path) -> dict:
    """Every entry under ``folder``: relative path -> bytes (a link's target for links)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        if p.is_symlink():
            out[rel] = ("link", os.readlink(p))
        elif p.is_file():
            out[rel] = p.read_bytes()
    return out


def _siblings(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}."))


def _hidden(out: Path) -> list[str]:
    return sorted(str(p.relative_to(out)) for p in out.rglob(".*"))


# ----------------------------------------------------------------------------- the set


def test_a_new_folder_appears_whole(tmp_path):
    out = tmp_path / "res"
    with output_set(out, ("*.png",)) as s:
        s.write_text("a.txt", "A")
        s.write_bytes("b.png", b"B")
        assert not out.exists()  # nothing visible until the whole set is written
        assert s.final("a.txt") == out / "a.txt"
    assert _snapshot(out) == {"a.txt": b"A", "b.png": b"B"}
    assert _siblings(out) == []


def test_a_set_replaces_the_previous_one_and_keeps_the_users_files(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    for name, data in {"map.png": b"old map", "layout.yaml": b"old layout", "lab-default.yaml": b"old lab", "notes.txt": b"mine"}.items():
        (out / name).write_bytes(data)
    (out / "link").symlink_to("notes.txt")
    os.chmod(out, 0o750)
    owned = ("map.png", "layout.yaml", "lab-default.yaml")
    with output_set(out, owned) as s:
        s.write_bytes("map.png", b"new map")
        s.write_bytes("layout.yaml", b"new layout")
    # the old lab-default.yaml belonged to the previous set: it goes with it
    assert _snapshot(out) == {
        "map.png": b"new map",
        "layout.yaml": b"new layout",
        "notes.txt": b"mine",
        "link": ("link", "notes.txt"),
    }
    assert (out / "notes.txt").stat().st_nlink == 1  # the old folder and its link are gone
    assert oct(out.stat().st_mode & 0o777) == oct(0o750)
    assert _siblings(out) == []


def test_an_exception_leaves_the_previous_set(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "map.png").write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with output_set(out, ("*.png",)) as s:
            s.write_bytes("map.png", b"new")
            raise RuntimeError("boom")
    assert _snapshot(out) == {"map.png": b"old"}
    assert _siblings(out) == []


def test_without_an_exchange_the_two_renames_do(tmp_path, monkeypatch):
    monkeypatch.setattr(atomic, "exchange", lambda a, b: False)
    out = tmp_path / "res"
    out.mkdir()
    (out / "map.png").write_bytes(b"old")
    (out / "notes.txt").write_bytes(b"mine")
    with output_set(out, ("*.png",)) as s:
        s.write_bytes("map.png", b"new")
    assert _snapshot(out) == {"map.png": b"new", "notes.txt": b"mine"}
    assert _siblings(out) == []


def test_exchange_swaps_two_folders(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("in a")
    if not atomic.exchange(a, b):
        pytest.skip("no renameat2(RENAME_EXCHANGE) here")
    assert (b / "x").read_text() == "in a" and not (a / "x").exists()


def test_out_that_is_a_file_or_a_link(tmp_path):
    f = tmp_path / "res"
    f.write_text("a file")
    with pytest.raises(ConfigError, match=r"res: exists and is not a folder; expected a folder for the outputs \(--out\)$"):
        OutputSet(f).path("a.txt")
    real = tmp_path / "real"
    real.mkdir()
    (real / "a.txt").write_text("old")
    link = tmp_path / "link"
    link.symlink_to(real)
    with output_set(link, ("a.txt",)) as s:
        s.write_text("a.txt", "new")
    assert link.is_symlink() and (real / "a.txt").read_text() == "new"
    assert s.final("a.txt") == link / "a.txt"


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_what_a_killed_run_left_is_cleared(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "map.png").write_bytes(b"current")
    dead = _dead_pid()
    stale = tmp_path / f".res.camplace-staging-{dead}"
    stale.mkdir()
    (stale / "map.png").write_bytes(b"half")
    other = tmp_path / ".other.camplace-staging-1"  # another folder's: not ours to touch
    other.mkdir()
    clear_stale(out)
    assert not stale.exists() and other.exists()
    assert _snapshot(out) == {"map.png": b"current"}
    # killed between moving the old set aside and moving the new one in: put it back
    out.rename(tmp_path / f".res.camplace-old-{dead}")
    clear_stale(out)
    assert _snapshot(out) == {"map.png": b"current"}


def test_live_runs_are_left_alone(tmp_path):
    out = tmp_path / "res"
    live = tmp_path / f".res.camplace-staging-{os.getppid()}"
    live.mkdir()
    clear_stale(out)
    assert live.exists()


def test_signals_are_held_during_the_commit_then_delivered():
    got = []
    with pytest.raises(KeyboardInterrupt):
        with atomic.signals_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            got.append("after the signal, still inside")
    assert got == ["after the signal, still inside"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# ----------------------------------------------------------------------------- a full disk


@pytest.fixture
def trials(tmp_path):
    return _walker(tmp_path / "walk01.c3d"), _walker(tmp_path / "walk02.c3d", n_frames=12, offset=0.2)


def test_a_full_disk_leaves_the_previous_set(trials, tmp_path, monkeypatch, capsys):
    out = tmp_path / "results"
    assert main(["-q", "solve", "-k", "2", str(trials[0]), "--out", str(out), "--alternatives", "0"]) == 0
    (out / "notes.txt").write_text("mine")
    before = _snapshot(out)
    real = OutputSet.write_text

    def full(self, name, text):
        if name == "report.html":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path(name)))
        return real(self, name, text)

    monkeypatch.setattr(OutputSet, "write_text", full)
    capsys.readouterr()
    assert main(["-q", "solve", "-k", "3", str(trials[1]), "--out", str(out), "--alternatives", "0"]) == 1
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("camplace: warning: ")]
    assert err == [f"camplace: error: {out / 'report.html'}: No space left on device"]
    assert _snapshot(out) == before
    assert _siblings(out) == [] and _hidden(out) == []


# ----------------------------------------------------------------------------- interrupted runs

CHILD = textwrap.dedent(
    """
    import sys, time
    from camplace.io import atomic

    point = sys.argv[1]

    def wait_here():
        print("READY", flush=True)
        time.sleep(float(sys.argv[2]))

    def wrap(owner, name, before=True, nth=1):
        real = getattr(owner, name)
        calls = []

        def wrapped(*a, **k):
            calls.append(1)
            if before and len(calls) == nth:
                wait_here()
            out = real(*a, **k)
            if not before and len(calls) == nth:
                wait_here()
            return out

        setattr(owner, name, wrapped)

    if point == "mapping":  # computing, nothing written yet
        import camplace.mapping.occlusion
        wrap(camplace.mapping.occlusion, "occlusion_map")
    elif point == "staging":  # some files of the new set written, not all
        wrap(atomic.OutputSet, "path", nth=3)
    elif point == "commit":  # every file written, the swap not yet made
        wrap(atomic.OutputSet, "_keep_foreign")
    elif point == "swap":  # in the middle of the swap: signals held until it is done
        wrap(atomic.OutputSet, "_exchange")
    elif point == "old":  # swapped, the old set not yet removed
        wrap(atomic.OutputSet, "_remove_old")

    from camplace.cli import main
    sys.exit(main(sys.argv[3:]))
    """
)


def _run_and_stop(tmp_path, point: str, sig: int, argv: list[str], wait: float = 60.0):
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, str(script), point, str(wait), *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    try:
        line = proc.stdout.readline()
        assert line.strip() == "READY", (line, proc.stderr.read())
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err


EXPECTED_CODE = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGKILL: -signal.SIGKILL}


@pytest.mark.slow
@pytest.mark.parametrize(
    "point, sig",
    [
        ("mapping", signal.SIGINT),
        ("staging", signal.SIGTERM),
        ("staging", signal.SIGKILL),
        ("commit", signal.SIGINT),
        ("commit", signal.SIGKILL),
    ],
)
def test_an_interrupted_map_leaves_the_previous_set(trials, tmp_path, point, sig):
    out = tmp_path / "maps"
    assert main(["-q", "map", str(trials[0]), "--out", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    before = _snapshot(out)
    code, err = _run_and_stop(tmp_path, point, sig, ["-q", "map", str(trials[1]), "--frames", "::2", "--out", str(out)])
    assert code == EXPECTED_CODE[sig]
    if sig != signal.SIGKILL:
        assert err.strip().splitlines()[-1] == "camplace: interrupted" and "Traceback" not in err
    assert _snapshot(out) == before
    assert _hidden(out) == []
    if sig == signal.SIGKILL and point != "mapping":
        assert len(_siblings(out)) == 1  # the dead run's staging folder, until the next run
    else:
        assert _siblings(out) == []
    # the next run clears what a killed one left, and writes its own set whole
    assert main(["-q", "map", str(trials[1]), "--out", str(out)]) == 0
    assert _siblings(out) == [] and _hidden(out) == []
    assert sorted(_snapshot(out)) == ["lab-default.yaml", "map.png", "notes.txt", "occlusion.npz"]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM])
def test_a_signal_during_the_swap_waits_for_it(trials, tmp_path, sig):
    import camplace

    out = tmp_path / "maps"
    assert main(["-q", "map", str(trials[0]), "--out", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    code, err = _run_and_stop(tmp_path, "swap", sig, ["-q", "map", str(trials[1]), "--frames", "::2", "--out", str(out)], wait=1.0)
    assert code == EXPECTED_CODE[sig] and err.strip().splitlines()[-1] == "camplace: interrupted"
    # the swap went through whole: the new set, the user's file, nothing left over
    assert camplace.load_map(out / "occlusion.npz").trials[0][2] == 6
    assert sorted(_snapshot(out)) == ["lab-default.yaml", "map.png", "notes.txt", "occlusion.npz"]
    assert (out / "notes.txt").read_text() == "mine"
    assert _siblings(out) == [] and _hidden(out) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL])
def test_stopped_after_the_swap_the_new_set_is_whole(trials, tmp_path, sig):
    import camplace

    out = tmp_path / "maps"
    assert main(["-q", "map", str(trials[0]), "--out", str(out)]) == 0
    code, _ = _run_and_stop(tmp_path, "old", sig, ["-q", "map", str(trials[1]), "--frames", "::2", "--out", str(out)])
    assert code == EXPECTED_CODE[sig]
    assert camplace.load_map(out / "occlusion.npz").trials[0][2] == 6
    assert sorted(_snapshot(out)) == ["lab-default.yaml", "map.png", "occlusion.npz"]
    assert _hidden(out) == []
    assert len(_siblings(out)) == (1 if sig == signal.SIGKILL else 0)  # the old set, for the next run to remove
    clear_stale(out)
    assert _siblings(out) == []


def test_an_interrupted_solve_is_never_a_mix(trials, tmp_path):
    """The campaign's case: a solve stopped near the end left a new map.png beside the
    old layout.yaml (and a stray temporary file on SIGTERM)."""
    out = tmp_path / "results"
    assert main(["-q", "solve", "-k", "2", str(trials[0]), "--out", str(out), "--alternatives", "0"]) == 0
    before = _snapshot(out)
    code, err = _run_and_stop(
        tmp_path, "staging", signal.SIGTERM, ["-q", "solve", "-k", "3", str(trials[1]), "--out", str(out), "--alternatives", "0"]
    )
    assert code == 143 and err.strip().splitlines()[-1] == "camplace: interrupted"
    assert _snapshot(out) == before
    assert _siblings(out) == [] and _hidden(out) == []


def test_a_folder_with_folders_of_the_users_is_written_in_place(tmp_path):
    out = tmp_path / "res"
    (out / "sub").mkdir(parents=True)
    (out / "sub" / "deep.txt").write_bytes(b"deep")
    (out / "map.png").write_bytes(b"old")
    inode = out.stat().st_ino
    with output_set(out, ("*.png",)) as s:
        s.write_bytes("map.png", b"new")
        assert s.in_place
    assert _snapshot(out) == {"map.png": b"new", "sub/deep.txt": b"deep"}
    assert out.stat().st_ino == inode and _hidden(out) == [] and _siblings(out) == []


def test_the_working_directory_is_written_in_place(tmp_path, monkeypatch):
    out = tmp_path / "res"
    out.mkdir()
    (out / "map.png").write_bytes(b"old")
    (out / "lab-default.yaml").write_bytes(b"old lab")
    (out / "notes.txt").write_bytes(b"mine")
    monkeypatch.chdir(out)
    with output_set(".", ("*.png", "lab-default.yaml")) as s:
        s.write_bytes("map.png", b"new")
        assert s.in_place and s.staging.parent == out
        assert (out / "map.png").read_bytes() == b"old"  # nothing changes before the commit
    assert _snapshot(out) == {"map.png": b"new", "notes.txt": b"mine"}
    assert _hidden(out) == [] and _siblings(out) == []
    assert Path.cwd() == out and s.final("map.png") == Path(".") / "map.png"


def test_in_place_when_the_folder_cannot_be_swapped(tmp_path, monkeypatch):
    monkeypatch.setattr(atomic, "_swappable", lambda out: False)
    out = tmp_path / "res"
    out.mkdir()
    (out / "a.png").write_bytes(b"old")
    dead = tmp_path / "res" / f".camplace-staging-{_dead_pid()}"  # an earlier in-place run, killed
    dead.mkdir()
    with pytest.raises(RuntimeError):
        with output_set(out, ("*.png",)) as s:
            s.write_bytes("a.png", b"new")
            raise RuntimeError("stopped")
    assert _snapshot(out) == {"a.png": b"old"} and _hidden(out) == []
    with output_set(out, ("*.png",)) as s:
        s.write_bytes("b.png", b"new")
    assert _snapshot(out) == {"b.png": b"new"}
