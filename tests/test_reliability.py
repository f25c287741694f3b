"""Library-level reliability (issue 15): typed exceptions, the divergence guard,
staged output folders, the internal-error path."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from ej_drake.errors import ScenarioError, SimulationDiverged
from ej_drake.outputs import FAILED, MANIFEST, check_output_dir, staged_output
from ej_drake.scenario import build_scenario, load_scenario, simulate
from ej_drake.scenario.run import collect_log

CLI = Path(sys.executable).parent / "ej-drake"

DIVERGING = """\
robot: single_joint
trajectory: !Hold {positions: [0.5]}
controller: !MotorPd {kp: [20.0], kd: [1.0e+4]}
control_period: 0.01
duration: 2.0
"""


def write(tmp_path, text, name="s.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_scenario_error_carries_file_and_key(tmp_path):
    path = write(tmp_path, "robot: single_joint\ncontroller: !MotorPd {kp: [1.0], kd: [.nan]}\n")
    with pytest.raises(ScenarioError) as err:
        build_scenario(load_scenario(path))
    assert err.value.file == str(path.resolve()) and err.value.key == "controller.kd", (
        err.value.file,
        err.value.key,
    )
    assert str(err.value).startswith(f"{path.resolve()}: controller.kd: ")


@pytest.mark.parametrize("duration", [-1.0, 0.0, float("nan"), float("inf")])
def test_simulate_with_a_bad_duration_raises_not_exits(duration):
    built = build_scenario(load_scenario("single_joint_step"))
    try:
        simulate(built, duration=duration)
    except SystemExit:  # pragma: no cover - the failure this test is about
        pytest.fail("simulate raised SystemExit")
    except ScenarioError as err:
        assert err.key == "duration" and "single_joint_step.yaml" in str(err), str(err)
    else:
        pytest.fail(f"duration {duration} was accepted")


def test_yaml_1_2_floats_are_numbers(tmp_path):
    path = write(tmp_path, "robot: single_joint\nduration: 5e-2\nlog_period: 1e-3\n")
    sc = load_scenario(path).scenario
    assert sc.duration == 0.05 and sc.log_period == 0.001


def test_diverging_loop_stops_with_time_state_and_log(tmp_path):
    built = build_scenario(load_scenario(write(tmp_path, DIVERGING)))
    with pytest.raises(SimulationDiverged) as info:
        simulate(built)
    err = info.value
    assert 0.0 < err.time < 0.5, err.time  # 1e14 by 0.1 s without the guard
    names = [n for n, _ in err.entries]
    assert any(n.startswith("theta_dot[joint]") for n in names[:4]), names[:6]
    assert abs(err.entries[0][1]) > 1e6, err.entries[:2]
    assert "s.yaml: divergence.max_state: the run diverged at t = " in str(err), str(err)
    log = err.log
    assert log is not None and len(log.t) > 10 and log.t[-1] <= err.time + 1e-12
    x = np.hstack([log.q, log.v, log.theta, log.theta_dot])
    assert np.all(np.abs(x) <= 1e6), "the kept log must end at the last good sample"


def test_divergence_bound_is_the_scenario_key(tmp_path):
    """A bound below the start (0.5 rad) stops at the first check; the default later."""
    tight = build_scenario(
        load_scenario(write(tmp_path, DIVERGING + "divergence: {max_state: 0.3}\n", "tight.yaml"))
    )
    wide = build_scenario(load_scenario(write(tmp_path, DIVERGING, "wide.yaml")))
    errors = []
    for built in (tight, wide):
        with pytest.raises(SimulationDiverged) as info:
            simulate(built)
        errors.append(info.value)
    assert errors[0].time < errors[1].time, [e.time for e in errors]
    assert "> max_state 0.3" in str(errors[0]) and "> max_state 1e+06" in str(errors[1])


def test_minimum_step_guard_stops_a_crawl(tmp_path):
    """With no state bound in reach, the error-controlled integrator's minimum step
    is what stops the blow-up (Drake throws; the guard names it)."""
    built = build_scenario(
        load_scenario(
            write(tmp_path, DIVERGING + "divergence: {max_state: 1.0e+300, min_step: 1.0e-8}\n")
        )
    )
    with pytest.raises(SimulationDiverged) as info:
        simulate(built)
    assert info.value.key == "divergence.min_step" and "min_step 1e-08 s" in str(info.value)
    assert info.value.time < 1.0


def test_guarded_pieces_do_not_change_the_run():
    """The guard advances in pieces on the log grid: the log equals one AdvanceTo."""
    loaded = load_scenario("single_joint_fsj_step")
    guarded = simulate(build_scenario(loaded))
    built = build_scenario(loaded)
    sim = Simulator(built.diagram)
    ApplySimulatorConfig(loaded.scenario.simulator, sim)
    ctx = sim.get_mutable_context()
    built.set_initial_conditions(ctx)
    sim.Initialize()
    sim.AdvanceTo(loaded.scenario.duration)
    plain = collect_log(built, ctx)
    np.testing.assert_array_equal(guarded.t, plain.t)
    np.testing.assert_array_equal(guarded.q, plain.q)
    np.testing.assert_array_equal(guarded.motor_torque, plain.motor_torque)


def test_staged_output_commits_and_keeps_the_users_files(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("user")
    with staged_output(out) as tmp:
        (tmp / "metrics.json").write_text("{}")
        (tmp / "replay.html").write_text("x")
        assert not (out / "metrics.json").exists(), "written straight into --out"
    assert (out / "metrics.json").is_file() and (out / "replay.html").is_file()
    # A second run writes less: our earlier replay.html goes, the user's file stays.
    with staged_output(out) as tmp:
        (tmp / "metrics.json").write_text('{"new": 1}')
    assert not (out / "replay.html").exists() and (out / "mine.txt").read_text() == "user"
    assert json.loads((out / MANIFEST).read_text())["files"] == ["metrics.json"]
    # A failing run: no results left, a FAILED marker, the user's file untouched.
    with pytest.raises(RuntimeError):
        with staged_output(out) as tmp:
            (tmp / "metrics.json").write_text("half")
            raise RuntimeError("boom")
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, FAILED, "mine.txt"]
    text = (out / FAILED).read_text()
    assert "RuntimeError: boom" in text and "Traceback" in text  # not our own error: traceback
    # The next good run removes the marker.
    with staged_output(out) as tmp:
        (tmp / "metrics.json").write_text("{}")
    assert not (out / FAILED).exists()


def test_staged_output_entries_scope_keeps_other_papers(tmp_path):
    out = tmp_path / "results"
    with staged_output(out, scope="entries") as tmp:
        for paper in ("keppler", "ott"):
            (tmp / paper).mkdir()
            (tmp / paper / "claims.json").write_text(paper)
        (tmp / "report.md").write_text("both")
    with staged_output(out, scope="entries") as tmp:  # --paper ott alone
        (tmp / "ott").mkdir()
        (tmp / "ott" / "claims.json").write_text("ott 2")
        (tmp / "report.md").write_text("again")
    assert (out / "keppler" / "claims.json").read_text() == "keppler"
    assert (out / "ott" / "claims.json").read_text() == "ott 2"
    with pytest.raises(ScenarioError):
        with staged_output(out, scope="entries", entries=["ott", "report.md"]):
            raise ScenarioError("bad", key="x")
    assert (out / "keppler" / "claims.json").is_file(), "another paper's results went"
    assert not (out / "ott").exists() and not (out / "report.md").exists()
    assert (out / FAILED).read_text().startswith("ej-drake failed: ScenarioError: x: bad")


def test_output_dir_checks(tmp_path):
    (tmp_path / "f").write_text("x")
    for bad, words in ((tmp_path / "f", "is a file"), (tmp_path / "f" / "sub", "goes through")):
        with pytest.raises(ScenarioError) as err:
            check_output_dir(bad)
        assert err.value.key == "--out" and words in str(err.value), str(err.value)
    assert check_output_dir(tmp_path / "new" / "deep").is_dir()


def test_internal_error_exits_3_with_the_traceback_in_a_file(tmp_path):
    """A bug (here: tracking_metrics raising) is one line on the terminal, exit 3,
    and its traceback in FAILED under --out."""
    code = textwrap.dedent(f"""
        import sys
        import ej_drake.analysis.metrics as m
        def broken(log):
            raise RuntimeError("a bug in the metrics")
        m.tracking_metrics = broken
        from ej_drake.cli.main import main
        sys.exit(main(["run", "single_joint_step", "--duration", "0.05",
                       "--out", {str(tmp_path / "out")!r}]))
    """)
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path
    )
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("ej-drake:")]
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout, proc.stderr
    assert len(lines) == 1 and "internal error: RuntimeError: a bug in the metrics" in lines[0]
    failed = tmp_path / "out" / FAILED
    assert str(failed) in lines[0] and "Traceback" in failed.read_text()
    assert not (tmp_path / "out" / "metrics.json").exists()


def test_diverged_cli_run_keeps_the_log_next_to_failed(tmp_path):
    path = write(tmp_path, DIVERGING)
    proc = subprocess.run(
        [str(CLI), "run", str(path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "COLUMNS": "200"},
    )
    assert proc.returncode == 2, proc.stderr
    out = tmp_path / "out"
    assert (out / FAILED).is_file() and not (out / "run.npz").exists()
    log = np.load(out / "diverged_log.npz")
    assert len(log["t"]) > 10 and np.all(np.abs(log["theta_dot"]) <= 1e6)
