"""What the paper figures share: log axes with a floor, joint legends, limit lines.

Drawn with matplotlib's object API only (no pyplot, no backend change)."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np


def log_floor(
    ax, series: Iterable, factor: float = 0.3, percentile: float = 0.2, skip: float = 0.02
) -> None:
    """A log y-axis from ``factor`` x the ``percentile``-th percentile of the positive
    values of ``series``, leaving out the first ``skip`` of each (an error that starts
    at exactly 0, or a zero crossing of a signed error, would otherwise stretch the
    axis over decades of round-off down to 1e-17)."""
    parts = []
    for s in series:
        s = np.abs(np.asarray(s, float)).ravel()
        parts.append(s[int(skip * len(s)) :])
    values = np.concatenate(parts) if parts else np.zeros(0)
    values = values[np.isfinite(values) & (values > 0)]
    if values.size:
        ax.set_ylim(bottom=factor * float(np.percentile(values, percentile)))


def joint_labels(names: Sequence[str]) -> list:
    """Legend labels of the joints: "1 shoulder flexion", ..."""
    return [f"{i + 1} {str(n).replace('_', ' ')}" for i, n in enumerate(names)]


def limit_lines(ax, limit: float, label: str, color: str = "r", ls: str = "--") -> None:
    """Horizontal lines at +-limit, labelled once in the legend."""
    ax.axhline(limit, color=color, lw=0.8, ls=ls, label=label)
    ax.axhline(-limit, color=color, lw=0.8, ls=ls)
