"""Values checked against the config schema (:mod:`camplace.config.schema`).

Two kinds of messages, each one line:

- a command-line option's (:func:`check_option`), naming the flag::

      --alternatives: 50 is not allowed; expected a whole number from 0 to 20

- a lab or layout file's (:class:`Checker`), naming the file, the key path, the value as
  the user wrote it and what was expected::

      lab.yaml: grid.cell: 0 is not positive; expected a positive number [m]

The ranges, choices, units and required keys are the schema's fields; this module only
turns them into checks and words.  Standard library only (the command line's parser
reads it): a NumPy boolean is recognised without importing NumPy.
"""

from __future__ import annotations

import difflib
import ipaddress
import math
import numbers
import re
import sys
from typing import Any

from camplace.config import schema
from camplace.errors import ConfigError

__all__ = [
    "check_option",
    "option_expected",
    "range_words",
    "within",
    "Checker",
    "UNITS",
    "ROOM_SIDES",
    "UNIT_SLIPS",
    "show",
    "kind_of",
    "float_text",
    "number_text",
    "is_bool",
    "is_real",
    "is_whole",
    "join",
    "suggest",
    "SCHEDULER_SCHEMES",
    "SCHEDULER_EXPECTED",
    "scheduler_problem",
    "check_scheduler",
]

#: Unit name -> how many of them make a metre (divide by it: exact for whole numbers).
UNITS = {"m": 1.0, "cm": 100.0, "mm": 1000.0}

#: Room sides [m] a real room has.  A room, read in the file's units, with a side outside
#: these bounds that is inside them read in the other unit of a factor of 1,000 (m for mm,
#: mm for m) is a unit slip: the lab file is refused, naming the ``units`` it meant.
ROOM_SIDES = (0.2, 200.0)

#: The unit a value in the other is most often slipped for: 1,000 times apart.
UNIT_SLIPS = {"m": "mm", "mm": "m"}


# ----------------------------------------------------------------------------- ranges


def within(check: str, x: float) -> bool:
    """Whether the number ``x`` meets a field's ``check``."""
    if check == "positive":
        return x > 0
    if check == "non-negative":
        return x >= 0
    limits = schema.check_range(check)
    if limits is None:
        return True
    lo, hi, lo_in, hi_in = limits
    return (lo <= x if lo_in else lo < x) and (x <= hi if hi_in else x < hi)


def range_words(check: str, whole: bool = False) -> str:
    """A check as an option's error says it: ``> 0``, ``>= 1`` (whole numbers), ``>= 0``,
    ``from 0 to 20``, ``> 0 and <= 360``; ``""`` for none."""
    if check == "positive":
        return ">= 1" if whole else "> 0"
    if check == "non-negative":
        return ">= 0"
    limits = schema.check_range(check)
    if limits is None:
        return ""
    lo, hi, lo_in, hi_in = limits
    if lo_in and hi_in:
        return f"from {lo:g} to {hi:g}"
    return f"{'>=' if lo_in else '>'} {lo:g} and {'<=' if hi_in else '<'} {hi:g}"


# ----------------------------------------------------------------------------- options


def option_expected(f: schema.Field) -> str:
    """What an option's error says was expected: ``a candidate spacing > 0 [m]``."""
    if f.kind == "choice":
        return f"one of {', '.join(f.choices)}"
    noun = f.noun or {"whole": "a whole number", "number": "a number", "length": "a length"}[f.kind]
    words = range_words(f.check, whole=f.kind == "whole")
    return noun + (f" {words}" if words else "") + (f" [{f.unit}]" if f.unit else "")


