"""Write outputs atomically: a crash or a bad run never leaves a half-written file or
destroys what the user had.

Single files (:func:`write_text`, :func:`write_bytes`, :func:`atomic_path`) are written
beside their final name and renamed onto it.  A results folder is written as a set
(:class:`OutputSet`): staged aside, then swapped in as one unit, so it never holds files
of two runs.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import functools
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
from collections.abc import Iterable
from pathlib import Path

from camplace.errors import ConfigError


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; on success move it onto ``path``.

    The temporary file lives in the same folder so the final ``os.replace`` is atomic.
    On an exception the temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix if suffix is not None else path.suffix, dir=path.parent)
    os.close(fd)
    # mkstemp makes the file private (0600); outputs get the usual permissions instead
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


# ----------------------------------------------------------------------------- output sets

#: The hidden siblings of an output folder that camplace itself makes: ``.NAME.camplace-
#: staging-PID`` (the new set being written, or, after the swap, the old one being
#: removed) and ``.NAME.camplace-old-PID`` (the old set moved aside where folders cannot
#: be exchanged).  A name says whose they are, so the next run can clear them.
_SIBLING = re.compile(r"^\.(?P<name>.+)\.camplace-(?P<kind>staging|old)-(?P<pid>[0-9]+)$")

#: Linux ``renameat2`` flag: swap two paths atomically (both must exist).
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return False  # an earlier set of this very process that did not finish
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _remove_tree(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)


def clear_stale(out) -> None:
    """Remove what an earlier run killed outright (SIGKILL, power cut) left beside ``out``.

    A staging folder of a dead process is removed.  An old set moved aside by a dead
    process is put back when ``out`` is missing (the process died between its two
    renames), else removed.  Folders of live processes are left alone: another run may
    be writing the same folder.
    """
    out = Path(out)
    parent = out.parent if str(out.parent) else Path(".")
    with contextlib.suppress(OSError):
        for entry in os.scandir(out):  # left by a run that wrote in place
            m = re.match(r"^\.camplace-staging-([0-9]+)$", entry.name)
            if m and not _pid_alive(int(m[1])):
                _remove_tree(Path(entry.path))
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return
    for entry in entries:
        m = _SIBLING.match(entry.name)
        if not m or m["name"] != out.name or _pid_alive(int(m["pid"])):
            continue
        path = Path(entry.path)
        if m["kind"] == "old" and not os.path.lexists(out):
            # the only whole copy of the previous set: put it back, never remove it
            with contextlib.suppress(OSError):
                os.rename(path, out)
            continue
        _remove_tree(path)


def _swappable(out: Path) -> bool:
    """Whether the folder ``out`` can be replaced by a sibling: its parent is writable,
    on the same file system, and no one is inside it (the working directory of this
    process: swapping it would leave the shell in a deleted folder)."""
    try:
        st, pst = out.stat(), out.parent.stat()
        cwd = Path(os.getcwd()).resolve()
    except OSError:
        return False
    real = out.resolve()
    if cwd == real or real in cwd.parents:
        return False
    return st.st_dev == pst.st_dev and os.access(out.parent, os.W_OK | os.X_OK)


#: A folder with more entries than this of the user's is more than a results folder:
#: its files are renamed in one by one instead of linked into a new folder.
MAX_CARRIED = 1000


def _plain_folder(out: Path, owned) -> bool:
    """Whether the user's entries of ``out`` are a few files (no folders of their own):
    then a new folder holding links to them can replace it.  A folder that holds the
    user's own folders is written in place, so that no folder of theirs is re-created."""
    n = 0
    with os.scandir(out) as it:
        for entry in it:
            if any(fnmatch.fnmatchcase(entry.name, pat) for pat in owned):
                continue
            n += 1
            if n > MAX_CARRIED or entry.is_dir(follow_symlinks=False):
                return False
    return True


