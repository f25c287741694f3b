"""The tutorials are tested as programs.

Each notebook in tutorials/ must be committed without outputs, and must run
top to bottom in a fresh kernel of this interpreter with short horizons
(EJ_DRAKE_TUTORIAL_FAST=1) and deprecation warnings turned into errors by a
first cell that this harness injects (the notebook cannot opt out).
"""

import json
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

TUTORIALS = Path(__file__).resolve().parents[1] / "tutorials"
NOTEBOOKS = sorted(TUTORIALS.glob("*.ipynb"))
KERNEL = "ej_drake_tutorial_test"

STRICT_WARNINGS = (
    "import warnings\n"
    "warnings.simplefilter('error', DeprecationWarning)\n"
)


def test_there_are_tutorials():
    names = [p.name for p in NOTEBOOKS]
    for expected in ("01_elastic_joint_basics.ipynb", "02_giusti_id_pb.ipynb",
                     "03_keppler_nonlinear_springs.ipynb", "04_ott_flexible_base.ipynb",
                     "05_your_own_robot.ipynb"):
        assert expected in names, f"{expected} missing from tutorials/: {names}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    dirty = [k for k, c in enumerate(nb.cells) if c.cell_type == "code"
             and (c.get("outputs") or c.get("execution_count") is not None)]
    assert not dirty, f"{path.name}: cells {dirty} have outputs; clear them before committing"


@pytest.fixture(scope="module")
def kernel_dir(tmp_path_factory):
    """A kernelspec that runs *this* interpreter (the venv's), whatever else is installed."""
    root = tmp_path_factory.mktemp("jupyter")
    spec = root / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "ej-drake test (" + sys.executable + ")",
        "language": "python",
    }))
    return root


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_tutorial_runs(path, tmp_path, kernel_dir, monkeypatch):
    monkeypatch.setenv("JUPYTER_PATH", str(kernel_dir))
    monkeypatch.setenv("EJ_DRAKE_TUTORIAL_FAST", "1")
    monkeypatch.setenv("EJ_DRAKE_TUTORIAL_OUT", str(tmp_path / "out"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    nb.cells.insert(0, nbformat.v4.new_code_cell(STRICT_WARNINGS))
    client = NotebookClient(nb, kernel_name=KERNEL, timeout=600,
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError (cell source and traceback) on any error
    text = "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                     for o in c.get("outputs", []) if o.get("output_type") == "stream")
    assert "fast mode" in text, f"{path.name} did not report fast mode:\n{text[:2000]}"
