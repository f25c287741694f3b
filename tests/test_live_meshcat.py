"""Meshcat through the CLI: offline recordings say nothing about a server; a
scenario with ``meshcat: true`` serves a live session until Ctrl-C.

Real processes: the installed CLI (``python -m ej_drake.cli.main``), a real
Meshcat server, the live page fetched over HTTP and rendered in headless Chromium.
"""

import re
import signal
import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np
from PIL import Image

from ej_drake.scenario import scenarios_dir
from ej_drake.viz.browser import BrowserMissing, find_chromium, screenshot

CLI = [sys.executable, "-m", "ej_drake.cli.main"]


def _live_file(tmp_path):
    """single_joint_step with ``meshcat: true``, in a temp folder."""
    text = (scenarios_dir() / "single_joint_step.yaml").read_text()
    text = text.replace("robot: single_joint", "robot: single_joint\nmeshcat: true")
    path = tmp_path / "live_step.yaml"
    path.write_text(text)
    return path


def test_offline_replay_prints_no_listening_line(tmp_path):
    proc = subprocess.run(
        CLI
        + [
            "run",
            "single_joint_step",
            "--replay",
            "--duration",
            "0.2",
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout + proc.stderr
    assert "listening" not in text.lower() and "http://" not in text, (
        f"an offline replay announced a Meshcat server:\n{text}"
    )
    assert (tmp_path / "out" / "replay.html").stat().st_size > 1e6


def test_meshcat_true_with_exaggerate_is_refused(tmp_path):
    proc = subprocess.run(
        CLI
        + ["run", str(_live_file(tmp_path)), "--exaggerate", "10", "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "meshcat" in proc.stderr and "--exaggerate" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "http://" not in proc.stdout + proc.stderr, "a server was started for a refused run"


class _Lines:
    """The lines of a stream, read by a thread (the process does not end by itself)."""

    def __init__(self, stream):
        self.lines = []
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream):
        for line in stream:
            self.lines.append(line)

    def wait_for(self, pattern, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for line in self.lines:
                m = re.search(pattern, line)
                if m:
                    return m
            time.sleep(0.05)
        return None

    def text(self):
        self._thread.join(timeout=10)
        return "".join(self.lines)


def test_meshcat_true_serves_a_live_session_until_ctrl_c(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        CLI + ["run", str(_live_file(tmp_path)), "--duration", "0.5", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    stdout, stderr = _Lines(proc.stdout), _Lines(proc.stderr)
    try:
        m = stdout.wait_for(r"Meshcat: (http://\S+)", 120)
        assert m, f"no Meshcat URL on stdout: {stdout.lines} {stderr.lines}"
        url = m.group(1)
        assert stdout.wait_for(r"^live_step: max error norm", 120), (stdout.lines, stderr.lines)
        # The run finished and its files are in --out while the session is served.
        for name in ("metrics.json", "run.npz", "tracking.png"):
            assert (out / name).is_file(), f"{name} not in --out: {sorted(out.iterdir())}"
        assert stderr.wait_for(r"Ctrl-C to stop", 30), stderr.lines
        time.sleep(0.5)
        assert proc.poll() is None, "the session ended by itself"
        page = urllib.request.urlopen(url, timeout=10).read().decode()
        assert "meshcat" in page.lower(), page[:300]
        try:
            chromium = find_chromium()
        except BrowserMissing:
            chromium = None  # the browser half is covered (and required) in test_replay_browser
        if chromium is not None:
            png = screenshot(url, tmp_path / "live.png", 3000, chromium=chromium)
            img = np.asarray(Image.open(png).convert("RGB"), float)
            coloured = int(np.sum(img.max(axis=2) - img.min(axis=2) > 80))
            assert coloured > 200, f"the live page shows no robot ({coloured} coloured pixels)"
        proc.send_signal(signal.SIGINT)  # Ctrl-C
        try:
            rc = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            raise AssertionError(
                f"still running 30 s after Ctrl-C; stdout {stdout.lines}, stderr {stderr.lines}"
            ) from None
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = stderr.text()
    text = stdout.text() + err
    assert rc == 0, f"exit code {rc} after Ctrl-C:\n{err}"
    assert "Traceback" not in err and "interrupted" not in err, err
    assert text.count("http://") == 1, f"the URL must be printed once:\n{text}"
    assert "listening" not in text.lower(), text


# -- the notebooks' side: live_unavailable, run_live, replay_iframe ---------------------
def test_live_unavailable_says_why_no_browser_can_watch():
    from ej_drake.viz.live import live_unavailable

    assert live_unavailable({"DISPLAY": ":0"}, "linux") is None
    assert live_unavailable({}, "darwin") is None
    assert "display" in live_unavailable({}, "linux")
    assert "CI" in live_unavailable({"CI": "true", "DISPLAY": ":0"}, "linux")
    # The override wins both ways.
    assert live_unavailable({"CI": "true", "EJ_DRAKE_LIVE": "1"}, "linux") is None
    assert "EJ_DRAKE_LIVE=0" in live_unavailable({"EJ_DRAKE_LIVE": "0", "DISPLAY": ":0"}, "linux")


def test_run_live_records_and_replay_iframe_inlines_the_page(tmp_path, recwarn):
    """A real Meshcat server: run_live (as fast as possible) publishes the recording,
    replay_iframe puts the whole StaticHtml page, escaped, into an iframe's srcdoc."""
    import html

    from ej_drake.scenario import load_scenario
    from ej_drake.viz.live import replay_iframe, run_live
    from ej_drake.viz.replay import make_meshcat, save_replay

    meshcat = make_meshcat()
    live = run_live(
        load_scenario(scenarios_dir() / "single_joint_step.yaml"),
        meshcat,
        duration=0.2,
        realtime_rate=0.0,
    )
    assert live.log.t[-1] >= 0.2 - 1e-9
    page = meshcat.StaticHtml()
    assert "animation" in page.lower() and len(page) > 1e6
    path = save_replay(meshcat, tmp_path / "replay.html")
    for source in (path, str(path), page):
        frame = replay_iframe(source, height=300).data
        assert frame.startswith('<div><iframe srcdoc="') and 'height="300"' in frame
        srcdoc = frame.split('srcdoc="', 1)[1].split('" width=', 1)[0]
        assert '"' not in srcdoc and html.unescape(srcdoc) == page
    assert not [w for w in recwarn if "IFrame" in str(w.message)], "IPython warned"
