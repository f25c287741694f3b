"""Batches of the compiled plant (ej_drake/plant/compiled_batch.py, scenario/batch.py):
K copies stepped by one Python call per control period, each copy equal to its run
alone with ``plant: compiled``."""

from __future__ import annotations

import numpy as np
import pytest
from test_closed_loop import python_periodic
from test_compiled_plant import sampled_scenarios

from ej_drake.controllers.baseline import MotorPd
from ej_drake.plant.compiled_batch import BatchedCompiledPlantSystem
from ej_drake.robot import Payload
from ej_drake.scenario import build_scenario, scenarios_dir, simulate
from ej_drake.scenario.batch import build_batch, simulate_batch
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.schema import load_scenario
from ej_drake.trajectories.specs import Hold

#: The shipped scenarios the compiled plant serves: sampled control, no environment
#: bodies (keppler_impact's rope pendulum needs contact).
SERVED = [p for p in sampled_scenarios() if load_scenario(p).scenario.environment is None]

#: A copy against its run alone, at every logged sample (fixed before the first run).
COPY_TOL = 1e-12


def copy_deviation(log, alone) -> float:
    """max |batch - alone| over q, theta, v, theta_dot, motor torque and desired."""
    assert np.array_equal(log.t, alone.t)
    worst = 0.0
    for name in ("q", "v", "theta", "theta_dot", "motor_torque", "desired"):
        a, b = np.asarray(getattr(log, name)), np.asarray(getattr(alone, name))
        assert a.shape == b.shape, name
        if a.size:
            worst = max(worst, float(np.abs(a - b).max()))
    return worst


def variants(path, duration):
    """Three copies of a shipped scenario on the compiled plant: as shipped, its
    springs 10 % stiffer, and with those its controller's model masses 5 % off (and
    another noise seed where it has noise)."""
    base = with_changes(path, plant="compiled", duration=duration)
    stiffer = with_changes(base, spring_scale=1.1)
    off = with_changes(stiffer, controller_mass_scale=0.95)
    if base.scenario.sensor_noise is not None:
        off = with_changes(off, sensor_noise__seed=base.scenario.sensor_noise.seed + 7)
    return [base, stiffer, off]


def batch_deviations(path, duration):
    group = variants(path, duration)
    batch = build_batch(group)
    # every copy's fused stack inside the one plant system: one Python call per period
    assert [c.stack for c in batch.copies] == ["closed_loop"] * len(group)
    assert python_periodic(batch.diagram) == ["compiled_plants"]
    # the motor PD and Giusti stacks in one compiled call; Keppler's (a status, its
    # generic fallback) one closed_loop_step per copy
    keppler = type(batch.copies[0].controller.law).__name__.startswith("Keppler")
    assert batch.copies[0].plant.motor_side.system.samples_at_once == (not keppler)
    logs = simulate_batch(batch)
    devs = [copy_deviation(log, simulate(build_scenario(ld))) for ld, log in zip(group, logs)]
    return devs, logs


@pytest.mark.parametrize("path", SERVED, ids=lambda p: p.stem)
def test_copies_equal_their_runs_alone_short(path):
    """0.2 s of every sampled shipped scenario (the ones the compiled plant serves), 3
    varied copies in one batch; 2 s: the slow test below."""
    devs, logs = batch_deviations(path, 0.2)
    assert len(logs[0].t) == 201
    assert max(devs) <= COPY_TOL, f"{path.stem}: copies vs alone {devs}"


@pytest.mark.slow
@pytest.mark.parametrize("path", SERVED, ids=lambda p: p.stem)
def test_copies_equal_their_runs_alone_over_2s(path):
    devs, logs = batch_deviations(path, 2.0)
    assert len(logs[0].t) == 2001
    assert max(devs) <= COPY_TOL, f"{path.stem}: copies vs alone {devs}"


@pytest.mark.parametrize("scheme", ["semi_explicit_euler", "velocity_verlet", "leapfrog"])
def test_other_schemes_copies_equal_their_runs_alone(scheme):
    """A batch under another simulator.integration_scheme (in the same kernel call):
    3 varied copies of two shipped scenarios, each equal to its run alone, and
    different from the RK3 run (the scheme reached the kernel)."""
    for name in ("centauro_arm_fast_pd", "giusti_sawing_pdfc"):
        group = [
            with_changes(ld, simulator__integration_scheme=scheme)
            for ld in variants(scenarios_dir() / f"{name}.yaml", 0.2)
        ]
        batch = build_batch(group)
        assert python_periodic(batch.diagram) == ["compiled_plants"]
        logs = simulate_batch(batch)
        for k, (ld, log) in enumerate(zip(group, logs)):
            dev = copy_deviation(log, simulate(build_scenario(ld)))
            assert dev <= COPY_TOL, f"{name} copy {k}: {dev:.2e}"
        rk3 = simulate(build_scenario(variants(scenarios_dir() / f"{name}.yaml", 0.2)[0]))
        assert np.abs(np.asarray(rk3.q) - np.asarray(logs[0].q)).max() > 1e-9


