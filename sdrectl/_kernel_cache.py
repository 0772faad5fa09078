"""Whether numba's cache already holds sdrectl's kernels (without importing numba).

A parent process about to start workers compiles the kernels first
(:func:`sdrectl.plants.rrr2.precompile_for_workers`), so that the workers
load them from numba's cache instead of each compiling them.  With a warm
cache that is a second of CPU, and the workers wait for it, for nothing.
:func:`mark_warm` records, next to numba's cache files in the package's
``__pycache__`` folders, what the cache was filled from (the kernel modules'
sizes and modification times, the numba and Python versions); :func:`is_warm`
is true while that still holds and the cache files are there.

It is only a hint: if it is wrong (say, a cache file was removed by hand),
each worker compiles what it misses itself, which is slower but correct.
It is off (never warm) when ``NUMBA_CACHE_DIR`` moves the cache elsewhere.

numba's cache also has a blind spot: it checks each kernel against its own
source file only, and a kernel that calls a kernel of another module has
that one compiled into it.  Edit ``_small_linalg.py`` and the warm Riccati
step of ``_numba_kernels.py`` would still load the old code from the cache.
:func:`discard_stale`, which every kernel module calls as it is imported,
records the kernel sources the cache files were compiled from and removes
all of them (every kernel module's) when any source has changed since.
"""

import importlib.metadata
import importlib.util
import json
import os
import sys

_PACKAGE = os.path.dirname(os.path.abspath(__file__))

_KERNEL_SOURCES = ("_small_linalg.py", "_numba_kernels.py",
                   "_numba_diagnostics.py",
                   os.path.join("plants", "_rrr2_numba.py"),
                   os.path.join("plants", "_rrr2_generated.py"))
"""The modules with ``@numba.njit(cache=True)`` kernels, from the package."""

PRECOMPILE_GROUPS = (
    ("small dense linear algebra", "sdrectl._small_linalg", "precompile"),
    ("warm-started Riccati solver", "sdrectl._numba_kernels", "precompile"),
    ("2-RRR plant", "sdrectl.plants._rrr2_numba", "precompile"),
    ("pointwise diagnostics", "sdrectl.diagnostics", "_precompile"),
)
"""Every kernel group: its name, its module and the module's entry point
that compiles (or loads) it; ``sdrectl precompile`` and
:func:`sdrectl.plants.rrr2.precompile_for_workers` run them all."""

_MARK = os.path.join(_PACKAGE, "__pycache__", "sdrectl-kernels-cached.json")
_SOURCES_RECORD = os.path.join(_PACKAGE, "__pycache__",
                               "sdrectl-kernel-sources.json")
_checked = False


def _sources():
    """``{kernel source: [size, mtime_ns]}``, or None if one is missing."""
    sources = {}
    try:
        for name in _KERNEL_SOURCES:
            stat = os.stat(os.path.join(_PACKAGE, name))
            sources[name] = [stat.st_size, stat.st_mtime_ns]
    except OSError:
        return None
    return sources


def _state():
    """What the cache depends on, or None if it cannot be told."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    try:
        numba_version = importlib.metadata.version("numba")
    except importlib.metadata.PackageNotFoundError:
        return None
    sources = _sources()
    if sources is None:
        return None
    return {"numba": numba_version, "python": sys.version,
            "slycot": importlib.util.find_spec("slycot") is not None,
            "sources": sources}


def _cache_files(name):
    """numba's cache files (index and data) of kernel source `name`, or
    None if its ``__pycache__`` folder cannot be read."""
    folder, module = os.path.split(os.path.join(_PACKAGE, name))
    stem = os.path.splitext(module)[0] + "."
    cache = os.path.join(folder, "__pycache__")
    try:
        entries = os.listdir(cache)
    except OSError:
        return None
    return [os.path.join(cache, e) for e in entries
            if e.startswith(stem) and e.endswith((".nbi", ".nbc"))]


def _cache_files_present():
    for name in _KERNEL_SOURCES:
        files = _cache_files(name)
        if not files or not any(f.endswith(".nbi") for f in files):
            return False
    return True


def _write_json(path, value):
    """Write `value` to `path` atomically; False if the folder is
    read-only."""
    temporary = f"{path}.{os.getpid()}.tmp"
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(temporary, "w", encoding="utf-8") as f:
            json.dump(value, f)
        os.replace(temporary, path)
    except OSError:
        try:
            os.remove(temporary)
        except OSError:
            pass
        return False
    return True


def discard_stale():
    """Remove numba's cache files of every kernel module if any kernel
    source differs from the sources they were compiled from.

    Checks once per process; what the files were compiled from is taken to
    be the sources recorded at the last check (no record: unknown, so any
    files are removed).  Returns the number of files removed.  Does nothing
    when ``NUMBA_CACHE_DIR`` moves the cache elsewhere, or where the
    package folder is read-only (there numba keeps its cache in a user
    folder, and the sources do not change in place).
    """
    global _checked
    if _checked:
        return 0
    _checked = True
    sources = _sources()
    if sources is None or os.environ.get("NUMBA_CACHE_DIR"):
        return 0
    try:
        with open(_SOURCES_RECORD, encoding="utf-8") as f:
            recorded = json.load(f)
    except (OSError, ValueError):
        recorded = None
    if recorded == sources:
        return 0
    stale: list[str] = []
    for name in _KERNEL_SOURCES:
        stale += _cache_files(name) or []
    removed = 0
    for path in stale:
        try:
            os.remove(path)
            removed += 1
        except OSError:
            pass
    _write_json(_SOURCES_RECORD, sources)
    return removed


def is_warm():
    """True if :func:`mark_warm` was called for the kernels as they are now."""
    state = _state()
    if state is None:
        return False
    try:
        with open(_MARK, encoding="utf-8") as f:
            marked = json.load(f)
    except (OSError, ValueError):
        return False
    return marked == state and _cache_files_present()


def mark_warm():
    """Record that every kernel group was just compiled or loaded.

    Returns True if the record was written (the folder may be read-only).
    """
    state = _state()
    if state is None:
        return False
    return _write_json(_MARK, state)
