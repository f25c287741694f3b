"""Meshcat replays opened in a real browser (headless Chromium, software WebGL).

A replay of single_joint_step (1 s) must render a non-blank scene with the robot
in it, and screenshots at two virtual times must differ (the animation plays).
The flexible-base exaggeration must change the drawing and nothing else.
Chromium is required where CI is set (the environment variable CI, as in .ci/run,
which installs Debian's chromium): there a missing browser FAILS the tests. On a
machine without Chromium and without CI they are skipped, with a warning and the
command that installs it (so the README's test command passes anywhere).
"""

import time
from pathlib import Path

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
    assert '<script src="http' not in html and "<script src='http" not in html, (
        "the replay loads scripts from the network; StaticHtml should inline them"
    )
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
        f"{n_changed} pixels: the animation does not play"
    )


def test_exaggeration_changes_the_drawing_not_the_physics(chromium, tmp_path):
    loaded = load_scenario(scenarios_dir() / "ott_move_3iter.yaml")
    T = 2.0
    plain = simulate(build_scenario(loaded), duration=T)
    scaled = record_replay(loaded, tmp_path / "x100.html", duration=T, exaggerate=100.0)
    unscaled = record_replay(loaded, tmp_path / "x1.html", duration=T)
    assert scaled.passive_joints == ("base_joint",), scaled.passive_joints
    np.testing.assert_array_equal(
        scaled.log.q, plain.q, err_msg="exaggeration changed the simulated motion"
    )
    np.testing.assert_allclose(
        unscaled.log.q, plain.q, atol=1e-6, err_msg="recording changed the simulated motion"
    )
    deflection = float(np.max(np.abs(plain.q[:, 0])))
    assert 1e-4 < deflection < 0.02, f"base deflection {deflection} rad"
    a = _rgb(screenshot(unscaled.path, tmp_path / "x1.png", LATE_MS, chromium=chromium))
    b = _rgb(screenshot(scaled.path, tmp_path / "x100.png", LATE_MS, chromium=chromium))
    n_changed = _changed(a, b)
    assert n_changed > 500, (
        f"x100 and x1 replays differ in only {n_changed} pixels at the end of the run "
        f"(max base deflection {deflection:.2e} rad)"
    )


def test_exaggerate_must_be_at_least_one(tmp_path):
    loaded = load_scenario(scenarios_dir() / "single_joint_step.yaml")
    with pytest.raises(ValueError, match="exaggerate"):
        record_replay(loaded, tmp_path / "r.html", duration=0.1, exaggerate=0.5)


# --- Cameras and drawn bodies of the paper replays (issue 16) -----------------------
# Stills (one configuration, replay_positions) with the camera `ej-drake reproduce`
# uses, compared with the same camera's empty scene: the pixels that differ are the
# drawn bodies. Virtual time 1000 ms: enough for a still (shorter budgets sometimes
# hang headless Chromium).
STILL_MS = 1000


#: The empty scene's still, by camera (a test that draws twice with one camera
#: takes it once).
_BLANKS: dict = {}


def _blank(chromium, tmp_path, name, camera):
    key = None if camera is None else tuple(map(tuple, np.asarray(camera, float)))
    if key not in _BLANKS:
        from ej_drake.viz.replay import make_meshcat, save_replay

        empty = make_meshcat()
        if camera is not None:
            empty.SetCameraPose(np.asarray(camera[0], float), np.asarray(camera[1], float))
        save_replay(empty, tmp_path / f"{name}_empty.html")
        del empty
        _BLANKS[key] = _rgb(
            screenshot(
                tmp_path / f"{name}_empty.html",
                tmp_path / f"{name}_empty.png",
                STILL_MS,
                chromium=chromium,
            )
        )
    return _BLANKS[key]


def _drawn_mask(chromium, tmp_path, name, camera, draw):
    """(pixels that differ from the empty scene, the picture) of a still drawn by
    ``draw(html_path)`` with ``camera``."""
    blank = _blank(chromium, tmp_path, name, camera)
    html = draw(tmp_path / f"{name}.html")
    img = _rgb(screenshot(html, tmp_path / f"{name}.png", STILL_MS, chromium=chromium))
    return np.abs(img - blank).max(axis=2) > 12.0, img


def test_giusti_replay_camera_is_on_the_arm(chromium, tmp_path):
    from ej_drake.papers.giusti import PAPER
    from ej_drake.viz.replay import replay_positions

    spec = PAPER.replays()[0]
    assert spec.camera is not None, "Giusti's replay has no camera: Meshcat's default is far"
    built = build_scenario(load_scenario(scenarios_dir() / f"{spec.scenario}.yaml"))
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    mbp = built.plant.plant
    q0 = mbp.GetPositions(mbp.GetMyContextFromRoot(ctx))
    drawn, _ = _drawn_mask(
        chromium,
        tmp_path,
        "giusti_start",
        spec.camera,
        lambda path: replay_positions(
            built.plant.robot, [0.0], q0[None, :], path, camera=spec.camera
        ),
    )
    rows = np.nonzero(drawn.any(axis=1))[0]
    height = (rows.max() - rows.min()) / drawn.shape[0] if rows.size else 0.0
    # Meshcat's default camera: 0.4 % of the pixels, 16 % of the height; this one
    # (1 m away): 5.4 % and 61 %.
    assert drawn.mean() > 0.03, f"the robot covers only {100 * drawn.mean():.2f} % of the frame"
    assert height > 0.4, f"the robot is only {100 * height:.0f} % of the frame tall"


