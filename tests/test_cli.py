"""The ej-drake command: list, run (metrics, time series, plots)."""

import json
import os
import subprocess
import sys
from pathlib import Path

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
            sys.executable,
            "-m",
            "ej_drake.cli.main",
            "run",
            "single_joint_step",
            "--duration",
            "0.3",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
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


def _readme_commands():
    """Every `ej-drake ...` line of the README's sh code blocks (comments cut)."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    lines = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = line.split("#", 1)[0].strip()
            if line.startswith("ej-drake "):
                lines.append(line)
    return lines


def test_readme_commands_work_from_any_folder(tmp_path):
    """The README's CLI examples name shipped scenarios and sweeps by name, so they
    work from any folder: `list`, `run` (shortened) and `check` (no audit) run; the
    file of `sweep` and the arguments of `reproduce` are checked (their runs are the
    slow suite's)."""
    import shlex
    import shutil

    from ej_drake.cli.main import make_parser
    from ej_drake.sweep.load import load_sweep

    cli = shutil.which("ej-drake") or str(Path(sys.executable).parent / "ej-drake")
    commands = _readme_commands()
    kinds = {shlex.split(c)[1] for c in commands}
    assert {"list", "run", "check", "reproduce", "sweep"} <= kinds, commands
    for k, command in enumerate(commands):
        argv = shlex.split(command)[1:]
        if "--help" in argv or "--version" in argv:
            proc = subprocess.run([cli, *argv], capture_output=True, text=True, cwd=tmp_path)
            assert proc.returncode == 0 and proc.stdout.startswith(("usage:", "ej-drake ")), (
                command,
                proc.stdout[:200],
                proc.stderr[-500:],
            )
            continue
        make_parser().parse_args(argv)  # every README line parses
        if argv[0] in ("list", "run", "check"):
            if argv[0] == "run":
                argv += ["--duration", "0.05"]
            if argv[0] == "check":
                argv += ["--no-audit"]
            if argv[0] != "list":
                argv += ["--out", str(tmp_path / f"out{k}")]
            proc = subprocess.run([cli, *argv], capture_output=True, text=True, cwd=tmp_path)
            assert proc.returncode == 0, (command, proc.stderr[-2000:])
        elif argv[0] == "sweep":
            load_sweep(argv[1])  # raises if the name does not resolve from here


def test_version_and_help_with_examples():
    import ej_drake

    cli = str(Path(sys.executable).parent / "ej-drake")
    proc = subprocess.run([cli, "--version"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.startswith(f"ej-drake {ej_drake.__version__} "), (
        proc.stdout,
        proc.stderr,
    )
    proc = subprocess.run([cli, "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "examples:" in proc.stdout and "exit codes:" in proc.stdout


def test_closed_pipe_is_quiet():
    """`ej-drake list | head -1`: the reader leaves early; no BrokenPipeError traceback."""
    cli = str(Path(sys.executable).parent / "ej-drake")
    # Unbuffered, every line is written at once: the later ones meet a closed pipe.
    proc = subprocess.run(
        f"'{cli}' list --all | head -1",
        shell=True,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    assert len(proc.stdout.splitlines()) == 1, proc.stdout
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr
