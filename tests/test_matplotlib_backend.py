"""Importing ej_drake leaves matplotlib alone (issue 16).

A notebook shows ``plt`` figures inline through the backend Jupyter chose
(``module://matplotlib_inline.backend_inline``). A library that calls
``matplotlib.use`` or imports ``pyplot`` at import time switches it, and
``plt.show()`` then shows nothing. The library draws with
``matplotlib.figure.Figure`` (``ej_drake.viz.plots.figure``) instead.
"""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import ej_drake

PACKAGE = Path(ej_drake.__file__).resolve().parent
INLINE = "module://matplotlib_inline.backend_inline"

IMPORT_EVERYTHING = r"""
import importlib, json, pkgutil, sys
import matplotlib
import ej_drake

before = dict.__getitem__(matplotlib.rcParams, "backend")
names = [m.name for m in pkgutil.walk_packages(ej_drake.__path__, "ej_drake.")]
for name in names:
    importlib.import_module(name)
print(json.dumps({
    "file": ej_drake.__file__,
    "modules": names,
    "before": before,
    "after": dict.__getitem__(matplotlib.rcParams, "backend"),
    "pyplot": "matplotlib.pyplot" in sys.modules,
}))
"""


def test_importing_every_module_keeps_the_backend(tmp_path):
    env = dict(os.environ, MPLBACKEND=INLINE, PYTHONPATH=str(PACKAGE.parent))
    # cwd outside the checkout: `python -c` puts the cwd first on sys.path, which would
    # import the source tree instead of the package this test process imported.
    proc = subprocess.run(
        [sys.executable, "-c", IMPORT_EVERYTHING],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert Path(got["file"]).resolve().parent == PACKAGE, got["file"]
    # Every subpackage was walked (a walk that stopped early would prove nothing).
    for expected in (
        "ej_drake.viz.plots",
        "ej_drake.cli.main",
        "ej_drake.sweep.figures",
        "ej_drake.report.assemble",
    ):
        assert expected in got["modules"], f"{expected} was not imported: {got['modules']}"
    assert got["before"] == INLINE, got["before"]
    assert got["after"] == INLINE, (
        f"importing ej_drake changed matplotlib's backend from {INLINE} to {got['after']}"
    )
    assert not got["pyplot"], "importing ej_drake imported matplotlib.pyplot"


def _offending_calls(path: Path) -> list:
    """``matplotlib.use(...)`` calls and ``pyplot`` imports anywhere in a source file
    (also inside functions, which the import test does not run)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.startswith("matplotlib.pyplot")]
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if mod.startswith("matplotlib.pyplot") or (
                mod == "matplotlib" and any(a.name == "pyplot" for a in node.names)
            ):
                found.append(f"from {mod} import ...")
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "use"
            and isinstance(node.func.value, ast.Name)
            and node.func.value.id in ("matplotlib", "mpl")
        ):
            found.append(f"{node.func.value.id}.use(...)")
    return [f"{path.relative_to(PACKAGE.parent)}:{x}" for x in found]


def test_no_source_file_uses_pyplot_or_sets_the_backend():
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 50, len(files)
    bad = [x for f in files for x in _offending_calls(f)]
    assert not bad, "the library must draw with matplotlib.figure.Figure: " + ", ".join(bad)
