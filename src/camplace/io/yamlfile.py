"""YAML files read within bounds: the reader of lab and layout files.

Nothing read can exhaust the machine: only regular files are read (a FIFO, a device or a
folder is refused before it is opened for reading), at most
:data:`~camplace.config.schema.MAX_FILE_BYTES` of them, nested at most
:data:`~camplace.config.schema.MAX_DEPTH` deep, whole numbers of at most
:data:`MAX_DIGITS` digits.  Every problem is a one-line
:class:`~camplace.errors.ConfigError` naming the file.

The YAML dialect is YAML 1.1 as PyYAML reads it, with fixes that matter for lab
files: ``1e-5`` is a number (not a string), ``1:30`` is a string (not the sexagesimal
integer 90, so ``frames: 1:30`` means what it says), ``010`` is ten (not octal eight),
and ``2024-05-01`` stays a string.  A key given twice in one mapping is an error.
``yaml`` is imported on first use.
"""

from __future__ import annotations

import functools
import os
import re
import stat
from typing import Any

from camplace.config import schema
from camplace.config.validate import show
from camplace.errors import ConfigError

__all__ = ["read_bounded", "read_text", "load_yaml", "loader_class", "MAX_DIGITS"]


def read_text(source: str, what: str = "a lab YAML file") -> str:
    """The file's text: a regular file of at most ``schema.MAX_FILE_BYTES``, UTF-8
    (a byte-order mark is skipped).

    Raises
    ------
    ConfigError
        ``<file>: <problem>; expected ...`` (``what`` names the file expected).
    """
    data = read_bounded(source, what)
    bom = b"\xef\xbb\xbf"
    skip = len(bom) if data.startswith(bom) else 0
    try:
        return data[skip:].decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{source}: byte {e.start + skip} is not UTF-8 text; expected a UTF-8 YAML file") from None


_SPECIAL = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _not_regular(mode: int) -> str:
    for test, name in _SPECIAL:
        if test(mode):
            return name
    return "not a regular file"


