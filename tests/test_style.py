"""Formatting and lint by tools, not memory: ruff as configured in pyproject.toml."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TREES = ["ej_drake", "tests", "benchmarks", "docs"]


def _ruff() -> list[str]:
    exe = Path(sys.executable).with_name("ruff")
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("ruff")
    if found:
        return [found]
    pytest.fail("ruff is in the [test] extra; install it: pip install '.[test]'")


@pytest.mark.parametrize("args", [["check"], ["format", "--check"]], ids=["check", "format"])
def test_ruff(args):
    r = subprocess.run(
        _ruff() + args + TREES, cwd=REPO, capture_output=True, text=True, timeout=240
    )
    assert r.returncode == 0, f"ruff {' '.join(args)}:\n{r.stdout}\n{r.stderr}"
