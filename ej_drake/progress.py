"""A dependency-free text progress bar for long simulations (stderr)."""

from __future__ import annotations

import shutil
import sys
import time


class ProgressBar:
    """``bar.update(t, T)`` redraws ``label [#####.....] 50% t=1.00/2.00 s  3.2 s``.

    On a non-interactive stream it prints at 25 % steps (``lines`` = 4) instead of
    redrawing. ``unit="step"`` counts steps instead of simulated seconds;
    ``unit="expected s"`` shows the fraction of an expected wall time T (s):
    ``reproduce [###.......] 31% of ~200 s expected  62.1 s``.
    """

    def __init__(self, label: str, width: int = 30, stream=None, unit: str = "s", lines: int = 4):
        self.label, self.width, self.unit, self.lines = label, width, unit, max(int(lines), 1)
        self.stream = sys.stderr if stream is None else stream
        self.start = time.perf_counter()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_quarter = -1
        self._line = ""

    def update(self, t: float, T: float, what: str = "") -> None:
        """Redraw at t of T (simulated seconds, or steps if ``unit`` is not "s");
        ``what`` names the current step."""
        frac = 0.0 if T <= 0 else min(max(t / T, 0.0), 1.0)
        filled = int(round(frac * self.width))
        if self.unit == "s":
            where = f"t={t:.2f}/{T:.2f} s"
        elif self.unit == "expected s":
            where = f"of ~{T:.0f} s expected"
        else:
            where = f"{t:g}/{T:g} {self.unit}"
        line = (
            f"{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {100 * frac:3.0f}% "
            f"{where}  {time.perf_counter() - self.start:.1f} s"
        ) + (f"  {what}" if what else "")
        if self.tty:
            # One terminal line: a wrapped line would not be redrawn in place.
            self._line = line[: max(shutil.get_terminal_size().columns - 1, 20)]
            self.stream.write("\r\033[K" + self._line)
            self.stream.flush()
        else:
            quarter = int(frac * self.lines)
            if quarter != self._last_quarter:
                self._last_quarter = quarter
                self.stream.write(line + "\n")
                self.stream.flush()

    def message(self, text: str, stream=None) -> None:
        """Print one line (to ``stream``, stdout by default) above the bar: on a
        terminal the bar is cleared first and redrawn after it."""
        stream = sys.stdout if stream is None else stream
        if self.tty and self._line:
            self.stream.write("\r\033[K")
            self.stream.flush()
        stream.write(text + "\n")
        stream.flush()
        if self.tty and self._line:
            self.stream.write(self._line)
            self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def progress_logger(progress):
    """An experiment's ``progress`` argument as a function of one message: a callable
    is used as it is (``ej-drake reproduce`` passes one writing ``<paper>/log.txt``
    and advancing its progress bar), True prints the message to stderr, False or
    None drops it."""
    if callable(progress):
        return progress
    if progress:
        return lambda msg: print(msg, file=sys.stderr, flush=True)
    return lambda msg: None