def test_keppler_impact_replay_draws_the_rope(chromium, tmp_path):
    from ej_drake.papers.keppler import PAPER
    from ej_drake.plant import make_elastic_plant
    from ej_drake.scenario import load_scenario
    from ej_drake.scenario.robots import scenario_environment
    from ej_drake.viz.replay import replay_positions

    spec = next(s for s in PAPER.replays() if s.name == "keppler_impact")
    pendulum = scenario_environment(load_scenario(spec.scenario), "hand_arm")
    plant = make_elastic_plant("hand_arm", add_environment=pendulum).plant
    q = plant.GetPositions(plant.CreateDefaultContext())  # rope at its release angle
    n_robot = len(q) - 1
    robot_only, _ = _drawn_mask(
        chromium,
        tmp_path,
        "arm",
        spec.camera,
        lambda path: replay_positions(
            "hand_arm", [0.0], q[None, :n_robot], path, camera=spec.camera
        ),
    )
    with_pendulum, img = _drawn_mask(
        chromium,
        tmp_path,
        "arm_pendulum",
        spec.camera,
        lambda path: replay_positions(
            "hand_arm",
            [0.0],
            q[None, :],
            path,
            add_environment=pendulum,
            camera=spec.camera,
        ),
    )
    pendulum = with_pendulum & ~robot_only
    ball = pendulum & (img[..., 0] > 1.8 * img[..., 1])  # the red sphere
    rows = lambda m: np.nonzero(m.any(axis=1))[0]  # noqa: E731
    assert rows(ball).size > 10, f"the pendulum's ball is not drawn ({ball.sum()} red pixels)"
    ball_h = np.ptp(rows(ball)) + 1
    drawn_h = np.ptp(rows(pendulum)) + 1
    # Without the rope the pendulum's pixels are the ball's (ratio 1); the 0.54 m
    # rope above the 0.12 m ball makes them several times taller.
    assert drawn_h > 2.5 * ball_h, (
        f"the pendulum is drawn {drawn_h} px tall, its ball {ball_h} px: no rope"
    )


def test_a_hanging_browser_run_is_killed_and_tried_again(tmp_path):
    """Headless Chromium sometimes never ends a --virtual-time-budget run. A stand-in
    executable (a real process) hangs on its first run, with a child in its process
    group, and writes a PNG on its second: screenshot() kills the first run's whole
    group and returns the second run's picture."""
    import stat

    good = tmp_path / "good.png"
    Image.new("RGB", (4, 3), (10, 20, 30)).save(good)
    marker, child_pid = tmp_path / "ran_once", tmp_path / "child.pid"
    fake = tmp_path / "fake-chromium"
    fake.write_text(f"""#!/bin/sh
for a in "$@"; do case "$a" in --screenshot=*) out="${{a#--screenshot=}}";; esac; done
if [ ! -e {marker} ]; then
  touch {marker}
  sleep 300 & echo $! > {child_pid}
  wait
fi
cp {good} "$out"
""")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    png = screenshot(
        tmp_path / "page.html",
        tmp_path / "shot.png",
        100,
        chromium=str(fake),
        timeout=3.0,
        attempts=2,
    )
    assert png.read_bytes() == good.read_bytes()
    _assert_ended(child_pid)  # the hung run's child was killed too
    fake.write_text("#!/bin/sh\nexit 7\n")
    with pytest.raises(RuntimeError, match=r"2 run\(s\).*exit 7"):
        screenshot(
            tmp_path / "page.html",
            tmp_path / "none.png",
            100,
            chromium=str(fake),
            timeout=3.0,
            attempts=2,
        )


def test_a_browser_hanging_after_its_screenshot_is_ended(tmp_path):
    """A stand-in that writes a complete PNG and then hangs (a child in its process
    group): screenshot() returns that PNG and kills the group once the picture is on
    disk, not at its ``timeout`` (600 s here, longer than the suite's per-test limit,
    so a run that waited for it fails the test)."""
    import stat

    good = tmp_path / "good.png"
    Image.new("RGB", (4, 3), (10, 20, 30)).save(good)
    child_pid = tmp_path / "child.pid"
    fake = tmp_path / "fake-chromium"
    fake.write_text(f"""#!/bin/sh
for a in "$@"; do case "$a" in --screenshot=*) out="${{a#--screenshot=}}";; esac; done
cp {good} "$out"
sleep 3000 & echo $! > {child_pid}
wait
""")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    png = screenshot(
        tmp_path / "page.html",
        tmp_path / "shot.png",
        100,
        chromium=str(fake),
        timeout=600.0,
        attempts=1,
    )
    assert png.read_bytes() == good.read_bytes()
    _assert_ended(child_pid)  # the run's child was killed too


def _assert_ended(pid_file: Path) -> None:
    """The process whose id ``pid_file`` holds is gone, or a zombie, within 5 s."""
    stat_file = Path(f"/proc/{int(pid_file.read_text())}/stat")
    for _ in range(50):
        if not stat_file.exists() or stat_file.read_text().split(")")[-1].split()[0] == "Z":
            return
        time.sleep(0.1)
    raise AssertionError("the hung run's child process is still running")
