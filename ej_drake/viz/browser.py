"""Screenshots of a replay.html in headless Chromium (docs/pydrake_pitfalls.md).

Chromium renders the self-contained replay offline with software WebGL;
``--virtual-time-budget`` runs the page's clock (and the Meshcat animation) for
that many milliseconds before the screenshot is taken, so two budgets give two
moments of the animation. Used by the browser test and for README pictures.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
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


def screenshot(
    html: Path,
    png: Path,
    virtual_time_ms: int = 5000,
    window=(800, 600),
    chromium: Optional[str] = None,
    timeout: float = 120.0,
) -> Path:
    """Open ``html`` (a file, or an ``http://`` URL such as a live Meshcat session's)
    in headless Chromium and write a PNG screenshot after ``virtual_time_ms`` of
    virtual page time. Raises RuntimeError (with Chromium's stderr) if no PNG was
    written."""
    exe = chromium or find_chromium()
    url = str(html) if str(html).startswith(("http://", "https://")) else None
    html, png = (url if url else Path(html).resolve()), Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    if png.exists():
        png.unlink()
    profile = tempfile.mkdtemp(prefix="ej_drake_chromium_")
    cmd = [exe, "--headless", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           "--hide-scrollbars", f"--user-data-dir={profile}", f"--screenshot={png}",
           f"--window-size={int(window[0])},{int(window[1])}",
           f"--virtual-time-budget={int(virtual_time_ms)}"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        cmd.insert(1, "--no-sandbox")  # Chromium refuses to run as root with the sandbox
    try:
        proc = subprocess.run(cmd + [url or html.as_uri()], capture_output=True, text=True,
                              timeout=timeout)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    if not png.is_file():
        raise RuntimeError(
            f"chromium wrote no screenshot of {html} (exit {proc.returncode}): "
            + proc.stderr[-2000:]
        )
    return png