@functools.lru_cache(maxsize=1)
def _libc_exchange():
    """``renameat2`` from the C library, or None where it does not exist."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


def exchange(a, b) -> bool:
    """Swap two existing paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``).

    Returns False where the system or the file system cannot (then nothing changed);
    raises OSError for any other failure.
    """
    fn = _libc_exchange()
    if fn is None:
        return False
    import ctypes

    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), os.fspath(b))


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT and SIGTERM for the few milliseconds of a commit, then deliver them.

    Only the main thread can set handlers; elsewhere this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []

    def hold(signum, frame):
        pending.append(signum)

    saved = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        old = signal.getsignal(sig)
        saved[sig] = signal.SIG_DFL if old is None else old
        signal.signal(sig, hold)
    try:
        yield
    finally:
        for sig, old in saved.items():
            signal.signal(sig, old)
        if pending:
            signal.raise_signal(pending[0])  # now to the handler the caller had


class OutputSet:
    """The files of one run, written aside and then put in place as one unit.

    Every file is first written into a hidden staging folder beside ``out`` (on the same
    file system, so renames are atomic).  :meth:`commit` then hard-links into it the
    entries of the existing ``out`` that camplace did not write (any name not matching
    ``owned``: a user's ``notes.txt`` stays), swaps the two folders in one atomic step
    and removes the old one.  Until that step ``out`` holds the previous run's set,
    complete; after it, the new one.  An interrupted or failed run (an exception,
    SIGINT, SIGTERM, a full disk) removes its staging folder; one killed outright leaves
    it, and the next run on the same ``out`` removes it (:func:`clear_stale`).

    Where ``out`` cannot be swapped (it is the working directory, its parent is not
    writable or is another file system) or should not be (it holds folders of the
    user's, or more than :data:`MAX_CARRIED` of their files) the files are staged inside
    ``out`` and renamed in one by one, with SIGINT and SIGTERM held until the last: each
    file is whole and an interrupt cannot split the set, but a run killed outright in
    those milliseconds can.

    Parameters
    ----------
    out : str or os.PathLike
        The results folder (created if missing).
    owned : iterable of str
        Glob patterns of the file names camplace writes into results folders; entries
        of an existing ``out`` that match them belong to the previous set and go.
    """

    def __init__(self, out, owned: Iterable[str] = ()):
        self.out = self.given = Path(out)
        self.owned = tuple(owned)
        self.names: list[str] = []
        self.staging: Path | None = None
        self.in_place = False
        self.committed = False

    # -- writing

    def _ensure_staging(self) -> Path:
        if self.staging is not None:
            return self.staging
        out = self.out
        if os.path.lexists(out) and not out.is_dir():
            raise ConfigError(f"{out}: exists and is not a folder; expected a folder for the outputs (--out)")
        if out.is_symlink() or out.name in ("", ".", ".."):  # swap the folder itself, keep a link
            self.out = out = Path(os.path.realpath(out))
        parent = out.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            clear_stale(out)
            self.in_place = out.is_dir() and not (_swappable(out) and _plain_folder(out, self.owned))
            if self.in_place:
                staging = out / f".camplace-staging-{os.getpid()}"
            else:
                staging = parent / f".{out.name}.camplace-staging-{os.getpid()}"
            _remove_tree(staging)
            # known before it exists: an interrupt from here on must find it to remove it
            self.staging = staging
            staging.mkdir()
        except OSError as exc:
            raise OSError(exc.errno, f"cannot write a results folder there ({exc.strerror or exc})", os.fspath(self.given)) from None
        if out.is_dir() and not self.in_place:
            with contextlib.suppress(OSError):
                st = out.stat()
                os.chmod(staging, stat.S_IMODE(st.st_mode))
                if (st.st_uid, st.st_gid) != (os.geteuid(), os.getegid()):
                    os.chown(staging, st.st_uid, st.st_gid)  # the folder keeps its owner (when we may)
        return staging

    def path(self, name: str) -> Path:
        """Where to write the file ``name`` of the set now (inside the staging folder)."""
        if not name or "/" in name or name.startswith("."):
            raise ValueError(f"output name {name!r}: expected a plain file name")
        staging = self._ensure_staging()
        if name not in self.names:
            self.names.append(name)
        return staging / name

    def final(self, name: str) -> Path:
        """Where the file ``name`` will be once the set is committed (under ``out`` as
        given)."""
        return self.given / name

    def write_bytes(self, name: str, data: bytes) -> Path:
        self.path(name).write_bytes(data)
        return self.final(name)

    def write_text(self, name: str, text: str) -> Path:
        self.path(name).write_text(text, encoding="utf-8")
        return self.final(name)

    # -- committing

    def _is_owned(self, name: str) -> bool:
        return name in self.names or any(fnmatch.fnmatchcase(name, pat) for pat in self.owned)

    def _keep_foreign(self, staging: Path) -> None:
        for entry in os.scandir(self.out):
            if self._is_owned(entry.name):
                continue
            src, dst = Path(entry.path), staging / entry.name
            try:
                if entry.is_dir(follow_symlinks=False):
                    shutil.copytree(src, dst, symlinks=True, copy_function=_link_or_copy)
                else:
                    _link_or_copy(src, dst)
            except OSError as exc:
                raise OSError(
                    exc.errno,
                    f"cannot carry over {entry.name} (not written by camplace) into the new results: "
                    f"{exc.strerror or exc}; move it out of the folder",
                    str(src),
                ) from None

    def _exchange(self, staging: Path) -> None:
        """Put the staging folder at ``out``; the old set ends up at ``staging``, or at
        ``old`` where folders cannot be exchanged."""
        out = self.out
        if exchange(staging, out):
            return
        old = out.parent / f".{out.name}.camplace-old-{os.getpid()}"
        os.rename(out, old)
        os.rename(staging, out)
        os.rename(old, staging)

    def _remove_old(self, staging: Path) -> None:
        _remove_tree(staging)

    def _commit_in_place(self, staging: Path) -> None:
        """Where the folder cannot be swapped: rename the files in one by one (each
        atomic, SIGINT and SIGTERM held until the last), then drop the previous set's
        other files."""
        with signals_deferred():
            for name in self.names:
                os.replace(staging / name, self.out / name)
            for entry in os.scandir(self.out):
                if entry.name not in self.names and self._is_owned(entry.name) and not entry.is_dir(follow_symlinks=False):
                    os.unlink(entry.path)
            self.committed = True
        _remove_tree(staging)

    def commit(self) -> list[Path]:
        """Put the set in place (see the class docstring); returns the final paths."""
        staging = self._ensure_staging()
        if self.in_place:
            self._commit_in_place(staging)
        elif self.out.is_dir():
            self._keep_foreign(staging)
            with signals_deferred():
                self._exchange(staging)
                self.committed = True
            self._remove_old(staging)
        else:
            with signals_deferred():
                os.rename(staging, self.out)
                self.committed = True
        self.staging = None
        return [self.final(n) for n in self.names]

    def discard(self) -> None:
        """Remove the staging folder; ``out`` stays as it was."""
        if self.staging is not None:
            _remove_tree(self.staging)
            self.staging = None


def _link_or_copy(src, dst) -> None:
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EXDEV, errno.EMLINK, errno.EACCES):
            raise
        shutil.copy2(src, dst, follow_symlinks=False)


@contextlib.contextmanager
def output_set(out, owned: Iterable[str] = ()):
    """``with output_set(out) as s: s.write_text(...)``: commit on success, else discard."""
    s = OutputSet(out, owned)
    try:
        yield s
        s.commit()
    except OSError as exc:
        staging = s.staging
        s.discard()
        name = os.fspath(exc.filename) if exc.filename is not None else ""
        if staging is not None and name.startswith(os.fspath(staging) + os.sep):
            # the user knows the folder they asked for, not the staging one beside it
            final = os.fspath(s.final(name[len(os.fspath(staging)) + 1 :]))
            raise OSError(exc.errno, exc.strerror, final) from None
        raise
    except BaseException:
        s.discard()
        raise
