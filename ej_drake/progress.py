"""A dependency-free text progress bar for long simulations (stderr)."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """``bar.update(t, T)`` redraws ``label [#####.....] 50% t=1.00/2.00 s  3.2 s``.

    On a non-interactive stream it prints at 25 % steps (``lines`` = 4) instead of
    redrawing. ``unit="step"`` counts steps instead of simulated seconds.
    """

    def __init__(self, label: str, width: int = 30, stream=None, unit: str = "s",
                 lines: int = 4):
        self.label, self.width, self.unit, self.lines = label, width, unit, max(int(lines), 1)
        self.stream = sys.stderr if stream is None else stream
        self.start = time.perf_counter()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_quarter = -1

    def update(self, t: float, T: float, what: str = "") -> None:
        """Redraw at t of T (simulated seconds, or steps if ``unit`` is not "s");
        ``what`` names the current step."""
        frac = 0.0 if T <= 0 else min(max(t / T, 0.0), 1.0)
        filled = int(round(frac * self.width))
        where = f"t={t:.2f}/{T:.2f} s" if self.unit == "s" else f"{t:g}/{T:g} {self.unit}"
        line = (
            f"{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {100 * frac:3.0f}% "
            f"{where}  {time.perf_counter() - self.start:.1f} s"
        ) + (f"  {what}" if what else "")
        if self.tty:
            self.stream.write("\r\033[K" + line)
            self.stream.flush()
        else:
            quarter = int(frac * self.lines)
            if quarter != self._last_quarter:
                self._last_quarter = quarter
                self.stream.write(line + "\n")
                self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
