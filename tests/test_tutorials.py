"""The tutorials are tested as programs.

Each notebook in tutorials/ must be committed without outputs, and must run
top to bottom in a fresh kernel of this interpreter with short horizons
(EJ_DRAKE_TUTORIAL_FAST=1) and deprecation warnings turned into errors by a
first cell that this harness injects (the notebook cannot opt out).
"""

import json
import re
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

TUTORIALS = Path(__file__).resolve().parents[1] / "tutorials"
NOTEBOOKS = sorted(TUTORIALS.glob("*.ipynb"))
KERNEL = "ej_drake_tutorial_test"

#: The tutorials with a live Meshcat session and an inline replay.
LIVE = [
    "01_elastic_joint_basics",
    "02_giusti_id_pb",
    "03_keppler_nonlinear_springs",
    "04_ott_flexible_base",
]

STRICT_WARNINGS = "import warnings\nwarnings.simplefilter('error', DeprecationWarning)\n"


def test_there_are_tutorials():
    names = [p.name for p in NOTEBOOKS]
    for expected in (
        "01_elastic_joint_basics.ipynb",
        "02_giusti_id_pb.ipynb",
        "03_keppler_nonlinear_springs.ipynb",
        "04_ott_flexible_base.ipynb",
        "05_your_own_robot.ipynb",
        "06_robot_over_lcm.ipynb",
    ):
        assert expected in names, f"{expected} missing from tutorials/: {names}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    dirty = [
        k
        for k, c in enumerate(nb.cells)
        if c.cell_type == "code" and (c.get("outputs") or c.get("execution_count") is not None)
    ]
    assert not dirty, f"{path.name}: cells {dirty} have outputs; clear them before committing"


def _code(path):
    return [c.source for c in nbformat.read(path, as_version=4).cells if c.cell_type == "code"]


@pytest.mark.parametrize("name", LIVE)
def test_live_session_and_inline_replay(name):
    """Each of 01-04 starts pydrake's StartMeshcat and runs its scenario live with
    run_live, guarded by live_unavailable (with a printed reason), and shows its
    recording inline with replay_iframe."""
    cells = _code(TUTORIALS / f"{name}.ipynb")
    live = [c for c in cells if "StartMeshcat()" in c]
    assert live, f"{name}: no cell calls StartMeshcat()"
    assert any(
        "run_live(" in c and "live_unavailable()" in c and "live run skipped" in c for c in live
    ), f"{name}: the StartMeshcat cell has no guarded run_live"
    assert any("display(replay_iframe(" in c for c in cells), f"{name}: no inline replay"


def test_one_tutorial_has_sliders_that_are_cleaned_up():
    with_sliders = [p.stem for p in NOTEBOOKS if any("AddSlider(" in c for c in _code(p))]
    assert with_sliders, "no tutorial adds a Meshcat slider"
    for stem in with_sliders:
        text = "\n".join(_code(TUTORIALS / f"{stem}.ipynb"))
        for call in ("GetSliderValue(", "DeleteAddedControls()", "GetButtonClicks("):
            assert call in text, f"{stem}: sliders without {call}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_markdown_links_resolve(path):
    """Relative links in the markdown cells (to the docs, to other tutorials) name files."""
    nb = nbformat.read(path, as_version=4)
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    text = re.sub(r"`[^`\n]*`", "", text)
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    broken = [
        t
        for t in targets
        if not re.match(r"^[a-z][a-z0-9+.-]*:", t)
        and not (TUTORIALS / t.partition("#")[0]).exists()
    ]
    assert not broken, f"{path.name}: links to missing files {broken}"


@pytest.fixture(scope="module")
def kernel_dir(tmp_path_factory):
    """A kernelspec that runs *this* interpreter (the venv's), whatever else is installed."""
    root = tmp_path_factory.mktemp("jupyter")
    spec = root / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": "ej-drake test (" + sys.executable + ")",
                "language": "python",
            }
        )
    )
    return root


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_tutorial_runs(path, tmp_path, kernel_dir, monkeypatch):
    monkeypatch.setenv("JUPYTER_PATH", str(kernel_dir))
    monkeypatch.setenv("EJ_DRAKE_TUTORIAL_FAST", "1")
    monkeypatch.setenv("EJ_DRAKE_TUTORIAL_OUT", str(tmp_path / "out"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    nb.cells.insert(0, nbformat.v4.new_code_cell(STRICT_WARNINGS))
    client = NotebookClient(
        nb, kernel_name=KERNEL, timeout=600, resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()  # raises CellExecutionError (cell source and traceback) on any error
    text = "\n".join(
        o.get("text", "")
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "stream"
    )
    assert "fast mode" in text, f"{path.name} did not report fast mode:\n{text[:2000]}"
    if path.stem in LIVE:  # skipped with its reason, never waiting for a browser
        assert "live run skipped: fast mode" in text, f"{path.name}: no live-skip message"
        frames = [
            o
            for c in nb.cells
            if c.cell_type == "code"
            for o in c.get("outputs", [])
            if o.get("output_type") == "display_data"
            and o.get("data", {}).get("text/html", "").startswith("<div><iframe srcdoc=")
        ]
        assert frames and len(frames[0]["data"]["text/html"]) > 1e6, (
            f"{path.name}: no inline replay (an iframe with the whole page) was displayed"
        )
    if path.stem == "01_elastic_joint_basics":
        assert "sliders read once" in text and "sliders and button removed" in text, text
