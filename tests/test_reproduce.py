"""``ej-drake reproduce``: the machinery (a stand-in paper, fast) and the real run (slow).

The stand-in paper returns one claim that holds and one that does not, writes a
figure and names a short replay through the ``replay_specs`` hook, so every
output and exit code is checked without running a paper's experiments.
"""

import json
import shutil
import sys
import time
import types

import pytest

from ej_drake.experiments import reproduce as rp
from ej_drake.experiments.artifacts import ReplaySpec
from ej_drake.experiments.claims import Claim

COLUMNS = "| id | statement | paper value | ours | unit | threshold | holds | note |"


def _fake_module(name, fail=False, hook=True):
    mod = types.ModuleType(name)

    def run(out, progress=True):
        if fail:
            raise RuntimeError("stand-in experiment broke")
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots()
        ax.plot([0, 1], [0, 1])
        fig.savefig(out / "fig1_line.png")
        plt.close(fig)
        return [
            Claim("fake.good", "fake", "a claim that holds", "1", 1.0, "-", "<= 1", True),
            Claim("fake.bad", "fake", "a claim that does not", "1", 2.0, "-", "<= 1", False,
                  note="reported, not re-tuned"),
        ]

    mod.run_fake = run
    if hook:
        mod.replay_specs = lambda: [ReplaySpec("step", "single_joint_step", duration=0.2,
                                               caption="stand-in replay")]
    sys.modules[name] = mod
    return mod


@pytest.fixture
def fake_paper(monkeypatch):
    _fake_module("ej_fake_paper")
    monkeypatch.setattr(rp, "PAPERS", {"fake": ("ej_fake_paper", "run_fake")})
    yield
    sys.modules.pop("ej_fake_paper", None)


def test_reproduce_writes_claims_report_replay_and_diagram(fake_paper, tmp_path, capsys):
    assert rp.reproduce("fake", tmp_path) == 0, "claims that do not hold must not fail the run"
    claims = json.loads((tmp_path / "claims.json").read_text())
    assert [c["id"] for c in claims] == ["fake.good", "fake.bad"], claims
    report = (tmp_path / "report.md").read_text()
    assert COLUMNS in report, report
    assert "| fake.bad |" in report and "**no**" in report and "reported, not re-tuned" in report
    assert "1 of 2 claims hold" in report, report
    assert "![fig1_line](fake/fig1_line.png)" in report, report
    html = tmp_path / "fake" / "replays" / "step.html"
    assert html.is_file() and html.stat().st_size > 1e6, html
    assert "(fake/replays/step.html)" in report
    if shutil.which("dot"):  # Graphviz draws the Diagram; without it the .dot is linked
        png = tmp_path / "fake" / "diagrams" / "step.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        assert "(fake/diagrams/step.png)" in report
    else:
        assert (tmp_path / "fake" / "diagrams" / "step.dot").is_file()
        assert "(fake/diagrams/step.dot)" in report
    art = json.loads((tmp_path / "fake" / "artifacts.json").read_text())
    assert art["claims"] == 2 and art["held"] == 1 and not art["error"], art
    err = capsys.readouterr().err
    assert "reproduce [" in err and "100%" in err, f"no overall progress bar on stderr:\n{err}"


def test_strict_exits_1_when_a_claim_does_not_hold(fake_paper, tmp_path):
    assert rp.reproduce("fake", tmp_path, strict=True) == rp.EXIT_STRICT == 1


def test_an_experiment_error_is_reported_and_exits_nonzero(monkeypatch, tmp_path):
    _fake_module("ej_fake_good", hook=False)
    _fake_module("ej_fake_broken", fail=True)
    monkeypatch.setattr(rp, "PAPERS", {"broken": ("ej_fake_broken", "run_fake"),
                                       "good": ("ej_fake_good", "run_fake")})
    try:
        code = rp.reproduce("all", tmp_path)
    finally:
        sys.modules.pop("ej_fake_good", None)
        sys.modules.pop("ej_fake_broken", None)
    assert code == rp.EXIT_ERROR and code not in (0, 1, 2), code
    report = (tmp_path / "report.md").read_text()
    assert "stand-in experiment broke" in report, "the error is not in the report"
    # The paper after the broken one still ran and its claims are reported.
    assert "| fake.good |" in report, report
    # `all` draws every shipped scenario's Diagram (a .dot file without Graphviz).
    suffix = ".png" if shutil.which("dot") else ".dot"
    assert (tmp_path / "diagrams" / f"single_joint_step{suffix}").is_file()


def test_report_keeps_other_papers_results(fake_paper, tmp_path):
    assert rp.reproduce("fake", tmp_path) == 0
    first = json.loads((tmp_path / "fake" / "artifacts.json").read_text())["started"]
    time.sleep(1.1)
    assert rp.reproduce("fake", tmp_path) == 0
    art = json.loads((tmp_path / "fake" / "artifacts.json").read_text())
    assert art["started"] != first, "the paper's folder was not refreshed"
    assert len(json.loads((tmp_path / "claims.json").read_text())) == 2, "claims duplicated"


def test_cli_rejects_an_unknown_paper():
    from ej_drake.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--paper", "nobody"])
    assert exc.value.code == 2


def test_diagram_picture_without_dot_writes_the_dot_file(tmp_path, monkeypatch):
    import shutil

    from conftest import require_tool

    from ej_drake.scenario import build_scenario, load_scenario, scenarios_dir
    from ej_drake.viz.diagram_graph import save_diagram_picture

    require_tool("dot", "apt-get install graphviz")
    diagram = build_scenario(load_scenario(scenarios_dir() / "single_joint_step.yaml")).diagram
    pic = save_diagram_picture(diagram, tmp_path / "with_dot")
    assert pic.png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and pic.svg.read_text().count("<svg")
    monkeypatch.setattr(shutil, "which", lambda name: None)
    pic = save_diagram_picture(diagram, tmp_path / "no_dot")
    assert pic.png is None and "graphviz" in pic.note.lower(), pic
    assert "digraph" in pic.dot.read_text() and "controller" in pic.dot.read_text()


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_reproduce_all(tmp_path):
    """The README's main job: every paper, its replays and diagrams, exit 0 (claims
    that do not hold are reported; tests/test_claims.py guards each claim). Its wall
    time is a benchmark's business, not a test's."""
    code = rp.reproduce("all", tmp_path)
    assert code == 0, f"ej-drake reproduce exited {code}; see {tmp_path / 'report.md'}"
    for paper in rp.PAPERS:
        art = json.loads((tmp_path / paper / "artifacts.json").read_text())
        assert art["claims"] > 0 and art["figures"] and art["replays"], (paper, art)


def test_run_exaggerate_must_be_at_least_one(tmp_path, capsys):
    from ej_drake.cli.main import main

    assert main(["run", "single_joint_step", "--exaggerate", "0.5", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "single_joint_step.yaml: --exaggerate: got 0.5 (finite and >= 1)" in err, err