def read_bounded(source: str, what: str, limit: int | None = None) -> bytes:
    """The bytes of a regular file, refusing anything else or anything longer than ``limit``.

    A FIFO, a device (or a link to one) and a folder are refused without reading from
    them, and never more than ``limit`` + 1 bytes are read, so a file that grows while it
    is read cannot exhaust memory either.

    Raises
    ------
    ConfigError
        ``<file>: <problem>; expected the path of <what>``.
    """
    limit = schema.MAX_FILE_BYTES if limit is None else limit
    try:
        info = os.stat(source)
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file; expected the path of {what}") from None
    except OSError as e:
        raise ConfigError(f"{source}: cannot be read ({e.strerror}); expected {what} that can be read") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"{source}: is a folder; expected the path of {what}")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{source}: is {_not_regular(info.st_mode)}, not a file; expected the path of {what}")
    too_big = f"expected {what} of at most {limit:,} bytes"
    if info.st_size > limit:
        raise ConfigError(f"{source}: is {info.st_size:,} bytes; {too_big}")
    try:
        # O_NONBLOCK: should the path have become a FIFO since the stat, opening it must not
        # wait for a writer; the fstat below then refuses it.
        fd = os.open(source, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file; expected the path of {what}") from None
    except IsADirectoryError:
        raise ConfigError(f"{source}: is a folder; expected the path of {what}") from None
    except OSError as e:
        raise ConfigError(f"{source}: cannot be read ({e.strerror}); expected {what} that can be read") from None
    with os.fdopen(fd, "rb") as fh:
        mode = os.fstat(fh.fileno()).st_mode
        if not stat.S_ISREG(mode):
            raise ConfigError(f"{source}: is {_not_regular(mode)}, not a file; expected the path of {what}")
        try:
            data = fh.read(limit + 1)
        except OSError as e:
            raise ConfigError(f"{source}: cannot be read ({e.strerror}); expected {what} that can be read") from None
    if len(data) > limit:
        raise ConfigError(f"{source}: is more than {limit:,} bytes; {too_big}")
    return data


@functools.lru_cache(maxsize=1)
def loader_class():
    """The safe loader class (made on first use: it imports ``yaml``)."""
    import yaml

    int_tag, float_tag = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"
    dropped = {int_tag, float_tag, "tag:yaml.org,2002:timestamp"}

    class Loader(yaml.SafeLoader):
        """Safe loader: YAML 1.2 numbers, no sexagesimal or timestamps, no duplicate keys,
        nesting at most ``schema.MAX_DEPTH`` deep."""

        _depth = 0

        def compose_node(self, parent, index):
            # The composer recurses once per level: stop long before Python's recursion limit.
            self._depth += 1
            try:
                if self._depth > schema.MAX_DEPTH:
                    raise _TooDeep(self.peek_event().start_mark)
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

        yaml_implicit_resolvers = {
            first: [(tag, rx) for tag, rx in resolvers if tag not in dropped]
            for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
        }

        def construct_yaml_int(self, node):
            text = self.construct_scalar(node).replace("_", "")
            if len(text) > MAX_DIGITS:
                raise _TooLong(node.start_mark, len(text))
            sign = -1 if text.startswith("-") else 1
            digits = text.lstrip("+-")
            if digits[:2] in ("0x", "0o"):
                return sign * int(digits[2:], 16 if digits[1] == "x" else 8)
            return sign * int(digits, 10)

        def construct_mapping(self, node, deep=False):
            seen = set()
            for key_node, _ in node.value:
                if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # unhashable key: the base class reports it
                    continue
                if duplicate:
                    raise _DuplicateKey(key, key_node.start_mark)
            return super().construct_mapping(node, deep=deep)

    Loader.add_implicit_resolver(int_tag, re.compile(r"^(?:[-+]?[0-9][0-9_]*|[-+]?0x[0-9a-fA-F_]+|[-+]?0o[0-7_]+)$"), list("-+0123456789"))
    Loader.add_implicit_resolver(
        float_tag,
        re.compile(
            r"^(?:[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)(?:[eE][-+]?[0-9]+)?"
            r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
        ),
        list("-+0123456789."),
    )
    Loader.add_constructor(int_tag, Loader.construct_yaml_int)
    return Loader


class _DuplicateKey(Exception):
    def __init__(self, key, mark):
        super().__init__(key)
        self.key, self.mark = key, mark


#: Longest whole number read [digits] (Python refuses to convert more than 4,300).
MAX_DIGITS = 1000


class _TooLong(Exception):
    def __init__(self, mark, n):
        super().__init__("too long")
        self.mark, self.n = mark, n


class _TooDeep(Exception):
    def __init__(self, mark):
        super().__init__("too deep")
        self.mark = mark


def load_yaml(text: str, source: str, hint_path: bool = False, what: str = "a YAML mapping of lab settings") -> Any:
    """The data of YAML ``text`` read with the hardened loader (:func:`loader_class`).

    ``source`` starts every message and ``what`` says what was expected; ``hint_path``:
    refuse a one-line text that looks like a file name (``parse_lab("lab.yaml")``).

    Raises
    ------
    ConfigError
        Too long, too deep, a number of too many digits, a duplicate key, not YAML.
    """
    import yaml

    if len(text) > schema.MAX_FILE_BYTES:
        raise ConfigError(f"{source}: is {len(text):,} characters; expected YAML text of at most {schema.MAX_FILE_BYTES:,}")
    try:
        data = yaml.load(text, Loader=loader_class())  # noqa: S506 - a SafeLoader subclass
    except _TooDeep as e:
        raise ConfigError(
            f"{source}: line {e.mark.line + 1}: nested more than {schema.MAX_DEPTH} levels deep; expected {what}, a few levels deep"
        ) from None
    except RecursionError:  # a deep structure the depth count did not see (e.g. in a flow scalar key)
        raise ConfigError(f"{source}: nested too deeply to read; expected {what}, a few levels deep") from None
    except _TooLong as e:
        raise ConfigError(
            f"{source}: line {e.mark.line + 1}: a whole number of {e.n:,} digits; expected numbers of at most {MAX_DIGITS:,} digits"
        ) from None
    except _DuplicateKey as e:
        raise ConfigError(f"{source}: line {e.mark.line + 1}: duplicate key {show(e.key)}; expected each key once in a mapping") from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = e.problem or e.context or "unreadable"
        raise ConfigError(f"{source}: {where}not valid YAML ({problem}); expected {what}") from None
    except yaml.YAMLError as e:
        problem = " ".join(str(e).split())[:200]
        raise ConfigError(f"{source}: not valid YAML ({problem}); expected {what}") from None
    if hint_path and isinstance(data, str) and "\n" not in text.strip() and data.endswith((".yaml", ".yml")):
        raise ConfigError(f"{source}: the text {show(data)} looks like a file name; expected YAML text (use load_lab to read a file)")
    return data
