"""``ej-drake reproduce``: the machinery (a stand-in paper, fast) and the real run (slow).

The stand-in paper returns one claim that holds and one that does not, writes a
figure and names a short replay in its Paper's ``replays``, so every
output and exit code is checked without running a paper's experiments.
"""

import json
import re
import shutil
import sys
import time
import types
from pathlib import Path

import pytest

from ej_drake.papers.claims import Claim
from ej_drake.report import reproduce as rp
from ej_drake.report.artifacts import ReplaySpec

COLUMNS = "| id | statement | paper value | ours | unit | threshold | holds | note |"


def _fake_module(name, fail=False, hook=True):
    mod = types.ModuleType(name)

    def run(out, progress=True):
        if callable(progress):
            progress("fake.good computed: 1.0 (a debug number)")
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
            Claim(
                "fake.bad",
                "fake",
                "a claim that does not",
                "1",
                2.0,
                "-",
                "<= 1",
                False,
                note="reported, not re-tuned",
                details="the numbers behind it: 2.0 > 1",
            ),
        ]

    mod.run_fake = run
    if hook:
        mod.replay_specs = lambda: [
            ReplaySpec("step", "single_joint_step", duration=0.2, caption="stand-in replay")
        ]
    sys.modules[name] = mod
    return mod


def _paper(name, module, run="run_fake"):
    """A stand-in module as a Paper (its run function and, if it has one, its
    replays)."""
    from ej_drake.papers.paper import Paper, no_replays

    return Paper(
        name=name,
        title=name,
        run=getattr(module, run),
        replays=getattr(module, "replay_specs", no_replays),
    )


@pytest.fixture
def fake_paper(monkeypatch):
    _fake_module("ej_fake_paper")
    monkeypatch.setattr(rp, "PAPERS", {"fake": _paper("fake", sys.modules["ej_fake_paper"])})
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
        png = tmp_path / "fake" / "wiring" / "step.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        assert "(fake/wiring/step.png)" in report
    else:
        assert (tmp_path / "fake" / "wiring" / "step.dot").is_file()
        assert "(fake/wiring/step.dot)" in report
    art = json.loads((tmp_path / "fake" / "artifacts.json").read_text())
    assert art["claims"] == 2 and art["held"] == 1 and not art["error"], art
    captured = capsys.readouterr()
    err, out = captured.err, captured.out
    assert "reproduce [" in err and "100%" in err, f"no overall progress bar on stderr:\n{err}"
    assert "expected" in err, f"the progress is not shown against the expected time:\n{err}"
    # The console: progress bars, one line per finished paper, the closing line; the
    # experiment's numbers and Drake's log go to the paper's log.txt.
    assert out.splitlines()[0].startswith("fake: 1 of 2 claims hold"), out
    assert len(out.splitlines()) == 2, out
    assert "debug number" not in err + out and "Meshcat listening" not in err + out, err + out
    log = (tmp_path / "fake" / "log.txt").read_text()
    assert "fake.good computed: 1.0 (a debug number)" in log, log
    assert all(line.startswith("reproduce [") for line in err.splitlines()), err
    # Details: kept in claims.json, footnotes of the paper's report, not in the top one.
    assert claims[1]["details"] == "the numbers behind it: 2.0 > 1", claims
    paper_report = (tmp_path / "fake" / "report.md").read_text()
    assert "[^fake-bad]" in paper_report and "[^fake-bad]: fake.bad: the numbers" in paper_report
    assert "the numbers behind it" not in report and "(fake/report.md)" in report, report


def relative_links(markdown: str) -> list:
    """The targets of the Markdown links and images that are relative paths (no
    scheme, no pure #anchor), without their #fragment."""
    targets = re.findall(r"!?\[[^\]]*\]\(([^)\s]+)\)", markdown)
    return [
        t.split("#")[0]
        for t in targets
        if not re.match(r"^[a-z][a-z0-9+.-]*:", t) and not t.startswith("#")
    ]


def test_every_relative_link_of_the_report_resolves(fake_paper, tmp_path):
    """report.md lives in the results folder: every relative link it has (figures,
    replays, diagrams, logs, the papers' own reports) resolves there, and it names
    the project's docs as text instead of linking into a repository it is not in."""
    assert rp.reproduce("fake", tmp_path) == 0
    for report in (tmp_path / "report.md", tmp_path / "fake" / "report.md"):
        text = report.read_text()
        links = relative_links(text)
        assert links or report.parent != tmp_path, f"no links in {report}"
        missing = [t for t in links if not (report.parent / t).exists()]
        assert not missing, f"{report}: links that do not resolve: {missing}"
        assert not re.search(r"\]\([^)]*docs/", text), "a link into the repository's docs"
        for stale in ("DESIGN.md", "MODEL_DATA", "DRAKE_NOTES", "../shared"):
            assert stale not in text, f"{report} cites {stale}"
    assert relative_links("[a](x/y.png) ![b](z.html#top) [c](https://e.org) [d](#sec)") == [
        "x/y.png",
        "z.html",
    ]


