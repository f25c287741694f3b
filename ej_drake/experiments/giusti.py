"""Giusti et al. (T-RO) reproduced: Table IV fast, Table III payload, Table II sawing.

Every run is a shipped scenario (diagrams/giusti_*.yaml) varied only in the
controller law, payload, sampling and estimator; thresholds are the issue's,
fixed before any result was seen. Gains: the paper's, with the printed K_CB1 and
K_CB3 rows swapped (as printed, cb_j has poles near -0.017 rad/s; see the
scenario files). Sawing phases: Lambda 100 % on 0-7 s, 50 % on 7-14 s, 25 % on 14-20 s.

Sampled runs are the paper's 1 kHz loop: ZeroOrderHold on the torque, the
controller's virtual motors advanced once per period, the discrete kinematic
Kalman filter (+ 5 rad/s low-pass) at the same period, sensor noise at 1 kHz.
Each sampled claim's note also gives the linearization of the *continuous*
counterpart of its closed loop (same gains, the Kalman filter's continuous-time
equivalent, no noise: the loop ``ej-drake check`` analyses)
at the start posture: the eigenvalue with the largest real part says whether a
divergence is the loop's (our model's) instability or the sampling's. It is given
twice: at rest, where the smoothed Coulomb friction's slope locks the motors, and
sliding, without the Coulomb term, as the loop is while the motors move.
"""

import copy
import dataclasses
import time
from pathlib import Path
from typing import List

import numpy as np

from ej_drake.controllers import giusti as gm
from ej_drake.experiments.claims import Claim

PHASES = [(0.0, 7.0), (7.0, 14.0), (14.0, 20.0)]


def _scenario(name):
    from ej_drake.scenario import load_scenario, scenario_files

    return load_scenario(next(p for p in scenario_files() if p.stem == name))


def _variant(loaded, law, **changes):
    """The scenario with the controller law switched (gains kept) and fields changed."""
    from ej_drake.scenario.schema import LoadedScenario

    sc = copy.deepcopy(loaded.scenario)
    cls = {"pdfc": gm.Pdfc, "idpb": gm.IdPb, "fwd_idpb": gm.FwdIdPb, "id": gm.ClassicalId}[law]
    fields = {f.name: getattr(sc.controller, f.name) for f in dataclasses.fields(gm.IdPb)}
    ctrl_changes = changes.pop("controller", {})
    fields.update(ctrl_changes)
    sc.controller = cls(**fields)
    if law == "pdfc":
        sc.controller.derivatives = "model"  # PDFC reads no derivatives
    for k, v in changes.items():
        setattr(sc, k, v)
    return LoadedScenario(sc, loaded.path)


def _run(loaded):
    from ej_drake.scenario import build_scenario, simulate

    log = simulate(build_scenario(loaded), chunks=1)
    return log, np.linalg.norm(log.error, axis=1)


def _worst_mode(loaded, sliding=False, plant_robot=None):
    """(Re, |Im|) of the rightmost eigenvalue of the continuous counterpart of the
    closed loop, linearized at the start state (t = 0, at rest on q_d(0)). The
    counterpart is ``ej-drake check``'s (:func:`ej_drake.analysis.loop.analysis_scenario`):
    control_period 0, no sensor noise, the sampled Kalman filter replaced by its
    continuous-time equivalent (same poles up to O(T)).

    At rest the plant's smoothed Coulomb friction beta_c tanh(w / w_c) has the
    slope beta_c / w_c (640 Nms/rad on joints 1-4), which locks the motors in the
    linearization; while a motor slides that slope is zero. ``sliding=True``
    linearizes the plant without the Coulomb term (the controller unchanged): the
    loop as it is during a motion. ``plant_robot`` (a Robot -> Robot map) alters
    the simulated robot further, after the Coulomb term is removed (the
    sensitivity diagnostic)."""
    from pydrake.systems.framework import InputPortSelection, OutputPortSelection
    from pydrake.systems.primitives import Linearize

    from ej_drake.analysis.loop import analysis_scenario
    from ej_drake.scenario import build_scenario

    def simulated(robot):
        robot = robot.without_coulomb() if sliding else robot
        return plant_robot(robot) if plant_robot is not None else robot

    built = build_scenario(analysis_scenario(loaded), control_period=0.0, plant_robot=simulated)
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    if ctx.num_discrete_state_groups():  # never Linearize a mixed diagram (DRAKE_NOTES)
        raise RuntimeError("continuous counterpart still has discrete state")
    # The trajectory is at rest at t = 0, but friction feedforward and the
    # initial virtual-motor state leave residuals: linearize anyway (a Jacobian).
    lin = Linearize(built.diagram, ctx, InputPortSelection.kNoInput,
                    OutputPortSelection.kNoOutput, equilibrium_check_tolerance=1e12)
    eig = np.linalg.eigvals(lin.A())
    k = int(np.argmax(eig.real))
    return float(eig[k].real), float(abs(eig[k].imag))