def check_option(flag: str, value):
    """A command-line option's value checked against its field: the value (an ``int``
    for a whole number, a ``float`` for a number).  ``None`` (the option not given)
    passes where the option has no default, and for numbers.

    >>> check_option("--alternatives", 3), check_option("--spacing", "0.5"), check_option("--scale", "log")
    (3, 0.5, 'log')
    >>> check_option("--alternatives", 50)
    Traceback (most recent call last):
    ...
    camplace.errors.ConfigError: --alternatives: 50 is not allowed; expected a whole number from 0 to 20
    """
    f = schema.field(flag, "option")
    expected = option_expected(f)
    if value is None:  # not given: fine where the option has no default, or is a number
        if f.default is None or f.kind in ("number", "length"):
            return None
        raise ConfigError(f"{flag}: None is not allowed; expected {expected}")
    if f.kind == "choice":
        if value not in f.choices:
            raise ConfigError(f"{flag}: {value!r} is not allowed; expected {expected}")
        return value
    if f.kind == "whole":
        if not (is_whole(value) and within(f.check, value)):
            raise ConfigError(f"{flag}: {value!r} is not allowed; expected {expected}")
        return int(value)
    if f.kind not in ("number", "length"):
        raise TypeError(f"{flag}: a {f.kind} option is checked by its own code")  # pragma: no cover
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{flag}: {value!r} is not a number; expected {expected}") from None
    if is_bool(value) or not (math.isfinite(x) and within(f.check, x)):
        raise ConfigError(f"{flag}: {value!r} is not allowed; expected {expected}")
    return x


# ----------------------------------------------------------------------------- scheduler addresses

#: The schemes of a Dask scheduler's address: four that reach another machine, and
#: ``inproc`` for a cluster in this process (from Python; ``ucx://`` needs packages Dask
#: does not install).
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "inproc")

#: What a scheduler's address is expected to be, in every message about one.
SCHEDULER_EXPECTED = "a Dask scheduler's address SCHEME://HOST:PORT, e.g. tcp://10.0.0.5:8786"

# A host name's label (RFC 1123, with the underscore some container networks use).
_LABEL = re.compile(r"[A-Za-z0-9_](?:[A-Za-z0-9_-]{0,61}[A-Za-z0-9_])?")


def scheduler_problem(address: str) -> str:
    """What is wrong with a Dask scheduler's address as Dask reads it (``host:port``
    means ``tcp://host:port``), in a few words; ``""`` when nothing is.  Only its form is
    checked here, never the network, so a lab file is checked as it is read.

    >>> scheduler_problem("tcp://10.0.0.5:8786"), scheduler_problem("[::1]:8786")
    ('', '')
    >>> scheduler_problem("garbage"), scheduler_problem("foo://h:1")
    ('no port', "the scheme 'foo' is not one of tcp, tls, ws, wss, inproc")
    """
    text = address.strip()
    if not text:
        return "it is empty"
    if len(text) > 300:
        return f"{len(text):,} characters long; a host name has at most 253"
    if any(c.isspace() or not c.isprintable() for c in text):
        return "a space or a control character in it"
    scheme, sep, loc = text.partition("://")
    if not sep:
        scheme, loc = "tcp", text
    if scheme.lower() not in SCHEDULER_SCHEMES:
        return f"the scheme {show(scheme, 20)} is not one of {', '.join(SCHEDULER_SCHEMES)}"
    if scheme.lower() == "inproc":  # inproc://HOST/PID/N, made by Dask in this process
        return "" if loc else "no address after inproc://"
    if loc.startswith("["):  # an IPv6 literal: [::1]:8786
        host, _, rest = loc[1:].partition("]")
        if not rest.startswith(":"):
            return "no port" if not rest else "text after the IPv6 host's ']' that is not :PORT"
        port = rest[1:]
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            return f"[{show(host, 40)[1:-1]}] is not an IPv6 address"
    else:
        host, sep, port = loc.rpartition(":")
        if not sep:
            return "no port"
        if ":" in host:
            return "an IPv6 host must be in brackets, e.g. tcp://[::1]:8786"
        if not host:
            return "no host"
        if len(host) > 253:
            return f"its host is {len(host):,} characters long; a host name has at most 253"
        if not all(_LABEL.fullmatch(label) for label in host.removesuffix(".").split(".")):
            return f"{show(host, 40)} is not a host name or an IP address"
    if not (port.isdigit() and port.isascii() and 1 <= int(port) <= 65535):
        return f"its port {show(port, 20)} is not a port from 1 to 65535" if port else "no port"
    return ""


