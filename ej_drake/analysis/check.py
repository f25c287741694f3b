"""The scenario-level check behind ``ej-drake check FILE --out DIR``.

For one scenario, on the continuous version of its closed loop
(:mod:`ej_drake.analysis.loop`):

1. Drake's ``Linearize`` at the equilibrium (hold posture, or the trajectory's
   final hold), with u = tau_ext and y the scenario's ``check.port``:
   eigenvalues, slowest mode, damping ratios (:mod:`~ej_drake.analysis.linearize`).
   If the robot has motor Coulomb friction, also the *sliding* linearization at
   the same state: plant and controller without the Coulomb term. The smoothed
   Coulomb friction beta_c tanh(w / w_c) has the slope beta_c / w_c at w = 0
   (640 Nms/rad on the CENTAURO arm), which locks the motors at rest and can hide
   a loop that is unstable as soon as the motors move; ``passed`` needs both.
2. Passivity of that linearization: the KYP-lemma SDP (Clarabel/SCS through
   MathematicalProgram) and the frequency-domain test
   (:mod:`~ej_drake.analysis.passivity`).
3. The energy audit of the controller's storage function along a nonlinear
   simulation (:mod:`~ej_drake.analysis.energy`), if the controller has one for
   this port.

Writes ``DIR/check.json`` (keys ``hurwitz``, ``slowest_eigenvalue``, ``hurwitz_sliding``,
``passive_sdp``, ``passive_frequency``, ``energy_margin``, ``passed`` and the
details), ``DIR/check.md`` (a table) and ``DIR/storage.npz`` (the SDP's storage
matrix P and the state names, when a certificate exists).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Optional

import numpy as np

from ej_drake.analysis.energy import audit_energy, excitation_amplitudes, storage_for
from ej_drake.analysis.linearize import (
    SampledLoopError,
    linearize_continuous,
    modal_summary,
)
from ej_drake.analysis.loop import (
    INPUT_PORT,
    OUTPUT_PORT,
    POSITION_PORT,
    build_analysis_loop,
    check_port,
    equilibrium_of,
    set_equilibrium,
)
from ej_drake.analysis.passivity import DEFAULT_TOLERANCE, passivity

TABLE_HEADER = (
    "| scenario | equilibrium | port | hurwitz | slowest eigenvalue | min zeta | "
    "hurwitz sliding (rightmost eigenvalue) | passive (SDP) | passive (freq.) | "
    "energy margin | passed |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|"
)


def _fmt_eig(z: Optional[dict]) -> str:
    if z is None:
        return "-"
    re, im = z["real"], z["imag"]
    return f"{re:.4g}" if im == 0 else f"{re:.4g} ± {abs(im):.4g}j"


def _fmt_bool(b) -> str:
    return "n/a" if b is None else ("yes" if b else "**no**")


def table_row(result: dict) -> str:
    """One check.md table row for a check result."""
    m = result.get("energy_margin")
    margin = (
        "n/a" if m is None else f"{m:+.2e}" + ("" if result["energy"]["holds"] else " **fails**")
    )
    zeta = result.get("linearization", {}).get("min_damping_ratio")
    sl = result.get("sliding")
    sliding = (
        "n/a (no Coulomb)"
        if sl is None
        else f"{_fmt_bool(sl['hurwitz'])} ({_fmt_eig(sl['slowest_eigenvalue'])})"
    )
    return (
        f"| {result['scenario']} | {result['equilibrium']['description']} | {result['port']} | "
        f"{_fmt_bool(result['hurwitz'])} | {_fmt_eig(result['slowest_eigenvalue'])} | "
        f"{'-' if zeta is None else f'{zeta:.3g}'} | {sliding} | "
        f"{_fmt_bool(result['passive_sdp'])} | "
        f"{_fmt_bool(result['passive_frequency'])} | {margin} | "
        f"{'yes' if result['passed'] else '**no**'} |"
    )


def check_scenario(
    loaded,
    tol: float = DEFAULT_TOLERANCE,
    solver: str = "clarabel",
    audit: bool = True,
    audit_duration: Optional[float] = None,
) -> dict:
    """Run the whole check on one LoadedScenario; returns the check.json record."""
    t_start = time.perf_counter()
    sc = loaded.scenario
    port = check_port(sc.check.port, loaded.path or loaded.name)
    built = build_analysis_loop(loaded, port)
    diagram = built.diagram
    context = diagram.CreateDefaultContext()
    lay = built.plant.layout
    eq = equilibrium_of(loaded, lay.n_measured)
    result = {
        "scenario": loaded.name,
        "file": str(loaded.path),
        "controller": type(sc.controller).__name__,
        "port": port,
        "input": "external_torque (tau_ext, robot-local, all joints)",
        "loop": ("continuous (control period 0, no sensor noise; sampling and noise not analysed)"),
        "tolerance": tol,
        "equilibrium": {
            "kind": eq.kind,
            "description": eq.description,
            "time": eq.time,
            "q_d": eq.q_d.tolist(),
        },
        "hurwitz": None,
        "slowest_eigenvalue": None,
        "hurwitz_sliding": None,
        "sliding": None,
        "passive_sdp": None,
        "passive_frequency": None,
        "energy_margin": None,
        "energy": None,
        "notes": [],
    }
    est = getattr(sc, "estimator", None)
    if est is not None and est.period > 0 and built.estimator is not None:
        result["notes"].append(
            f"the scenario's sampled Kalman filter (period {est.period:g} s) is analysed as its "
            "continuous-time equivalent (period 0, measurement std x sqrt(period): the same "
            "poles as the discrete filter's (log z) / T); its low-pass "
            f"({est.lowpass_cutoff:g} rad/s) is kept"
        )
    storage_matrix = None
    compliance = None
    x_eq = None
    try:
        result["equilibrium"].update(set_equilibrium(built, context, eq))
        if not result["equilibrium"]["method"].startswith("static"):
            result["equilibrium"]["description"] = (
                f"{eq.description}: final equilibrium (simulated + Newton)"
            )
        if not result["equilibrium"]["converged"]:
            result["notes"].append(
                "no equilibrium found: max |x_dot| = "
                f"{result['equilibrium']['residual']:.3e} at the linearization point"
            )
        x_eq = context.get_continuous_state_vector().CopyToVector()
        lin = linearize_continuous(diagram, context, INPUT_PORT, OUTPUT_PORT)
    except SampledLoopError as err:
        result["notes"].append(f"linearization refused: {err}")
        lin = None
    if lin is not None:
        result["equilibrium"]["q"] = built.plant.plant.GetPositions(
            built.plant.plant.GetMyContextFromRoot(context), built.plant.instance
        ).tolist()
        modal = modal_summary(lin.A, lin.state_names)
        lj = modal.to_json()
        lj["states"] = lin.A.shape[0]
        lj["state_names"] = lin.state_names
        result["linearization"] = lj
        result["hurwitz"] = lj["hurwitz"]
        result["slowest_eigenvalue"] = lj["slowest_eigenvalue"]
        if built.plant.robot.has_coulomb or np.any(built.controller_model.motor_coulomb != 0):
            result["sliding"] = _sliding_linearization(loaded, port, context, x_eq)
            result["hurwitz_sliding"] = result["sliding"]["hurwitz"]
            if not result["equilibrium"]["converged"]:
                result["notes"].append(
                    "the sliding linearization is at the same "
                    "non-equilibrium state as the one at rest"
                )
        pres = passivity(lin.A, lin.B, lin.C, lin.D, tol=tol, solver=solver)
        result["sdp"] = pres.sdp.to_json()
        result["sdp"]["verdict"] = pres.sdp.verdict
        result["sdp"]["balanced"] = pres.normalized.balanced
        result["frequency"] = pres.frequency.to_json()
        result["passive_sdp"] = pres.sdp.passive
        result["passive_frequency"] = pres.frequency.passive
        storage_matrix = pres.sdp.storage
        if pres.sdp.status.startswith("not solved"):
            result["notes"].append(f"SDP {pres.sdp.status}: {pres.sdp.note}")
        elif pres.sdp.passive != pres.frequency.passive:
            result["notes"].append("the SDP and the frequency test disagree")
        if getattr(sc.controller, "known_external_torque", None) is False:
            result["notes"].append(_keppler_known_torque_note(loaded, pres, tol))
        lp = linearize_continuous(diagram, context, INPUT_PORT, POSITION_PORT)
        try:
            compliance = -lp.C @ np.linalg.solve(lp.A, lp.B)
        except np.linalg.LinAlgError:
            compliance = None
        result["_names"] = lin.state_names
    storage = storage_for(built)
    if not audit:
        result["notes"].append("energy audit skipped (--no-audit)")
    elif storage is None:
        result["notes"].append(
            f"no storage function registered for {type(sc.controller).__name__}: no energy audit"
        )
    elif storage.port != port:
        result["notes"].append(
            f"energy audit n/a: the storage of {type(sc.controller).__name__} is for port "
            f"'{storage.port}', the check's port is '{port}'"
        )
    else:
        amps = (
            excitation_amplitudes(compliance, sc.check.excitation_deflection)
            if compliance is not None
            else np.ones(lay.n)
        )
        ea = audit_energy(loaded, storage, amps, duration=audit_duration, x_equilibrium=x_eq)
        result["energy"] = ea.to_json()
        result["energy_margin"] = ea.margin
        if ea.note:
            result["notes"].append(f"energy audit: {ea.note}")
    verdicts = [result["hurwitz"], result["passive_sdp"], result["passive_frequency"]]
    if result["sliding"] is not None:
        verdicts.append(result["hurwitz_sliding"])
    if result["energy"] is not None:
        verdicts.append(result["energy"]["holds"])
    result["passed"] = bool(all(v is True for v in verdicts))
    result["wall_time"] = time.perf_counter() - t_start
    result["_storage_matrix"] = storage_matrix
    return result


def _sliding_linearization(loaded, port, context, x_eq) -> dict:
    """Eigenvalues of the loop with plant and controller without motor Coulomb
    friction, linearized at the at-rest equilibrium's state and time (the same
    state: tanh(0) = 0, so it is an equilibrium of the sliding loop too)."""
    built = build_analysis_loop(loaded, port, robot_map=lambda r: r.without_coulomb())
    ctx = built.diagram.CreateDefaultContext()
    ctx.SetTime(context.get_time())
    ctx.SetContinuousState(x_eq)
    lin = linearize_continuous(built.diagram, ctx, INPUT_PORT, OUTPUT_PORT)
    modal = modal_summary(lin.A, lin.state_names)
    return {
        "hurwitz": bool(modal.hurwitz),
        "slowest_eigenvalue": modal.to_json()["slowest_eigenvalue"],
        "slowest_mode_states": modal.slowest_states,
        "note": "plant and controller without motor Coulomb friction (the loop while the "
        "motors slide), linearized at the same state",
    }


def _keppler_known_torque_note(loaded, pres, tol) -> str:
    """Keppler: the same frequency test on the audit-only loop given tau_ext."""
    from ej_drake.analysis.keppler_residuals import known_torque_frequency_test

    k = known_torque_frequency_test(loaded, pres.normalized)
    f = pres.frequency
    observer = getattr(loaded.scenario.controller, "external_torque", "none") == "observer"
    cause = "the lag of the estimate of tau_ext" if observer else "the unmeasured tau_ext"
    if observer:
        head = (
            "Keppler: the controller reads a momentum observer's residual r (a first-order "
            "lag of tau_ext) and its filtered rate in place of tau_ext and tau_ext_dot, so "
            "its model-based "
            "link acceleration and jerk (footnote 6) differ from the true ones while "
            "tau_ext changes and the loop is (26) plus A^T B (a_dot_model - a_dot_true), "
            "not exactly passive from tau_ext "
        )
    else:
        head = (
            "Keppler: the implemented controller cannot measure tau_ext, so its "
            "model-based link acceleration and jerk (footnote 6) omit tau_ext and "
            "tau_ext_dot and the loop is (26) plus A^T B (a_dot_model - a_dot_true), not "
            "exactly passive from tau_ext "
        )
    return (
        head + f"(frequency test: min Hermitian eig {f.min_hermitian_eig:+.3e} at "
        f"w = {f.worst_frequency:.4g} rad/s, tolerance -{tol:g}). Diagnostic, same "
        "equilibrium and scaling: the audit-only controller given tau_ext and its rate "
        "(KepplerPb.known_external_torque, Keppler (31)'s assumption) has min Hermitian eig "
        f"{k['min_hermitian_eig']:+.3e} (at w = {k['worst_frequency']:.4g} rad/s): "
        + (
            f"passive, so the failure is {cause}, not a sign or model error"
            if k["min_hermitian_eig"] >= -tol
            else "not passive either"
        )
    )


def write_check(result: dict, out: Path) -> None:
    """DIR/check.json, DIR/check.md, DIR/storage.npz (if a certificate exists)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    P = result.pop("_storage_matrix", None)
    names = result.pop("_names", None)
    if P is not None:
        np.savez_compressed(out / "storage.npz", P=P, state_names=np.array(names or []))
        result["storage_file"] = "storage.npz"  # next to check.json
    (out / "check.json").write_text(json.dumps(result, indent=2))
    (out / "check.md").write_text(render_markdown(result))