def _modes(loaded):
    """Rightmost eigenvalues at rest and sliding (see :func:`_worst_mode`)."""
    return _worst_mode(loaded), _worst_mode(loaded, sliding=True)


def _modes_note(modes):
    return ("linearized continuous counterpart (continuous-time Kalman equivalent) at t = 0, "
            "rightmost eigenvalue (1/s, rad/s), at rest "
            "| sliding (no Coulomb slope): " + ", ".join(
                f"{k} {a[0]:+.2f} +- {a[1]:.0f}j | {b[0]:+.2f} +- {b[1]:.0f}j"
                for k, (a, b) in modes.items()))


def _claim(id_, statement, paper_value, measured, unit, threshold, holds, note=""):
    return Claim(id=id_, paper="giusti", statement=statement, paper_value=paper_value,
                 measured=float(measured), unit=unit, threshold=threshold, holds=bool(holds),
                 note=note)


def exact_convergence() -> List[Claim]:
    fast = _scenario("giusti_fast_fwd_idpb")
    out = []
    worst = {}
    for law in ("idpb", "fwd_idpb"):
        v = _variant(fast, law, controller={"derivatives": "model", "friction": "measured"},
                     control_period=0.0, sensor_noise=None, estimator=None,
                     initial_offset=[0.05] * 7, spring_damping_scale=0.0)
        log, en = _run(v)
        worst[law] = en[log.t >= 0.8 * log.t[-1]].max()
    m = max(worst.values())
    out.append(_claim(
        "giusti.exact_convergence",
        "ID/PB and fwd-ID/PB with the exact model converge to the trajectory (Giusti (13))",
        "e -> 0", m, "rad", "<= 1e-5", m <= 1e-5,
        f"Table IV, start 0.05 rad off on every joint, continuous control, model-based "
        f"(15)-(16), exact friction, plant without spring damping (spring_damping_scale 0, "
        f"so the plant is the controller's model (1)); max |e| over the last 20 %: "
        f"ID/PB {worst['idpb']:.2e}, "
        f"fwd-ID/PB {worst['fwd_idpb']:.2e}. Paper gains (K_CB1/K_CB3 rows swapped)."))
    return out


def fast(out_dir: Path) -> List[Claim]:
    fastsc = _scenario("giusti_fast_fwd_idpb")
    peaks, logs, modes = {}, {}, {}
    for law in ("pdfc", "idpb", "fwd_idpb"):
        v = _variant(fastsc, law)
        log, en = _run(v)
        peaks[law], logs[law] = en.max(), (log.t, en, log.motor_torque[:, 0])
        modes[law] = _modes(v)
    holds = peaks["fwd_idpb"] <= peaks["idpb"] <= peaks["pdfc"]
    _plot(out_dir / "giusti_fig4_fast.png", logs, "Table IV fast trajectory (Fig. 4)")
    return [_claim(
        "giusti.fast_fwd_best",
        "On the fast trajectory fwd-ID/PB tracks best, then ID/PB, then PDFC (Fig. 4)",
        "fwd-ID/PB < ID/PB < PDFC", peaks["fwd_idpb"], "rad",
        "max|e|: fwd <= ID/PB <= PDFC", holds,
        f"max |e|: PDFC {peaks['pdfc']:.4f}, ID/PB {peaks['idpb']:.4f}, fwd-ID/PB "
        f"{peaks['fwd_idpb']:.4f} rad; 1 kHz, discrete Kalman + 5 rad/s low-pass, sensor "
        f"noise, friction fed forward at qd_d. {_modes_note(modes)}. " + _MODEL_NOTE)]


