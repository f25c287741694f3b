"""Meshcat through the CLI: offline recordings say nothing about a server."""

import subprocess
import sys

CLI = [sys.executable, "-m", "ej_drake.cli.main"]


def test_offline_replay_prints_no_listening_line(tmp_path):
    proc = subprocess.run(CLI + ["run", "single_joint_step", "--replay", "--duration", "0.2",
                                 "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout + proc.stderr
    assert "listening" not in text.lower() and "http://" not in text, (
        f"an offline replay announced a Meshcat server:\n{text}")
    assert (tmp_path / "out" / "replay.html").stat().st_size > 1e6