def render_markdown(result: dict) -> str:
    lines = [f"# ej-drake check: {result['scenario']}", "", TABLE_HEADER, table_row(result), ""]
    lines.append(f"- file: `{result['file']}`; controller {result['controller']}")
    lines.append(f"- loop: {result['loop']}")
    eq = result["equilibrium"]
    lines.append(
        f"- equilibrium: {eq['description']} at t = {eq['time']:.4g} s, q_d = "
        f"{np.round(eq['q_d'], 4).tolist()}; {eq.get('method', '')}; "
        f"residual max|x_dot| = {eq.get('residual', float('nan')):.2e}"
    )
    lines.append(
        f"- passivity port: u = {result['input']}, y = {result['port']}; "
        f"tolerance {result['tolerance']:g} of the peak gain"
    )
    lin = result.get("linearization")
    if lin:
        lines.append(
            f"- linearization: {lin['states']} states; slowest mode "
            f"{_fmt_eig(lin['slowest_eigenvalue'])} ({', '.join(lin['slowest_mode_states'])}); "
            f"min damping ratio {lin['min_damping_ratio']:.3g}"
        )
    sl = result.get("sliding")
    if sl:
        lines.append(
            f"- sliding linearization ({sl['note']}): rightmost "
            f"{_fmt_eig(sl['slowest_eigenvalue'])} ({', '.join(sl['slowest_mode_states'])}); "
            f"Hurwitz {sl['hurwitz']}"
        )
    if "sdp" in result:
        s = result["sdp"]
        lines.append(
            f"- KYP SDP: {s['verdict']}; {s['states']} states in the SDP "
            f"({s['dropped_states']} dropped as uncontrollable/unobservable)"
        )
        f = result["frequency"]
        wf = f["worst_frequency"]
        lines.append(
            f"- frequency test: min eig of the Hermitian part {f['min_hermitian_eig']:+.3e} at "
            f"w = {wf:.4g} rad/s on {f['num_frequencies']} frequencies "
            f"{f['w_min']:g}..{f['w_max']:g} rad/s; A Hurwitz: {f['hurwitz']}"
        )
    e = result.get("energy")
    if e:
        lines.append(
            f"- energy audit ({e['reference']}; port {e['port']}, "
            f"{'along the trajectory' if e['along_trajectory'] else 'at the equilibrium'}, "
            f"{e['duration']:.3g} s, {e['steps']} steps): max violation of S(t) - S(0) <= W(t) "
            f"{e['max_violation']:+.3e} J, storage drop below S(x*) {e['storage_drop']:+.3e} J, "
            f"scale {e['scale']:.3e} J -> margin {e['margin']:+.2e} "
            f"(tolerance {e['tolerance']:g}); supply {e.get('supply', '')}"
        )
    for n in result["notes"]:
        lines.append(f"- note: {n}")
    lines.append("")
    return "\n".join(lines)