def check_scheduler(address, where: str = "--scheduler") -> str:
    """``address`` stripped, or the one-line error that names ``where`` (the flag, or
    ``lab.yaml: scheduler``) and says what is wrong with it."""
    if not isinstance(address, str):
        raise ConfigError(f"{where}: {show(address)} is {kind_of(address)}; expected {SCHEDULER_EXPECTED}")
    problem = scheduler_problem(address)
    if problem:
        raise ConfigError(
            f"{where}: {show(address.strip() or address)} is not a scheduler address ({problem}); expected {SCHEDULER_EXPECTED}"
        )
    return address.strip()


# ----------------------------------------------------------------------------- values in messages


def is_bool(value) -> bool:
    """A Python or NumPy boolean (NumPy is only looked at when something imported it)."""
    if isinstance(value, bool):
        return True
    np = sys.modules.get("numpy")
    return np is not None and isinstance(value, np.bool_)


def is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not is_bool(value)


def is_whole(value) -> bool:
    return isinstance(value, numbers.Integral) and not is_bool(value)


def kind_of(value) -> str:
    """What a value is, for ``... is a string``."""
    if value is None:
        return "empty"
    if is_bool(value):
        return "a boolean"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, numbers.Number):
        return "a number"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return f"a {type(value).__name__}"


def float_text(x) -> str:
    """A float as YAML that PyYAML's own safe loader also reads as a float."""
    x = float(x)
    if math.isnan(x):
        return ".nan"
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    text = repr(x)
    mantissa, e, exponent = text.partition("e")
    if e and "." not in mantissa:
        text = f"{mantissa}.0e{exponent}"
    return text


def number_text(x: float) -> str:
    """A computed length for a message: 6 significant digits, always with a point."""
    text = f"{x:.6g}"
    return text if any(c in text for c in ".einf") else text + ".0"


def show(value, limit: int = 60) -> str:
    """A value as the user would have written it in YAML, shortened."""
    parts: list[str] = []
    _show_into(value, parts, [limit + 1])
    text = "".join(parts)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _show_into(value, parts: list[str], budget: list) -> None:
    """Append the text of ``value`` to ``parts`` until ``budget[0]`` characters are spent,
    so that a huge or alias-laden value costs no more than the text shown."""
    if budget[0] <= 0:
        return

    def put(text: str) -> None:
        parts.append(text)
        budget[0] -= len(text)

    if value is None:
        put("null")
    elif is_bool(value):
        put("true" if value else "false")
    elif isinstance(value, numbers.Integral):
        v = int(value)
        # str() of a huge whole number is slow (and refused above 4,300 digits): show its size
        put(str(v) if abs(v) < 10**50 else f"{'-' * (v < 0)}~1e{int(abs(v).bit_length() * 0.30103)}")
    elif isinstance(value, numbers.Real):
        put(float_text(value))
    elif isinstance(value, str):
        put(repr(value[: int(min(budget[0], len(value))) + 1]) if len(value) > budget[0] else repr(value))
    elif isinstance(value, (list, tuple)):
        put("[")
        for i, v in enumerate(value):
            if budget[0] <= 0:
                return
            if i:
                put(", ")
            _show_into(v, parts, budget)
        put("]")
    elif isinstance(value, dict):
        put("{")
        for i, (k, v) in enumerate(value.items()):
            if budget[0] <= 0:
                return
            if i:
                put(", ")
            _show_into(k, parts, budget)
            put(": ")
            _show_into(v, parts, budget)
        put("}")
    else:
        put(repr(value)[: int(min(budget[0], 1000))])


# ----------------------------------------------------------------------------- files


def join(path: str, key) -> str:
    """``path.key`` (``key`` alone at the top level)."""
    return f"{path}.{key}" if path else str(key)


def suggest(key: str, section: str, file: str = "lab") -> str:
    """`` (did you mean 'radius'?)`` for a misspelt key, or `` (did you mean grid.cell?)``
    for a key of another section; ``""`` when nothing is close."""
    table = {s: schema.keys(s, file) for s in schema.sections(file)}
    close = difflib.get_close_matches(key, table[section], n=1, cutoff=0.6)
    if close:
        return f" (did you mean '{close[0]}'?)"
    elsewhere = [join(other, key) for other, keys in table.items() if other != section and "[" not in other and key in keys]
    if elsewhere:
        return f" (did you mean {' or '.join(elsewhere)}?)"
    return ""


