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


#: Most points per line in a run's figures; a longer log is drawn as its envelope.
MAX_PLOT_POINTS = 4000


def plot_series(log, max_points: int = MAX_PLOT_POINTS):
    """(t, q_m, q_d, motor torque) of a run for line plots: every sample of a log of
    at most ``max_points`` samples; for a longer one, per bucket of consecutive
    samples its first and last time and the minimum and maximum of each signal (the
    envelope a line at figure resolution draws), read block by block."""
    from ej_drake.scenario.run import BLOCK_ROWS

    m = len(log.measured)
    if len(log.t) <= max_points:
        return (
            np.asarray(log.t),
            np.asarray(log.q[:, log.measured]),
            np.asarray(log.q_d),
            np.asarray(log.motor_torque),
        )
    k = -(-len(log.t) // (max_points // 2))  # samples per bucket
    ts, ys = [], []
    for _, b in log.blocks(("t", "q", "desired", "motor_torque"), rows=k * max(1, BLOCK_ROWS // k)):
        y = np.hstack([b["q"][:, log.measured], b["desired"][:, :m], b["motor_torque"]])
        nb = -(-len(y) // k)
        pad = nb * k - len(y)
        y = np.vstack([y, np.repeat(y[-1:], pad, axis=0)]).reshape(nb, k, -1)
        t = np.concatenate([b["t"], np.repeat(b["t"][-1:], pad)]).reshape(nb, k)
        ts.append(np.column_stack([t[:, 0], t[:, -1]]).ravel())
        ys.append(np.stack([y.min(axis=1), y.max(axis=1)], axis=1).reshape(2 * nb, -1))
    y = np.vstack(ys)
    return np.concatenate(ts), y[:, :m], y[:, m : 2 * m], y[:, 2 * m :]


def plot_run(log, out: Path, title: str = "") -> list:
    """Write ``tracking.png`` (q and q_d per measured joint) and ``torques.png``
    (applied motor torques) into ``out``; returns the paths."""
    out = Path(out)
    names = [log.joint_names[i] for i in log.measured]
    n = len(names)
    t, q, q_d, u = plot_series(log)
    paths = []
    fig, axes = figure(n, 1, sharex=True, squeeze=False, figsize=(8, 1.8 * n + 1))
    for k, ax in enumerate(axes[:, 0]):
        ax.plot(t, np.rad2deg(q[:, k]), label="q")
        ax.plot(t, np.rad2deg(q_d[:, k]), "--", label="q_d")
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
        ax.plot(t, u[:, k], label=names[k])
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
