"""A bad Dask scheduler is one line and a non-zero exit, within a bounded time, and
nothing more at exit: the address's form (flag and lab key), a refused port, a server
that takes the connection and never answers, one that answers garbage or hangs up, a
scheduler without workers; ``--scheduler`` with ``--map`` is checked as ``map`` checks it.

Every connection goes to 127.0.0.1: the stand-ins are the fuzz harness's loopback stubs
(``benchmarks/fuzzing.py``: ``SchedulerStub``)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import fuzzing
import numpy as np
import pytest
from support.walkers import LABELS, walk_z_up

from camplace.commands import MapOptions
from camplace.config.validate import check_scheduler, scheduler_problem
from camplace.errors import ConfigError
from camplace.io.lab import parse_lab

ROOT = Path(__file__).resolve().parents[1]
WALK = ROOT / "examples" / "trials" / "walk01.c3d"
ROOM = "room: {x: [-1.5, 6.0], y: [-2.0, 3.0], z: [0.0, 3.0]}\n"
EXPECTED = "expected a Dask scheduler's address SCHEME://HOST:PORT, e.g. tcp://10.0.0.5:8786"


# ----------------------------------------------------------------------------- the form


@pytest.mark.parametrize(
    "address, problem",
    [
        ("!!!garbage!!!", "no port"),
        ("garbage", "no port"),
        ("tcp://127.0.0.1", "no port"),
        ("tcp://[::1]", "no port"),
        ("foo://127.0.0.1:1", "the scheme 'foo' is not one of tcp, tls, ws, wss, inproc"),
        ("tcp://127.0.0.1:0", "its port '0' is not a port from 1 to 65535"),
        ("tcp://127.0.0.1:99999", "its port '99999' is not a port from 1 to 65535"),
        ("tcp://127.0.0.1:1/x", "its port '1/x' is not a port from 1 to 65535"),
        ("tcp://:8786", "no host"),
        ("::1:8786", "an IPv6 host must be in brackets, e.g. tcp://[::1]:8786"),
        ("tcp://a b:1", "a space or a control character in it"),
        ("tcp://-x:1", "'-x' is not a host name or an IP address"),
        ("tcp://" + "a" * 5000 + ":1", "5,008 characters long; a host name has at most 253"),
        ("tcp://" + "a." * 130 + ":1", "its host is 260 characters long; a host name has at most 253"),
        ("tcp://10.0.0.5:8786", ""),
        ("10.0.0.5:8786", ""),
        ("tls://scheduler.lab.example:8786", ""),
        ("tcp://[::1]:8786", ""),
        ("inproc://192.0.2.2/123/1", ""),
    ],
)
def test_the_form_of_an_address(address, problem):
    assert scheduler_problem(address) == problem


def test_a_bad_address_is_one_short_line_naming_the_flag_or_the_key():
    with pytest.raises(ConfigError) as info:
        MapOptions(scheduler="tcp://" + "a" * 5000 + ":1")
    msg = str(info.value)
    assert msg.startswith("--scheduler: 'tcp://aaa") and msg.endswith(EXPECTED) and len(msg) < 300
    with pytest.raises(ConfigError, match=r"^--scheduler: '  ' is not a scheduler address \(it is empty\)"):
        MapOptions(scheduler="  ")
    with pytest.raises(ConfigError) as info:
        parse_lab(ROOM + "scheduler: garbage\n", "lab.yaml")
    assert str(info.value) == f"lab.yaml: scheduler: 'garbage' is not a scheduler address (no port); {EXPECTED}"
    assert check_scheduler(" tcp://10.0.0.5:8786 ") == "tcp://10.0.0.5:8786"


def test_the_timeout_flag_and_lab_key():
    lab = parse_lab(ROOM + "scheduler: tcp://10.0.0.5:8786\nscheduler_timeout: 2.5\n", "lab.yaml")
    assert lab.scheduler_timeout == 2.5
    assert parse_lab(ROOM, "lab.yaml").scheduler_timeout == 10.0
    assert MapOptions(scheduler_timeout=3).scheduler_timeout == 3.0
    for bad in ("0", "-1", ".nan", "7200", "soon", "true"):
        with pytest.raises(ConfigError, match=r"^lab.yaml: scheduler_timeout: .*; expected a number of seconds > 0 and <= 3600$"):
            parse_lab(ROOM + f"scheduler_timeout: {bad}\n", "lab.yaml")
    for bad in (0, float("nan"), 1e9, "soon"):
        with pytest.raises(ConfigError, match=r"^--scheduler-timeout: .*; expected a time > 0 and <= 3600 \[s\]$"):
            MapOptions(scheduler_timeout=bad)


# ----------------------------------------------------------------------------- the network, on loopback


@pytest.fixture(scope="module")
def stubs():
    pytest.importorskip("distributed")
    running = fuzzing.start_stubs(fuzzing.STUB_KINDS, seed=3)
    yield running
    for stub in running.values():
        stub.close()


@pytest.mark.parametrize(
    "kind, words, most",
    [
        ("closed", "cannot reach a Dask scheduler at {a} (connection refused)", 1.0),
        (
            "silent",
            "cannot reach a Dask scheduler at {a} (no answer within 1 s; a busy scheduler may need a longer --scheduler-timeout)",
            3.0,
        ),
        ("garbage", "{a} answered, but not as a Dask scheduler does", 1.0),
        ("hangup", "cannot reach a Dask scheduler at {a} (it closed the connection without answering)", 1.0),
    ],
)
def test_each_wrong_server_is_named_within_the_timeout(stubs, kind, words, most):
    from camplace.mapping.parallel import dask_client

    address = stubs[kind].address
    t0 = time.monotonic()
    with pytest.raises(ConfigError) as info:
        dask_client(address, timeout=1.0)
    took = time.monotonic() - t0
    msg = str(info.value)
    assert msg.startswith("--scheduler: " + words.format(a=address)) and "\n" not in msg
    assert took < most, f"{kind}: {took:.1f} s"
    if kind == "silent":
        assert took >= 1.0


def _camplace(tmp_path, *args, timeout=60):
    (tmp_path / "lab.yaml").write_bytes(fuzzing.FAST_LAB)
    env = os.environ | {"PYTHONPATH": str(ROOT / "src")}
    t0 = time.monotonic()
    r = subprocess.run(
        [sys.executable, "-m", "camplace", *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        stdin=subprocess.DEVNULL,
    )
    return r, time.monotonic() - t0


@pytest.mark.parametrize("kind", ["silent", "bad-form"])
def test_the_command_says_one_line_and_nothing_at_exit(stubs, tmp_path, kind):
    """As a user runs it: one line, exit 2, and no Client.__del__ traceback at exit (the
    half-made client is closed while its loop runs)."""
    address = stubs["silent"].address if kind == "silent" else "!!!garbage!!!"
    r, took = _camplace(
        tmp_path,
        "map",
        str(WALK),
        "--lab",
        "lab.yaml",
        "--frames",
        "::20",
        "--out",
        "m",
        "-q",
        "--scheduler",
        address,
        "--scheduler-timeout",
        "1",
    )
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("camplace: error: --scheduler: ") and address in r.stderr
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr
    assert took < 15, f"{took:.1f} s"
    assert not (tmp_path / "m").exists()


def test_a_real_scheduler_passes_the_check_and_one_without_workers_is_one_line():
    distributed = pytest.importorskip("distributed")
    from camplace.mapping.parallel import check_scheduler_answers, dask_client

    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        check_scheduler_answers(address, 5.0)  # a real handshake
        client, own = dask_client(address, timeout=5.0)
        client.close()
        assert own
        from camplace.mapping.occlusion import occlusion_map
        from camplace.model import Box, Lab, Trial

        walk = walk_z_up(3)
        trial = Trial(name="walk", labels=tuple(LABELS), positions=walk, rate=100, frames=np.arange(3), radius=0.007)
        lab = Lab(room=Box([-1.5, -2.0, 0.0], [6.0, 3.0, 3.0]), cell=0.2)
        with pytest.raises(ConfigError) as info:
            occlusion_map(trial, lab, layers="merges", scheduler=address, scheduler_timeout=1.0)
        assert str(info.value).startswith(f"--scheduler: the Dask scheduler at {address} gives no worker to map on")


def test_scheduler_with_a_map_file_is_checked_as_map_checks_it(stubs, tmp_path, capsys):
    """``view`` and ``solve`` with ``--map`` map nothing, yet refuse the address ``map``
    refuses, in the same words."""
    from camplace.cli import main
    from camplace.commands import run_map

    (tmp_path / "lab.yaml").write_bytes(fuzzing.FAST_LAB)
    run_map([str(WALK)], lab=str(tmp_path / "lab.yaml"), mapping=MapOptions(layers="merges"), out=tmp_path / "m")
    closed = stubs["closed"].address
    line = f"camplace: error: --scheduler: cannot reach a Dask scheduler at {closed} (connection refused)"
    common = ["--lab", str(tmp_path / "lab.yaml"), "--map", str(tmp_path / "m" / "occlusion.npz"), "--scheduler", closed]
    assert main(["solve", *common, "--cameras", "2", "--out", str(tmp_path / "s"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(line) and err.count("\n") == 1
    pytest.importorskip("dash")
    assert main(["view", str(WALK), *common, "--frames", "::20", "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1].startswith(line), err
    assert sum(ln.startswith("camplace: error:") for ln in err.splitlines()) == 1
