#!/usr/bin/env python
"""Execute the tutorials for the documentation site.

The site shows each tutorial with its outputs and plots.  It does not run
the notebooks while it builds (the test suite already runs each of them
once, with nbmake); it renders the executed copies this script writes::

    python tools/execute_tutorials.py                 # all, full versions
    python tools/execute_tutorials.py 05 06           # some of them
    python tools/execute_tutorials.py --quick 06      # SDRECTL_QUICK=1 versions
    python tools/execute_tutorials.py --text-only 06  # after a change to text only

Each ``tutorials/NN_*.ipynb`` (committed without outputs) is executed top to
bottom in a fresh kernel, in ``tutorials/`` as its working directory, and
written with its outputs to ``docs/tutorials/NN_*.ipynb``; its metadata
records how (``sdrectl_execution``: quick or full, the sdrectl version).
``tests/test_tutorials.py`` fails while an executed copy's cells differ
from its tutorial's script, so a tutorial edited without running this
script again cannot publish stale outputs.
"""

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = ROOT / "tutorials"
EXECUTED = ROOT / "docs" / "tutorials"


def execute(source, quick, timeout):
    import nbformat
    from nbclient import NotebookClient
    sys.path.insert(0, str(ROOT))
    import sdrectl
    nb = nbformat.read(source, as_version=4)
    env = {"SDRECTL_QUICK": "1" if quick else "0", "OPENBLAS_NUM_THREADS": "1",
           "MPLBACKEND": "module://matplotlib_inline.backend_inline",
           "PYTHONPATH": os.pathsep.join(
               [str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p])}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)   # the kernel inherits this process's environment
    try:
        NotebookClient(nb, timeout=timeout, kernel_name="python3",
                       resources={"metadata": {"path": str(TUTORIALS)}}).execute()
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    nb.metadata["sdrectl_execution"] = {
        "mode": "quick (SDRECTL_QUICK=1)" if quick else "full",
        "sdrectl": sdrectl.__version__,
        "by": "tools/execute_tutorials.py"}
    return nb


def refresh_text(source, executed):
    """The executed copy with the text cells of `source`: only when every
    code cell is unchanged, so the outputs still belong to the code."""
    import nbformat
    nb = nbformat.read(source, as_version=4)
    old = nbformat.read(executed, as_version=4)
    new_code = [c for c in nb.cells if c.cell_type == "code"]
    old_code = [c for c in old.cells if c.cell_type == "code"]
    if [c.source for c in new_code] != [c.source for c in old_code]:
        raise SystemExit(f"{source.name}: code cells changed since it was executed; "
                         "run it again (without --text-only)")
    for new, ran in zip(new_code, old_code):
        new.outputs, new.execution_count = ran.outputs, ran.execution_count
        new.metadata = ran.metadata
    nb.metadata = old.metadata          # the kernel's and how it was run
    return nb


def main(argv=None):
    import nbformat
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("which", nargs="*",
                        help="tutorial numbers or names (default: all)")
    parser.add_argument("--quick", action="store_true",
                        help="run the short versions the test suite runs")
    parser.add_argument("--text-only", action="store_true",
                        help="take the text cells of the tutorials into their "
                             "executed copies without running them (refused "
                             "if a code cell changed)")
    parser.add_argument("--timeout", type=float, default=3600,
                        help="seconds per cell (default 3600)")
    args = parser.parse_args(argv)
    sources = sorted(TUTORIALS.glob("[0-9][0-9]_*.ipynb"))
    if args.which:
        sources = [s for s in sources
                   if any(s.name.startswith(w) or s.stem == w for w in args.which)]
        if not sources:
            parser.error(f"no tutorial matches {args.which}")
    EXECUTED.mkdir(exist_ok=True)
    for source in sources:
        start = time.perf_counter()
        nb = (refresh_text(source, EXECUTED / source.name) if args.text_only
              else execute(source, args.quick, args.timeout))
        nbformat.write(nb, EXECUTED / source.name)
        done = "text refreshed" if args.text_only else "executed"
        print(f"{source.name}: {done} in {time.perf_counter() - start:.0f} s "
              f"-> {(EXECUTED / source.name).relative_to(ROOT)}")


if __name__ == "__main__":
    main()
