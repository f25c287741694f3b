"""Diagnostic beside the Giusti claims: which signals the 1 kHz loops read.

Not a claim. For each sampled claim's loop (sawing PDFC and fwd-ID/PB, fast ID/PB
and fwd-ID/PB, 4 kg payload ID/PB) the rightmost eigenvalue of its continuous
counterpart, linearized at t = 0 with the motors sliding (no Coulomb slope;
:func:`ej_drake.papers.giusti.setup.worst_mode`), for

* the reading on the elastic joints: ``measurement`` motor (Giusti Sec. IV-C: the
  Kalman filter reads the motor; the law's velocity feedback is the motor's too) or
  link (the filter and the velocity feedback on the link side), and
* the rows of the rigid (virtual) joints in [qdd; q3]: ``virtual_derivatives``
  block (De Luca's partition with the filter's elastic rows, shipped) or model
  (the full (15)-(16) with the measured spring torques).

A second table adds viscous link-side damping to the link reading: how much the
non-collocated feedback would need to be stable. Writes giusti_readings.md and
giusti_readings.png.
"""

from __future__ import annotations

from pathlib import Path
from typing import List

from ej_drake.papers.giusti.setup import variant, worst_mode
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.schema import load_scenario

READINGS = (("motor", "block"), ("motor", "model"), ("link", "block"), ("link", "model"))
#: Link-side viscous damping added on joints 1-4 (Nms/rad), with the link reading.
LINK_DAMPING_GRID = (0.0, 3.0, 10.0, 30.0, 100.0)


def loops():
    """The five sampled claims' loops as shipped (name -> LoadedScenario)."""
    saw, fast = load_scenario("giusti_sawing_pdfc"), load_scenario("giusti_fast_fwd_idpb")
    pay = load_scenario("giusti_payload_idpb")
    return {
        "sawing PDFC": variant(saw, "pdfc"),
        "sawing fwd-ID/PB": variant(saw, "fwd_idpb", controller={"derivatives": "estimate"}),
        "fast ID/PB": variant(fast, "idpb"),
        "fast fwd-ID/PB": variant(fast, "fwd_idpb"),
        "payload 4 kg ID/PB": variant(pay, "idpb"),
    }


def with_reading(loaded, measurement: str, virtual: str):
    """The loop with ``controller.measurement`` and ``virtual_derivatives`` set."""
    return with_changes(
        loaded, controller__measurement=measurement, controller__virtual_derivatives=virtual
    )


def _cell(z) -> str:
    return f"{z[0]:+.2f} ± {z[1]:.0f}j"


def readings(out_dir: Path) -> List:
    """Compute both tables, write the .md and .png; returns no claims."""
    from ej_drake.robot import Elastic

    ls = loops()
    table = {
        name: [worst_mode(with_reading(v, m, r), sliding=True) for m, r in READINGS]
        for name, v in ls.items()
    }
    damped = {}
    for name, v in ls.items():
        link = with_reading(v, "link", "block")
        damped[name] = [
            worst_mode(
                link,
                sliding=True,
                plant_robot=lambda rb, d=d: rb.with_joints(
                    Elastic, link_damping=lambda js: js.link_damping + d
                ),
            )
            for d in LINK_DAMPING_GRID
        ]
    pdfc = "(PDFC reads no derivatives: its two rows per reading are the same loop.)"
    rows = [
        "# Giusti: which signals the 1 kHz loops read (diagnostic, not a claim)",
        "",
        "Rightmost eigenvalue (1/s ± rad/s) of each sampled claim's loop, its continuous "
        "counterpart linearized at t = 0 with the motors sliding (no Coulomb slope). "
        "'motor': the Kalman filter reads the motor position and velocity and the law feeds "
        "back the motor velocity on the elastic joints (Giusti IV-C; shipped). 'link': both "
        "read the link side. 'block': the rigid joints' rows of [qdd; q3] from De Luca's "
        "partition with the filter's elastic rows (shipped); 'model': from the full "
        f"(15)-(16) with the measured spring torques. {pdfc}",
        "",
        "| loop | " + " | ".join(f"{m}, {r}" for m, r in READINGS) + " |",
        "|---|" + "---|" * len(READINGS),
    ]
    for name, zs in table.items():
        rows.append(f"| {name} | " + " | ".join(_cell(z) for z in zs) + " |")
    rows += [
        "",
        "With the link reading (block rows), link-side viscous damping added on "
        "joints 1-4 (the plant has none; its springs carry 0.05 Nms/rad): how much the "
        "non-collocated feedback would need.",
        "",
        "| loop | " + " | ".join(f"d_l {d:g}" for d in LINK_DAMPING_GRID) + " |",
        "|---|" + "---|" * len(LINK_DAMPING_GRID),
    ]
    for name, zs in damped.items():
        rows.append(f"| {name} | " + " | ".join(_cell(z) for z in zs) + " |")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "giusti_readings.md").write_text("\n".join(rows) + "\n")
    _figure(out_dir / "giusti_readings.png", table, damped)
    return []


def _figure(path: Path, table, damped) -> None:
    import numpy as np
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4), layout="constrained")
    a1, a2 = fig.subplots(1, 2, sharey=True)
    names = list(table)
    x = np.arange(len(names))
    w = 0.8 / len(READINGS)
    for k, (m, r) in enumerate(READINGS):
        a1.bar(
            x + (k - 1.5) * w,
            [table[nm][k][0] for nm in names],
            w,
            label=f"{m} reading, {r} rows" + (" (shipped)" if (m, r) == READINGS[0] else ""),
        )
    a1.set_xticks(x, [nm.replace(" ", "\n", 1) for nm in names], fontsize=8)
    a1.set_ylabel("rightmost Re(eigenvalue) (1/s); > 0 unstable")
    a1.legend(fontsize=8)
    for nm in names:
        a2.plot(LINK_DAMPING_GRID, [z[0] for z in damped[nm]], "o-", label=nm)
    a2.set_xscale("symlog", linthresh=3.0)
    a2.set_xticks(LINK_DAMPING_GRID, [f"{d:g}" for d in LINK_DAMPING_GRID])
    a2.set_xlabel("link-side damping added on joints 1-4 (Nms/rad), link reading")
    a2.set_title("link reading with added link damping", fontsize=9)
    a1.set_title("each reading as shipped (no added damping)", fontsize=9)
    a2.legend(fontsize=8)
    for ax in (a1, a2):
        ax.axhline(0.0, color="k", lw=0.8)
        ax.grid(alpha=0.3)
    fig.suptitle("Giusti's 1 kHz loops, motors sliding: the reading decides stability (diagnostic)")
    fig.savefig(path, dpi=120)
