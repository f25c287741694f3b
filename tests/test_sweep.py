"""Robustness sweeps (ej-drake sweep): sweep files, points, the model-error factor,
dask runs on a LocalCluster and on a scheduler + worker started here, resume,
failing points, figures and the report section.

Clusters run on 127.0.0.1 only; every process a test starts is stopped by the
test (its own process group), also when the test fails.
"""

import copy
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from ej_drake.analysis.metrics import tracking_metrics
from ej_drake.cli.main import main
from ej_drake.dynamics import gravity, mass_matrix
from ej_drake.scenario import build_scenario, load_scenario, simulate
from ej_drake.scenario.schema import LoadedScenario
from ej_drake.sweep import load_sweep, run_sweep, sweep_files
from ej_drake.sweep.points import Point
from ej_drake.sweep.report import sweep_sections
from ej_drake.sweep.run import run_point
from ej_drake.typed_yaml import ConfigError

TINY = """\
title: tiny
description: "four short runs of the single joint"
base: single_joint_step
set: {duration: 0.2, plant: discrete}
axes:
  - {path: controller.kp.0, values: [10.0, 30.0]}
  - {path: controller.kd.0, values: [0.5, 2.0]}
metrics: [max_error_norm, peak_torque, settling_time]
figures:
  - !HeatMap {metric: max_error_norm, x: controller.kp.0, y: controller.kd.0, threshold: 0.03}
  - !Lines {metric: peak_torque, x: controller.kp.0, series: controller.kd.0}
  - !Strip {metric: max_error_norm, x: controller.kp.0}
"""

IGNORED = {"wall_time", "worker"}  # differ between runs by nature


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _comparable(table):
    rows = sorted(table.to_pylist(), key=lambda r: r["index"])
    return [{k: v for k, v in r.items() if k not in IGNORED} for r in rows]


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    """The tiny sweep run once on a LocalCluster of 2 processes."""
    folder = tmp_path_factory.mktemp("sweep")
    path = _write(folder / "tiny.yaml", TINY)
    loaded = load_sweep(path)
    out = folder / "out"
    info = run_sweep(loaded, out, workers=2, progress=False)
    return loaded, out, info


# -- the sweep on a LocalCluster ------------------------------------------------------
def test_tiny_sweep_on_a_local_cluster_writes_table_figures_and_section(local_run):
    loaded, out, info = local_run
    assert info["points"] == 4 and info["computed"] == 4 and info["reused"] == 0, info
    table = pq.read_table(out / "table.parquet")
    rows = table.to_pylist()
    assert [r["index"] for r in rows] == [0, 1, 2, 3]
    assert {(r["controller.kp.0"], r["controller.kd.0"]) for r in rows} == {
        (10.0, 0.5),
        (10.0, 2.0),
        (30.0, 0.5),
        (30.0, 2.0),
    }
    for r in rows:
        assert r["status"] == "ok" and r["error"] == "", r
        assert r["worker"].startswith("tcp://127.0.0.1:"), f"not run on a dask worker: {r}"
        assert abs(r["sim_time"] - 0.2) < 2e-3, r
        assert np.isfinite(r["max_error_norm"]) and r["max_error_norm"] > 1e-3, r
        assert r["diverged"] is False, r
    # A stiffer PD tracks better: the metrics respond to the axis values.
    by = {(r["controller.kp.0"], r["controller.kd.0"]): r for r in rows}
    assert by[(30.0, 0.5)]["max_error_norm"] < by[(10.0, 0.5)]["max_error_norm"]
    csv = pacsv.read_csv(out / "table.csv")
    assert csv.num_rows == 4
    np.testing.assert_allclose(
        csv.column("max_error_norm").to_numpy(),
        table.column("max_error_norm").to_numpy(),
        rtol=1e-12,
        err_msg="CSV and Parquet tables differ",
    )
    for k, kind in enumerate(("heatmap", "lines", "strip"), 1):
        png = next(out.glob(f"fig{k}_{kind}_*.png")).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000, kind
    section = (out / "section.md").read_text()
    assert section.startswith("## Sweep: tiny")
    assert "4 points" in section and "table.parquet" in section
    assert "![Figure 1](fig1_heatmap_max_error_norm.png)" in section
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["hash"] == loaded.hash and manifest["points"] == 4


