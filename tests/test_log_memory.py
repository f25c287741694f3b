"""A run's log streams to disk (issue 27): the same run, memory flat in its length."""

import importlib.util
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

import ej_drake.scenario.run as run
from ej_drake.analysis.metrics import tracking_metrics
from ej_drake.errors import OutputError, SimulationDiverged
from ej_drake.scenario import build_scenario, load_scenario, simulate
from ej_drake.scenario.logstore import HEADER_BYTES, LogStore
from ej_drake.viz.plots import plot_series

REPO = Path(__file__).resolve().parents[1]


def _bench():
    spec = importlib.util.spec_from_file_location(
        "bench_memory", REPO / "benchmarks" / "bench_memory.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _same(a, b):
    for k in run.SERIES:
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape and np.array_equal(x, y), k


def test_log_store_files_are_npy_after_every_block(tmp_path):
    store = LogStore({"t": None, "x": 3, "e": 0}, folder=tmp_path / "s")
    rng = np.random.default_rng(1)
    t, x = [], []
    for k in (5, 1, 7):
        t.append(rng.normal(size=k))
        x.append(rng.normal(size=(k, 3)))
        store.append({"t": t[-1], "x": x[-1], "e": np.zeros((k, 0))})
        assert np.array_equal(np.load(store.path("x")), np.vstack(x))  # a valid .npy now
    assert store.rows == 13 and store.path("t").stat().st_size == HEADER_BYTES + 13 * 8
    assert np.array_equal(store.mapped("t"), np.concatenate(t))
    assert np.array_equal(store.read("x", 4, 9), np.vstack(x)[4:9])
    assert store.mapped("e").shape == (13, 0) and store.read("e", 0, 13).shape == (13, 0)
    with pytest.raises(ValueError):
        store.append({"t": np.zeros(2), "x": np.zeros((3, 3)), "e": np.zeros((2, 0))})


def test_temporary_store_is_removed_with_its_log():
    store = LogStore({"t": None})
    folder = store.folder
    store.append({"t": np.arange(3.0)})
    assert folder.is_dir()
    del store
    assert not folder.exists()


def test_a_full_device_is_one_error_naming_the_file(tmp_path):
    """A write the kernel refuses (ENOSPC from /dev/full) is an OutputError naming
    the file, not an OSError from deep inside the run."""
    store = LogStore({"t": None}, folder=tmp_path)
    store._files["t"] = open("/dev/full", "wb", buffering=0)
    with pytest.raises(OutputError) as err:
        store.append({"t": np.arange(3.0)})
    assert str(tmp_path / "t.npy") in str(err.value)
    assert "no space left on the device" in str(err.value), str(err.value)


@pytest.mark.parametrize("name", ["centauro_arm_fast_pd", "keppler_tracking", "ott_move_3iter"])
def test_streamed_run_equals_the_run_in_memory(name, monkeypatch, tmp_path):
    """Every series, the metrics, run.npz and the plotted envelope: the same whether
    the samples moved to disk in many small chunks or stayed in memory."""
    T = 1.5
    loaded = load_scenario(name)
    kept = simulate(build_scenario(loaded, duration=T), duration=T)
    assert kept.store is None
    monkeypatch.setattr(run, "LOG_CHUNK_BYTES", 20_000)
    streamed = simulate(build_scenario(loaded, duration=T), duration=T)
    assert streamed.store is not None and streamed.store.rows == len(kept.t)
    assert isinstance(streamed.q, np.memmap)
    _same(kept, streamed)
    a, b = tracking_metrics(kept), tracking_metrics(streamed)
    a.pop("wall_time"), b.pop("wall_time")
    assert a == b
    monkeypatch.setattr(run, "BLOCK_ROWS", 97)  # blocks that do not divide the log
    b = tracking_metrics(streamed)
    b.pop("wall_time")
    assert a == b
    kept.save_npz(tmp_path / "a.npz")
    streamed.save_npz(tmp_path / "b.npz")
    A, B = np.load(tmp_path / "a.npz"), np.load(tmp_path / "b.npz")
    assert sorted(A.files) == sorted(B.files) and "joint_names" in A.files
    for k in A.files:
        assert np.array_equal(A[k], B[k]), k
    assert zipfile.ZipFile(tmp_path / "b.npz").testzip() is None
    for x, y in zip(plot_series(kept, 300), plot_series(streamed, 300)):
        assert np.array_equal(x, y)


def test_plot_envelope_keeps_every_extreme():
    loaded = load_scenario("centauro_arm_fast_pd")
    log = simulate(build_scenario(loaded, duration=1.0), duration=1.0)
    t, q, q_d, u = plot_series(log, 100)
    assert len(t) <= 100 and t[0] == log.t[0] and t[-1] == log.t[-1]
    assert np.array_equal(q.max(0), log.q[:, log.measured].max(0))
    assert np.array_equal(u.min(0), log.motor_torque.min(0))


def test_streamed_divergence_keeps_the_log_up_to_the_last_good_sample(monkeypatch, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        textwrap.dedent(
            """\
            robot: single_joint
            trajectory: !Hold {positions: [0.5]}
            controller: !MotorPd {kp: [20.0], kd: [1.0e+4]}
            control_period: 0.01
            duration: 2.0
            log_period: 0.0001
            """
        )
    )
    errs = []
    for chunk in (run.LOG_CHUNK_BYTES, 2_000):
        monkeypatch.setattr(run, "LOG_CHUNK_BYTES", chunk)
        with pytest.raises(SimulationDiverged) as info:
            simulate(build_scenario(load_scenario(path)))
        errs.append(info.value)
    kept, streamed = errs[0].log, errs[1].log
    assert kept.store is None and streamed.store is not None
    assert len(kept.t) > 10
    _same(kept, streamed)


def _memory_run(tmp_path, durations):
    bench = _bench()
    scenario = bench.write_scenario(tmp_path, "discrete")
    peaks = {}
    for T in durations:
        rss, _ = bench.run_peak(scenario, T, tmp_path / f"out_{T:g}")
        peaks[T] = rss
    return peaks


def _first_equal(tmp_path, short, long):
    a = np.load(tmp_path / f"out_{short:g}" / "run.npz")
    b = np.load(tmp_path / f"out_{long:g}" / "run.npz")
    n = len(a["t"])
    assert len(b["t"]) > n
    for k in run.SERIES:
        assert np.array_equal(a[k], b[k][:n]), k


def test_peak_memory_does_not_grow_with_the_run(tmp_path):
    """`ej-drake run` of the 7-DoF arm at 1 kHz (discrete plant), each length in
    its own process: 150 s peaks within 50 MB of 10 s (the full 600 s claim is the
    slow test below); the 150 s log starts with the 60 s run's log."""
    peaks = _memory_run(tmp_path, [10.0, 60.0, 150.0])
    assert peaks[150.0] - peaks[10.0] <= 50.0, peaks
    _first_equal(tmp_path, 60.0, 150.0)


@pytest.mark.slow
def test_peak_memory_of_600_s_is_within_50_mb_of_10_s(tmp_path):
    peaks = _memory_run(tmp_path, [10.0, 60.0, 600.0])
    assert peaks[600.0] - peaks[10.0] <= 50.0, peaks
    _first_equal(tmp_path, 60.0, 600.0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-v"]))


def test_streamed_run_logger_blocks_read_back_whole(monkeypatch):
    """built.log_data (the whole plant's state, environment bodies included) reads
    the samples on disk and those still in the logger: Keppler's impact run (rope
    pendulum bodies beside the arm) gives the same log and contact episodes."""
    from ej_drake.papers.keppler.experiment import impact_run
    from ej_drake.scenario.run import advance, collect_log

    loaded = load_scenario("hand_arm_hold")
    kept = impact_run(loaded, T=0.6)
    monkeypatch.setattr(run, "LOG_CHUNK_BYTES", 30_000)
    streamed = impact_run(loaded, T=0.6)
    assert streamed[0].store is not None and kept[0].store is None
    _same(kept[0], streamed[0])
    assert kept[1] == streamed[1] and kept[1], (kept[1], streamed[1])
    built = build_scenario(loaded, duration=0.3)
    _, ctx, _ = advance(built, 0.3)
    t, x = built.log_data("state", ctx)  # before collect_log: disk + the logger's tail
    log = collect_log(built, ctx)
    assert len(t) == len(log.t) and np.array_equal(t, log.t)
    assert np.array_equal(x[:, : log.q.shape[1]], log.q)