def test_report_opens_with_a_summary_per_paper_and_short_notes(fake_paper, tmp_path):
    assert rp.reproduce("fake", tmp_path) == 0
    report = (tmp_path / "report.md").read_text()
    head, _, rest = report.partition("## Claims")
    assert "## Summary" in head and "**fake** (1 of 2 hold)." in head, head
    assert "fake.bad does not hold: reported, not re-tuned." in head, head
    rows = [r for r in rest.splitlines() if r.startswith("| fake.")]
    assert len(rows) == 2 and all(len(r.split(" | ")[-1].split()) <= 60 for r in rows), rows


#: Phrases of development history, and the working notes the package does not ship.
HISTORY = re.compile(r"first version|earlier (choice|version)|was fixed|; fixed\b", re.I)
STALE = re.compile(r"DESIGN\.md|MODEL_DATA|DRAKE_NOTES|\bSTYLE\b|\.\./shared")


def test_experiment_sources_cite_no_history_and_no_working_notes():
    """The claim notes and docstrings of ej_drake/papers say what is, not how it
    came to be, and point at the repository's docs/ pages, not at working notes."""
    folder = Path(rp.__file__).parent
    for path in sorted(folder.glob("*.py")):
        text = path.read_text()
        assert not HISTORY.search(text), f"{path.name}: {HISTORY.search(text).group(0)!r}"
        assert not STALE.search(text), f"{path.name}: cites {STALE.search(text).group(0)!r}"


def test_overall_progress_is_weighted_by_expected_time(tmp_path, monkeypatch):
    """A 45 s experiment counts 30 times a 1.5 s replay; an earlier run's measured
    times in the output folder replace the defaults."""
    import io

    monkeypatch.setattr(rp, "_replay_names", lambda names: {n: ["r"] for n in names})
    monkeypatch.setattr(rp, "EXPECTED_S", {"a": 45.0, "b": 10.0})
    stages = rp.expected_stages(["a", "b"], tmp_path, diagrams=True)
    assert stages == {
        "a": 45.0,
        "a: replay r": rp.REPLAY_S,
        "b": 10.0,
        "b: replay r": rp.REPLAY_S,
        "scenario diagrams": rp.SCENARIO_DIAGRAMS_S,
    }
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "artifacts.json").write_text(
        json.dumps({"experiment_s": 20.0, "error": "", "replays": [{"name": "r", "wall_s": 0.5}]})
    )
    stages = rp.expected_stages(["a", "b"], tmp_path, diagrams=False)
    assert stages["b"] == 20.0 and stages["b: replay r"] == 0.5, stages
    stream = io.StringIO()
    overall = rp.Overall({"a": 45.0, "a: replay r": 1.5, "b": 3.5}, stream=stream)
    overall.start("a")
    overall.finish()
    assert " 90% of ~50 s expected" in stream.getvalue().splitlines()[-1], stream.getvalue()


def test_strict_exits_1_when_a_claim_does_not_hold(fake_paper, tmp_path):
    assert rp.reproduce("fake", tmp_path, strict=True) == rp.EXIT_STRICT == 1


def test_an_experiment_error_is_reported_and_exits_nonzero(monkeypatch, tmp_path):
    _fake_module("ej_fake_good", hook=False)
    _fake_module("ej_fake_broken", fail=True)
    monkeypatch.setattr(
        rp,
        "PAPERS",
        {
            "broken": _paper("broken", sys.modules["ej_fake_broken"]),
            "good": _paper("good", sys.modules["ej_fake_good"]),
        },
    )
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
    assert (tmp_path / "wiring" / f"single_joint_step{suffix}").is_file()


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
    from ej_drake.scenario.changes import with_changes

    loaded = load_scenario(scenarios_dir() / "single_joint_step.yaml")
    diagram = build_scenario(with_changes(loaded, control_stack="modular")).diagram  # as drawn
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


_WORKER_PAPER = """
import os
from ej_drake.papers.claims import Claim

def replay_specs():
    return []

def run(out, progress=True):
    if callable(progress):
        progress("{name}: step 1")
    if {fail}:
        raise RuntimeError("stand-in experiment broke in a worker")
    (out / "pid.txt").write_text(str(os.getpid()))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, {value}])
    fig.savefig(out / "fig1_line.png")
    plt.close(fig)
    return [Claim("{name}.one", "{name}", "a claim", "1", {value}, "-", "<= 1", {value} <= 1)]
"""


