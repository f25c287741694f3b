"""The ej-drake command: list, run (metrics, time series, plots)."""

import json
import subprocess
import sys

import numpy as np

from ej_drake.cli.main import main
from ej_drake.scenario import scenario_files


def test_list_shows_every_scenario_with_description(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for path in scenario_files():
        line = next((ln for ln in out.splitlines() if ln.startswith(path.name)), None)
        assert line is not None, f"{path.name} missing from `ej-drake list`:\n{out}"
        assert len(line.split(None, 1)) == 2, f"no description for {path.name}: {line!r}"


def test_run_writes_metrics_timeseries_and_plots(tmp_path):
    proc = subprocess.run(
        [
            sys.executable, "-m", "ej_drake.cli.main", "run", "single_joint_step",
            "--duration", "0.3", "--out", str(tmp_path),
        ],
        capture_output=True, text=True,
        cwd=tmp_path,  # the installed package, not the source tree in the cwd
    )
    assert proc.returncode == 0, proc.stderr
    assert "100%" in proc.stderr, f"no progress bar on stderr: {proc.stderr!r}"
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["joints"] == ["joint"], m
    for key in ("final_error", "max_error", "max_motor_torque"):
        assert len(m[key]) == 1 and np.isfinite(m[key][0]), (key, m)
    assert m["max_motor_torque"][0] > 1.0, "the step needs torque; got none"
    run = np.load(tmp_path / "run.npz")
    t = run["t"]
    assert t[0] == 0.0 and abs(t[-1] - 0.3) < 2e-3, (t[0], t[-1])
    np.testing.assert_allclose(np.diff(t), 1e-3, rtol=1e-9, err_msg="log period")
    assert run["q"].shape == (len(t), 1) and run["motor_torque"].shape == (len(t), 1)
    # The logged error is the metrics' error: q - q_d over the run.
    err = np.abs(run["q"][:, 0] - run["desired"][:, 0])
    np.testing.assert_allclose(err.max(), m["max_error"][0], rtol=1e-12)
    np.testing.assert_allclose(err[-1], m["final_error"][0], rtol=1e-12)
    for png in ("tracking.png", "torques.png"):
        data = (tmp_path / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, png
