"""Atomic output files: a result is either complete on disk or absent.

Every file sdrectl writes for a user (JSON, Markdown, CSV, figures) goes
through these helpers.  Each writes to a temporary file in the destination's
directory, flushes it to disk and then ``os.replace``-s it over the
destination, so an interrupted run, a full disk or a signal never leaves a
truncated file that looks complete, and a reader never sees half a file.

A run that writes several files into one directory also uses

* :func:`locked_directory`: an exclusive ``flock`` on ``DIR/.sdrectl.lock``
  (removed when the run ends), so that a second run into the same
  directory fails at once (:class:`DirectoryBusyError`) instead of mixing
  its files with the first;
* :func:`staged_outputs`: the files are written into a hidden staging
  directory inside ``DIR`` and moved in only when all of them exist.  The
  move removes the previous *commit record* (``metrics.json`` for
  ``sdrectl reproduce``) first, then moves the new files in, deletes the
  outputs of earlier runs that this run did not produce, and moves the new
  commit record in last.  So the directory holds either one complete run,
  with its commit record listing its files, or (while a run commits or
  after it was killed during the commit) no commit record at all; an
  interrupted run leaves the previous results untouched.
"""

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, Callable, Iterator

if TYPE_CHECKING:
    import fcntl
    from matplotlib.figure import Figure

    from ._typing import StrPath        # for mypy only: _io imports no numpy
else:
    try:
        import fcntl
    except ImportError:         # pragma: no cover - Windows: no locking
        fcntl = None

__all__ = ["atomic_path", "atomic_write_text", "atomic_write_bytes",
           "atomic_write_json", "atomic_savefig", "locked_directory",
           "staged_outputs", "DirectoryBusyError", "LOCK_FILE"]

LOCK_FILE = ".sdrectl.lock"
"""Name of the lock file :func:`locked_directory` keeps in a directory."""

_STAGING_PREFIX = ".sdrectl-staging-"


def _current_umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: "StrPath") -> Iterator[str]:
    """Yield a temporary path beside `path`; move it into place on success.

    The temporary name starts with ``.`` and ends like `path` (so tools that
    look at the suffix, such as matplotlib's ``savefig``, still work).  On
    any exception the temporary file is removed and `path` is untouched.

    Examples
    --------
    >>> import os, tempfile
    >>> from sdrectl._io import atomic_path
    >>> d = tempfile.mkdtemp()
    >>> with atomic_path(os.path.join(d, 'a.txt')) as tmp:
    ...     _ = open(tmp, 'w').write('done')
    >>> open(os.path.join(d, 'a.txt')).read(), sorted(os.listdir(d))
    ('done', ['a.txt'])
    """
    path = os.fspath(path)
    directory, base = os.path.split(os.path.abspath(path))
    root, ext = os.path.splitext(base)
    fd, tmp = tempfile.mkstemp(prefix=f".{root}.", suffix=f".tmp{ext}",
                               dir=directory)
    os.close(fd)
    try:
        yield tmp
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        # mkstemp makes the file private (0600); give it the mode an
        # ordinary open() would have
        os.chmod(tmp, 0o666 & ~_current_umask())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_bytes(path: "StrPath", data: bytes) -> None:
    """Write `data` (bytes) to `path` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def atomic_write_text(path: "StrPath", text: str, encoding: str = "utf-8"
                      ) -> None:
    """Write `text` to `path` atomically."""
    atomic_write_bytes(path, text.encode(encoding))


def atomic_write_json(path: "StrPath", document: Any, **kwargs: Any) -> None:
    """Serialise `document` first, then write it atomically (indent 2)."""
    kwargs.setdefault("indent", 2)
    atomic_write_text(path, json.dumps(document, **kwargs) + "\n")


def atomic_savefig(fig: "Figure", path: "StrPath", **kwargs: Any) -> None:
    """``fig.savefig(path, **kwargs)`` through a temporary file."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **kwargs)


_held: dict[str, int] = {}
"""Directories this process holds locked: real path -> nesting depth."""


class DirectoryBusyError(BlockingIOError):
    """Another process holds the lock of an output directory."""


def _same_file(fd, path):
    try:
        return os.path.samestat(os.fstat(fd), os.stat(path))
    except FileNotFoundError:
        return False


def _lock(path, lock_path):
    """An fd of `lock_path` holding its ``flock``; DirectoryBusyError."""
    while True:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        if fcntl is None:
            return fd
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
            os.close(fd)
            raise DirectoryBusyError(
                f"another sdrectl run (pid {holder or '?'}) is writing "
                f"to {path!r}; wait for it to finish or choose another "
                "output directory") from None
        except BaseException:
            os.close(fd)
            raise
        # The holder before us removes the file as it lets go: a lock on a
        # file no longer at `lock_path` locks nothing, so try again.
        if _same_file(fd, lock_path):
            return fd
        os.close(fd)


