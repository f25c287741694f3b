"""Meshcat replays opened in a real browser (headless Chromium, software WebGL).

A replay of single_joint_step (1 s) must render a non-blank scene with the robot
in it, and screenshots at two virtual times must differ (the animation plays).
The flexible-base exaggeration must change the drawing and nothing else.
Chromium is required where CI is set (the environment variable CI, as in .ci/run,
which installs Debian's chromium): there a missing browser FAILS the tests. On a
machine without Chromium and without CI they are skipped, with a warning and the
command that installs it (so the README's test command passes anywhere).
"""

import numpy as np
import pytest
from PIL import Image

from ej_drake.scenario import build_scenario, load_scenario, scenarios_dir, simulate
from ej_drake.viz.browser import BrowserMissing, find_chromium, screenshot
from ej_drake.viz.replay import record_replay

EARLY_MS, LATE_MS = 200, 4000  # virtual page time of the two screenshots
SINGLE_JOINT_CAMERA = ([0.3, -1.3, 0.0], [0.0, 0.0, -0.3])


@pytest.fixture(scope="module")
def chromium():
    try:
        return find_chromium()
    except BrowserMissing:
        from conftest import require_tool

        return require_tool("chromium", "apt-get install chromium")


def _rgb(path):
    return np.asarray(Image.open(path).convert("RGB"), float)


def _changed(a, b, level=8.0):
    """Number of pixels whose grey value differs by more than ``level`` (of 255)."""
    return int(np.sum(np.abs(a.mean(axis=2) - b.mean(axis=2)) > level))


def _colourful(img, chroma=80.0):
    """Pixels far from grey (the orange bob, the robot's colours; Meshcat's
    background and grid are grey)."""
    return int(np.sum(img.max(axis=2) - img.min(axis=2) > chroma))


@pytest.fixture(scope="module")
def single_joint_replay(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "single_joint_step.html"
    loaded = load_scenario(scenarios_dir() / "single_joint_step.yaml")
    return record_replay(loaded, out, duration=1.0, camera=SINGLE_JOINT_CAMERA)


def test_replay_is_one_self_contained_file(single_joint_replay):
    r = single_joint_replay
    html = r.path.read_text()
    assert 1.0e6 < r.size_bytes < 6.0e6, f"replay.html is {r.size_bytes} bytes"
    assert "<script src=\"http" not in html and "<script src='http" not in html, (
        "the replay loads scripts from the network; StaticHtml should inline them")
    assert abs(r.log.t[-1] - 1.0) < 2e-3, r.log.t[-1]


def test_replay_renders_and_plays_in_chromium(chromium, single_joint_replay, tmp_path):
    r = single_joint_replay
    early = _rgb(screenshot(r.path, tmp_path / "early.png", EARLY_MS, chromium=chromium))
    late = _rgb(screenshot(r.path, tmp_path / "late.png", LATE_MS, chromium=chromium))
    grey = early.mean(axis=2)
    # A page that failed to render WebGL is one flat colour (variance ~ 0); the
    # Meshcat scene has a gradient, a grid and the robot.
    assert grey.var() > 100.0, f"blank canvas: grey-value variance {grey.var():.1f}"
    for name, img in (("early", early), ("late", late)):
        n = _colourful(img)
        assert n > 200, f"{name} screenshot: only {n} coloured pixels, the robot is not drawn"
    n_changed = _changed(early, late)
    assert n_changed > 500, (
        f"screenshots at {EARLY_MS} and {LATE_MS} ms virtual time differ in only "
        f"{n_changed} pixels: the animation does not play")


def test_exaggeration_changes_the_drawing_not_the_physics(chromium, tmp_path):
    loaded = load_scenario(scenarios_dir() / "ott_move_3iter.yaml")
    T = 2.0
    plain = simulate(build_scenario(loaded), duration=T)
    scaled = record_replay(loaded, tmp_path / "x100.html", duration=T, exaggerate=100.0)
    unscaled = record_replay(loaded, tmp_path / "x1.html", duration=T)
    assert scaled.passive_joints == ("base_joint",), scaled.passive_joints
    np.testing.assert_array_equal(
        scaled.log.q, plain.q, err_msg="exaggeration changed the simulated motion")
    np.testing.assert_allclose(
        unscaled.log.q, plain.q, atol=1e-6, err_msg="recording changed the simulated motion")
    deflection = float(np.max(np.abs(plain.q[:, 0])))
    assert 1e-4 < deflection < 0.02, f"base deflection {deflection} rad"
    a = _rgb(screenshot(unscaled.path, tmp_path / "x1.png", LATE_MS, chromium=chromium))
    b = _rgb(screenshot(scaled.path, tmp_path / "x100.png", LATE_MS, chromium=chromium))
    n_changed = _changed(a, b)
    assert n_changed > 500, (
        f"x100 and x1 replays differ in only {n_changed} pixels at the end of the run "
        f"(max base deflection {deflection:.2e} rad)")


def test_exaggerate_must_be_at_least_one(tmp_path):
    loaded = load_scenario(scenarios_dir() / "single_joint_step.yaml")
    with pytest.raises(ValueError, match="exaggerate"):
        record_replay(loaded, tmp_path / "r.html", duration=0.1, exaggerate=0.5)
