"""Screenshots of a replay.html in headless Chromium (docs/pydrake_pitfalls.md).

Chromium renders the self-contained replay offline with software WebGL;
``--virtual-time-budget`` runs the page's clock (and the Meshcat animation) for
that many milliseconds before the screenshot is taken, so two budgets give two
moments of the animation. Used by the browser test and for README pictures.

Headless Chromium sometimes never ends a ``--virtual-time-budget`` run (a known,
intermittent Chromium behaviour), or writes the screenshot and then hangs on
shutdown. Chromium 156 hung in 4 of 16 stills of the hand arm's replay with the
flags alone, and in 0 of 56 with ``--run-all-compositor-stages-before-draw``, which
is therefore always passed. :func:`screenshot` therefore kills the whole
process group after ``timeout`` seconds, or a few seconds after the screenshot is
complete on disk, keeps a complete PNG written before the hang, and otherwise tries
again (``attempts`` in all).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Optional

#: Executables tried in order (Debian's package installs ``chromium``).
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")


class BrowserMissing(RuntimeError):
    """No Chromium executable was found."""


def find_chromium() -> str:
    """Path of a Chromium executable, or raise BrowserMissing naming the fix."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    raise BrowserMissing(
        "no Chromium found (tried " + ", ".join(CHROMIUM_NAMES) + "); install it with "
        "`apt-get install chromium` (.ci/run does)"
    )


def _complete_png(path: Path) -> bool:
    """A PNG file that was written to the end (its IEND chunk is there)."""
    try:
        data = path.read_bytes()
    except OSError:
        return False
    return data.startswith(b"\x89PNG") and data.endswith(b"IEND\xaeB`\x82")


#: Seconds a Chromium run may keep going after its screenshot is complete on disk
#: (it normally exits within half a second) before its process group is killed.
EXIT_GRACE_S = 5.0


def _run_chromium(cmd, timeout: float, png: Optional[Path] = None):
    """(exit code or None if killed, stderr) of one Chromium run, in its own process
    group so that a hang leaves no browser behind. Killed after ``timeout`` seconds,
    or ``EXIT_GRACE_S`` after ``png`` is a complete PNG (a run that hangs on
    shutdown after writing its screenshot)."""
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.monotonic() + timeout
    while True:
        try:
            _, err = proc.communicate(timeout=max(0.0, min(0.25, deadline - time.monotonic())))
            return proc.returncode, err
        except subprocess.TimeoutExpired:
            pass
        now = time.monotonic()
        if png is not None and now + EXIT_GRACE_S < deadline and _complete_png(png):
            deadline = now + EXIT_GRACE_S
        if now >= deadline:
            break
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    _, err = proc.communicate()
    return None, err


def screenshot(
    html: Path,
    png: Path,
    virtual_time_ms: int = 5000,
    window=(800, 600),
    chromium: Optional[str] = None,
    timeout: float = 60.0,
    attempts: int = 3,
) -> Path:
    """Open ``html`` (a file, or an ``http://`` URL such as a live Meshcat session's)
    in headless Chromium and write a PNG screenshot after ``virtual_time_ms`` of
    virtual page time. A run that takes longer than ``timeout`` seconds is killed
    (its PNG kept if complete) and tried again, up to ``attempts`` runs. Raises
    RuntimeError (with Chromium's stderr) if no complete PNG was written."""
    exe = chromium or find_chromium()
    url = str(html) if str(html).startswith(("http://", "https://")) else None
    html, png = (url if url else Path(html).resolve()), Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    failures = []
    for _ in range(max(1, int(attempts))):
        if png.exists():
            png.unlink()
        profile = tempfile.mkdtemp(prefix="ej_drake_chromium_")
        cmd = [
            exe,
            "--headless",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--hide-scrollbars",
            # Draw each frame through every compositor stage: without it, 4 of 16
            # stills of the hand arm hung (no screenshot, killed after the timeout);
            # with it, 0 of 56 (module docstring).
            "--run-all-compositor-stages-before-draw",
            f"--user-data-dir={profile}",
            f"--screenshot={png}",
            f"--window-size={int(window[0])},{int(window[1])}",
            f"--virtual-time-budget={int(virtual_time_ms)}",
        ]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            cmd.insert(1, "--no-sandbox")  # Chromium refuses to run as root with the sandbox
        try:
            code, err = _run_chromium(cmd + [url or html.as_uri()], timeout, png)
        finally:
            shutil.rmtree(profile, ignore_errors=True)
        if _complete_png(png):
            return png
        failures.append(
            f"{'killed after %g s' % timeout if code is None else f'exit {code}'}: " + err[-1500:]
        )
    raise RuntimeError(
        f"chromium wrote no screenshot of {html} in {len(failures)} run(s): " + " | ".join(failures)
    )