def _worker_papers(tmp_path, monkeypatch, fail=()):
    """Two stand-in papers as importable files (spawned workers import them anew)."""
    src = tmp_path / "src"
    src.mkdir()
    papers = {}
    for name, value in (("alpha", 0.5), ("beta", 2.0)):
        module = f"ej_worker_paper_{name}"
        (src / f"{module}.py").write_text(
            _WORKER_PAPER.format(name=name, value=value, fail=name in fail)
        )
    monkeypatch.syspath_prepend(str(src))
    for name in ("alpha", "beta"):
        import importlib

        papers[name] = _paper(name, importlib.import_module(f"ej_worker_paper_{name}"), "run")
    monkeypatch.setattr(rp, "PAPERS", papers)
    import ej_drake.report.artifacts as artifacts

    monkeypatch.setattr(artifacts, "write_scenario_pictures", lambda out: [])
    return papers


def test_papers_run_in_worker_processes_with_the_results_of_a_run_alone(tmp_path, monkeypatch):
    """--jobs 2: each paper runs in its own spawned process (its pid is not ours, nor
    the other's), and writes the claims, figures and artifacts a one-process run
    writes; the report says how many processes ran."""
    import os

    _worker_papers(tmp_path, monkeypatch)
    runs = {}
    for jobs in (1, 2):
        out = tmp_path / f"jobs{jobs}"
        assert rp.reproduce("all", out, jobs=jobs) == 0
        runs[jobs] = out
        for paper in ("alpha", "beta"):
            art = json.loads((out / paper / "artifacts.json").read_text())
            assert art["claims"] == 1 and art["figures"] == ["fig1_line.png"], (jobs, art)
            assert "step 1" in (out / paper / "log.txt").read_text()
    for paper in ("alpha", "beta"):
        one, two = (json.loads((runs[j] / paper / "claims.json").read_text()) for j in (1, 2))
        assert one == two, paper
    pids = {int((runs[2] / p / "pid.txt").read_text()) for p in ("alpha", "beta")}
    assert len(pids) == 2 and os.getpid() not in pids, pids
    assert int((runs[1] / "alpha" / "pid.txt").read_text()) == os.getpid()
    assert "2 worker processes" in (runs[2] / "report.md").read_text()
    assert "1 worker process)" in (runs[1] / "report.md").read_text()


def test_a_paper_failing_in_a_worker_is_reported_and_the_other_still_runs(
    tmp_path, monkeypatch, capsys
):
    _worker_papers(tmp_path, monkeypatch, fail=("alpha",))
    assert rp.reproduce("all", tmp_path / "out", jobs=2) == rp.EXIT_ERROR
    art = json.loads((tmp_path / "out" / "alpha" / "artifacts.json").read_text())
    assert "stand-in experiment broke in a worker" in art["error"]
    assert json.loads((tmp_path / "out" / "beta" / "artifacts.json").read_text())["claims"] == 1
    assert "alpha experiment failed" in capsys.readouterr().err


def test_bad_jobs_is_refused(tmp_path, capsys):
    from ej_drake.cli.main import main
    from ej_drake.errors import ScenarioError

    for bad in (0, -1, 1.5, True):
        with pytest.raises(ScenarioError, match="--jobs"):
            rp.reproduce("all", tmp_path, jobs=bad)
    assert main(["reproduce", "--jobs", "0", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--jobs" in err and ">= 1" in err, err
    assert not (tmp_path / "o").exists()


def test_overall_progress_with_stages_side_by_side(tmp_path):
    """Two stages at once (papers in workers): each advances its own share, and
    finishing one neither resets the other nor moves the bar back."""
    import io

    overall = rp.Overall({"a": 10.0, "b": 30.0}, stream=io.StringIO())
    overall.start("a")
    overall.start("b")
    overall.within(0.5, stage="a")
    overall.within(0.5, stage="b")
    shown = overall.done + sum(overall.stages[k] * r[1] for k, r in overall._running.items())
    assert shown == 20.0
    overall.finish("a")
    assert overall.done == 10.0 and overall._running["b"][1] == 0.5
    assert overall.current == "b"
    overall.finish()
    assert overall.done == 40.0 and not overall._running and overall.current is None


def test_the_command_lines_paper_names_are_the_papers():
    """``ej-drake reproduce --paper`` offers ej_drake.papers.NAMES (the parser does not
    import the papers); they are the papers reproduce runs, in its order."""
    from ej_drake.papers import NAMES

    assert tuple(rp.PAPERS) == NAMES