def payload(out_dir: Path) -> List[Claim]:
    base = _scenario("giusti_payload_idpb")
    res, logs, modes = {}, {}, {}
    for mass in (2.0, 4.0):
        for law in ("idpb", "fwd_idpb", "id"):
            if law == "id" and mass != 4.0:
                continue
            pl = copy.deepcopy(base.scenario.payload)
            pl.mass = mass
            ctrl = {"extra_pole": [100.0]} if law == "id" else {}
            v = _variant(base, law, payload=pl, controller=ctrl)
            log, en = _run(v)
            if mass == 4.0:
                modes[law] = _modes(v)
            half = log.t >= 0.5 * log.t[-1]
            q1 = en[half][: half.sum() // 2].max()
            q2 = en[half][half.sum() // 2:].max()
            res[(law, mass)] = (en.max(), q1, q2, np.all(np.isfinite(en)))
            logs[f"{law} {mass:g} kg"] = (log.t, en, log.motor_torque[:, 0])
    _plot(out_dir / "giusti_fig5_payload.png", logs, "Table III with unknown payload (Fig. 5)")
    ok = all(res[(l, m)][0] <= 0.1 and res[(l, m)][2] <= 1.5 * res[(l, m)][1] + 1e-3
             and res[(l, m)][3] for l in ("idpb", "fwd_idpb") for m in (2.0, 4.0))
    worst = max(res[(l, m)][0] for l in ("idpb", "fwd_idpb") for m in (2.0, 4.0))
    detail = "; ".join(f"{l} {m:g} kg max {res[(l, m)][0]:.4f}" for l in ("idpb", "fwd_idpb")
                       for m in (2.0, 4.0))
    ratio = res[("id", 4.0)][0] / res[("idpb", 4.0)][0]
    return [
        _claim("giusti.payload_bounded",
               "With 2 and 4 kg unknown payloads ID/PB and fwd-ID/PB stay stable and bounded "
               "(Fig. 5)", "no instability", worst, "rad",
               "max|e| <= 0.1 and no growth over the 2nd half", ok,
               detail + ". 'No growth': max of the last quarter <= 1.5 x max of the third "
               f"quarter + 1 mrad. 4 kg: {_modes_note(modes)}. " + _MODEL_NOTE),
        _claim("giusti.id_vs_idpb_mismatch",
               "With a 4 kg unknown payload classical ID errs more than ID/PB", None, ratio,
               "-", "ID max|e| / ID/PB max|e| > 1", ratio > 1,
               f"classical ID (8) max |e| {res[('id', 4.0)][0]:.4f} rad, ID/PB "
               f"{res[('idpb', 4.0)][0]:.4f} rad; ID's fourth pole 100 rad/s (ours); "
               f"1 kHz, discrete Kalman estimates. {_modes_note(modes)}."),
    ]


def sawing(out_dir: Path) -> List[Claim]:
    base = _scenario("giusti_sawing_pdfc")
    pp, logs, modes = {}, {}, {}
    for law in ("pdfc", "fwd_idpb"):
        ctrl = {"derivatives": "estimate"}  # PDFC reads none (_variant)
        v = _variant(base, law, controller=ctrl)
        log, en = _run(v)
        modes[law] = _modes(v)
        e = log.error
        pp[law] = []
        for a, b in PHASES:
            sel = (log.t >= a + 1.0) & (log.t < b)  # skip 1 s after each switch
            pp[law].append(float(np.max(np.ptp(e[sel], axis=0))))
        logs[law] = (log.t, np.linalg.norm(e, axis=1), log.motor_torque[:, 0])
    _plot(out_dir / "giusti_fig6_sawing.png", logs, "Sawing, Lambda 100/50/25 % (Fig. 6)")
    # Diagnostic beside the claim (not the claim): the same fwd-ID/PB run with the
    # model-based (15)-(16) instead of the Kalman estimates.
    log_m, _ = _run(_variant(base, "fwd_idpb", controller={"derivatives": "model"}))
    pp_m = [float(np.max(np.ptp(log_m.error[(log_m.t >= a + 1.0) & (log_m.t < b)], axis=0)))
            for a, b in PHASES]
    r_pd = pp["pdfc"][2] / pp["pdfc"][0]
    r_fwd = pp["fwd_idpb"][2] / pp["fwd_idpb"][0]
    rel = max(f / p for f, p in zip(pp["fwd_idpb"], pp["pdfc"]))
    note = (f"peak-to-peak (largest joint) per phase 0-7/7-14/14-20 s: PDFC "
            f"{pp['pdfc'][0]:.4f}/{pp['pdfc'][1]:.4f}/{pp['pdfc'][2]:.4f}, fwd-ID/PB "
            f"{pp['fwd_idpb'][0]:.4f}/{pp['fwd_idpb'][1]:.4f}/{pp['fwd_idpb'][2]:.4f} rad; "
            "1 kHz; fwd-ID/PB with the discrete Kalman estimates (+ 5 rad/s low-pass). "
            f"{_modes_note(modes)}. Diagnostic, not the claim: fwd-ID/PB with model-based "
            f"(15)-(16) instead of the estimates: {pp_m[0]:.4f}/{pp_m[1]:.4f}/{pp_m[2]:.4f} rad "
            f"(x{pp_m[2] / pp_m[0]:.2f}). " + _MODEL_NOTE)
    return [
        _claim("giusti.sawing_pd_degrades", "PDFC's oscillation grows when Lambda drops to 25 %",
               "0.128 -> 0.205 rad (x1.6)", r_pd, "-", ">= 1.3", r_pd >= 1.3, note),
        _claim("giusti.sawing_fwd_robust",
               "fwd-ID/PB's error barely grows at 25 % Lambda and stays below PDFC's",
               "0.046 -> 0.065 rad (x1.41)", r_fwd, "-", "<= 1.6 and fwd/PDFC <= 0.5 per phase",
               r_fwd <= 1.6 and rel <= 0.5, note + f" max fwd/PDFC ratio {rel:.3f}."),
    ]


#: Sensitivity diagnostic grid: link-side viscous damping added on the elastic
#: joints (Nms/rad), and a factor on every motor's viscous friction.
LINK_DAMPING_GRID = (0.0, 3.0, 10.0, 30.0, 100.0)
MOTOR_VISCOUS_GRID = (1.0, 2.0, 5.0, 10.0)
#: ... the K_G rule (s + K_G)^3 on joints 1-4 instead of the paper's gains (5-7 kept) ...
KG_GRID = (2.0, 10.0, 40.0)
#: ... and the kinematic Kalman filter's settings: (low-pass cutoff rad/s, snap intensity).
ESTIMATOR_GRID = tuple((c, q) for c in (5.0, 50.0, 1e4) for q in (1e7, 1e10, 1e13))


def sensitivity(out_dir: Path) -> List[Claim]:
    """Diagnostic, not a claim (chosen after the claims were seen): how much unmodelled
    damping would the sampled claims' loops need? The rightmost eigenvalue of each
    loop's sliding linearization (:func:`_worst_mode`, plant without Coulomb) with
    link-side viscous damping d_l added on joints 1-4, with every motor's viscous
    friction scaled, with K_G-rule gains on joints 1-4, and (loops that read
    estimates) with other Kalman filter and low-pass settings. Writes
    giusti_sensitivity.png and giusti_sensitivity.md; the claims, scenarios and
    plant are unchanged."""
    from ej_drake.robot import Elastic, Rigid

    saw, fastsc = _scenario("giusti_sawing_pdfc"), _scenario("giusti_fast_fwd_idpb")
    loops = {
        "sawing PDFC": _variant(saw, "pdfc"),
        "sawing fwd-ID/PB": _variant(saw, "fwd_idpb", controller={"derivatives": "estimate"}),
        "fast ID/PB": _variant(fastsc, "idpb"),
        "fast fwd-ID/PB": _variant(fastsc, "fwd_idpb"),
    }
    link, visc = {}, {}
    for name, v in loops.items():
        link[name] = [_worst_mode(v, sliding=True, plant_robot=lambda r, d=d: r.with_joints(
            Elastic, link_damping=lambda js: js.link_damping + d)) for d in LINK_DAMPING_GRID]
        visc[name] = [_worst_mode(v, sliding=True, plant_robot=lambda r, f=f: r.with_joints(
            (Elastic, Rigid), motor_viscous=lambda js: js.motor_viscous * f))
            for f in MOTOR_VISCOUS_GRID]
    kg = {}
    for name, v in loops.items():
        kg[name] = []
        for k_g in KG_GRID:
            w = copy.deepcopy(v)
            c = w.scenario.controller
            for field, val in zip(("kcb1", "kcb2", "kcb3"), gm.kg_gains(k_g)):
                setattr(c, field, [float(val)] * 4 + list(getattr(c, field))[4:])
            kg[name].append(_worst_mode(w, sliding=True))
    est = {}
    for name, v in loops.items():
        if v.scenario.controller.derivatives != "estimate" or isinstance(v.scenario.controller,
                                                                         gm.Pdfc):
            continue
        est[name] = []
        for cutoff, q in ESTIMATOR_GRID:
            w = copy.deepcopy(v)
            w.scenario.estimator.lowpass_cutoff, w.scenario.estimator.snap_intensity = cutoff, q
            est[name].append(_worst_mode(w, sliding=True))
    rows = ["# Giusti: damping sensitivity of the sliding loops (diagnostic, not a claim)", "",
            "Rightmost eigenvalue (1/s, rad/s) of the continuous counterpart of each sampled "
            "claim's loop, linearized at t = 0 with the plant's Coulomb term removed "
            "(sliding). Columns: link-side viscous damping added on joints 1-4 (the robot's "
            "flange-bearing friction is not modelled), then every motor's viscous friction "
            "scaled. Computed after the claims were seen; the claims use neither.", "",
            "| loop | " + " | ".join(f"d_l {d:g}" for d in LINK_DAMPING_GRID) + " | "
            + " | ".join(f"beta_v x{f:g}" for f in MOTOR_VISCOUS_GRID) + " |",
            "|---|" + "---|" * (len(LINK_DAMPING_GRID) + len(MOTOR_VISCOUS_GRID))]
    for name in loops:
        cells = [f"{a:+.2f} ± {b:.0f}j" for a, b in link[name] + visc[name]]
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    rows += ["", "Same loops, sliding, with K_CB of joints 1-4 by the K_G rule (s + K_G)^3 "
             "(joints 5-7 and Lambda as in the scenario):", "",
             "| loop | " + " | ".join(f"K_G {k:g}" for k in KG_GRID) + " |",
             "|---|" + "---|" * len(KG_GRID)]
    for name, zs in kg.items():
        rows.append(f"| {name} | " + " | ".join(f"{a:+.2f} ± {b:.0f}j" for a, b in zs) + " |")
    rows += ["", "Same loops, sliding, plant unchanged otherwise, with the kinematic Kalman "
             "filter's snap intensity and the low-pass cutoff varied (scenario: 1e7 and "
             "5 rad/s):", "",
             "| loop | " + " | ".join(f"{c:g} rad/s, {q:g}" for c, q in ESTIMATOR_GRID) + " |",
             "|---|" + "---|" * len(ESTIMATOR_GRID)]
    for name, zs in est.items():
        rows.append(f"| {name} | " + " | ".join(f"{a:+.2f} ± {b:.0f}j" for a, b in zs) + " |")
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "giusti_sensitivity.md").write_text("\n".join(rows) + "\n")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for name in loops:
        a1.plot(LINK_DAMPING_GRID, [z[0] for z in link[name]], "o-", label=name)
        a2.plot(MOTOR_VISCOUS_GRID, [z[0] for z in visc[name]], "o-", label=name)
    for ax in (a1, a2):
        ax.axhline(0.0, color="k", lw=0.8)
        ax.grid(alpha=0.3)
    a1.set_xscale("symlog", linthresh=3.0)
    a1.set_xlim(0.0, 1.2 * LINK_DAMPING_GRID[-1])
    a1.set_xlabel("link-side damping added on joints 1-4 (Nms/rad)")
    a2.set_xlabel("factor on every motor's viscous friction")
    a1.set_ylabel("rightmost Re(eigenvalue) (1/s), > 0 unstable")
    a1.legend(fontsize=8)
    fig.suptitle("Giusti loops sliding (no Coulomb slope): damping sensitivity, diagnostic")
    fig.tight_layout()
    fig.savefig(out_dir / "giusti_sensitivity.png", dpi=120)
    plt.close(fig)
    return []


def _identify(loaded):
    """(beta_v, beta_c, relative error, max |e|) of the LS identification on one run."""
    from ej_drake.estimation.friction_id import identify_from_log
    from ej_drake.scenario import build_scenario, simulate

    built = build_scenario(loaded)
    log = simulate(built, chunks=1)
    m = built.controller_model
    bv, bc = identify_from_log(log, m)
    ie = m.layout.elastic_in_measured
    err = max(np.max(np.abs(bv / m.motor_viscous[ie] - 1)),
              np.max(np.abs(bc / m.motor_coulomb[ie] - 1)))
    return bv, bc, err, float(np.linalg.norm(log.error, axis=1).max()), m


def friction_identification() -> List[Claim]:
    base = _scenario("giusti_fast_fwd_idpb")
    v = _variant(base, "fwd_idpb", controller={"derivatives": "model"}, sensor_noise=None,
                 estimator=None, duration=6.0)
    bv, bc, err, emax, m = _identify(v)
    ie = m.layout.elastic_in_measured
    # Diagnostic beside the claim (not the claim, added after it was seen): the same
    # identification on the continuous, model-based ID/PB loop over the same 6 s.
    _, _, err_c, emax_c, _ = _identify(_variant(
        base, "idpb", controller={"derivatives": "model"}, sensor_noise=None, estimator=None,
        duration=6.0, control_period=0.0))
    return [_claim("giusti.friction_id",
                   "Least-squares friction identification from a closed-loop run (Sec. IV-B)",
                   None, 100 * err, "%", "<= 5", err <= 0.05,
                   f"elastic joints; viscous {np.round(bv, 3).tolist()} (plant "
                   f"{m.motor_viscous[ie].tolist()}), Coulomb {np.round(bc, 3).tolist()} (plant "
                   f"{m.motor_coulomb[ie].tolist()}); first 6 s of Table IV under fwd-ID/PB "
                   "(1 kHz, model-based (15)-(16), no noise); max |e| of that run "
                   f"{emax:.4f} rad. Diagnostic, not the claim: the same identification on "
                   f"the continuous model-based ID/PB loop over the same 6 s (max |e| "
                   f"{emax_c:.1e} rad) is off by {100 * err_c:.2f} %, so a failure here is the "
                   "run's, not the regression's.")]


def control_step_times(n: int = 2000):
    """Per-evaluation times (s) of one sampled fwd-ID/PB control step on the 7-DoF
    arm through Drake: the controller's motor_torque Eval in the built Table IV
    diagram, its cache invalidated by changing the root context's time (so the
    measured state, desired trajectory and Kalman estimate are re-evaluated too)."""
    from ej_drake.scenario import build_scenario

    built = build_scenario(_scenario("giusti_fast_fwd_idpb"))
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    c = built.controller
    cctx = c.GetMyContextFromRoot(ctx)
    port = c.GetOutputPort("motor_torque")
    times = np.empty(n)
    for k in range(n):
        ctx.SetTime(1e-6 * (k + 1))  # invalidates every time-dependent cache entry
        t0 = time.perf_counter()
        port.Eval(cctx)
        times[k] = time.perf_counter() - t0
    return times[n // 10:]


def control_time() -> List[Claim]:
    times = control_step_times()
    med, worst = 1e6 * float(np.median(times)), 1e6 * float(np.max(times))
    return [_claim("giusti.control_time", "fwd-ID/PB control step time",
                   "0.14 ms (max, 1.8 GHz i5)", med, "us", "<= 140 (median)", med <= 140,
                   f"median over {len(times)} sampled fwd-ID/PB steps on the 7-DoF arm through "
                   "Drake (motor_torque Eval after a root-context time change, so the inputs are "
                   f"re-evaluated too), Python + numba on this machine; max {worst:.0f} us "
                   "(the paper reports its maximum on the robot's PC).")]


_MODEL_NOTE = (
    "Model: CENTAURO-like stand-in (MODEL_DATA 1) with the sourced 0.05 Nms/rad spring "
    "damping on joints 1-4 (plant only; the controller's model (1) has none), no link-side "
    "damping (the robot's flange-bearing friction, Giusti Sec. IV-C, is not modelled) and "
    "estimated motor friction. With Kalman estimates, the rigid joints' rows of qdd, q3 "
    "come from (15)-(16) with the virtual spring torques (virtual_derivatives: model, "
    "decided from [35] before these runs; controllers/giusti.py). How much link-side or "
    "motor damping the sliding loops would need: giusti_sensitivity.md (diagnostic).")


def _plot(path: Path, logs, title):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, (ax, axu) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for name, (t, en, u1) in logs.items():
        ax.plot(t, en, label=name)
        axu.plot(t, u1, label=name, lw=0.8)
    ax.set_ylabel("|e| (rad)")
    ax.set_yscale("log")
    ax.set_title(title)
    ax.legend()
    axu.set_xlabel("t (s)")
    axu.set_ylabel("u_1 applied (Nm)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_giusti(out: Path, progress: bool = False) -> List[Claim]:
    """Run every Giusti experiment; figures into ``out``; returns the claims."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    claims: List[Claim] = []
    steps = [("exact_convergence", exact_convergence), ("fast", lambda: fast(out)),
             ("payload", lambda: payload(out)), ("sawing", lambda: sawing(out)),
             ("friction_id", friction_identification), ("control_time", control_time),
             ("sensitivity", lambda: sensitivity(out))]
    for name, step in steps:
        t0 = time.perf_counter()
        claims.extend(step())
        if progress:
            print(f"giusti {name}: {time.perf_counter() - t0:.0f} s", flush=True)
    return claims