def test_different_stacks_sampled_in_one_call_equal_their_runs_alone():
    """A motor PD copy, a Giusti fwd-ID/PB copy (Kalman filter, sensor noise) and
    another motor PD robot in one batch: one compiled call samples the three
    stacks, each copy equal to its run alone."""
    group = [
        with_changes(name, plant="compiled", duration=0.2)
        for name in ("centauro_arm_fast_pd", "giusti_fast_fwd_idpb", "hand_arm_move")
    ]
    batch = build_batch(group)
    assert batch.copies[0].plant.motor_side.system.samples_at_once
    logs = simulate_batch(batch)
    for k, (ld, log) in enumerate(zip(group, logs)):
        dev = copy_deviation(log, simulate(build_scenario(ld)))
        assert dev <= COPY_TOL, f"copy {k}: {dev:.2e}"


def arm(mass=0.0, kp=1500.0, duration=0.3):
    loaded = with_changes("centauro_arm_fast_pd", plant="compiled", duration=duration)
    sc = loaded.scenario
    sc.payload = Payload(mass=mass, body="arm_ee") if mass else None
    sc.controller = MotorPd(kp=[kp] * 4 + [300.0, 300.0, 100.0], kd=sc.controller.kd)
    return loaded


def test_every_served_scenario_is_covered():
    names = {p.stem for p in SERVED}
    assert {"centauro_arm_fast_pd", "giusti_sawing_pdfc", "keppler_hold_observer"} <= names
    assert len(names) >= 12


def test_one_system_steps_every_copy_with_its_own_model():
    """Payloads (a copy with one, one without: different trees), gains, a held
    trajectory and another robot in one batch: one BatchedCompiledPlantSystem, every
    copy equal to its run alone, the payload visible."""
    held = arm()
    held.scenario.trajectory = Hold()
    other = with_changes("hand_arm_move", plant="compiled", duration=0.3)
    group = [arm(), arm(2.0), arm(1.0, 800.0), held, other]
    batch = build_batch(group)
    systems = {id(c.plant.motor_side.system): c.plant.motor_side.system for c in batch.copies}
    (system,) = systems.values()
    assert isinstance(system, BatchedCompiledPlantSystem) and system.size == 5
    logs = simulate_batch(batch)
    for k, (ld, log) in enumerate(zip(group, logs)):
        dev = copy_deviation(log, simulate(build_scenario(ld)))
        assert dev <= COPY_TOL, f"copy {k}: {dev:.2e}"
    assert np.abs(logs[0].q - logs[1].q).max() > 1e-4, "the payload changed nothing"


def test_a_modular_copy_keeps_the_other_stacks_apart():
    """A copy with control_stack: modular in a batch: the plant keeps its motor_torque
    inputs, the other copies' fused stacks are systems of their own, and every copy
    still equals its run alone."""
    group = [arm(), with_changes(arm(2.0), control_stack="modular"), arm(1.0, 800.0)]
    batch = build_batch(group)
    assert [c.stack for c in batch.copies] == ["fused", "modular", "fused"]
    assert batch.copies[0].plant.motor_side.controller is None
    logs = simulate_batch(batch)
    for k, (ld, log) in enumerate(zip(group, logs)):
        dev = copy_deviation(log, simulate(build_scenario(ld)))
        assert dev <= COPY_TOL, f"copy {k}: {dev:.2e}"


def test_mixtures_and_refusals_in_one_line():
    compiled = arm()
    with pytest.raises(ValueError, match="plant: 'discrete' differs from copy 0's 'compiled'"):
        build_batch([compiled, with_changes(compiled, plant="discrete")])
    with pytest.raises(ValueError, match="a batch needs plant: discrete or compiled"):
        build_batch([compiled, with_changes(compiled, plant="continuous")])
    with pytest.raises(ValueError, match="environment: a batch has no environment bodies"):
        build_batch([compiled, with_changes("keppler_impact", plant="compiled")])
    euler = with_changes(compiled, simulator__integration_scheme="semi_explicit_euler")
    with pytest.raises(ValueError, match="'semi_explicit_euler' differs from copy 0's"):
        build_batch([compiled, euler])
    with pytest.raises(ValueError, match="simulator.integration_scheme 'radau3' is not one"):
        build_batch([with_changes(compiled, simulator__integration_scheme="radau3")])
    with pytest.raises(ValueError, match="control_period: 0.002 differs"):
        build_batch([compiled, with_changes(compiled, control_period=0.002, log_period=0.002)])
    for err in (
        _raised(lambda: build_batch([compiled, with_changes(compiled, plant="discrete")])),
        _raised(lambda: build_batch([with_changes(compiled, control_period=0.0), compiled])),
    ):
        assert "\n" not in str(err)


