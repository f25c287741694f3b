"""Smoke test of benchmarks/bench_precision.py (issue 26 item 4): its functions on a
short run with a few settings. No wall-clock assertion: the rows, finite deviations,
the sub-stepped discrete plant's hold, and the MuJoCo model check where MuJoCo is
installed (the optional ``[bench]`` extra)."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
T = 0.2


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location(
        "bench_precision", REPO / "benchmarks" / "bench_precision.py"
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    yield mod
    sys.modules.pop(spec.name, None)


def _pick(settings, *labels):
    """The first setting of each label (the compiled rows repeat the continuous
    plant's fixed-step labels after it)."""
    by = {}
    for s in settings:
        by.setdefault(s.label, s)
    return [by[label] for label in labels]


def test_rows_and_fastest_within_tolerance(bench, tmp_path):
    settings = _pick(bench.drake_settings(), "rk3 h=1ms", "sap h=0.5ms", "seuler h=1ms")
    settings += [s for s in bench.drake_settings() if s.mode == "compiled"][:2]
    settings += _pick([s for s in bench.drake_settings() if s.mode == "compiled"], "seuler h=1ms")
    settings += _pick(
        [s for s in bench.drake_settings() if s.mode == "compiled batch"],
        f"K={bench.BATCH_K} rk3 h=1ms",
        f"K={bench.BATCH_K} seuler h=1ms",
    )
    settings += _pick(
        [s for s in bench.drake_settings() if s.periods > 1],
        "seuler h=1ms M=10",
        "K=8 rk3 h=1ms M=10",
    )
    rows, ref_err = bench.measure_case(True, T, settings, [], reference_accuracy=1e-8)
    got = [(r.setting.mode, r.setting.label, r.status.split(" ")[0]) for r in rows]
    assert got == [
        ("continuous", "rk3 h=1ms", "ok"),
        ("discrete", "sap h=0.5ms", "ok"),
        ("continuous", "seuler h=1ms", "ok"),
        ("compiled", "rk3 h=1ms", "ok"),
        ("compiled", "rk3 h=0.5ms", "ok"),
        ("compiled", "seuler h=1ms", "ok"),
        ("compiled batch", f"K={bench.BATCH_K} rk3 h=1ms", "ok"),
        ("compiled batch", f"K={bench.BATCH_K} seuler h=1ms", "ok"),
        ("compiled", "seuler h=1ms M=10", "ok"),
        ("compiled batch", f"K={bench.BATCH_K} rk3 h=1ms M=10", "ok"),
    ]
    assert all(r.case == "coulomb" for r in rows)
    assert math.isfinite(ref_err) and ref_err < 1e-6
    for r in rows:
        assert math.isfinite(r.deviation) and 0 <= r.deviation < 1e-2
        assert r.rtf_cpu > 0 and r.rtf_wall > 0
    assert rows[0].ratio == 1.0
    # The compiled plant at 1 ms is the continuous plant's fixed 1 ms run, per scheme.
    assert abs(rows[3].deviation - rows[0].deviation) <= 1e-8
    assert abs(rows[5].deviation - rows[2].deviation) <= 1e-8
    # The one-stage scheme is the less accurate one.
    assert rows[5].deviation > 10 * rows[3].deviation
    # Every copy of a batch is the compiled arm alone under the same scheme.
    assert abs(rows[6].deviation - rows[3].deviation) <= 1e-12
    assert abs(rows[7].deviation - rows[5].deviation) <= 1e-12
    # Ten periods per update: the same runs.
    assert rows[8].deviation == rows[5].deviation and rows[9].deviation == rows[6].deviation
    assert [line.split(":")[0] for line in bench.periods_lines(rows)] == [
        "  compiled seuler h=1ms M=10 over M=1",
        f"  compiled batch K={bench.BATCH_K} rk3 h=1ms M=10 over M=1",
    ]
    assert all("deviations equal" in line for line in bench.periods_lines(rows))
    lines = bench.batch_lines(rows, [])
    heads = [line for line in lines if "real time per arm" in line]
    assert len(heads) == 3 and all("over one compiled arm alone" in h for h in heads[:2])
    assert len(lines) == 3 + len(bench.TOLERANCES)
    assert "batch K=8 " in lines[3] and "MuJoCo: none" in lines[3]  # (the fastest: timing)
    lines = bench.compiled_lines(rows)
    assert [line.split(":")[0] for line in lines] == [
        "  compiled rk3 h=1ms over continuous rk3 h=1ms",
        "  compiled seuler h=1ms over continuous seuler h=1ms",
    ]
    lines = bench.table_lines(rows)
    assert len(lines) == 1 + len(rows)
    loose = bench.fastest_within(rows, 1.0)
    assert loose is max(rows, key=lambda r: r.rtf_cpu)
    assert bench.fastest_within(rows, 0.0) is None
    assert len(bench.fastest_lines(rows)) == len(bench.TOLERANCES)
    bench.plot({"coulomb": rows}, tmp_path / "wp.png")
    assert (tmp_path / "wp.png").stat().st_size > 0
    bench.write_csv(rows, tmp_path / "wp.csv")
    assert len((tmp_path / "wp.csv").read_text().splitlines()) == 1 + len(rows)


def test_paired_verdicts_alternate_and_take_the_median_ratio(bench):
    """paired_lines: per tolerance and mode, MuJoCo's fastest row within it, then each
    of our fastest rows within it, in turn; the medians of the CPU-time ratios, and
    the verdict from the best."""
    S, R = bench.Setting, bench.Row
    nc = "no coulomb"
    mj_fast = R(nc, S("mujoco", "euler dt=1ms", "euler", 1e-3), 90.0, 90.0, deviation=2e-5)
    mj_fine = R(nc, S("mujoco", "rk4 dt=1ms", "rk4", 1e-3), 50.0, 50.0, deviation=1e-10)
    batch = R(nc, S("compiled batch", "K=8 x", "leapfrog", 1e-3), 70.0, 70.0, deviation=2e-6)
    arm = R(nc, S("compiled", "y", "velocity_verlet", 1e-3), 60.0, 60.0, deviation=1e-7)
    arm2 = R(nc, S("compiled", "z", "runge_kutta3", 1e-3), 50.0, 50.0, deviation=1e-9)
    cpu = {"euler dt=1ms": 1.0, "rk4 dt=1ms": 2.0, "K=8 x": 1.5, "y": 1.0, "z": 0.8}
    calls = []

    def run(setting):
        calls.append(setting.label)
        return cpu[setting.label]

    rows = [mj_fast, mj_fine, batch, arm, arm2]
    lines = bench.paired_lines(rows, run, rounds=3, tolerances=(1e-4, 1e-6))
    # 1e-4: MuJoCo's euler against the batch (1/1.5), then the arm's two rows, the
    # faster by the table first (1/1.0, 1/0.8); 1e-6: rk4 against the arm's two
    # (2/1, 2/0.8), the batch is not within it.
    pairs = [["euler dt=1ms", c] * 3 for c in ("K=8 x", "y", "z")]
    pairs += [["rk4 dt=1ms", c] * 3 for c in ("y", "z")]
    assert calls == [c for p in pairs for c in p]
    assert "batch K=8 x over MuJoCo euler dt=1ms: 0.67x" in lines[0]
    assert lines[1] == "    within 1e-04 rad, batch: behind (0.67x)"
    assert "one arm y over MuJoCo euler dt=1ms: 1.00x" in lines[2]
    assert "one arm z over MuJoCo euler dt=1ms: 1.25x" in lines[3]
    assert lines[4] == "    within 1e-04 rad, one arm: ahead (1.25x)"
    assert lines[-1] == "    within 1e-06 rad, one arm: ahead (2.50x)"
    assert len(lines) == 8


def test_hold_reproduces_the_plant_stepping_at_the_control_period(bench):
    """The hooks' discrete plant (plant_stand_in + MotorPd + hold) at the control
    period is the scenario's plant: discrete, number for number."""
    loaded, robot_map = bench.load_case(False)
    (s,) = _pick(bench.drake_settings(), "sap h=1ms")
    q_scenario, _, _ = bench.run_drake(loaded, robot_map, s, T)
    q_hooks, _, _ = bench.run_drake(loaded, robot_map, s, T, hooks=True)
    assert q_scenario.shape == q_hooks.shape
    assert np.abs(q_scenario - q_hooks).max() <= 1e-12


def test_mujoco_model_matches_drake(bench):
    pytest.importorskip("mujoco", reason="MuJoCo not installed (pip install -e '.[bench]')")
    from ej_drake.scenario.robots import scenario_robots

    loaded, robot_map = bench.load_case(False)
    robot, _ = scenario_robots(loaded, robot_map=robot_map)
    check = bench.mujoco_model_check(robot, samples=3)
    assert bench.model_check_passes(check), check
    assert max(check["worst"].values()) < 1e-10
    (s,) = _pick(bench.mujoco_settings(("implicitfast",)), "implicitfast dt=1ms")
    rows, _ = bench.measure_case(False, T, [], [s], reference_accuracy=1e-8, mj_check=check)
    (row,) = [r for r in rows if r.setting.mode == "mujoco"]
    assert row.status == "ok" and math.isfinite(row.deviation) and row.deviation < 1e-3
