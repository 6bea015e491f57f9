"""What the view's server takes from a browser, checked before it is used.

Every POST to Dash's callback route is checked here before Dash reads it
(:func:`update_problem`): a JSON object of at most :data:`MAX_BODY` bytes, naming one of
the app's callbacks with exactly its inputs and states, in the shapes Dash's own page
sends.  Anything else is answered 400 with a short reason, and nothing reaches Dash or
the log.  Each callback then checks the values it uses (the ``whole``, ``number``,
``point``, ``one_of`` helpers): a value of the wrong kind or out of range is no update.

Pure Python (no Dash, no Flask): the checks are tested on plain data.
"""

from __future__ import annotations

import json
import math
import numbers

#: Largest request body the callback route reads [bytes]: the page's own requests (a
#: click, a button, the camera's eye) are a few kB.
MAX_BODY = 1_000_000


def parse_body(data: bytes):
    """The JSON document in ``data``, or a :class:`ValueError` saying why there is none
    (not UTF-8, not JSON, nested deeper than Python's JSON reader goes)."""
    try:
        return json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError("the body is not UTF-8") from None
    except RecursionError:
        raise ValueError("the JSON is nested too deep") from None
    except ValueError:
        raise ValueError("the body is not JSON") from None


def callback_shapes(callback_map: dict) -> dict[str, tuple[tuple, tuple, tuple | None]]:
    """Per callback (Dash's output key): its inputs, its states and its outputs as (id,
    property) pairs (outputs None for a callback of one output, which Dash's page sends
    as one object rather than a list)."""
    out = {}
    for key, cb in callback_map.items():
        inputs = tuple((i["id"], i["property"]) for i in cb.get("inputs", ()))
        states = tuple((s["id"], s["property"]) for s in cb.get("state", ()))
        out[key] = (inputs, states, _outputs(key))
    return out


def _outputs(key: str) -> tuple | None:
    """The outputs named by Dash's key of a callback: ``..a.b...c.d..`` for several,
    ``a.b`` for one (None); ``@hash`` marks an output that callbacks share."""
    if not key.startswith(".."):
        return None
    return tuple(tuple(part.split("@")[0].rsplit(".", 1)) for part in key[2:-2].split("..."))


def update_problem(body, shapes: dict[str, tuple[tuple, tuple]]) -> str:
    """What is wrong with a callback request's parsed ``body`` ("" for nothing), against
    the app's :func:`callback_shapes`.

    >>> shapes = {"frame.value": ((("tick", "n_intervals"),), (("frame", "value"),))}
    >>> update_problem(None, shapes)
    'the request is not a JSON object'
    >>> update_problem({"output": "x.y", "inputs": [], "state": []}, shapes)
    'no callback has the output x.y'
    >>> good = {"output": "frame.value", "outputs": {"id": "frame", "property": "value"},
    ...         "inputs": [{"id": "tick", "property": "n_intervals", "value": 3}],
    ...         "state": [{"id": "frame", "property": "value", "value": 7}], "changedPropIds": ["tick.n_intervals"]}
    >>> update_problem(good, shapes)
    ''
    """
    if not isinstance(body, dict):
        return "the request is not a JSON object"
    output = body.get("output")
    if not isinstance(output, str) or output not in shapes:
        return f"no callback has the output {_short(output)}"
    inputs, states, outs = shapes[output]
    for name, want in (("inputs", inputs), ("state", states)):
        given = body.get(name, [])
        if not isinstance(given, list) or len(given) != len(want):
            return f"{name}: expected a list of {len(want)}"
        for item, (id_, prop) in zip(given, want):
            if not isinstance(item, dict) or item.get("id") != id_ or item.get("property") != prop:
                return f"{name}: expected {id_}.{prop}"
    given = body.get("outputs")
    if outs is None:
        single = output.split("@")[0].rsplit(".", 1)
        if not _is_output(given, *single):
            return f"outputs: expected {'.'.join(single)}"
    elif not (isinstance(given, list) and len(given) == len(outs) and all(_is_output(g, *o) for g, o in zip(given, outs))):
        return f"outputs: expected a list of {len(outs)}"
    changed = body.get("changedPropIds", [])
    known = {f"{i}.{p}" for i, p in inputs}
    if not isinstance(changed, list) or not all(isinstance(c, str) and c in known for c in changed):
        return "changedPropIds: expected some of the callback's inputs"
    for key in ("streamDownlink", "streamCancel"):  # the view streams nothing
        if body.get(key) is not None:
            return f"{key}: the view streams nothing"
    return ""


def _is_output(item, id_: str, prop: str) -> bool:
    return (
        isinstance(item, dict)
        and item.get("id") == id_
        and isinstance(item.get("property"), str)
        and item["property"].split("@")[0] == prop
    )


def _short(value) -> str:
    text = value if isinstance(value, str) else type(value).__name__
    return text if len(text) <= 60 else text[:57] + "..."


# ----------------------------------------------------------------------------- values


def number(value) -> float | None:
    """``value`` as a finite float (a JSON number, not a boolean), else None."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    x = float(value)
    return x if math.isfinite(x) else None


def whole(value, lo: int, hi: int) -> int | None:
    """``value`` as a whole number in [lo, hi] (a float with no fraction too), else None."""
    x = number(value)
    if x is None or x != int(x) or not lo <= x <= hi:
        return None
    return int(x)


def point(value) -> list[float] | None:
    """Three finite numbers (a mapping's x, y, z or a list), else None."""
    if isinstance(value, dict):
        value = [value.get(k) for k in "xyz"]
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        return None
    xs = [number(v) for v in value]
    return None if any(x is None for x in xs) else [x for x in xs if x is not None]


def one_of(value, options):
    """``value`` if it is one of ``options`` (compared as JSON scalars), else None."""
    if isinstance(value, (str, int, float)) and not isinstance(value, bool) and value in options:
        return value
    return None


def text(value, most: int = 4096) -> str | None:
    """A string of at most ``most`` characters with no NUL, else None."""
    if isinstance(value, str) and len(value) <= most and "\x00" not in value:
        return value
    return None
