"""Real-time statistics of a control run over LCM (docs/hardware.md).

:class:`Timing` collects, per status the controller answered, the robot time of
the status, its arrival (a monotonic clock) and the command's publication; then
:meth:`Timing.summary` gives

* ``latency_us``: status received -> command published: median, p99, max;
* ``period_jitter_us``: the spread of the status arrival intervals about the
  control period (std and the largest deviation);
* ``success_rate``: libfranka's command success rate, per 100 ms window of robot
  time: the fraction of the window's control periods whose status arrived and was
  answered within the deadline (a dropped status counts as a failure); the min over
  whole windows and the mean weighted by each window's periods (a trailing
  part-window, such as the run's last status alone, weighs its share);
* ``missed_deadlines``: commands later than ``deadline`` x period;
* ``longest_gap_ms``: the longest interval between two status arrivals;
* ``scheduling``: the loop's scheduling policy (SCHED_FIFO or normal, and why);

plus the counters (dropped, delayed, rejected, duplicate statuses; watchdog trips;
``robot_stops``: 1 when the run stopped because the robot left normal operation).
:func:`write_timing` writes ``timing.json`` and ``latency.png`` (latency over time).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


class Timing:
    """Per-status timing of one run (module docstring); ``period`` s, ``deadline`` a
    fraction of the period."""

    def __init__(self, period: float, deadline: float):
        self.period = float(period)
        self.deadline = float(deadline)
        self.t, self.arrival, self.latency = [], [], []
        self.counters = dict(
            dropped_status=0,
            delayed_status=0,
            rejected_messages=0,
            duplicate_status=0,
            stale_status=0,
            watchdog_trips=0,
            robot_stops=0,
            torque_limited=0,
        )
        self.robot_success_min = 1.0
        self.scheduling = ""  # the loop's scheduling policy (realtime.Scheduling)

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] = self.counters.get(name, 0) + n

    def answered(self, t: float, arrival: float, published: float) -> None:
        self.t.append(t)
        self.arrival.append(arrival)
        self.latency.append(published - arrival)

    def summary(self) -> dict:
        h = self.period
        lat = np.asarray(self.latency) * 1e6
        arr = np.asarray(self.arrival)
        t = np.asarray(self.t)
        gaps = np.diff(arr) if arr.size > 1 else np.zeros(0)
        dev = (gaps - h) * 1e6
        ok = lat <= self.deadline * h * 1e6
        windows, sizes, per = [], [], 1
        if t.size:
            k = np.rint((t - t[0]) / h).astype(int)
            per = int(round(0.1 / h)) or 1
            last = int(k[-1])
            for w0 in range(0, last + 1, per):
                sel = (k >= w0) & (k < w0 + per)
                expected = min(per, last + 1 - w0)
                windows.append(float(np.count_nonzero(ok[sel])) / expected)
                sizes.append(expected)
        # The min over whole 100 ms windows: a trailing part-window (e.g. the run's last
        # status alone, answered by the hand-over to the safe law, whose Python gravity
        # takes longer than a control command) is not a 100 ms window; the mean weighs
        # each window by its periods (the part-window by its share).
        whole = [w for w, n in zip(windows, sizes) if n == per] or windows
        mean = float(np.dot(windows, sizes) / np.sum(sizes)) if windows else None
        return dict(
            periods=int(t.size),
            control_period_s=h,
            latency_us=dict(
                median=float(np.median(lat)) if lat.size else None,
                p99=float(np.percentile(lat, 99)) if lat.size else None,
                max=float(lat.max()) if lat.size else None,
            ),
            period_jitter_us=dict(
                std=float(dev.std()) if dev.size else None,
                max_abs=float(np.abs(dev).max()) if dev.size else None,
            ),
            success_rate=dict(
                window_s=0.1,
                min=float(min(whole)) if windows else None,
                mean=mean,
                robot_reported_min=float(self.robot_success_min),
            ),
            missed_deadlines=int(np.count_nonzero(~ok)),
            deadline_us=self.deadline * h * 1e6,
            longest_gap_ms=float(gaps.max() * 1e3) if gaps.size else None,
            scheduling=self.scheduling,
            **self.counters,
        )

    def line(self) -> str:
        """The summary in one line, as ``ej-drake control`` prints it."""
        s = self.summary()
        lat, sr = s["latency_us"], s["success_rate"]
        if not s["periods"]:
            return "timing: no status answered"
        return (
            f"timing: {s['periods']} periods; latency median {lat['median']:.0f} us, p99 "
            f"{lat['p99']:.0f} us, max {lat['max']:.0f} us; jitter std "
            f"{s['period_jitter_us']['std'] or 0:.0f} us; success/100 ms min "
            f"{100 * (sr['min'] or 0):.1f} % mean {100 * (sr['mean'] or 0):.2f} %; missed "
            f"deadlines {s['missed_deadlines']}; longest gap {s['longest_gap_ms'] or 0:.2f} ms; "
            f"dropped {s['dropped_status']}, delayed {s['delayed_status']}, rejected "
            f"{s['rejected_messages']}; watchdog trips {s['watchdog_trips']}; robot stops "
            f"{s['robot_stops']}"
        )


def write_timing(timing: Timing, out: Path, title: str = "") -> dict:
    """``timing.json`` and ``latency.png`` in ``out``; returns the summary."""
    from ej_drake.viz.plots import figure

    out = Path(out)
    summary = timing.summary()
    (out / "timing.json").write_text(json.dumps(summary, indent=2))
    fig, ax = figure(figsize=(8, 3.2))
    t = np.asarray(timing.t)
    lat = np.asarray(timing.latency) * 1e6
    if t.size:
        ax.plot(t - t[0], lat, ".", ms=1.5)
        ax.axhline(timing.deadline * timing.period * 1e6, color="r", lw=0.8, label="deadline")
        ax.legend(loc="best")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("latency (us)")
    ax.set_title(f"{title}: status received -> command published")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "latency.png", dpi=90)
    return summary
