"""The view's server under malformed requests: each is a 400 or no update (204), never
a traceback in the log, and the server keeps serving; a busy port is one line naming it
and ``--port``.  In process through Flask's test client (the issue's reproducers, one by
one), and from outside against ``camplace view`` (the fuzz harness's seeded requests)."""

from __future__ import annotations

import json
import logging
import socket
from pathlib import Path

import fuzzing
import pytest

pytest.importorskip("dash", reason="the 'view' extra is not installed (pip install \".[view]\")")

ROOT = Path(__file__).resolve().parents[1]
WALK = ROOT / "examples" / "trials" / "walk01.c3d"


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from camplace.app import build_app
    from camplace.app.session import open_session
    from camplace.commands import MapOptions, TrialSelection
    from camplace.commands.options import parse_frames
    from camplace.commands.view import run_view

    lab = tmp_path_factory.mktemp("view") / "lab.yaml"
    lab.write_bytes(fuzzing.FAST_LAB + fuzzing.FAST_LAYOUT)
    inputs = run_view(
        (), [str(WALK)], lab=str(lab), select=TrialSelection(frames=parse_frames("::20")), mapping=MapOptions(layers="merges")
    )
    return build_app(open_session(inputs))


def _key(app, input_id: str) -> str:
    return next(k for k, cb in app.callback_map.items() if cb["inputs"][0]["id"] == input_id)


def _request(app, input_id, value, state=(), outputs=None):
    cb = app.callback_map[_key(app, input_id)]
    inputs = [{"id": i["id"], "property": i["property"], "value": value if i["id"] == input_id else None} for i in cb["inputs"]]
    states = [{"id": s["id"], "property": s["property"], "value": v} for s, v in zip(cb["state"], state)]
    key = _key(app, input_id)
    if outputs is None:
        outputs = (
            [dict(zip(("id", "property"), p.rsplit(".", 1))) for p in key[2:-2].split("...")]
            if key.startswith("..")
            else dict(zip(("id", "property"), key.rsplit(".", 1)))
        )
    prop = next(i["property"] for i in cb["inputs"] if i["id"] == input_id)
    return {"output": key, "outputs": outputs, "inputs": inputs, "state": states, "changedPropIds": [f"{input_id}.{prop}"]}


def _post(app, body, raw: bool = False):
    data = body if raw else json.dumps(body)
    return app.server.test_client().post("/_dash-update-component", data=data, content_type="application/json")


@pytest.mark.parametrize(
    "name, body, status",
    [
        ("null", b"null", 400),
        ("garbage JSON", b"{{{garbage", 400),
        ("100,000 deep", b"[" * 100_000 + b"]" * 100_000, 400),
        ("not UTF-8", b"\xff\xfe\x00", 400),
        ("an unknown output", {"output": "scene.figure@abc", "inputs": [], "state": []}, 400),
        ("too big", b'{"output": "' + b"a" * 1_100_000 + b'"}', 413),
    ],
)
def test_a_malformed_request_is_refused_without_a_traceback(app, caplog, capfd, name, body, status):
    with caplog.at_level(logging.DEBUG):
        r = _post(app, body, raw=isinstance(body, bytes))
    assert r.status_code == status, (name, r.data[:200])
    assert not [rec for rec in caplog.records if rec.levelno >= logging.ERROR or rec.exc_info]
    assert "Traceback" not in capfd.readouterr().err