def test_a_point_equals_the_scenario_changed_by_hand_and_run_alone(local_run):
    loaded, out, _ = local_run
    row = next(
        r
        for r in pq.read_table(out / "table.parquet").to_pylist()
        if r["controller.kp.0"] == 30.0 and r["controller.kd.0"] == 2.0
    )
    base = load_scenario("single_joint_step")
    sc = copy.deepcopy(base.scenario)
    sc.duration, sc.plant = 0.2, "discrete"
    sc.controller.kp, sc.controller.kd = [30.0], [2.0]
    log = simulate(build_scenario(LoadedScenario(sc, base.path)))
    m = tracking_metrics(log)
    np.testing.assert_allclose(
        row["max_error_norm"],
        m["max_error_norm"],
        rtol=1e-9,
        err_msg="the sweep's point differs from the same run by hand",
    )
    np.testing.assert_allclose(row["peak_torque"], max(m["max_motor_torque"]), rtol=1e-9)


# -- a scheduler and a worker started by hand --------------------------------------------
def _start(args, log, cwd):
    # cwd outside the checkout: `python -m` puts the cwd first on sys.path, and the
    # source tree's ej_drake/ lacks the models and diagrams an installed package has.
    return subprocess.Popen(
        [sys.executable, "-m", *args],
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
        cwd=cwd,
    )


def _stop(proc) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


def test_the_same_sweep_through_a_scheduler_and_worker_gives_the_same_table(local_run, tmp_path):
    loaded, out_local, _ = local_run
    sched_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "w")
    procs = []
    try:
        procs.append(
            _start(
                [
                    "distributed.cli.dask_scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    "0",
                    "--no-dashboard",
                    "--scheduler-file",
                    str(sched_file),
                ],
                log,
                tmp_path,
            )
        )
        deadline = time.time() + 60
        while not sched_file.is_file() and time.time() < deadline:
            assert procs[0].poll() is None, (tmp_path / "dask.log").read_text()
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:"), address
        procs.append(
            _start(
                [
                    "distributed.cli.dask_worker",
                    address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--host",
                    "127.0.0.1",
                    "--no-dashboard",
                ],
                log,
                tmp_path,
            )
        )
        out = tmp_path / "out"
        assert (
            main(["sweep", str(loaded.path), "--out", str(out), "--scheduler", address, "--quiet"])
            == 0
        )
    finally:
        for p in reversed(procs):
            _stop(p)
        log.close()
    remote = pq.read_table(out / "table.parquet")
    assert _comparable(remote) == _comparable(pq.read_table(out_local / "table.parquet"))
    workers = set(remote.column("worker").to_pylist())
    assert len(workers) == 1 and workers.pop().startswith("tcp://127.0.0.1:")


# -- resume ------------------------------------------------------------------------------
RESUMABLE = """\
base: single_joint_step
set: {duration: 1.5}
axes:
  - {path: controller.kp.0, values: [10.0, 15.0, 20.0, 25.0, 30.0, 35.0]}
  - {path: controller.kd.0, values: [1.0, 2.0]}
metrics: [max_error_norm]
"""


def _lines(path: Path) -> list:
    return (
        [json.loads(x) for x in path.read_text().splitlines() if x.strip()]
        if path.is_file()
        else []
    )


def test_resume_after_killing_the_run_recomputes_only_the_missing_points(tmp_path):
    sweep = _write(tmp_path / "resumable.yaml", RESUMABLE)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ej_drake.cli.main",
            "sweep",
            str(sweep),
            "--out",
            str(out),
            "--workers",
            "1",
            "--quiet",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
        cwd=tmp_path,
    )  # the installed package, not the source tree
    try:
        deadline = time.time() + 120
        while len(_lines(out / "rows.jsonl")) < 2 and time.time() < deadline:
            assert proc.poll() is None, (
                f"the sweep ended before it was killed: {proc.stderr.read().decode()[-2000:]}"
            )
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the CLI, its cluster and its workers
        proc.wait(timeout=30)
        proc.stderr.close()
    before = {r["point_id"]: r for r in _lines(out / "rows.jsonl")}
    assert 2 <= len(before) < 12, f"kill came too late to test resuming: {len(before)} rows"
    deadline = time.time() + 30
    while time.time() < deadline:  # the killed group is gone (no orphan workers)
        try:
            os.killpg(proc.pid, 0)
            time.sleep(0.2)
        except ProcessLookupError:
            break
    else:
        pytest.fail("processes of the killed sweep are still running")

    info = run_sweep(load_sweep(sweep), out, workers=1, progress=False)
    assert info["reused"] == len(before) and info["computed"] == 12 - len(before), info
    after = _lines(out / "rows.jsonl")
    ids = [r["point_id"] for r in after]
    assert len(ids) == len(set(ids)) == 12, "a point was computed twice or is missing"
    for r in after:
        if r["point_id"] in before:
            assert r == before[r["point_id"]], "a finished point was recomputed"
    table = pq.read_table(out / "table.parquet")
    assert table.num_rows == 12 and set(table.column("status").to_pylist()) == {"ok"}


