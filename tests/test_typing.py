"""Type hints of the public API, checked with mypy.

The modules listed in ``[tool.mypy] files`` of pyproject.toml are the typed
ones: each public function and method there is fully annotated (checked
here, by inspection), and mypy passes on them at the strictness that
pyproject.toml states.  ``sdrectl/py.typed`` tells type checkers that the
package carries its own hints.
"""

import importlib
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:        # Python 3.10
    tomllib = pytest.importorskip("tomli")

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
TYPED_FILES = CONFIG["tool"]["mypy"]["files"]


def module_name(path):
    return path[:-3].replace("/", ".").removesuffix(".__init__")


TYPED_MODULES = [module_name(f) for f in TYPED_FILES]


def unannotated(func, qualname):
    """Parameters (and the return) of `func` that carry no annotation."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    missing = [f"{qualname}({p.name})" for i, p in enumerate(sig.parameters.values())
               if p.annotation is inspect.Parameter.empty
               and not (i == 0 and p.name in ("self", "cls"))]
    if sig.return_annotation is inspect.Signature.empty:
        missing.append(f"{qualname} -> ?")
    return missing


def public_callables(module):
    for name in getattr(module, "__all__", []):
        obj = getattr(module, name)
        if inspect.isclass(obj) and obj.__module__ == module.__name__:
            for attr, member in vars(obj).items():
                if inspect.isfunction(member) and (not attr.startswith("_") or attr == "__init__"):
                    yield f"{name}.{attr}", member
        elif inspect.isfunction(obj) and obj.__module__ == module.__name__:
            yield name, obj


def missing_annotations(module):
    out = []
    for qualname, func in public_callables(module):
        out += unannotated(func, f"{module.__name__}.{qualname}")
    return out


def test_typed_modules_are_public_modules():
    assert "sdrectl/riccati.py" in TYPED_FILES
    for name in TYPED_MODULES:
        importlib.import_module(name)


@pytest.mark.parametrize("name", [m for m in TYPED_MODULES if not m.split(".")[-1].startswith("_")])
def test_public_signatures_are_annotated(name):
    assert missing_annotations(importlib.import_module(name)) == []


def test_an_unannotated_function_is_detected():
    def f(x, y: int = 0):
        return x

    assert unannotated(f, "f") == ["f(x)", "f -> ?"]


def test_py_typed_is_shipped():
    assert (ROOT / "sdrectl" / "py.typed").exists()
    assert "py.typed" in CONFIG["tool"]["setuptools"]["package-data"]["sdrectl"]


@pytest.mark.slow
def test_mypy_passes_on_the_typed_modules():
    out = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-5000:] + out.stderr[-2000:]
