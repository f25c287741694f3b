"""The documentation: links that resolve, no references to files users never get,
scenario keys and robot parameters that match the code, and a Sphinx build with
warnings as errors.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"

#: What a user gets: the package, its models, the README, the docs, the tutorials.
SHIPPED = ["ej_drake", "models", "README.md", "docs", "tutorials"]
#: The team's working notes, which are not part of the repository.
PRIVATE_NOTES = re.compile(r"DESIGN\.md|MODEL_DATA|DRAKE_NOTES|\.\./shared|\bSTYLE(\.md|\s+\d)")
TEXT_SUFFIXES = {
    ".py",
    ".md",
    ".yaml",
    ".yml",
    ".urdf",
    ".sdf",
    ".xml",
    ".ipynb",
    ".txt",
    ".toml",
    ".css",
    ".json",
}


def markdown_files():
    """README.md and every page of docs/ (not the build output)."""
    pages = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)
    return [REPO / "README.md"] + pages


def _without_code(text: str) -> str:
    """The Markdown with fenced code blocks and inline code removed (links in code
    are examples, not links)."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def relative_links(path: Path):
    """(line-free) targets of the Markdown links and images in ``path`` that are
    neither URLs nor mail addresses."""
    targets = LINK.findall(_without_code(path.read_text()))
    return [t for t in targets if not re.match(r"^[a-z][a-z0-9+.-]*:", t)]


def github_slug(title: str) -> str:
    """GitHub's (and MyST's) anchor of a heading."""
    title = re.sub(r"`([^`]*)`", r"\1", title)
    title = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", title)
    return re.sub(r"[^\w\u4e00-\u9fff\- ]", "", title.strip().lower().replace(" ", "-"))


def anchors(path: Path) -> set:
    text = re.sub(r"^```.*?^```", "", path.read_text(), flags=re.S | re.M)
    return {github_slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.*?)\s*$", text, re.M)}


def test_the_docs_pages_exist():
    names = [
        "index",
        "architecture",
        "port_contract",
        "scalars",
        "claims",
        "models",
        "pydrake_pitfalls",
        "scenarios",
        "reliability",
        "api",
        "papers/keppler",
        "papers/ott",
        "papers/giusti",
    ]
    missing = [n for n in names if not (DOCS / f"{n}.md").is_file()]
    assert not missing, f"docs pages missing: {missing}"


