"""Several control periods per Drake update (scenario key ``periods_per_update``;
ej_drake/scenario/fused_wiring.py closed_loop_periods, fused_kernels.closed_loop_block):
the closed loop on the compiled plant advanced M periods per update in one compiled
call gives the M = 1 run exactly (threshold 0.0, fixed before the first run: the
same floating-point operations in the same order), alone and in batches, logs
drained to disk included; M falls back to 1 where it could not, and runs that are
not whole blocks are refused in one line. Real Drake throughout; no wall-clock
assertion."""

from __future__ import annotations

import numpy as np
import pytest
from test_compiled_plant import sampled_scenarios

from ej_drake.errors import ScenarioError
from ej_drake.scenario import build_scenario, run, simulate
from ej_drake.scenario.batch import build_batch, simulate_batch
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.disturbance import TorqueStep, TorqueSteps
from ej_drake.scenario.fused_wiring import whole_blocks
from ej_drake.scenario.probes import Probe
from ej_drake.scenario.schema import load_scenario

SERIES = ("t", "q", "v", "theta", "theta_dot", "motor_torque", "desired", "spring_torque")
SERVED = [p for p in sampled_scenarios() if load_scenario(p).scenario.environment is None]


def difference(a, b) -> float:
    """max |a - b| over every series of two RunLogs (their shapes equal)."""
    worst = 0.0
    for name in SERIES:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        assert x.shape == y.shape, (name, x.shape, y.shape)
        if x.size:
            worst = max(worst, float(np.abs(x - y).max()))
    return worst


def _keppler(built) -> bool:
    return type(built.controller.law).__name__.startswith("Keppler")


@pytest.mark.parametrize("path", SERVED, ids=lambda p: p.stem)
def test_ten_periods_per_update_equal_one_on_every_served_scenario(path):
    """0.2 s (200 periods, M = 10) of every shipped scenario the compiled plant
    serves, under RK3; the Keppler stacks (a status and a fallback) stay at M = 1."""
    base = with_changes(path, plant="compiled", duration=0.2)
    one = simulate(build_scenario(base))
    built = build_scenario(with_changes(base, periods_per_update=10))
    assert built.log_rows == (1 if _keppler(built) else 10)
    ten = simulate(built)
    assert len(ten.t) == 201
    assert difference(one, ten) == 0.0


@pytest.mark.parametrize(
    "name, scheme",
    [
        ("centauro_arm_fast_pd", "semi_explicit_euler"),
        ("giusti_sawing_pdfc", "semi_explicit_euler"),
        ("centauro_arm_fast_pd", "velocity_verlet"),
        ("giusti_sawing_pdfc", "leapfrog"),
    ],
)
def test_other_schemes_blocks_and_the_final_state(name, scheme):
    """Under the other schemes too, and the plant's state at the end (the context's,
    not the log's) is the M = 1 run's."""
    base = with_changes(name, plant="compiled", duration=0.3, simulator__integration_scheme=scheme)
    finals, logs = [], []
    for m in (1, 10):
        built = build_scenario(with_changes(base, periods_per_update=m))
        _, context, _ = run.advance(built)
        logs.append(run.collect_log(built, context))
        finals.append(np.array(built.plant.output_port("state").Eval(
            built.plant.diagram.GetMyContextFromRoot(context))))  # fmt: skip
    assert difference(*logs) == 0.0
    assert np.array_equal(finals[0], finals[1])


def test_batches_of_blocks_equal_their_runs_alone():
    """Three copies (other springs, masses, noise seed; a Giusti copy with the Kalman
    filter and noise) with M = 10 in one batch: each equal to its M = 1 run alone."""
    group = [
        with_changes("centauro_arm_fast_pd", plant="compiled", duration=0.2),
        with_changes("centauro_arm_fast_pd", plant="compiled", duration=0.2, spring_scale=1.1),
        with_changes("giusti_fast_fwd_idpb", plant="compiled", duration=0.2),
    ]
    batch = build_batch([with_changes(ld, periods_per_update=10) for ld in group])
    assert batch.copies[0].plant.motor_side.system.periods == 10
    assert [c.log_rows for c in batch.copies] == [10, 10, 10]
    logs = simulate_batch(batch)
    for k, (ld, log) in enumerate(zip(group, logs)):
        assert difference(simulate(build_scenario(ld)), log) == 0.0, f"copy {k}"


def test_a_long_run_drained_to_disk_equals_one_period_per_update(monkeypatch):
    """The run logger's blocks moved to disk in small chunks (unfolded on the way)."""
    monkeypatch.setattr(run, "LOG_CHUNK_BYTES", 20_000)
    base = with_changes("giusti_fast_fwd_idpb", plant="compiled", duration=0.5)
    one = simulate(build_scenario(base))
    built = build_scenario(with_changes(base, periods_per_update=10))
    ten = simulate(built)
    assert ten.store is not None, "the run was not drained"
    assert difference(one, ten) == 0.0


