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


def _state():
    """What the cache depends on, or None if it cannot be told."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    try:
        numba_version = importlib.metadata.version("numba")
        sources = {}
        for name in _KERNEL_SOURCES:
            stat = os.stat(os.path.join(_PACKAGE, name))
            sources[name] = [stat.st_size, stat.st_mtime_ns]
    except (importlib.metadata.PackageNotFoundError, OSError):
        return None
    return {"numba": numba_version, "python": sys.version,
            "slycot": importlib.util.find_spec("slycot") is not None,
            "sources": sources}


def _cache_files_present():
    for name in _KERNEL_SOURCES:
        folder, module = os.path.split(os.path.join(_PACKAGE, name))
        stem = os.path.splitext(module)[0] + "."
        try:
            entries = os.listdir(os.path.join(folder, "__pycache__"))
        except OSError:
            return False
        if not any(e.startswith(stem) and e.endswith(".nbi")
                   for e in entries):
            return False
    return True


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
    temporary = f"{_MARK}.{os.getpid()}.tmp"
    try:
        with open(temporary, "w", encoding="utf-8") as f:
            json.dump(state, f)
        os.replace(temporary, _MARK)
    except OSError:
        try:
            os.remove(temporary)
        except OSError:
            pass
        return False
    return True