@contextmanager
def locked_directory(path: "StrPath") -> Iterator[None]:
    """Hold an exclusive lock on the existing directory `path`; fail fast.

    The lock is an ``flock`` on ``path/.sdrectl.lock``, which records the
    holder's pid and is removed when the lock is let go (a failed run
    leaves nothing behind); the kernel releases the lock when the holder
    exits, however it exits, so a killed run (which leaves the file) never
    leaves a stale lock.  Within one process the lock is re-entrant (a
    function that locks may call another).

    Raises
    ------
    DirectoryBusyError
        If another process holds the lock.

    Examples
    --------
    >>> import os, tempfile
    >>> from sdrectl._io import locked_directory, LOCK_FILE
    >>> d = tempfile.mkdtemp()
    >>> with locked_directory(d):
    ...     with locked_directory(d):      # the same process: re-entrant
    ...         holder = open(os.path.join(d, LOCK_FILE)).read()
    >>> int(holder) == os.getpid(), os.listdir(d)
    (True, [])
    """
    key = os.path.realpath(path)
    if key in _held:            # re-entrant within one process
        _held[key] += 1
        try:
            yield
        finally:
            _held[key] -= 1
        return
    lock_path = os.path.join(path, LOCK_FILE)
    fd = _lock(path, lock_path)
    try:
        if fcntl is not None:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        _held[key] = 1
        try:
            yield
        finally:
            del _held[key]
            # removed while still locked, and only if it is still ours
            if fcntl is not None and _same_file(fd, lock_path):
                os.unlink(lock_path)
    finally:
        os.close(fd)


def _fsync_directory(path):
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:             # pragma: no cover - platforms without it
        return
    try:
        os.fsync(fd)
    except OSError:             # pragma: no cover
        pass
    finally:
        os.close(fd)


def _commit(stage, out_dir, record, is_output):
    names = set(os.listdir(stage))
    if record not in names:
        raise FileNotFoundError(
            f"the run wrote no {record!r}: nothing committed to {out_dir!r}")
    target = os.path.join(out_dir, record)
    if os.path.lexists(target):
        os.unlink(target)
        _fsync_directory(out_dir)
    for name in sorted(names - {record}):
        os.replace(os.path.join(stage, name), os.path.join(out_dir, name))
    for name in os.listdir(out_dir):
        if name not in names and is_output(name):
            path = os.path.join(out_dir, name)
            if os.path.isfile(path) or os.path.islink(path):
                os.unlink(path)
    os.replace(os.path.join(stage, record), target)
    _fsync_directory(out_dir)


@contextmanager
def staged_outputs(out_dir: "StrPath", record: str,
                   is_output: Callable[[str], bool] = lambda name: False
                   ) -> Iterator[str]:
    """Yield a staging directory; move its files into `out_dir` on success.

    Hold :func:`locked_directory` on `out_dir` around this.

    Parameters
    ----------
    out_dir : str
        Existing output directory.
    record : str
        File name of the commit record, which the block must write into the
        staging directory; it is moved last.
    is_output : callable, optional
        ``is_output(name)`` is true for the names of files that a run of
        this kind writes: those in `out_dir` that this run did not write are
        deleted at the commit, so that no stale output sits beside the new
        ones.

    Examples
    --------
    >>> import os, tempfile
    >>> from sdrectl._io import staged_outputs, atomic_write_text
    >>> d = tempfile.mkdtemp()
    >>> atomic_write_text(os.path.join(d, 'old.txt'), 'stale')
    >>> with staged_outputs(d, 'record.json', lambda n: n.endswith('.txt')) as s:
    ...     atomic_write_text(os.path.join(s, 'new.txt'), 'x')
    ...     atomic_write_text(os.path.join(s, 'record.json'), '{}')
    >>> sorted(os.listdir(d))
    ['new.txt', 'record.json']
    """
    for name in os.listdir(out_dir):        # left by a killed run
        if name.startswith(_STAGING_PREFIX):
            shutil.rmtree(os.path.join(out_dir, name), ignore_errors=True)
    stage = tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=out_dir)
    try:
        try:
            yield stage
        except OSError as exc:
            if exc.filename is None and exc.errno is not None:
                # a write error without a name (matplotlib's, for one):
                # name the staging directory, so callers can say where
                raise OSError(exc.errno, exc.strerror, stage) from exc
            raise
        _commit(stage, out_dir, record, is_output)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