@pytest.mark.parametrize(
    "input_id, value, state",
    [
        ("layer", "[[[[]]]]", ()),  # the layer name: was ConfigError: layer ...
        ("layer", [[[[]]]], ()),
        ("frame", float("nan"), ()),  # was ValueError: cannot convert float NaN to integer
        ("frame", 1e308, ()),
        ("frame", "3", ()),
        ("tick", 1, (float("nan"),)),
        ("play", 1, ("yes",)),
        ("moved", 1, (float("inf"),)),
        ("scene", {"points": [{"x": "a", "y": None, "z": []}]}, ("layout.yaml", 1, 0)),
        ("scene", {"points": "x"}, ("layout.yaml", 1, 0)),
    ],
)
def test_a_hostile_value_is_no_update_without_a_traceback(app, caplog, capfd, input_id, value, state):
    with caplog.at_level(logging.DEBUG):
        r = _post(app, _request(app, input_id, value, state))
    assert r.status_code in (200, 204), r.data[:300]
    if r.status_code == 200:  # the edit callback's "no change": every output no_update
        assert json.loads(r.data)["response"] == {}
    assert not [rec for rec in caplog.records if rec.levelno >= logging.ERROR or rec.exc_info]
    assert "Traceback" not in capfd.readouterr().err


def test_each_edit_input_with_a_wrong_value_changes_nothing(app):
    session = app._camplace_session
    before = session.current
    for trigger in ("camera", "layout-choice", "marker"):
        for value in ("nope", 7.5, -1, [1], {"a": 1}, 10**30):
            cb = app.callback_map[_key(app, "scene")]
            body = _request(app, "scene", None, ("layout.yaml", 1, 0))
            for item in body["inputs"]:
                if item["id"] == trigger:
                    item["value"] = value
            body["changedPropIds"] = [f"{trigger}.value"]
            assert cb["inputs"][0]["id"] == "scene"
            assert _post(app, body).status_code == 204, (trigger, value)
    assert session.current == before


def test_a_good_request_still_answers(app):
    r = _post(app, _request(app, "layer", "total"))
    assert r.status_code == 200 and b"surfacecolor" in r.data
    r = _post(app, _request(app, "tick", 1, (2,)))
    assert r.status_code == 200 and json.loads(r.data)["response"] == {"frame": {"value": 3}}
    r = _post(app, _request(app, "layer", "total", outputs=[]))
    assert r.status_code == 400  # the outputs Dash would have failed on


def test_the_request_checks_say_what_is_wrong():
    from camplace.app.requests import update_problem

    shapes = {"..a.b...c.d..": (((("i", "v")),), (), (("a", "b"), ("c", "d")))}
    good = {"output": "..a.b...c.d..", "outputs": [{"id": "a", "property": "b"}, {"id": "c", "property": "d"}]}
    good |= {"inputs": [{"id": "i", "property": "v"}], "changedPropIds": ["i.v"]}
    assert update_problem(good, shapes) == ""
    assert update_problem(good | {"outputs": good["outputs"][:1]}, shapes) == "outputs: expected a list of 2"
    assert update_problem(good | {"inputs": []}, shapes) == "inputs: expected a list of 1"
    assert update_problem(good | {"changedPropIds": ["x.v"]}, shapes) == "changedPropIds: expected some of the callback's inputs"
    assert update_problem(good | {"streamCancel": 1}, shapes) == "streamCancel: the view streams nothing"


def test_a_busy_port_is_one_line_naming_the_port_and_the_flag(capsys):
    from camplace import cli

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        assert cli.main(["view", "--no-browser", "--port", str(port), str(WALK)]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"camplace: error: --port: cannot listen on 127.0.0.1:{port} (Address already in use); "
        "expected a free port, or --port 0 for any free one\n"
    )


def test_100_malformed_requests_in_a_row_leave_it_serving(tmp_path):
    """From outside, as a browser would: ``camplace view`` on a free port, 100 seeded
    malformed requests (benchmarks/fuzzing.py: view_request), then the page and a good
    request, then Ctrl-C: exit 0 and no traceback in its log."""
    run = fuzzing.run_view_requests(100, 0, tmp_path)
    assert run.served_after and run.rc == 0, run.stderr[-3000:]
    assert not run.tracebacks, run.stderr[-3000:]
    assert sum(run.statuses.values()) == 100 and set(run.statuses) <= {200, 204, 400, 413}


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_many_malformed_requests_leave_it_serving(tmp_path, seed):
    run = fuzzing.run_view_requests(2000, seed, tmp_path)
    assert run.served_after and run.rc == 0 and not run.tracebacks, run.stderr[-3000:]