def test_a_changed_sweep_file_is_refused_not_mixed_in(local_run, tmp_path, capsys):
    import shutil

    loaded, out_local, _ = local_run
    out = tmp_path / "out"
    shutil.copytree(out_local, out)
    same = _write(tmp_path / "tiny.yaml", TINY)
    info = run_sweep(load_sweep(same), out, progress=False)  # same content: all reused
    assert info["computed"] == 0 and info["reused"] == 4, info
    changed = _write(tmp_path / "tiny.yaml", TINY.replace("duration: 0.2", "duration: 0.25"))
    assert main(["sweep", str(changed), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ej-drake: error:") and "different sweep" in err, err
    assert len(err.splitlines()) == 1, err
    assert len(_lines(out / "rows.jsonl")) == 4, "rows of the changed sweep were mixed in"


# -- failing and diverging points ---------------------------------------------------------
FAILING = """\
base: single_joint_step
set: {duration: 0.3, plant: discrete}
diverged_error: 0.001
cases:
  - {label: runs}
  - label: bad gains
    set: {controller: !MotorPd {kp: [1.0, 2.0, 3.0]}}
axes:
  - {path: controller.kd.0, values: [1.0, 2.0]}
metrics: [max_error_norm, diverged]
"""


def test_a_failing_point_is_a_row_with_its_error_and_the_sweep_goes_on(tmp_path):
    sweep = _write(tmp_path / "failing.yaml", FAILING)
    info = run_sweep(load_sweep(sweep), tmp_path / "out", workers=1, progress=False)
    assert info["failed"] == 2 and info["diverged"] == 2, info
    rows = pq.read_table(tmp_path / "out" / "table.parquet").to_pylist()
    assert len(rows) == 4
    for r in rows:
        if r["case"] == "bad gains":
            assert r["status"] == "failed" and "gain 'kp' has 3 entries" in r["error"], r
            assert np.isnan(r["max_error_norm"]) and r["diverged"] is None, r
        else:  # the 0.5 rad step leaves the 1 mrad "divergence" band at once
            assert r["status"] == "diverged" and r["diverged"] is True, r
            assert "link error" in r["error"] and r["sim_time"] < 0.3, r
    section = (tmp_path / "out" / "section.md").read_text()
    assert "2 x failed (bad gains)" in section and "gain 'kp' has 3 entries" in section


def _ott_point(tmp_path, scale: float):
    sweep = _write(
        tmp_path / "ott.yaml",
        f"""\
base: ott_move_3iter
set: {{duration: 0.05}}
diverged_error: 10.0
axes:
  - {{path: passive_spring_scale, values: [{scale}]}}
metrics: [ott_task_error, ott_alpha, ott_contraction]
""",
    )
    loaded = load_sweep(sweep)
    return run_point(loaded.plan, loaded.points()[0])


def test_where_ott_refuses_to_build_the_row_says_so_and_gives_alpha(tmp_path):
    row = _ott_point(tmp_path, 0.01)
    assert row["status"] == "failed" and "Assumption" in row["error"], row
    # alpha scales with 1 / K_b: 0.0314 at the paper's K_b (the next test) -> 3.14.
    assert row["ott_alpha"] > 1.0 and np.isfinite(row["ott_contraction"]), row
    assert np.isnan(row["ott_task_error"]), row
    ok = _ott_point(tmp_path, 1.0)
    assert ok["status"] == "ok", ok
    np.testing.assert_allclose(
        row["ott_alpha"],
        100.0 * ok["ott_alpha"],
        rtol=1e-9,
        err_msg="alpha_g + alpha_c must scale with 1 / K_b",
    )
    assert ok["ott_task_error"] < 1e-2, ok


# -- bad sweep files ------------------------------------------------------------------------
BASE_OK = "base: single_joint_step\nmetrics: [max_error_norm]\n"


@pytest.mark.parametrize(
    "text, key",
    [
        ("axes: [{path: controller.kd.0, valuez: [1.0]}]", "axes[0].valuez"),
        ("axes: [{path: controller.kd.0, values: [fast]}]", "axes[0].values[0]"),
        ("axes: [{path: controller.kd.0, values: []}]", "axes[0].values"),
        ("axes: [{path: controller.kd.0, low: 1.0, high: 2.0, num: 0}]", "axes[0].num"),
        ("axes: [{path: controller.kd.0, values: [.nan]}]", "axes[0].values"),
        ("axes: [{path: controller.nope, values: [1.0]}]", "axes[0].path"),
        ("axes: [{path: controller.kd.3, values: [1.0]}]", "axes[0].path"),
        ("axes: [{path: saturate, values: [1.0]}]", "axes[0].path"),
        ("axes: [{path: spring_scale, values: [-1.0]}]", "spring_scale"),
        (
            "axes: [{path: controller.kd.0, values: [1.0]}]\n"
            "figures: [!HeatMap {metric: max_error_norm, "
            "x: controller.kd.0, y: payload.mass}]",
            "figures[0].y",
        ),
        (
            "cases: [{label: a, set: {controller: !MotorPd {kq: [1.0]}}}]",
            "cases[0].set.controller.kq",
        ),
    ],
)
def test_bad_sweep_files_exit_2_naming_file_and_key(tmp_path, capsys, text, key):
    path = _write(tmp_path / "bad.yaml", BASE_OK + text + "\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ej-drake: error:") and len(err.splitlines()) == 1, err
    assert "bad.yaml" in err and key in err, err
    assert not (tmp_path / "out").exists(), "nothing is written for a bad sweep file"


def test_unknown_metric_and_missing_base_are_named(tmp_path):
    path = _write(
        tmp_path / "m.yaml",
        "base: single_joint_step\nmetrics: [speed]\naxes: [{path: duration, values: [0.1]}]\n",
    )
    with pytest.raises(ConfigError, match=r"metrics\[0\]: unknown metric 'speed'"):
        load_sweep(path)
    path = _write(tmp_path / "b.yaml", "base: no_such_scenario\nmetrics: [max_error]\n")
    with pytest.raises(ConfigError, match=r"b.yaml: base: scenario 'no_such_scenario' not found"):
        load_sweep(path)
    path = _write(
        tmp_path / "o.yaml",
        "base: single_joint_step\nmetrics: [ott_alpha]\naxes: [{path: duration, values: [0.1]}]\n",
    )
    with pytest.raises(ConfigError, match=r"metrics\[0\]: 'ott_alpha' needs an OttCompliance"):
        load_sweep(path)


def test_workers_and_scheduler_together_exit_2(local_run, capsys):
    loaded, _, _ = local_run
    assert (
        main(["sweep", str(loaded.path), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    )
    assert "not both" in capsys.readouterr().err


# -- points, edits and ids ----------------------------------------------------------------
def test_point_ids_are_stable_and_cases_skip_axes(tmp_path):
    text = TINY.replace(
        "axes:", "cases:\n  - {label: a}\n  - {label: b, skip_axes: [controller.kd.0]}\naxes:"
    )
    path = _write(tmp_path / "s.yaml", text)
    one, two = load_sweep(path).points(), load_sweep(path).points()
    assert [p.id for p in one] == [p.id for p in two]
    assert len(one) == 4 + 2 and len({p.id for p in one}) == 6
    assert all("controller.kd.0" not in p.values for p in one if p.case == "b")
    other = _write(tmp_path / "o.yaml", text.replace("30.0", "31.0"))
    assert {p.id for p in load_sweep(other).points()} & {p.id for p in one} == {
        p.id for p in one if p.values.get("controller.kp.0") == 10.0
    }


def test_monte_carlo_draws_are_seeded_and_within_their_ranges(tmp_path):
    text = (
        "base: single_joint_step\nmetrics: [max_error]\nsample: {count: 7, seed: 3}\n"
        "axes:\n  - {path: controller.kp.0, low: 5.0, high: 50.0, spacing: log}\n"
        "  - {path: sensor_noise.seed, values: [0, 1, 2]}\n"
        "set: {sensor_noise: {position_std: 1.0e-4}}\n"
    )
    path = _write(tmp_path / "mc.yaml", text)
    a, b = load_sweep(path).points(), load_sweep(path).points()
    assert len(a) == 7 and [p.values for p in a] == [p.values for p in b]
    assert all(5.0 <= p.values["controller.kp.0"] <= 50.0 for p in a)
    assert {p.values["sensor_noise.seed"] for p in a} <= {0.0, 1.0, 2.0}
    other = _write(tmp_path / "mc2.yaml", text.replace("seed: 3", "seed: 4"))
    assert [p.values for p in load_sweep(other).points()] != [p.values for p in a]


def test_a_tag_switches_the_controller_keeping_its_gains_and_axes_set_entries(tmp_path):
    from ej_drake.sweep.run import point_scenario

    text = (
        "base: giusti_payload_idpb\nmetrics: [max_error]\n"
        "cases:\n  - {label: ID, set: {controller: !ClassicalId {extra_pole: [50.0]}}}\n"
        "axes:\n  - {path: controller.lam.2, values: [33.0]}\n"
        "  - {path: sensor_noise.seed, values: [4]}\n"
        "  - {path: controller.kcb3, values: [7.0]}\n"
    )
    loaded = load_sweep(_write(tmp_path / "g.yaml", text))
    (p,) = loaded.points()
    sc, _ = point_scenario(loaded.plan, p)
    base = load_scenario("giusti_payload_idpb").scenario.controller
    c = sc.scenario.controller
    assert type(c).__name__ == "ClassicalId" and c.extra_pole == [50.0]
    assert c.kcb1 == base.kcb1 and c.kcb2 == base.kcb2, "gains shared by both types are kept"
    assert c.lam == base.lam[:2] + [33.0] + base.lam[3:], c.lam
    assert c.kcb3 == [7.0], "a list field without an index gets one entry for all joints"
    assert sc.scenario.sensor_noise.seed == 4 and isinstance(sc.scenario.sensor_noise.seed, int)
    bad = _write(tmp_path / "b.yaml", text.replace("values: [4]", "values: [4.5]"))
    with pytest.raises(ConfigError, match=r"sensor_noise.seed: needs an integer"):
        load_sweep(bad)


# -- the model-error factor and the base stiffness in the scenario layer ----------------------
def test_controller_mass_scale_changes_the_controller_model_only():
    base = load_scenario("giusti_fast_fwd_idpb")
    sc = copy.deepcopy(base.scenario)
    sc.controller_mass_scale = 1.25
    exact = build_scenario(base)
    wrong = build_scenario(LoadedScenario(sc, base.path))
    q = np.linspace(-0.4, 0.6, 7)
    Ir = np.diag(wrong.controller_model.tree.reflected_inertia)
    M_true = mass_matrix(exact.controller_model.tree, q)
    M_ctrl = mass_matrix(wrong.controller_model.tree, q)
    np.testing.assert_allclose(
        M_ctrl - Ir,
        1.25 * (M_true - Ir),
        rtol=1e-12,
        atol=1e-12,
        err_msg="link inertias of the controller model not scaled",
    )
    # The simulated plant is the robot file's: Drake's mass matrix of the plant in the
    # sweep's diagram equals the exact model's (and the exact model equals Drake's).
    mbp = wrong.plant.plant
    ctx = mbp.CreateDefaultContext()
    mbp.SetPositions(ctx, wrong.plant.instance, q)
    M_plant = mbp.CalcMassMatrix(ctx)
    np.testing.assert_allclose(
        M_plant[:7, :7],
        M_true,
        rtol=1e-9,
        atol=1e-12,
        err_msg="the simulated plant must keep the file's masses",
    )
    np.testing.assert_allclose(
        gravity(wrong.controller_model.tree, q),
        1.25 * gravity(exact.controller_model.tree, q),
        rtol=1e-12,
        atol=1e-12,
    )
    sc.controller_mass_scale = float("nan")
    from ej_drake.scenario.schema import check_scenario

    with pytest.raises(
        ValueError, match=r"s.yaml: controller_mass_scale: got nan \(finite and > 0\)"
    ):
        check_scenario(sc, "s.yaml")


def test_mass_scale_keeps_drake_tags_of_the_model_file():
    from ej_drake.robot import load_robot
    from ej_drake.robot.mass_scale import scaled_model_text

    robot = load_robot("hand_arm")
    text, kind = scaled_model_text(robot.model_path, 2.0)
    assert kind == "urdf" and "drake:point_contact_stiffness" in text and "ns0:" not in text
    assert 'value="3.0"' in text, "the 1.5 kg links should weigh 3 kg"


def test_passive_spring_scale_changes_plant_and_controller_base_stiffness():
    base = load_scenario("ott_move_3iter")
    sc = copy.deepcopy(base.scenario)
    sc.passive_spring_scale = 0.5
    built = build_scenario(LoadedScenario(sc, base.path))
    np.testing.assert_allclose(np.diag(built.controller.task.K_b), [5000.0])
    assert built.plant.robot.spec.joints["base_joint"].spring.stiffness == 5000.0


# -- shipped sweeps and the reproduction report -----------------------------------------------
def test_every_shipped_sweep_loads_and_one_point_of_each_runs():
    files = sweep_files()
    assert {p.stem for p in files} >= {
        "giusti_payload_mass_error",
        "keppler_impact_damping",
        "ott_base_stiffness",
    }
    for path in files:
        loaded = load_sweep(path)
        full = load_sweep(path, full=True)
        assert len(full.points()) > len(loaded.points()) >= 20, path.name
        assert len(loaded.points()) <= 150, f"{path.name}: default size must stay small"
        p = loaded.points()[0]
        plan = copy.deepcopy(loaded.plan)
        plan.edits = plan.edits + [("set", "duration", 0.05)]  # a smoke run, not the study
        row = run_point(plan, Point(p.index, p.id, p.case, p.values))
        assert row["status"] in ("ok", "failed", "diverged") and row["wall_time"] > 0, row
        assert row["status"] != "failed" or "Assumption" in row["error"], row


def test_reproduce_report_includes_the_sections_of_sweeps_below_it(
    local_run, tmp_path, monkeypatch
):
    import shutil
    import types

    from ej_drake.report import reproduce as rp

    _, out_local, _ = local_run
    shutil.copytree(out_local, tmp_path / "sweeps" / "tiny")
    (found,) = sweep_sections(tmp_path)
    assert "![Figure 1](sweeps/tiny/fig1_heatmap_max_error_norm.png)" in found
    assert "[table.csv](sweeps/tiny/table.csv)" in found
    mod = types.ModuleType("ej_fake_sweep_paper")
    mod.run = lambda out, progress=True: []
    mod.replay_specs = lambda: []
    monkeypatch.setitem(sys.modules, "ej_fake_sweep_paper", mod)
    from ej_drake.papers.paper import Paper

    monkeypatch.setattr(rp, "PAPERS", {"fake": Paper("fake", "fake", mod.run, replays=lambda: [])})
    assert rp.reproduce("fake", tmp_path) == 0
    report = (tmp_path / "report.md").read_text()
    assert "## Sweep: tiny" in report and "sweeps/tiny/fig1_heatmap" in report


def test_energy_margin_metric_is_the_checks_audit(tmp_path):
    """The energy_margin metric of a point equals `ej-drake check`'s energy margin of
    that point's scenario, and a controller without a storage function gives NaN."""
    from ej_drake.analysis.check import check_scenario

    text = (
        "title: margin\nbase: keppler_hold\nset: {duration: 0.05}\n"
        "axes:\n  - {path: controller.kp.0, values: [1000.0, 400.0]}\n"
        "metrics: [energy_margin]\n"
    )
    loaded = load_sweep(_write(tmp_path / "m.yaml", text))
    rows = [run_point(loaded.plan, p) for p in loaded.points()]
    assert all(r["status"] == "ok" for r in rows), rows
    from ej_drake.sweep.run import point_scenario

    for p, row in zip(loaded.points(), rows):
        sc, _ = point_scenario(loaded.plan, p)
        expected = check_scenario(sc, audit=True)["energy_margin"]
        assert row["energy_margin"] == pytest.approx(expected, abs=1e-12), (row, expected)
        assert row["energy_margin"] >= -1e-3, row  # Keppler's loop is passive (Prop. 2)
    _write(
        tmp_path / "zero.yaml", "robot: single_joint\ncontroller: !ZeroTorque {}\nduration: 0.05\n"
    )
    zero = (
        "title: zero\nbase: zero.yaml\n"
        "axes:\n  - {path: spring_scale, values: [1.0]}\nmetrics: [energy_margin]\n"
    )
    loaded = load_sweep(_write(tmp_path / "z.yaml", zero))
    (p,) = loaded.points()
    row = run_point(loaded.plan, p)
    assert row["status"] == "ok" and np.isnan(row["energy_margin"]), row
