"""Tests of sdrectl._optional: a missing optional package names its extra
and the command that installs it from the checkout.

A missing package is simulated with ``sys.modules[name] = None`` (import
then raises ModuleNotFoundError), so these run wherever the extras are
installed.
"""

import os
import re
import subprocess
import sys
from functools import partial

import pytest

import sdrectl
from sdrectl import _optional
from sdrectl._optional import MissingDependencyError, require

REPO = os.path.dirname(os.path.dirname(os.path.abspath(sdrectl.__file__)))
INSTALL = {extra: f'python -m pip install -e ".[{extra}]"'
           for extra in ("montecarlo", "fast")}


# distributions whose import name differs from their name on the index
IMPORT_NAMES = {"pin": "pinocchio"}


def _extras():
    tomllib = pytest.importorskip("tomllib")        # Python 3.11+
    with open(os.path.join(REPO, "pyproject.toml"), "rb") as fh:
        extras = tomllib.load(fh)["project"]["optional-dependencies"]

    def packages(extra):
        out = set()
        for req in extras[extra]:
            name = re.match(r"[A-Za-z0-9_.-]+", req).group(0)
            inner = re.fullmatch(r"sdrectl\[(\w+)\]", req)
            out |= packages(inner.group(1)) if inner else \
                {IMPORT_NAMES.get(name.lower(), name.lower())}
        return out
    return {extra: packages(extra) for extra in extras}


def _missing(monkeypatch, *names):
    for name in names:
        monkeypatch.setitem(sys.modules, name, None)


def test_require_names_the_extra_and_the_install_command(monkeypatch):
    _missing(monkeypatch, "distributed")
    with pytest.raises(MissingDependencyError) as info:
        require("distributed", "montecarlo", "a sweep on Dask")
    message = str(info.value)
    assert message.startswith("a sweep on Dask needs distributed, which is "
                              "not installed: it comes with sdrectl's "
                              "'montecarlo' extra; install it with "
                              f"{INSTALL['montecarlo']} in the sdrectl "
                              "checkout")
    assert REPO in message                  # where that checkout is
    assert "pip install sdrectl" not in message
    assert info.value.name == "distributed"
    assert info.value.extra == "montecarlo"
    assert isinstance(info.value, ImportError)


def test_available_counts_a_blocked_module_as_missing(monkeypatch):
    assert _optional.available("json")
    assert not _optional.available("sdrectl_no_such_module")
    _missing(monkeypatch, "pyarrow")
    assert not _optional.available("pyarrow")


_SITE = re.compile(r"""(?:require|missing_message)\(\s*["']([\w.]+)["'],\s*"""
                   r"""["'](\w+)["']""")


def _sites():
    found = []
    for root, _, files in os.walk(os.path.join(REPO, "sdrectl")):
        for name in files:
            if name.endswith(".py") and name != "_optional.py":
                text = open(os.path.join(root, name), encoding="utf-8").read()
                found += [(name, module, extra)
                          for module, extra in _SITE.findall(text)]
    return found


def test_every_import_site_names_an_extra_that_provides_the_package():
    extras = _extras()
    sites = _sites()
    modules = {module.partition(".")[0] for _, module, _ in sites}
    assert {"distributed", "pandas", "tqdm", "pyarrow", "numba",
            "pinocchio"} <= modules
    for where, module, extra in sites:
        assert module.partition(".")[0] in extras[extra], (where, module,
                                                           extra)


def test_no_text_suggests_installing_sdrectl_from_an_index():
    # sdrectl is not on a package index: `pip install "sdrectl[x]"` fails.
    # (README.md is rewritten by the lead and checked there.)
    pattern = re.compile(r"pip install\s+[\"']?sdrectl\[")
    bad = []
    for top in ("sdrectl", "docs", "tutorials"):
        for root, dirs, files in os.walk(os.path.join(REPO, top)):
            dirs[:] = [d for d in dirs if not d.startswith((".", "_build"))]
            for name in files:
                if name.endswith((".py", ".md", ".rst", ".ipynb", ".toml")):
                    path = os.path.join(root, name)
                    if pattern.search(open(path, encoding="utf-8").read()):
                        bad.append(os.path.relpath(path, REPO))
    assert bad == []


# --- the sites ---------------------------------------------------------------

