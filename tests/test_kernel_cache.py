"""The warm-cache hint of the numba kernels (sdrectl._kernel_cache)."""

import os

import pytest

from sdrectl import _kernel_cache


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A fake package: the kernel sources and one numba index file each."""
    for name in _kernel_cache._KERNEL_SOURCES:
        path = tmp_path / name
        (path.parent / "__pycache__").mkdir(parents=True, exist_ok=True)
        path.write_text("# kernels\n")
        (path.parent / "__pycache__" / f"{path.stem}.f-1.py311.nbi").write_text("")
    monkeypatch.setattr(_kernel_cache, "_PACKAGE", str(tmp_path))
    monkeypatch.setattr(_kernel_cache, "_MARK", str(
        tmp_path / "__pycache__" / "sdrectl-kernels-cached.json"))
    monkeypatch.setattr(_kernel_cache, "_SOURCES_RECORD", str(
        tmp_path / "__pycache__" / "sdrectl-kernel-sources.json"))
    monkeypatch.setattr(_kernel_cache, "_checked", False)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    pytest.importorskip("numba")
    return tmp_path


def _edit(package):
    (package / "_numba_kernels.py").write_text("# kernels, edited\n")


def _drop_index(package):
    os.remove(package / "plants" / "__pycache__" / "_rrr2_numba.f-1.py311.nbi")


@pytest.mark.parametrize("change", [_edit, _drop_index])
def test_warm_only_after_marking_and_until_a_change(package, change):
    assert not _kernel_cache.is_warm()
    assert _kernel_cache.mark_warm()
    assert _kernel_cache.is_warm()
    change(package)
    assert not _kernel_cache.is_warm()


def test_never_warm_with_a_numba_cache_dir(package, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(package / "elsewhere"))
    assert not _kernel_cache.mark_warm()
    assert not _kernel_cache.is_warm()


def test_a_corrupt_mark_is_not_warm(package):
    assert _kernel_cache.mark_warm()
    with open(_kernel_cache._MARK, "w") as f:
        f.write("{not json")
    assert not _kernel_cache.is_warm()


def test_workers_precompile_is_skipped_only_when_warm(monkeypatch):
    pytest.importorskip("numba")
    from sdrectl import _linalg
    from sdrectl.plants import _rrr2_numba, rrr2
    if not _linalg.COMPILED_DEFAULT:
        pytest.skip("the compiled path is off here")
    calls = []
    monkeypatch.setattr(_rrr2_numba, "precompile", lambda: calls.append(1))
    monkeypatch.setattr(_kernel_cache, "mark_warm", lambda: True)
    monkeypatch.setattr(_kernel_cache, "is_warm", lambda: True)
    rrr2.precompile_for_workers(2, 2)
    assert calls == []
    monkeypatch.setattr(_kernel_cache, "is_warm", lambda: False)
    rrr2.precompile_for_workers(2, 2)
    assert calls == [1]


def _cache_files(package):
    return sorted(str(p.relative_to(package))
                  for p in package.rglob("__pycache__/*.nb[ic]"))


def _fill(package):
    """One index and one data file per kernel module, as numba writes."""
    for name in _kernel_cache._KERNEL_SOURCES:
        path = package / name
        for suffix in ("nbi", "1.nbc"):
            (path.parent / "__pycache__"
             / f"{path.stem}.f-1.py311.{suffix}").write_text("")


def _check_again(monkeypatch):
    monkeypatch.setattr(_kernel_cache, "_checked", False)
    return _kernel_cache.discard_stale()


def test_unknown_cache_files_are_discarded_once(package, monkeypatch):
    _fill(package)
    assert _kernel_cache.discard_stale() == 2 * len(
        _kernel_cache._KERNEL_SOURCES)
    assert _cache_files(package) == []
    _fill(package)                        # numba compiles from these sources
    assert _check_again(monkeypatch) == 0
    assert len(_cache_files(package)) == 2 * len(
        _kernel_cache._KERNEL_SOURCES)


def test_an_edited_source_discards_every_modules_cache(package, monkeypatch):
    """The blind spot: a kernel compiled into another module's kernel."""
    _kernel_cache.discard_stale()
    _fill(package)
    (package / "_small_linalg.py").write_text("# kernels, edited twice\n")
    assert _check_again(monkeypatch) == 2 * len(
        _kernel_cache._KERNEL_SOURCES)
    assert _cache_files(package) == []


def test_a_process_checks_once(package, monkeypatch):
    _kernel_cache.discard_stale()
    _fill(package)
    _edit(package)
    assert _kernel_cache.discard_stale() == 0      # already checked
    assert _check_again(monkeypatch) > 0


def test_nothing_is_discarded_with_a_numba_cache_dir(package, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(package / "elsewhere"))
    _fill(package)
    assert _kernel_cache.discard_stale() == 0
    assert len(_cache_files(package)) == 2 * len(
        _kernel_cache._KERNEL_SOURCES)


def test_the_kernel_modules_check_as_they_are_imported():
    import inspect
    pytest.importorskip("numba")
    from sdrectl import _numba_diagnostics, _numba_kernels, _small_linalg
    from sdrectl.plants import _rrr2_numba
    for module in (_small_linalg, _numba_kernels, _numba_diagnostics,
                   _rrr2_numba):
        assert "\ndiscard_stale()" in inspect.getsource(module)
    assert _kernel_cache._checked
