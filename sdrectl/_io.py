"""Atomic output files: a result is either complete on disk or absent.

Every file sdrectl writes for a user (JSON, Markdown, CSV, figures) goes
through these helpers.  Each writes to a temporary file in the destination's
directory, flushes it to disk and then ``os.replace``-s it over the
destination, so an interrupted run, a full disk or a signal never leaves a
truncated file that looks complete, and a reader never sees half a file.
"""

import json
import os
import tempfile
from contextlib import contextmanager

__all__ = ["atomic_path", "atomic_write_text", "atomic_write_bytes",
           "atomic_write_json", "atomic_savefig"]


def _current_umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path):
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


def atomic_write_bytes(path, data):
    """Write `data` (bytes) to `path` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def atomic_write_text(path, text, encoding="utf-8"):
    """Write `text` to `path` atomically."""
    atomic_write_bytes(path, text.encode(encoding))


def atomic_write_json(path, document, **kwargs):
    """Serialise `document` first, then write it atomically (indent 2)."""
    kwargs.setdefault("indent", 2)
    atomic_write_text(path, json.dumps(document, **kwargs) + "\n")


def atomic_savefig(fig, path, **kwargs):
    """``fig.savefig(path, **kwargs)`` through a temporary file."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **kwargs)
