"""Giusti Figs. 4-6 as reproduced: error norms, task-space error, joint-1 torque.

Drawn with matplotlib's object API (``matplotlib.figure.Figure``), so nothing here
touches the user's backend. Colours are fixed per law across the three figures:
PDFC grey, ID/PB blue, fwd-ID/PB red, classical ID green; commanded torques
dashed, applied (after saturation) solid, as in the paper's Fig. 4. Log axes start
from the data (:func:`~ej_drake.papers.figure_style.log_floor`).
"""

from __future__ import annotations

from pathlib import Path

from ej_drake.papers.figure_style import log_floor

E_LABEL = "joint-space error $\\|e\\|$ (rad)"
EE_LABEL = "task-space error $\\|e_{ee}\\|$ (m)"
COLORS = {"pdfc": "0.45", "idpb": "tab:blue", "fwd_idpb": "tab:red", "id": "tab:green"}
LABELS = {"pdfc": "PDFC", "idpb": "ID/PB", "fwd_idpb": "fwd-ID/PB", "id": "classical ID"}


def _figure(rows, height=2.3, width=8.0):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height * rows), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def fig4_fast(path: Path, runs: dict, limit: float) -> None:
    """Fig. 4: ||e|| (rad), ||e_ee|| (m) and joint 1's commanded/applied torque (Nm)
    with its +-``limit`` saturation, per law. ``runs[law]`` has t, e_norm, ee_t,
    ee_norm, u1_cmd, u1."""
    fig, (ax_e, ax_x, ax_u) = _figure(3)
    for law, r in runs.items():
        c, name = COLORS[law], LABELS[law]
        ax_e.plot(r["t"], r["e_norm"], color=c, lw=0.9, label=name)
        ax_x.plot(r["ee_t"], r["ee_norm"], color=c, lw=0.9, label=name)
        ax_u.plot(r["t"], r["u1_cmd"], color=c, lw=0.7, ls="--", label=f"{name} commanded")
        ax_u.plot(r["t"], r["u1"], color=c, lw=0.9, label=f"{name} applied")
    ax_u.axhline(limit, color="k", lw=0.8, ls=":", label=f"saturation $\\pm${limit:g} Nm")
    ax_u.axhline(-limit, color="k", lw=0.8, ls=":")
    ax_e.set_ylabel(E_LABEL)
    ax_x.set_ylabel(EE_LABEL)
    ax_u.set_ylabel("joint 1 motor torque $u_1$ (Nm)")
    ax_u.set_xlabel("t (s)")
    for ax, key in ((ax_e, "e_norm"), (ax_x, "ee_norm")):
        ax.set_yscale("log")
        log_floor(ax, [r[key] for r in runs.values()])
    for ax in (ax_e, ax_x, ax_u):
        ax.grid(alpha=0.3)
    ax_e.legend(fontsize=8, ncol=3)
    ax_u.set_ylim(-1.2 * limit, 1.2 * limit)
    ax_u.legend(fontsize=7, ncol=4, loc="lower center")
    fig.suptitle("Giusti Fig. 4: fast trajectory (Table IV), 1 kHz, Kalman estimates")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def fig5_payload(path: Path, runs: dict) -> None:
    """Fig. 5: ||e|| (rad) and ||e_ee|| (m) with unknown payloads; ``runs[(law,
    mass)]`` has t, e_norm, ee_t, ee_norm."""
    styles = {2.0: "-", 4.0: "--"}
    fig, (ax_e, ax_x) = _figure(2)
    for (law, mass), r in runs.items():
        kw = dict(
            color=COLORS[law], ls=styles.get(mass, ":"), lw=0.9, label=f"{LABELS[law]}, {mass:g} kg"
        )
        ax_e.plot(r["t"], r["e_norm"], **kw)
        ax_x.plot(r["ee_t"], r["ee_norm"], **kw)
    ax_e.set_ylabel(E_LABEL)
    ax_x.set_ylabel(EE_LABEL)
    ax_x.set_xlabel("t (s)")
    for ax, key in ((ax_e, "e_norm"), (ax_x, "ee_norm")):
        ax.set_yscale("log")
        log_floor(ax, [r[key] for r in runs.values()])
        ax.grid(alpha=0.3)
    ax_e.legend(fontsize=8, ncol=3)
    fig.suptitle("Giusti Fig. 5: Table III with a payload the controller does not know")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def fig6_sawing(path: Path, runs: dict, phases, scales) -> None:
    """Fig. 6: ||e|| (rad) of PDFC and fwd-ID/PB while Lambda is reduced online;
    the phases ``phases`` [(t0, t1), ...] with Lambda factors ``scales`` are shaded
    (orange 50 %, red 25 %, the text's reading). ``runs[law]`` has t, e_norm."""
    fig, (ax,) = _figure(1, height=3.2)
    shade = {0.5: "orange", 0.25: "red"}
    for (a, b), s in zip(phases, scales):
        if s != 1.0:
            ax.axvspan(
                a,
                b,
                color=shade.get(s, "gold"),
                alpha=0.15,
                lw=0,
                label=f"$\\Lambda$ at {100 * s:g} %",
            )
    for law, r in runs.items():
        ax.plot(r["t"], r["e_norm"], color=COLORS[law], lw=0.8, label=LABELS[law])
    ax.set_ylabel(E_LABEL)
    ax.set_xlabel("t (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=4, loc="upper left")
    fig.suptitle(
        "Giusti Fig. 6: sawing (Table II), Lambda to 50 % and to 25 % online\n"
        "(the text's reading; the caption's 'of 25 % (orange) and of 50 % (red)' "
        "would be 75 %/50 %)",
        fontsize=9,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