montecarlo = pytest.importorskip("sdrectl.montecarlo")
SWEEP = dict(n=2, seed=0, reduce=montecarlo.pendulum_outputs)
BUILD = partial(montecarlo.pendulum_trial, t_final=0.05)


@pytest.mark.parametrize("missing, kwargs", [
    ("distributed", dict(workers=1, progress=False)),
    ("distributed", dict(client="tcp://127.0.0.1:1", progress=False)),
    ("pandas", dict(workers=0, progress=False)),
    ("tqdm", dict(workers=0, progress=True)),
])
def test_a_sweep_without_its_extra_says_how_to_install_it(missing, kwargs,
                                                          monkeypatch):
    _missing(monkeypatch, missing)
    with pytest.raises(MissingDependencyError,
                       match=f"needs {missing}, which is not installed: it "
                             f"comes with sdrectl's 'montecarlo' extra; "
                             f"install it with python -m pip install -e "
                             rf'"\.\[montecarlo\]"'):
        montecarlo.montecarlo(BUILD, montecarlo.pendulum_sampler, **SWEEP,
                              **kwargs)


def test_a_sweep_in_this_process_needs_no_dask(monkeypatch):
    pytest.importorskip("pandas")
    _missing(monkeypatch, "distributed", "tqdm")
    table = montecarlo.montecarlo(BUILD, montecarlo.pendulum_sampler,
                                  workers=0, progress=False, **SWEEP)
    assert table.ok.tolist() == [True, True]


def test_cli_robustness_without_dask(monkeypatch, capsys, tmp_path):
    from sdrectl.cli import main
    _missing(monkeypatch, "distributed")
    out = tmp_path / "r"
    assert main(["robustness", "--n", "1", "--t-final", "0.01", "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith("sdrectl: error: a Monte Carlo sweep on Dask "
                          "(workers=0 runs without it, in this process) "
                          "needs distributed, which is not installed: it "
                          "comes with sdrectl's 'montecarlo' extra; install "
                          f"it with {INSTALL['montecarlo']} in the sdrectl "
                          "checkout")
    assert not out.exists()                 # nothing left behind


def test_no_pyarrow_writes_the_csv_and_says_why_not_the_parquet(
        monkeypatch, tmp_path):
    pd = pytest.importorskip("pandas")
    from sdrectl.paper.robustness import ModelErrorFamily, write_outputs
    _missing(monkeypatch, "pyarrow")
    table = pd.DataFrame({"sample_id": [0], "ok": [True],
                          "failure_type": [""], "failure_message": [""]})
    with pytest.warns(RuntimeWarning,
                      match=r"runs.parquet \(runs.csv is written\) needs "
                            r"pyarrow, .* 'montecarlo' extra"):
        paths = write_outputs(table, ModelErrorFamily(), tmp_path,
                              plots=False)
    assert sorted(paths) == ["summary", "table"]
    assert sorted(os.listdir(tmp_path)) == ["runs.csv", "summary.md"]


def test_compiled_plant_without_numba_names_the_fast_extra(monkeypatch):
    from sdrectl.plants import rrr2
    from sdrectl.exceptions import SDREArgumentError
    monkeypatch.setattr(rrr2, "HAVE_NUMBA", False)
    with pytest.raises(SDREArgumentError,
                       match=r"compiled=True needs numba, .* 'fast' extra; "
                             r'install it with python -m pip install -e '
                             r'"\.\[fast\]"'):
        rrr2.elastic_2rrr(compiled=True)


def test_precompile_without_numba_names_the_install_command(monkeypatch,
                                                            capsys):
    from sdrectl import _linalg
    from sdrectl.cli import main
    monkeypatch.setattr(_linalg, "HAVE_NUMBA", False)
    monkeypatch.setattr(_linalg, "COMPILED_DEFAULT", False)
    assert main(["precompile"]) == 0
    assert f"{INSTALL['fast']} in the sdrectl checkout installs it" in \
        capsys.readouterr().out


def test_without_numba_the_package_imports_and_says_so():
    code = ("import sys\n"
            "sys.modules['numba'] = None\n"
            "from sdrectl.cli import main\n"
            "main(['precompile'])\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True, env=dict(os.environ, PYTHONPATH=REPO))
    assert proc.returncode == 0, proc.stderr
    assert INSTALL["fast"] in proc.stdout