@pytest.mark.parametrize(
    "changes, duration, expect",
    [
        ({}, 0.2, 10),
        ({}, 0.014, 7),  # 14 periods: the largest divisor <= 10
        ({}, 0.013, 1),  # 13 periods: prime
        ({"periods_per_update": 4}, 0.2, 4),
        ({"log_period": 0.002}, 0.2, 1),
        ({"simulator__start_time": 0.01}, 0.2, 1),
        ({"probes": [Probe(quantity="storage", every=10)]}, 0.2, 1),
        ({"plant": "discrete"}, 0.2, 1),
        ({"control_stack": "modular"}, 0.2, 1),
    ],
)
def test_periods_taken_or_one_where_blocks_would_change_the_run(changes, duration, expect):
    kw = {"periods_per_update": 10, "plant": "compiled", **changes}
    loaded = with_changes("centauro_arm_fast_pd", duration=duration, **kw)
    built = build_scenario(loaded)
    assert built.log_rows == expect


def test_external_torque_and_hooks_keep_one_period():
    loaded = with_changes("keppler_hold", plant="compiled", periods_per_update=10)
    assert build_scenario(loaded).log_rows == 1  # a Keppler stack
    pushed = with_changes(
        "centauro_arm_fast_pd",
        plant="compiled",
        periods_per_update=10,
        external_torque=TorqueSteps([TorqueStep(time=0.05, torque=[1.0] * 7)]),
    )
    assert build_scenario(pushed).log_rows == 1
    hooked = with_changes("centauro_arm_fast_pd", plant="compiled", periods_per_update=10)
    assert build_scenario(hooked, extra=lambda builder, built: None).log_rows == 1


def test_a_run_that_is_not_whole_blocks_is_refused_in_one_line():
    built = build_scenario(
        with_changes("centauro_arm_fast_pd", plant="compiled", duration=0.2, periods_per_update=10)
    )
    with pytest.raises(ScenarioError) as err:
        simulate(built, duration=0.205)
    text = str(err.value)
    assert "\n" not in text and "periods_per_update" in text
    assert "10 control periods per update" in text
    assert len(simulate(built, duration=0.1).t) == 101  # whole blocks: fine


@pytest.mark.parametrize("bad", [0, -3, 2.5, "ten", True])
def test_bad_periods_per_update_is_refused_naming_the_key(bad):
    with pytest.raises(ScenarioError, match="periods_per_update"):
        build_scenario(with_changes("centauro_arm_fast_pd", periods_per_update=bad))


@pytest.mark.parametrize("duration, most", [(0.3, 25), (0.3, 50), (0.6, 100), (0.2, 100)])
def test_blocks_are_taken_only_where_drake_times_them_exactly(duration, most):
    """Drake times a block's events at j (M h), M h rounded first: for 0.3 s and M = 25
    the last one falls an ulp past 0.3 s and its rows would be missing. M is then the
    largest whose blocks end on the periods' last event, and the log is the M = 1
    log, every row (found by an independent review; fixed before this test ran)."""
    assert not whole_blocks(0.3, 0.001, 25)  # 12 x 0.025 != 300 x 0.001
    base = with_changes("centauro_arm_fast_pd", plant="compiled", duration=duration)
    one = simulate(build_scenario(base))
    built = build_scenario(with_changes(base, periods_per_update=most))
    assert 1 < built.log_rows <= most
    assert whole_blocks(duration, 0.001, built.log_rows)
    assert difference(one, simulate(built)) == 0.0


def test_a_sweep_point_run_alone_takes_one_period_per_update(tmp_path):
    """A sweep point run alone stops every check_interval to read its error, so it is
    built with one period per update (several were refused there: every such point
    was an error row); its row equals the point's row in a batch of blocks."""
    from ej_drake.sweep import load_sweep
    from ej_drake.sweep.batches import group_points, run_batch
    from ej_drake.sweep.run import run_point

    path = tmp_path / "s.yaml"
    path.write_text(
        "base: centauro_arm_fast_pd\n"
        "set: {duration: 0.2, plant: compiled, periods_per_update: 10}\n"
        "batch: 2\n"
        "axes:\n  - {path: controller_mass_scale, values: [0.9, 1.1]}\n"
        "metrics: [max_error_norm, peak_torque]\n"
    )
    loaded = load_sweep(path)
    points = loaded.points()
    (group,) = group_points(loaded.plan, points)
    alone = [run_point(loaded.plan, p) for p in points]
    assert {r["status"] for r in alone} == {"ok"}, [r.get("reason") for r in alone]
    batched = run_batch(loaded.plan, group)
    drop = {"wall_time", "worker"}
    assert [{k: v for k, v in r.items() if k not in drop} for r in batched] == [
        {k: v for k, v in r.items() if k not in drop} for r in alone
    ]


def test_the_refusal_names_its_reason():
    built = build_scenario(
        with_changes("centauro_arm_fast_pd", plant="compiled", duration=0.2, periods_per_update=10)
    )
    with pytest.raises(ScenarioError, match="not a whole number of blocks of 10"):
        simulate(built, duration=0.205)
    with pytest.raises(ScenarioError, match="stops or a monitor"):
        run.advance(built, 0.2, stops=[0.1], at_stop=lambda ctx: None)
