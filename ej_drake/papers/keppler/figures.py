"""Keppler's Figs. 4 (tracking) and 5 (pendulum impact) as ours: joint legends,
the +-65 Nm limit, the +-1 deg band and the contact and settling lines labelled,
compared panels on shared axes. Drawn with matplotlib's object API (no backend
change); called by :func:`ej_drake.papers.keppler.experiment.run_keppler`."""

from __future__ import annotations

import numpy as np

U_MAX = 65.0  # Nm, the Hand Arm System's motor torque limit (Keppler Sec. VI-B)


def _joint_names(log):
    from ej_drake.papers.figure_style import joint_labels

    return joint_labels([log.joint_names[i] for i in log.measured])


def _joint_legend(fig, ax, n, top=0.93):
    """The joints' colours once, above the panels (``ax`` holds one line per joint
    first, n joints); the panels keep their own legends for bands and limits."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(
        handles[:n],
        labels[:n],
        loc="upper center",
        ncol=n,
        fontsize=8,
        bbox_to_anchor=(0.5, top),
        frameon=False,
    )
    fig.tight_layout(rect=(0, 0, 1, top - 0.025))


def figure_tracking(log, u_cmd, out):
    """Keppler Fig. 4 as ours: link positions against the desired ones, the link
    errors and the commanded motor torques with the 65 Nm limit, per joint."""
    from ej_drake.papers.figure_style import limit_lines
    from ej_drake.viz.plots import figure

    names = _joint_names(log)
    fig, ax = figure(3, 1, sharex=True, figsize=(8, 8.5))
    for j, name in enumerate(names):
        c = f"C{j}"
        ax[0].plot(log.t, np.degrees(log.q[:, log.measured[j]]), color=c, label=name)
        ax[1].plot(log.t, np.degrees(log.error[:, j]), color=c)
        ax[2].plot(np.linspace(log.t[0], log.t[-1], len(u_cmd)), u_cmd[:, j], color=c)
    for j in range(len(names)):
        ax[0].plot(
            log.t,
            np.degrees(log.q_d[:, j]),
            color="k",
            ls=":",
            lw=0.9,
            label="desired $q_d$ (dotted)" if j == 0 else None,
        )
    limit_lines(ax[2], U_MAX, f"motor torque limit $\\pm${U_MAX:g} Nm")
    ax[2].set_ylim(-1.3 * U_MAX, 1.3 * U_MAX)
    ax[0].set_ylabel("link position $q$ (deg)")
    ax[1].set_ylabel("link error $\\tilde q = q - q_d$ (deg)")
    ax[2].set_ylabel("commanded motor\ntorque $u$ (Nm)")
    ax[2].set_xlabel("t (s)")
    handles, labels = ax[0].get_legend_handles_labels()
    ax[0].legend(handles[len(names) :], labels[len(names) :], fontsize=8, loc="center right")
    ax[2].legend(fontsize=8, loc="lower right")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle("Keppler Fig. 4 (ours): tracking with a 0.6 s time constant, 1 ms sampling")
    _joint_legend(fig, ax[0], len(names), top=0.94)
    fig.savefig(out / "keppler_fig4_tracking.png", dpi=100)


def figure_impact(logk, tk, logp, tp, out, settle_k=None, settle_p=None):
    """Keppler Fig. 5 as ours: link errors (top) and applied motor torques (bottom) of
    the motor PD (left, the paper's reference) and Keppler's controller (right) when
    the 3 kg pendulum hits the holding arm. Rows share their y-axis; the +-1 deg band,
    the first contact and the settling time are in the legend."""
    from ej_drake.papers.figure_style import limit_lines
    from ej_drake.viz.plots import figure

    names = _joint_names(logk)
    fig, ax = figure(2, 2, sharex=True, sharey="row", figsize=(11, 7.5))
    runs = (
        (logp, tp, settle_p, "motor PD (the paper's reference)"),
        (logk, tk, settle_k, "Keppler's controller (modal damping)"),
    )
    for col, (log, t_imp, settle, title) in enumerate(runs):
        top, bottom = ax[0, col], ax[1, col]
        for j, name in enumerate(names):
            top.plot(log.t, np.degrees(log.error[:, j]), color=f"C{j}", label=name)
            bottom.plot(log.t, log.motor_torque[:, j], color=f"C{j}")
        top.axhspan(-1, 1, color="g", alpha=0.15, label="$\\pm$1 deg band")
        if t_imp is not None:
            for a in (top, bottom):
                a.axvline(
                    t_imp,
                    color="k",
                    lw=0.8,
                    label=f"first contact, t = {t_imp:.3f} s" if a is top else None,
                )
            if settle is not None and np.isfinite(settle):
                top.axvline(
                    t_imp + settle,
                    color="k",
                    ls="--",
                    lw=0.8,
                    label=f"in the band {settle:.3f} s after it",
                )
        limit_lines(bottom, U_MAX, f"motor torque limit $\\pm${U_MAX:g} Nm")
        top.set_title(title)
        bottom.set_xlabel("t (s)")
        handles, labels = top.get_legend_handles_labels()
        top.legend(handles[len(names) :], labels[len(names) :], fontsize=8, loc="lower right")
        for a in (top, bottom):
            a.grid(alpha=0.3)
    ax[0, 0].set_ylabel("link error $\\tilde q$ (deg)")
    ax[1, 0].set_ylabel("applied motor torque $u$ (Nm)")
    ax[1, 0].set_ylim(-1.3 * U_MAX, 1.3 * U_MAX)
    ax[1, 1].legend(fontsize=8, loc="lower right")
    fig.suptitle(
        "Keppler Fig. 5 (ours): a 3 kg rope pendulum hits the arm while it holds its posture"
    )
    _joint_legend(fig, ax[0, 0], len(names), top=0.93)
    fig.savefig(out / "keppler_fig5_impact.png", dpi=100)
