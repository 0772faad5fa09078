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
