"""Matplotlib figures of a run: link positions against the desired ones, torques.

Drawn with matplotlib's object API (``matplotlib.figure.Figure``, :func:`figure`),
so the library never touches pyplot's global state or the backend: a notebook
that imports ej_drake still shows its own ``plt`` figures inline."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def figure(*args, figsize=(8, 4), **kwargs):
    """(Figure, axes) like ``pyplot.subplots(*args, figsize=..., **kwargs)``, without
    pyplot (no backend, no global figure list: save it with ``fig.savefig``)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*args, **kwargs)


def plot_run(log, out: Path, title: str = "") -> list:
    """Write ``tracking.png`` (q and q_d per measured joint) and ``torques.png``
    (applied motor torques) into ``out``; returns the paths."""
    out = Path(out)
    names = [log.joint_names[i] for i in log.measured]
    n = len(names)
    paths = []
    fig, axes = figure(n, 1, sharex=True, squeeze=False, figsize=(8, 1.8 * n + 1))
    for k, ax in enumerate(axes[:, 0]):
        ax.plot(log.t, np.rad2deg(log.q[:, log.measured[k]]), label="q")
        ax.plot(log.t, np.rad2deg(log.q_d[:, k]), "--", label="q_d")
        ax.set_ylabel(f"{names[k]}\n(deg)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best")
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle(f"{title}: link positions")
    fig.tight_layout()
    paths.append(out / "tracking.png")
    fig.savefig(paths[-1], dpi=90)

    fig, ax = figure(figsize=(8, 3.5))
    for k in range(n):
        ax.plot(log.t, log.motor_torque[:, k], label=names[k])
    ax.set_xlabel("t (s)")
    ax.set_ylabel("motor torque (Nm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small", ncol=2)
    ax.set_title(f"{title}: applied motor torques")
    fig.tight_layout()
    paths.append(out / "torques.png")
    fig.savefig(paths[-1], dpi=90)
    return paths


def write_run_files(log, loaded, out: Path) -> dict:
    """The files of one scenario run in ``out``: ``metrics.json`` (tracking metrics
    and the scenario's path), ``run.npz`` (the log) and :func:`plot_run`'s pictures.
    Returns the metrics. Shared by ``ej-drake run`` and its live (Meshcat) variant."""
    import json

    from ej_drake.analysis.metrics import tracking_metrics

    out = Path(out)
    metrics = tracking_metrics(log)
    metrics["scenario"] = str(loaded.path)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    log.save_npz(out / "run.npz")
    plot_run(log, out, title=loaded.name)
    return metrics
