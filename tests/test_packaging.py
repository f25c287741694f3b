"""Models and scenarios are found through the package, never the source tree."""

import re
from pathlib import Path

import ej_drake
from ej_drake.robot import models_dir, robot_names
from ej_drake.scenario import scenario_files, scenarios_dir

PACKAGE = Path(ej_drake.__file__).resolve().parent


def test_data_folders_are_inside_the_imported_package():
    for folder in (models_dir(), scenarios_dir()):
        assert folder.is_dir(), folder
    assert robot_names(), "no robots shipped"
    assert scenario_files(include_negative=True), "no scenarios shipped"
    assert (scenarios_dir() / "data" / "giusti_table4_fast.yaml").is_file()


def test_no_module_reaches_outside_the_package_by_file_path():
    """Paths built from __file__ up to the repository break installed packages."""
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text()
        if re.search(r"__file__\)?(\.resolve\(\))?\.parents?\[?[1-9]|\.\./", text):
            offenders.append(str(path.relative_to(PACKAGE)))
    assert not offenders, f"modules using repository-relative paths: {offenders}"


def test_the_wheel_ships_every_model_scenario_and_data_file(tmp_path):
    """Built as pip builds it (a wheel of the repository), whatever this environment's
    install: every robot model and spec, every scenario and its data, under the
    package (ej_drake/models, ej_drake/diagrams), and no module outside ej_drake."""
    import shutil
    import subprocess
    import sys
    import zipfile

    repo = Path(__file__).resolve().parents[1]  # the repository these tests belong to
    assert (repo / "pyproject.toml").is_file(), repo
    # Built from a clean copy: setuptools reuses a checkout's build/ folder, whose
    # stale files would hide a package missing from pyproject's list.
    src = tmp_path / "src"
    shutil.copytree(
        repo,
        src,
        ignore=shutil.ignore_patterns(
            ".git", ".venv", "build", "*.egg-info", "__pycache__", "_build", "results"
        ),
    )
    r = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(src)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    (wheel,) = tmp_path.glob("ej_drake-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for path in (repo / "models").rglob("*"):
        if path.suffix in (".urdf", ".sdf", ".yaml", ".xml") or path.name == "README.md":
            rel = "ej_drake/models/" + path.relative_to(repo / "models").as_posix()
            assert rel in names, f"{rel} not in the wheel"
    for path in (repo / "diagrams").rglob("*.yaml"):
        rel = "ej_drake/diagrams/" + path.relative_to(repo / "diagrams").as_posix()
        assert rel in names, f"{rel} not in the wheel"
    # Every module of the source package is in the wheel (a subpackage missing
    # from pyproject's packages list installs without its modules).
    for path in (repo / "ej_drake").rglob("*.py"):
        rel = path.relative_to(repo).as_posix()
        assert rel in names, f"{rel} not in the wheel (list its package in pyproject.toml)"
    tops = {n.split("/")[0] for n in names if not n.startswith("ej_drake-")}
    assert tops == {"ej_drake"}, tops
    # PEP 561 marker, and the license in the wheel's metadata.
    assert "ej_drake/py.typed" in names
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    assert "BSD-3-Clause" in zipfile.ZipFile(wheel).read(meta).decode()
    assert (repo / "LICENSE").read_text().startswith("BSD 3-Clause License")


def _ej_imports(path):
    """Every ej_drake module a source file imports (at any depth of the file)."""
    import ast

    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return {n for n in names if n == "ej_drake" or n.startswith("ej_drake.")}


def test_house_rules_on_imports():
    """The CLI is the top floor (nothing below imports it); springs and the dynamics
    core are leaf math (they import no other part of ej-drake)."""
    import ej_drake

    root = Path(ej_drake.__file__).parent
    broken = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        imports = _ej_imports(path)
        if not rel.startswith("cli/"):
            broken += [f"{rel} imports {m}" for m in imports if m.startswith("ej_drake.cli")]
        for leaf in ("springs", "dynamics"):
            if rel.startswith(f"{leaf}/"):
                broken += [
                    f"{rel} imports {m}" for m in imports if not m.startswith(f"ej_drake.{leaf}")
                ]
    assert not broken, broken


def test_every_import_follows_the_layer_contracts():
    """import-linter's contracts in pyproject.toml (the layers of docs/architecture.md,
    the papers' controllers independent of each other, no import cycle between two
    sibling modules), over every import, top level or inside a function."""
    import shutil
    import subprocess
    import sys

    repo = Path(__file__).resolve().parents[1]
    exe = Path(sys.executable).with_name("lint-imports")
    cmd = [str(exe)] if exe.is_file() else [shutil.which("lint-imports") or "lint-imports"]
    r = subprocess.run(cmd, cwd=repo, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert "Contracts: 3 kept, 0 broken." in r.stdout, r.stdout[-2000:]