class Checker:
    """Checks the settings of one lab or layout file against the schema: knows the file's
    name (it starts every message), which table (``lab`` or ``layout``) and the file's
    length unit; collects the warnings.

    :meth:`mapping` checks a section's keys (unknown keys, with a suggestion; required
    ones); :meth:`value` reads a key by its field (kind, check, choices, unit, default);
    the other methods check one kind of value at a key path.
    """

    def __init__(self, source: str, file: str = "lab"):
        self.source = source
        self.file = file
        self.unit = "m"
        self.notes: list[str] = []

    # -- messages

    def error(self, path: str, what: str, expected: str) -> ConfigError:
        where = f"{path}: " if path else ""
        return ConfigError(f"{self.source}: {where}{what}; expected {expected}")

    def warn(self, path: str, what: str, advice: str) -> None:
        self.notes.append(f"{self.source}: {path}: {what}; {advice}")

    def wrong_type(self, value, path: str, expected: str) -> ConfigError:
        return self.error(path, f"{show(value)} is {kind_of(value)}", expected)

    def unique_name(self, names: dict[str, int], section: str, i: int, name: str) -> None:
        """Record that item ``i`` of ``section`` is called ``name``; refuse a name an
        earlier item of the section has."""
        if name in names:
            raise self.error(f"{section}[{i}].name", f"{show(name)} is already the name of {section}[{names[name]}]", "a unique name")
        names[name] = i

    # -- units

    def metres(self, x: float) -> float:
        return float(x) / UNITS[self.unit]

    def slipped_unit(self) -> str | None:
        """The unit 1,000 times apart from the file's (mm for m, m for mm), or None."""
        return UNIT_SLIPS.get(self.unit)

    def check_room_units(self, path: str, spans: dict[str, tuple[float, float]]) -> None:
        """Refuse a room that is no room in the file's units but is one in the unit 1,000
        times apart (:data:`ROOM_SIDES`): a room written in millimetres without ``units: mm``
        (or in metres under ``units: mm``), before its size is turned into map cells."""
        other = self.slipped_unit()
        if other is None:
            return
        sides = {a: (hi - lo) / UNITS[self.unit] for a, (lo, hi) in spans.items()}
        low, high = ROOM_SIDES

        def real(ms) -> bool:
            return all(low <= m <= high for m in ms)

        if real(sides.values()):
            return
        as_other = [m * UNITS[self.unit] / UNITS[other] for m in sides.values()]
        if not real(as_other):
            return
        a = max(sides, key=lambda k: sides[k] if sides[k] > high else high / max(sides[k], 1e-300))
        fix = "`units: mm`" if other == "mm" else "`units: m` (or no `units` key)"
        read_as = "metres (no `units: mm`)" if self.unit == "m" else f"{self.unit} (`units: {self.unit}`)"
        raise self.error(
            f"{path}.{a}",
            f"{show(list(spans[a]))} read in {read_as} is a side of {sides[a]:,.6g} m",
            f"a room {low:g} to {high:g} m a side: did you mean {fix}? (then the room is {' x '.join(f'{m:,.6g}' for m in as_other)} m)",
        )

    @property
    def u(self) -> str:
        return f"[{self.unit}]"

    # -- structure

    def mapping(self, value, path: str, section: str) -> dict:
        """``value`` as the mapping of a schema section: known keys only, required ones given."""
        fields = [f for f in (schema.LAYOUT_FIELDS if self.file == "layout" else schema.LAB_FIELDS) if f.parent == section]
        info = {f.name for f in fields if f.kind == "info"}
        known = tuple(f.name for f in fields if f.kind != "info")
        if not isinstance(value, dict):
            raise self.wrong_type(value, path, f"a mapping with key{'s' * (len(known) > 1)} {', '.join(known)}")
        for key in value:
            if key not in known and key not in info:
                raise self.error(join(path, key), f"unknown key{suggest(str(key), section, self.file)}", f"one of {', '.join(known)}")
        for f in fields:
            if f.required and f.name not in value:
                raise self.error(join(path, f.name), "missing", f.missing.format(u=self.u))
        return value

    def value(self, m: dict, key: str, path: str | None = None) -> tuple[Any, Any]:
        """The value of schema key ``key`` in mapping ``m``, checked and in metres, and the
        raw value (None when left out, which gives the default)."""
        f = schema.field(key, self.file)
        path = path or key
        if f.name not in m:
            return f.default, None
        raw = m[f.name]
        if f.kind == "length":
            return self.metres(self.length(raw, path, f.check)), raw
        if f.kind == "bool":
            return self.boolean(raw, path), raw
        if f.kind == "choice":
            return self.choice(raw, path, f.choices), raw
        if f.kind == "whole":
            return self.whole(raw, path, f), raw
        if f.kind == "number" and f.unit == "degrees" and schema.check_range(f.check):
            return self.angle(raw, path, f.check), raw
        raise TypeError(f"{key}: a {f.kind} is read by its own function")  # pragma: no cover - programming error

    def whole(self, value, path: str, f: schema.Field) -> int:
        expected = f"a {'positive ' if f.check == 'positive' else ''}whole number"
        if not is_whole(value):
            what = f"{show(value)} is not a whole number" if is_real(value) else f"{show(value)} is {kind_of(value)}"
            raise self.error(path, what, expected)
        if f.check == "positive" and value <= 0:
            raise self.error(path, f"{show(value)} is not positive", expected)
        return int(value)

    def items(self, value, path: str, expected: str) -> list:
        if not isinstance(value, (list, tuple)):
            raise self.wrong_type(value, path, expected)
        return list(value)

    def glob_map(self, value, path: str, expected_value: str) -> list[tuple[str, Any]]:
        if not isinstance(value, dict):
            raise self.wrong_type(value, path, f"a mapping of label glob: {expected_value}")
        out = []
        for key, item in value.items():
            if not isinstance(key, str) or not key:
                raise self.error(
                    path,
                    f"the key {show(key)} is {'an empty string' if key == '' else kind_of(key)}",
                    "a glob (a non-empty string; quote globs that start with *)",
                )
            out.append((key, item))
        return out

    # -- scalars

    def number(self, value, path: str, expected: str, *, limit: float = schema.MAX_NUMBER) -> float:
        if not is_real(value):
            raise self.wrong_type(value, path, expected)
        try:
            x = float(value)
        except OverflowError:  # a whole number beyond the float range
            raise self.error(path, f"{show(value)} is too large", expected) from None
        if not math.isfinite(x):
            raise self.error(path, f"{show(value)} is not finite", expected)
        if abs(x) > limit:
            signed = not expected.startswith(("a positive", "a non-negative"))
            raise self.error(
                path, f"{show(value)} is out of range", f"{expected}, {f'from -{limit:g} to' if signed else 'at most'} {limit:g}"
            )
        return x

    def length(self, value, path: str, check: str = "") -> float:
        """A length in file units meeting ``check`` (``positive``, ``non-negative`` or ``""``)."""
        expected = f"a {'positive ' if check == 'positive' else 'non-negative ' if check == 'non-negative' else ''}number {self.u}"
        x = self.number(value, path, expected, limit=self.reach)
        if check == "positive" and not x > 0:
            raise self.error(path, f"{show(value)} is not positive", expected)
        if check == "non-negative" and x < 0:
            raise self.error(path, f"{show(value)} is negative", expected)
        return x

    @property
    def reach(self) -> float:
        """The largest coordinate or length read, in file units: 1,000 times
        :data:`~camplace.config.schema.MAX_LENGTH_M`, so that a length written in the
        unit 1,000 times apart (a room or a camera in millimetres without ``units: mm``)
        still reads and its own check can say which unit was meant; the room itself is
        then held to ``MAX_LENGTH_M``, and every position to the room."""
        return 1000.0 * schema.MAX_LENGTH_M * UNITS[self.unit]

    def turn(self, value, path: str, expected: str) -> float:
        """An angle [degrees] of at most one turn each way
        (:data:`~camplace.config.schema.MAX_TURN_DEG`)."""
        return self.number(value, path, expected, limit=schema.MAX_TURN_DEG)

    def angle(self, value, path: str, check: str) -> float:
        """An angle [degrees] in the interval ``check`` (``[0, 180)``)."""
        limits = schema.check_range(check)
        if limits is None:
            raise ValueError(f"{check!r} is not an interval check")
        lo, hi, lo_in, hi_in = limits
        expected = f"an angle [degrees], {'at least' if lo_in else 'above'} {lo:g} and {'at most' if hi_in else 'below'} {hi:g}"
        x = self.number(value, path, expected)
        if not within(check, x):
            raise self.error(path, f"{show(value)} is outside {check}", expected)
        return x

    def string(self, value, path: str, what: str, allow_empty: bool = False) -> str:
        if is_whole(value):
            value = str(int(value))
        if not isinstance(value, str):
            raise self.wrong_type(value, path, f"{what} (a string; quote it)")
        if not value and not allow_empty:
            raise self.error(path, "'' is empty", what)
        if len(value) > schema.MAX_TEXT_CHARS:
            raise self.error(path, f"a text of {len(value):,} characters", f"{what} of at most {schema.MAX_TEXT_CHARS} characters")
        return value

    def boolean(self, value, path: str) -> bool:
        if not is_bool(value):
            raise self.wrong_type(value, path, "true or false")
        return bool(value)

    def choice(self, value, path: str, options: tuple[str, ...]) -> str:
        if not isinstance(value, str) or value not in options:
            raise self.error(path, f"{show(value)} is not recognised", f"one of {', '.join(options)}")
        return value

    def globs(self, value, path: str) -> tuple[str, ...]:
        items = self.items(value, path, "a list of label globs, e.g. ['*ASI', 'C7']")
        return tuple(self.string(g, f"{path}[{i}]", "a label glob") for i, g in enumerate(items))

    # -- vectors, in file units

    def numbers(self, value, path: str, n: int, expected: str, nullable: bool = False, limit: float | None = None) -> list:
        if not isinstance(value, (list, tuple)):
            raise self.wrong_type(value, path, expected)
        if len(value) != n:
            raise self.error(path, f"{show(value)} has {len(value)} value{'s' * (len(value) != 1)}", expected)
        out: list[float | None] = []
        for i, x in enumerate(value):
            if nullable and x is None:
                out.append(None)
            elif nullable and isinstance(x, numbers.Real) and not is_whole(x) and math.isinf(x):
                out.append(float(x))
            else:
                expected_i = f"a number {self.u}" + (" or null" if nullable else "")
                out.append(self.number(x, f"{path}[{i}]", expected_i, limit=self.reach if limit is None else limit))
        return out

    def span(self, value, path: str, limit: float | None = None) -> tuple[float, float]:
        """[low, high] with low < high, in file units (each within ``limit``, default
        :attr:`reach`)."""
        expected = f"[low, high] {self.u} with low < high"
        lo, hi = self.numbers(value, path, 2, expected, limit=limit)
        if lo > hi:
            raise self.error(path, f"{show(value)} is inverted", "[low, high] with low < high")
        if lo == hi:
            raise self.error(path, f"{show(value)} is empty", "[low, high] with low < high")
        return lo, hi

    def labels(self, value, path: str) -> tuple[str, ...]:
        """A non-empty list of marker labels (strings)."""
        expected = "a non-empty list of marker labels, e.g. [LKNE]"
        items = self.items(value, path, expected)
        if not items:
            raise self.error(path, "[] is empty", expected)
        for j, label in enumerate(items):
            if not isinstance(label, str):
                raise self.wrong_type(label, f"{path}[{j}]", "a marker label (a string; quote it)")
            if not label.strip():
                raise self.error(f"{path}[{j}]", f"{show(label)} is empty", "a marker label")
        return tuple(items)

    def point(self, value, path: str) -> list[float]:
        return self.numbers(value, path, 3, f"[x, y, z] {self.u}")

    def pair(self, value, path: str, expected: str) -> list[float]:
        """Two finite numbers (a field of view, focal lengths, a sensor's size)."""
        if not isinstance(value, (list, tuple)):
            raise self.wrong_type(value, path, expected)
        if len(value) != 2:
            raise self.error(path, f"{show(value)} has {len(value)} value{'s' * (len(value) != 1)}", expected)
        return [self.number(x, f"{path}[{i}]", expected) for i, x in enumerate(value)]