@pytest.mark.parametrize("page", markdown_files(), ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_resolves(page):
    """Every relative link of README.md and docs/ names a file (or folder) of the
    repository, and an anchor into a Markdown file names one of its headings."""
    broken = []
    for target in relative_links(page):
        file, _, anchor = target.partition("#")
        dest = page if not file else (page.parent / file).resolve()
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading with the anchor '{anchor}' in {dest.name}")
    assert not broken, f"{page.relative_to(REPO)}: " + "; ".join(broken)


def test_link_check_sees_links_and_anchors(tmp_path):
    """The checker itself: it finds links outside code and reads headings' anchors."""
    page = tmp_path / "p.md"
    page.write_text(
        "# Top\n\n## The `x` part (y)\n\n[a](q.md) `[b](not.md)` [c](#top) "
        "[d](https://example.org)\n\n```\n[e](code.md)\n```\n"
    )
    assert relative_links(page) == ["q.md", "#top"]
    assert anchors(page) == {"top", "the-x-part-y"}


def _owned_files():
    for part in SHIPPED:
        root = REPO / part
        files = [root] if root.is_file() else sorted(root.rglob("*"))
        for path in files:
            rel = path.relative_to(REPO).as_posix()
            if (
                "_build" in path.parts
                or "__pycache__" in path.parts
                or not path.is_file()
                or path.suffix not in TEXT_SUFFIXES
            ):
                continue
            yield rel, path


def test_no_references_to_the_private_notes():
    """Users get the package, the models, the README, the docs and the tutorials,
    not the team's working notes: nothing there may send them to one."""
    hits = []
    for rel, path in _owned_files():
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if PRIVATE_NOTES.search(line):
                hits.append(f"{rel}:{number}: {line.strip()[:80]}")
    assert not hits, "references to notes users do not have:\n" + "\n".join(hits)


def test_the_private_notes_pattern_matches_what_it_must():
    for text in ("see DESIGN.md", "MODEL_DATA 2", "(DRAKE_NOTES)", "../shared/x", "(STYLE 1)"):
        assert PRIVATE_NOTES.search(text), text
    for text in ("LINE_STYLES = {}", "linestyle", "design", "model data"):
        assert not PRIVATE_NOTES.search(text), text


# -- the scenario reference lists every key -------------------------------------------
def _documented(page: str) -> set:
    return set(re.findall(r"`([a-z_0-9]+)`", (DOCS / page).read_text()))


def _spec_types():
    from ej_drake.controllers.baseline import MotorPd
    from ej_drake.controllers.giusti import ClassicalId, IdPb
    from ej_drake.controllers.keppler import KepplerPb
    from ej_drake.controllers.ott import OttCompliance
    from ej_drake.estimation.kalman import KinematicKalman
    from ej_drake.estimation.momentum_observer import MomentumObserverSpec
    from ej_drake.estimation.noise import SensorNoise
    from ej_drake.robot import Payload
    from ej_drake.scenario.disturbance import (
        EndEffectorTorque,
        RandomSmoothTorque,
        TorqueStep,
        TorqueSteps,
    )
    from ej_drake.scenario.driver import Lcm
    from ej_drake.scenario.environment import Obstacle, RopePendulum
    from ej_drake.scenario.probes import Probe
    from ej_drake.scenario.schema import CheckSpec, Divergence, Scenario
    from ej_drake.sweep.spec import Axis, Case, Pendulum, Sample, Sweep
    from ej_drake.trajectories import FilteredStep, Hold, ViaPoints, ViaPointsFile

    return [
        Scenario,
        Payload,
        Divergence,
        CheckSpec,
        Lcm,
        RopePendulum,
        Obstacle,
        EndEffectorTorque,
        RandomSmoothTorque,
        TorqueSteps,
        TorqueStep,
        Probe,
        MotorPd,
        KepplerPb,
        OttCompliance,
        IdPb,
        ClassicalId,
        KinematicKalman,
        MomentumObserverSpec,
        SensorNoise,
        ViaPoints,
        ViaPointsFile,
        FilteredStep,
        Hold,
        Sweep,
        Axis,
        Case,
        Sample,
        Pendulum,
    ]


def test_scenario_reference_documents_every_key():
    """docs/scenarios.md names every field of the scenario file, its sections, the
    controllers' entries, the trajectories and the sweep file."""
    documented = _documented("scenarios.md")
    missing = [
        f"{cls.__name__}.{f.name}"
        for cls in _spec_types()
        for f in dataclasses.fields(cls)
        if f.name not in documented
    ]
    assert not missing, f"keys missing from docs/scenarios.md: {missing}"


def test_scenario_reference_lists_only_real_top_level_keys():
    """The top-level table of docs/scenarios.md has a row for each Scenario field and
    no row for a key the loader would refuse."""
    from ej_drake.scenario.schema import Scenario

    text = (DOCS / "scenarios.md").read_text()
    table = text.split("## Top-level keys", 1)[1].split("\n#", 1)[0]
    rows = re.findall(r"^\| `([a-z_]+)` \|", table, re.M)
    fields = [f.name for f in dataclasses.fields(Scenario)]
    assert sorted(rows) == sorted(fields), (
        sorted(set(rows) - set(fields)),
        sorted(set(fields) - set(rows)),
    )


# -- the robots page carries the robot files' numbers ------------------------------------
def _section(text: str, robot: str) -> str:
    for part in re.split(r"^## ", text, flags=re.M)[1:]:
        heading = part.splitlines()[0]
        if robot in re.findall(r"[a-z_0-9]+", heading):
            return part
    return ""


def _number(x: float) -> str:
    return re.escape(f"{x:g}")


ROBOTS = [
    "single_joint",
    "single_joint_fsj",
    "hand_arm",
    "flexible_base_arm",
    "flexible_base_arm_3d",
    "centauro_arm",
]


@pytest.mark.parametrize("robot", ROBOTS)
def test_robots_page_matches_the_robot_files(robot):
    """Each robot's section of docs/models.md states the motor inertias, torque
    limits, spring stiffnesses (sigma in degrees for FSJ springs) and base dampers
    of its robot.yaml."""
    import math

    from ej_drake.robot import Fsj, Linear, load_robot
    from ej_drake.robot.spec import Elastic, PassiveElastic, Rigid

    spec = load_robot(REPO / "models" / robot / "robot.yaml").spec
    section = _section((DOCS / "models.md").read_text(), robot)
    assert section, f"docs/models.md has no section for {robot}"
    wanted = set()
    for joint in spec.joints.values():
        if isinstance(joint, (Elastic, Rigid)):
            if joint.motor_inertia:
                wanted.add(f"{joint.motor_inertia:g}")
            if joint.torque_limit is not None:
                wanted.add(f"{joint.torque_limit:g}")
        if isinstance(joint, PassiveElastic):
            wanted.add(f"{joint.damping:g}")
        spring = getattr(joint, "spring", None)
        if isinstance(spring, Linear):
            wanted.add(f"{spring.stiffness:g}")
        elif isinstance(spring, Fsj):
            wanted.add(f"{math.degrees(spring.sigma):g} deg")
    missing = [
        w
        for w in sorted(wanted)
        if not re.search(r"(?<![\d.])" + re.escape(w) + r"(?![\d])", section)
    ]
    assert not missing, f"docs/models.md, {robot}: {missing} not stated"


# -- the Sphinx build ------------------------------------------------------------------
def _require_sphinx():
    """Sphinx and MyST (in the [test] extra, and in [docs]): missing, the build test
    FAILS where CI is set and is skipped, loudly, elsewhere."""
    missing = [m for m in ("sphinx", "myst_parser") if importlib.util.find_spec(m) is None]
    if not missing:
        return
    message = f'SKIPPED: {", ".join(missing)} not installed; pip install -e ".[test]"'
    if os.environ.get("CI"):
        pytest.fail(f'{", ".join(missing)} needed (CI is set); install: pip install ".[test]"')
    warnings.warn(message, stacklevel=2)
    pytest.skip(message)


#: Pages written by hand (the API reference is generated from docstrings).
PAGES = [
    "index",
    "architecture",
    "port_contract",
    "scalars",
    "claims",
    "models",
    "pydrake_pitfalls",
    "scenarios",
    "reliability",
    "papers/keppler",
    "papers/ott",
    "papers/giusti",
]


@pytest.mark.timeout(660)
def test_sphinx_build_has_no_warnings(tmp_path):
    """sphinx-build -W (warnings are errors: broken links between pages, docstrings
    that are not valid reStructuredText, port blocks that do not parse) succeeds,
    every system's port block becomes a table, and every cross-reference into the
    API from the pages resolves. (How long the build takes is not checked: tests
    do not time themselves.)"""
    _require_sphinx()
    out = tmp_path / "html"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-q",
            "-b",
            "html",
            "-d",
            str(tmp_path / "doctrees"),
            str(DOCS),
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, f"sphinx-build -W failed:\n{r.stderr[-4000:]}"
    api = (out / "api.html").read_text()
    blocks = sum(
        len(re.findall(r"^\s*\.\. pydrake_system::", p.read_text(), re.M))
        for p in (REPO / "ej_drake").rglob("*.py")
    )
    assert blocks >= 10, blocks
    assert api.count('<table class="pydrake-system') == blocks
    assert "<strong>ElasticPlant</strong>" in api and "<code class" in api
    unresolved = []
    for page in PAGES:
        html = (out / f"{page}.html").read_text()
        for m in re.finditer(
            r'(<a [^>]*>)?<code class="xref py[^"]*"><span class="pre">'
            r"([^<]*)</span>",
            html,
        ):
            if not m.group(1):
                unresolved.append(f"{page}: {m.group(2)}")
    assert not unresolved, f"cross-references that do not resolve: {unresolved}"