def _raised(fn):
    try:
        fn()
    except Exception as err:  # the refusal under test
        return err
    raise AssertionError("not refused")


# -- sweeps ---------------------------------------------------------------------------
SWEEP = """\
base: centauro_arm_fast_pd
set: {duration: 0.2, plant: compiled, payload: {mass: 0.0, body: arm_ee}}
batch: 4
cases:
  - {label: pd}
  - {label: alone, set: {plant: continuous}}
axes:
  - {path: payload.mass, values: [0.0, 2.0, 4.0]}
  - {path: controller_mass_scale, values: [0.9, 1.1]}
metrics: [max_error_norm, peak_torque, settling_time, diverged]
diverged_error: 0.001
"""

#: Row columns that differ between runs by nature.
IGNORED = {"wall_time", "worker"}


def _rows(rows):
    return [{k: v for k, v in r.items() if k not in IGNORED} for r in rows]


def test_sweep_points_run_in_batches_with_their_rows_alone(tmp_path):
    """``batch: 4``: the 6 compiled points of a case run as batches of 4 and 2 (the
    continuous case's points alone), every row equal to the point's row run alone,
    to the last bit; a diverging copy's row is its run alone (stopped at its check)."""
    from ej_drake.sweep import load_sweep
    from ej_drake.sweep.batches import group_points, run_batch
    from ej_drake.sweep.run import run_point

    path = tmp_path / "s.yaml"
    path.write_text(SWEEP)
    loaded = load_sweep(path)
    points = loaded.points()
    groups = group_points(loaded.plan, points)
    sizes = sorted(len(g) for g in groups)
    assert sizes == [1] * 6 + [2, 4], sizes
    compiled = [p for g in groups if len(g) > 1 for p in g]
    assert {p.case for p in compiled} == {"pd"}
    batched = [r for g in groups if len(g) > 1 for r in run_batch(loaded.plan, g)]
    alone = [run_point(loaded.plan, p) for p in compiled]
    assert _rows(batched) == _rows(alone)
    statuses = {r["status"] for r in alone}
    assert statuses == {"ok", "diverged"}, statuses  # 1 mrad: the payloads of 2 and 4 kg leave it


def test_a_batched_sweep_runs_on_dask(tmp_path):
    """run_sweep with ``batch: 4`` on one worker: every point a row, as run alone."""
    from ej_drake.sweep import load_sweep, run_sweep
    from ej_drake.sweep.run import run_point

    text = SWEEP.replace("  - {label: alone, set: {plant: continuous}}\n", "")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    loaded = load_sweep(path)
    info = run_sweep(loaded, tmp_path / "out", workers=1, progress=False, report=False)
    assert info["computed"] == 6
    import pyarrow.parquet as pq

    table = sorted(
        pq.read_table(tmp_path / "out" / "table.parquet").to_pylist(), key=lambda r: r["index"]
    )
    alone = sorted((run_point(loaded.plan, p) for p in loaded.points()), key=lambda r: r["index"])
    keys = ["point_id", "status", "max_error_norm", "peak_torque", "diverged"]
    assert [{k: r[k] for k in keys} for r in table] == [{k: r[k] for k in keys} for r in alone]


def test_the_plant_kernels_never_get_a_read_only_array():
    """Every path that steps a compiled plant (one arm open loop and closed loop, a
    batch, blocks of periods, each scheme) hands the kernels writable arrays: numba
    compiles a function again, with everything it calls, for a read-only argument
    (Drake's context views are read-only), which had made the warm-up compile
    batch_steps twice and every step function three times."""
    from numba.core import types

    from ej_drake.plant import compiled_kernel as ck

    base = with_changes("hand_arm_move", plant="compiled", duration=0.02)
    runs = [base, with_changes(base, control_stack="modular")]
    runs += [with_changes(base, simulator__integration_scheme=s) for s in ck.SCHEMES[1:]]
    for ld in runs:
        simulate(build_scenario(ld))
    for m in (1, 10):
        simulate_batch(build_batch([with_changes(base, periods_per_update=m)] * 2))
    # The kernels Python calls (what they call is compiled into them: a callee's own
    # dispatcher has no signature when its callers come from the cache).
    kernels = [ck.batch_steps, *(ck.scheme_steps(s) for s in ck.SCHEMES)]
    for kernel in kernels:
        assert kernel.signatures, kernel.py_func.__name__
        for sig in kernel.signatures:
            read_only = [t for t in sig if isinstance(t, types.Array) and not t.mutable]
            assert not read_only, f"{kernel.py_func.__name__}{sig}"
