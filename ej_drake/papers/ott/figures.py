"""Ott's Figs. 4-9 and the passivity balance as ours (linear and log panels with
units, log floors from the data, the paper's line styles). Drawn with
matplotlib's object API (no backend change); called by
:func:`ej_drake.papers.ott.experiment.run_ott`."""

from __future__ import annotations

from pathlib import Path
from typing import Dict, List

import numpy as np

from ej_drake.papers.ott.setup import EE_TORQUE, K_DR, OttRun

#: The paper's steady-state bound of the 0.5 m move with 3 iterations (Sec. IV).
PAPER_POSITION_BOUND = 1.8e-5


def figures(out: Path, moves: Dict[str, OttRun], torques: Dict[str, OttRun], passive) -> List[Path]:
    """Ott Figs. 4-9 as ours, in the paper's line styles (proposed controller solid,
    reference dashed, estimate dotted; Fig. 9: 3 iterations solid, 5 dashed), plus the
    passivity balance. The error figures show a linear and a log panel; the log
    panel's floor is set from the data (:func:`log_floor`), not by round-off."""
    from ej_drake.papers.figure_style import log_floor
    from ej_drake.viz.plots import figure

    paths = []

    def save(fig, name):
        fig.tight_layout()
        p = out / name
        fig.savefig(p, dpi=100)
        paths.append(p)

    m3, m5, mr = moves["3iter"], moves["5iter"], moves["reference"]
    fig, ax = figure(figsize=(7, 3.5))
    ax.plot(m3.t, m3.f0[:, 0], "-", label="desired $x_0$")
    ax.plot(
        m3.t,
        m3.f0[:, 0] + m3.e[:, 0],
        "--",
        label="actual $x$, flexible base controller (3 iterations)",
    )
    ax.set(xlabel="t (s)", ylabel="end-effector x (m)", title="Ott Fig. 4: motion in x-direction")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "fig4_motion_x.png")

    units = {"e_t": "m", "e_r": "rad"}
    for idx, (name, label, fn) in enumerate(
        [
            ("e_t", "translational error $e_t$", "fig5_translational_error.png"),
            ("e_r", "orientation error $e_r$", "fig6_orientation_error.png"),
        ]
    ):
        fig, axes = figure(1, 2, figsize=(11, 3.8))
        runs = (
            (m3, "-", "flexible base controller, 3 iterations"),
            (m5, ":", "flexible base controller, 5 iterations"),
            (mr, "--", "reference controller ($\\bar x_b = 0$)"),
        )
        for ax, logscale in zip(axes, (False, True)):
            for run, style, lab in runs:
                y = getattr(run, name)
                ax.plot(run.t, np.abs(y) if logscale else y, style, label=lab)
            if logscale:
                ax.set_yscale("log")
                log_floor(ax, [getattr(run, name) for run, _, _ in runs])
                ax.set_ylabel(f"|{label}| ({units[name]}), log scale")
                if name == "e_t":
                    ax.axhline(
                        PAPER_POSITION_BOUND,
                        color="k",
                        lw=0.8,
                        ls="-.",
                        label="paper: steady state < 1.8e-5 m (3 iterations)",
                    )
                ax.legend(fontsize=7, loc="lower left")
            else:
                ax.set_ylabel(f"{label} ({units[name]})")
                ax.legend(fontsize=7)
            ax.set_xlabel("t (s)")
            ax.grid(alpha=0.3, which="both" if logscale else "major")
        fig.suptitle(f"Ott Fig. {5 + idx}: {label} during the 0.5 m move")
        save(fig, fn)

    fig, ax = figure(figsize=(7, 3.5))
    ax.plot(m3.t, m3.x_b[:, 0], "-", label="$x_b$, flexible base controller (3 iterations)")
    ax.plot(mr.t, mr.x_b[:, 0], "--", label="$x_b$, reference controller")
    ax.plot(m3.t, m3.x_bar[:, 0], ":", label="estimate $\\bar x_b(\\theta)$ (3 iterations)")
    ax.set(
        xlabel="t (s)", ylabel="base deflection $x_b$ (rad)", title="Ott Fig. 7: base deflection"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "fig7_base_deflection.png")

    t3, t5, tr = torques["3iter"], torques["5iter"], torques["reference"]
    fig, ax = figure(figsize=(7, 3.5))
    for run, style, lab in (
        (t3, "-", "3 iterations"),
        (t5, "--", "5 iterations"),
        (tr, ":", "reference controller"),
    ):
        ax.plot(run.t, run.e_r, style, label=lab)
    ax.axhline(
        EE_TORQUE / K_DR,
        color="k",
        lw=0.6,
        label=f"{EE_TORQUE:g} Nm / $K_{{d,r}}$ = {EE_TORQUE / K_DR:g} rad",
    )
    ax.set(
        xlabel="t (s)",
        ylabel="orientation error $e_r$ (rad)",
        title="Ott Fig. 8: orientation error, 5 Nm end-effector torque",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    save(fig, "fig8_torque_orientation_error.png")

    fig, axes = figure(1, 2, figsize=(11, 3.8))
    for ax, logscale in zip(axes, (False, True)):
        runs = [(t3, "-", "3 iterations"), (t5, "--", "5 iterations")]
        if logscale:
            runs.append((tr, ":", "reference controller"))
        for run, style, lab in runs:
            ax.plot(run.t, run.e_t, style, label=lab)
        if logscale:
            ax.set_yscale("log")
            log_floor(ax, [run.e_t for run, _, _ in runs])
            ax.set_ylabel("translational error $e_t$ (m), log scale")
        else:
            ax.set_ylabel("translational error $e_t$ (m)")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3, which="both" if logscale else "major")
        ax.legend(fontsize=7, loc="lower left" if logscale else "upper right")
    fig.suptitle("Ott Fig. 9: translational error, 5 Nm end-effector torque")
    save(fig, "fig9_torque_translational_error.png")

    if passive is not None:
        run, S = passive
        fig, ax = figure(figsize=(7, 3.5))
        ax.plot(run.t, S["V"] - S["V"][0], label="storage $V(t) - V(0)$")
        ax.plot(run.t, S["supply"], "--", label="supplied $\\int \\dot q^T \\tau_{ext}\\,dt$")
        ax.plot(run.t, S["supply"] - S["dissipation"], ":", label="supplied - dissipated (23)")
        ax.set(
            xlabel="t (s)",
            ylabel="energy (J)",
            title="Passivity (23) under a random smooth $\\tau_{ext}$",
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        save(fig, "passivity.png")
    return paths


# -- the experiment ---------------------------------------------------------------
