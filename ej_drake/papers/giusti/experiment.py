"""Giusti et al. (T-RO) reproduced: Table IV fast, Table III payload, Table II sawing.

Every run is a shipped scenario (diagrams/giusti_*.yaml) varied only in the
controller law, payload, sampling and estimator; thresholds are the issue's,
fixed before any result was seen. Gains: the paper's, with the printed K_CB1 and
K_CB3 rows swapped (as printed, cb_j has poles near -0.017 rad/s; see the
scenario files). Sawing phases: Lambda 100 % on 0-7 s, 50 % on 7-14 s, 25 % on
14-20 s (the text's "to 50 % and 25 %").

Sampled runs are the paper's 1 kHz loop: the controller holds its torque between
samples and advances its virtual motors once per period, the discrete kinematic
Kalman filter (+ 5 rad/s low-pass) runs at the same period on the motor readings,
sensor noise at 1 kHz. Signals as the paper's experiments read them (Sec. IV-C):
the filter measures the motor position and velocity, the law feeds back the motor
velocity on the elastic joints (``measurement: motor``) and the link position
error. The exact-model claim tests the theory of Sec. III, which feeds back the
link side (``measurement: link``).

Each sampled claim's details give the rightmost eigenvalue of the *continuous*
counterpart of its closed loop (``ej-drake check``'s loop: same gains, the Kalman
filter's continuous-time equivalent, no noise) at the start posture, sliding
(without the Coulomb slope, which locks the motors at rest), and beside it the
same loop with the link velocity fed back: the non-collocated reading.
"""

import time
from pathlib import Path
from typing import List

import numpy as np

from ej_drake.papers.claims import (
    Claim,
    above,
    all_of,
    at_least,
    at_most,
    condition,
    join_and,
)
from ej_drake.papers.giusti.setup import variant, worst_mode
from ej_drake.papers.paper import ReplaySpec
from ej_drake.scenario.schema import load_scenario

PHASES = [(0.0, 7.0), (7.0, 14.0), (14.0, 20.0)]


def _run(loaded):
    from ej_drake.scenario import build_scenario, simulate

    log = simulate(build_scenario(loaded))
    return log, np.linalg.norm(log.error, axis=1)


def _run_detailed(loaded, ee_period: float = 0.01):
    """(log, ||e||, commanded torque (N, n), ee_t, ||e_ee||): the run with the
    controller's own (pre-saturation) torque logged too (``log_commanded_torque``),
    and the task-space error ||p_EE(q) - p_EE(q_d)|| (m) of the end effector every
    ``ee_period`` s."""
    from ej_drake.scenario import build_scenario, simulate, with_changes

    built = build_scenario(with_changes(loaded, log_commanded_torque=True))
    log = simulate(built)
    cmd = log.commanded_torque
    step = max(1, int(round(ee_period / loaded.scenario.log_period)))
    ee_t, ee = ee_error(built.controller_model, log, step)
    return log, np.linalg.norm(log.error, axis=1), cmd, ee_t, ee


def ee_error(model, log, step: int = 1, body: str = "arm_ee"):
    """(t, ||p_EE(q) - p_EE(q_d)||) (s, m) every ``step``-th log sample, from the
    controller model's MultibodyPlant (forward kinematics of ``body``)."""
    plant = model.plant
    ctx = plant.CreateDefaultContext()
    frame = plant.GetBodyByName(body).body_frame()
    world = plant.world_frame()

    def position(q):
        plant.SetPositions(ctx, model.full_q(q))
        return plant.CalcPointsPositions(ctx, frame, np.zeros(3), world)[:, 0]

    idx = np.arange(0, len(log.t), step)
    qm = log.q[:, log.measured]
    err = [np.linalg.norm(position(qm[k]) - position(log.q_d[k])) for k in idx]
    return log.t[idx], np.array(err)


#: giusti.sawing_fwd_robust: fwd-ID/PB's peak-to-peak over PDFC's, at most, per phase.
PHASE_LIMIT = "0.5"


def _claim(id_, statement, paper_value, measured, unit, check, note="", details=""):
    return Claim.of(
        id=id_,
        paper="giusti",
        statement=statement,
        paper_value=paper_value,
        measured=float(measured),
        unit=unit,
        check=check,
        note=note,
        details=details,
    )


def exact_convergence() -> List[Claim]:
    fast = load_scenario("giusti_fast_fwd_idpb")
    worst = {}
    for meas in ("link", "motor"):
        for law in ("idpb", "fwd_idpb"):
            v = variant(
                fast,
                law,
                controller={"derivatives": "model", "friction": "measured", "measurement": meas},
                control_period=0.0,
                sensor_noise=None,
                estimator=None,
                initial_offset=[0.05] * 7,
                spring_damping_scale=0.0,
            )
            log, en = _run(v)
            worst[(meas, law)] = en[log.t >= 0.8 * log.t[-1]].max()
    m = max(worst[("link", law)] for law in ("idpb", "fwd_idpb"))
    return [
        _claim(
            "giusti.exact_convergence",
            "ID/PB and fwd-ID/PB with the exact model converge to the trajectory (Giusti (13))",
            "e -> 0",
            m,
            "rad",
            at_most(m, "1e-5"),
            "Sec. III's loop (exact model, continuous control, link readings, model-based "
            "(15)-(16)) on Table IV from 0.05 rad off; max |e| over the last 20 %: ID/PB "
            f"{worst[('link', 'idpb')]:.1e}, fwd-ID/PB {worst[('link', 'fwd_idpb')]:.1e} rad.",
            details="The exact model: the plant without its spring damping. With the motor "
            f"velocity fed back instead (the experiments' reading): {worst[('motor', 'idpb')]:.1e} "
            f"/ {worst[('motor', 'fwd_idpb')]:.1e} rad, since theta_dot - qd = tau_e_dot / K is "
            "not zero while the arm moves.",
        )
    ]


def _link_reading(loaded):
    """The same loop with the link velocity fed back (and filtered) instead of the
    motor's: the non-collocated reading (a diagnostic beside the claims)."""
    law = _LAW_OF[type(loaded.scenario.controller).__name__]
    return variant(loaded, law, controller={"measurement": "link"})


_LAW_OF = {"Pdfc": "pdfc", "IdPb": "idpb", "FwdIdPb": "fwd_idpb", "ClassicalId": "id"}


def _readings_note(loops):
    """Sliding rightmost eigenvalues of each loop with the motor reading (the claim's)
    and with the link reading (diagnostic), in one sentence."""
    cells = []
    for name, v in loops.items():
        m, l = worst_mode(v, sliding=True), worst_mode(_link_reading(v), sliding=True)
        cells.append(f"{name} {m[0]:+.2f} (link reading {l[0]:+.2f})")
    return (
        "Rightmost eigenvalue of the continuous counterpart at t = 0, motors sliding "
        "(1/s; < 0 stable): " + ", ".join(cells) + "."
    )


def fast(out_dir: Path) -> List[Claim]:
    from ej_drake.papers.giusti import figures as giusti_figures

    fastsc = load_scenario("giusti_fast_fwd_idpb")
    peaks, runs, loops = {}, {}, {}
    for law in ("pdfc", "idpb", "fwd_idpb"):
        v = loops[LABEL[law]] = variant(fastsc, law)
        log, en, cmd, ee_t, ee = _run_detailed(v)
        peaks[law] = en.max()
        runs[law] = dict(
            t=log.t, e_norm=en, ee_t=ee_t, ee_norm=ee, u1_cmd=cmd[:, 0], u1=log.motor_torque[:, 0]
        )
    limit = float(_torque_limits(fastsc)[0])
    giusti_figures.fig4_fast(out_dir / "giusti_fig4_fast.png", runs, limit)
    order = condition(
        "max|e|: fwd <= ID/PB <= PDFC", peaks["fwd_idpb"] <= peaks["idpb"] <= peaks["pdfc"]
    )
    sat = {law: float(np.mean(np.abs(r["u1_cmd"]) > limit)) for law, r in runs.items()}
    if max(sat.values()) == 0.0:
        saturation = f"Unlike the paper's run, joint 1 never asks for more than its {limit:g} Nm."
    else:
        saturation = (
            f"Joint 1 is commanded beyond its {limit:g} Nm limit "
            f"{100 * sat['pdfc']:.1f} / {100 * sat['idpb']:.1f} / "
            f"{100 * sat['fwd_idpb']:.1f} % of the time."
        )
    return [
        _claim(
            "giusti.fast_fwd_best",
            "On the fast trajectory fwd-ID/PB tracks best, then ID/PB, then PDFC (Fig. 4)",
            "fwd-ID/PB < ID/PB < PDFC",
            peaks["fwd_idpb"],
            "rad",
            order,
            f"max |e|: PDFC {peaks['pdfc']:.4f}, ID/PB {peaks['idpb']:.4f}, fwd-ID/PB "
            f"{peaks['fwd_idpb']:.4f} rad. {saturation}",
            details=f"Joint 1 commanded beyond {limit:g} Nm: PDFC {100 * sat['pdfc']:.1f} %, ID/PB "
            f"{100 * sat['idpb']:.1f} %, fwd-ID/PB {100 * sat['fwd_idpb']:.1f} % of the time. "
            + _readings_note(loops),
        )
    ]


LABEL = {"pdfc": "PDFC", "idpb": "ID/PB", "fwd_idpb": "fwd-ID/PB", "id": "classical ID"}


def _torque_limits(loaded):
    """Motor torque limits of the scenario's robot (n_m, Nm; inf where none)."""
    from ej_drake.controllers.model import ControllerModel

    return ControllerModel.from_robot(loaded.scenario.robot).layout.torque_limits()


def payload(out_dir: Path) -> List[Claim]:
    from ej_drake.papers.giusti import figures as giusti_figures

    base = load_scenario("giusti_payload_idpb")
    res, runs, loops = {}, {}, {}
    for mass in (2.0, 4.0):
        for law in ("idpb", "fwd_idpb", "id"):
            if law == "id" and mass != 4.0:
                continue
            ctrl = {"extra_pole": [100.0]} if law == "id" else {}
            v = variant(base, law, payload__mass=mass, controller=ctrl)
            if mass == 4.0:
                loops[f"{LABEL[law]} 4 kg"] = v
            log, en, _, ee_t, ee = _run_detailed(v)
            half = log.t >= 0.5 * log.t[-1]
            q1 = en[half][: half.sum() // 2].max()
            q2 = en[half][half.sum() // 2 :].max()
            res[(law, mass)] = (en.max(), q1, q2, np.all(np.isfinite(en)))
            runs[(law, mass)] = dict(t=log.t, e_norm=en, ee_t=ee_t, ee_norm=ee)
    giusti_figures.fig5_payload(out_dir / "giusti_fig5_payload.png", runs)
    worst = max(res[(law, m)][0] for law in ("idpb", "fwd_idpb") for m in (2.0, 4.0))
    bounded = all_of(
        at_most(worst, "0.1", what="max|e|"),
        condition(
            "no growth over the 2nd half",
            all(
                res[(law, m)][2] <= 1.5 * res[(law, m)][1] + 1e-3 and res[(law, m)][3]
                for law in ("idpb", "fwd_idpb")
                for m in (2.0, 4.0)
            ),
        ),
    )
    detail = "; ".join(
        f"{LABEL[law]} {m:g} kg {res[(law, m)][0]:.4f}"
        for law in ("idpb", "fwd_idpb")
        for m in (2.0, 4.0)
    )
    ratio = res[("id", 4.0)][0] / res[("idpb", 4.0)][0]
    readings = _readings_note(loops)
    return [
        _claim(
            "giusti.payload_bounded",
            "With 2 and 4 kg unknown payloads ID/PB and fwd-ID/PB stay stable and bounded (Fig. 5)",
            "no instability",
            worst,
            "rad",
            bounded,
            "Largest max |e| of the four runs (ID/PB and fwd-ID/PB, 2 and 4 kg); 'no "
            "growth': each run's last-quarter max <= 1.5 x its third-quarter max + 1 mrad.",
            details=f"max |e| (rad): {detail}. {readings}",
        ),
        _claim(
            "giusti.id_vs_idpb_mismatch",
            "With a 4 kg unknown payload classical ID errs more than ID/PB",
            None,
            ratio,
            "-",
            above(ratio, "1", what="ID max|e| / ID/PB max|e|"),
            f"max |e|: classical ID (8) {res[('id', 4.0)][0]:.4f} rad, ID/PB "
            f"{res[('idpb', 4.0)][0]:.4f} rad; ID's fourth pole at 100 rad/s is ours.",
        ),
    ]


def sawing(out_dir: Path) -> List[Claim]:
    from ej_drake.papers.giusti import figures as giusti_figures

    base = load_scenario("giusti_sawing_pdfc")
    pp, runs, loops = {}, {}, {}
    for law in ("pdfc", "fwd_idpb"):
        ctrl = {"derivatives": "estimate"}  # PDFC reads none (variant)
        v = loops[LABEL[law]] = variant(base, law, controller=ctrl)
        log, en = _run(v)
        e = log.error
        pp[law] = []
        for a, b in PHASES:
            sel = (log.t >= a + 1.0) & (log.t < b)  # skip 1 s after each switch
            pp[law].append(float(np.max(np.ptp(e[sel], axis=0))))
        runs[law] = dict(t=log.t, e_norm=en)
    c = base.scenario.controller
    giusti_figures.fig6_sawing(
        out_dir / "giusti_fig6_sawing.png", runs, PHASES, [1.0] + list(c.lam_scales)
    )
    r_pd = pp["pdfc"][2] / pp["pdfc"][0]
    r_fwd = pp["fwd_idpb"][2] / pp["fwd_idpb"][0]
    ratios = [f / p for f, p in zip(pp["fwd_idpb"], pp["pdfc"])]
    rel = max(ratios)
    per_phase = (
        f"Peak-to-peak (largest joint, from 1 s after each switch) per phase 0-7/7-14/"
        f"14-20 s: PDFC {pp['pdfc'][0]:.4f}/{pp['pdfc'][1]:.4f}/{pp['pdfc'][2]:.4f}, "
        f"fwd-ID/PB {pp['fwd_idpb'][0]:.4f}/{pp['fwd_idpb'][1]:.4f}/"
        f"{pp['fwd_idpb'][2]:.4f} rad."
    )
    lam = ("100 %", "50 %", "25 %")
    over = [(p, r) for p, r in zip(lam, ratios) if r > float(PHASE_LIMIT)]
    fwd = (
        f"fwd-ID/PB's peak-to-peak goes {pp['fwd_idpb'][0]:.3f} -> {pp['fwd_idpb'][2]:.3f} "
        f"rad (x{r_fwd:.2f}; paper x1.41)"
    )
    if over:
        fwd += (
            f", but at {join_and(p for p, _ in over)} Lambda it is "
            f"{join_and(f'{r:.2f}' for _, r in over)} of PDFC's "
            f"(the claim asks at most {PHASE_LIMIT})."
        )
    else:
        fwd += f" and stays at most {rel:.2f} of PDFC's."
    return [
        _claim(
            "giusti.sawing_pd_degrades",
            "PDFC's oscillation grows when Lambda drops to 25 %",
            "0.128 -> 0.205 rad (x1.6)",
            r_pd,
            "-",
            at_least(r_pd, "1.3"),
            f"PDFC's peak-to-peak (largest joint, from 1 s after each switch) goes "
            f"{pp['pdfc'][0]:.3f} -> {pp['pdfc'][2]:.3f} rad from 100 % to 25 % Lambda.",
            details=f"{per_phase} {_readings_note(loops)}",
        ),
        _claim(
            "giusti.sawing_fwd_robust",
            "fwd-ID/PB's error barely grows at 25 % Lambda and stays below PDFC's",
            "0.046 -> 0.065 rad (x1.41)",
            r_fwd,
            "-",
            all_of(
                at_most(r_fwd, "1.6"), at_most(rel, PHASE_LIMIT, what="fwd/PDFC", unit=" per phase")
            ),
            fwd,
            details=f"fwd/PDFC peak-to-peak per phase {', '.join(f'{x:.3f}' for x in ratios)} "
            f"(largest {rel:.3f}); ratio 25 %/100 %: fwd-ID/PB {r_fwd:.2f}, PDFC {r_pd:.2f}. "
            + per_phase,
        ),
    ]


def _identify(loaded):
    """(beta_v, beta_c, relative error, max |e|) of the LS identification on one run."""
    from ej_drake.estimation.friction_id import identify_from_log
    from ej_drake.scenario import build_scenario, simulate

    built = build_scenario(loaded)
    log = simulate(built)
    m = built.controller_model
    bv, bc = identify_from_log(log, m)
    ie = m.layout.elastic_in_measured
    err = max(
        np.max(np.abs(bv / m.motor_viscous[ie] - 1)), np.max(np.abs(bc / m.motor_coulomb[ie] - 1))
    )
    return bv, bc, err, float(np.linalg.norm(log.error, axis=1).max()), m


def _model_based_hold(control_period: float):
    """(max |e| rad, max |u| per joint Nm) of fwd-ID/PB with model-based (15)-(16),
    no noise, held at rest on Table IV's start posture for 0.5 s at this period."""
    from ej_drake.trajectories import make_trajectory_source
    from ej_drake.trajectories.specs import Hold

    base = load_scenario("giusti_fast_fwd_idpb")
    n = len(base.scenario.controller.lam)
    _, info = make_trajectory_source(base.scenario.trajectory, n, base_dir=base.base_dir)
    hold = Hold(positions=[float(x) for x in info.evaluate(0.0)[:n]])
    v = variant(
        base,
        "fwd_idpb",
        controller={"derivatives": "model"},
        sensor_noise=None,
        estimator=None,
        duration=0.5,
        control_period=control_period,
        trajectory=hold,
    )
    log, en = _run(v)
    return float(en.max()), np.abs(log.motor_torque).max(axis=0)


def friction_identification() -> List[Claim]:
    base = load_scenario("giusti_fast_fwd_idpb")
    v = variant(base, "fwd_idpb", duration=6.0)  # the shipped loop, as the paper ran it
    bv, bc, err, emax, m = _identify(v)
    ie = m.layout.elastic_in_measured
    # The model-based (15)-(16) loop cannot identify here: at 1 kHz it is unstable on
    # this arm even at rest; at 4 kHz it holds (both recorded in the details).
    e1, u1 = _model_based_hold(1e-3)
    e4, u4 = _model_based_hold(2.5e-4)
    return [
        _claim(
            "giusti.friction_id",
            "Least-squares friction identification from a closed-loop run (Sec. IV-B)",
            None,
            100 * err,
            "%",
            at_most(100 * err, "5"),
            "Largest relative error of the elastic joints' viscous and Coulomb motor "
            "friction, identified from the first 6 s of the shipped Table IV loop "
            "(fwd-ID/PB, 1 kHz, Kalman estimates, sensor noise).",
            details=f"Viscous {np.round(bv, 3).tolist()} Nms/rad (plant "
            f"{m.motor_viscous[ie].tolist()}), Coulomb {np.round(bc, 3).tolist()} Nm "
            f"(plant {m.motor_coulomb[ie].tolist()}); max |e| of the run "
            f"{emax:.4f} rad. The model-based (15)-(16) loop is not usable here: held "
            f"at rest on the start posture for 0.5 s at 1 kHz its joint-3 torque "
            f"chatters to {u1[2]:.0f} Nm (|e| {e1:.1e} rad), at 4 kHz it stays at "
            f"{u4[2]:.1f} Nm (|e| {e4:.0e} rad): (15)-(16) feed the spring-torque rate "
            "back unfiltered, so the law cancels the joint's spring mode, which a 1 kHz "
            "hold cannot do for the light joint 3 (its locked-motor mode about "
            "680 rad/s at that posture). The paper ran the filter (Sec. IV-C).",
        )
    ]


def control_step_times(n: int = 2000):
    """Per-step times (s) of one sampled fwd-ID/PB control step on the 7-DoF arm
    through Drake: the controller's periodic update (the law at t_k, the held torque
    and the virtual motors' step; with the fused stack, the scenario builder's choice,
    also the desired signal, the noise and the Kalman filter's step: the whole
    period's control work) evaluated in the built Table IV diagram, its cache
    invalidated by changing the root context's time, so the measured state, the
    desired trajectory and the Kalman estimate are re-evaluated too."""
    from ej_drake.scenario import build_scenario

    built = build_scenario(load_scenario("giusti_fast_fwd_idpb"))
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    c = built.controller
    if not c.samples_itself():
        raise RuntimeError("control_step_times expects the sampled controller")
    cctx = c.GetMyContextFromRoot(ctx)
    times = np.empty(n)
    for k in range(n):
        ctx.SetTime(1e-6 * (k + 1))  # invalidates every time-dependent cache entry
        t0 = time.perf_counter()
        c.EvalUniquePeriodicDiscreteUpdate(cctx)
        times[k] = time.perf_counter() - t0
    return times[n // 10 :]


def control_time() -> List[Claim]:
    times = control_step_times()
    med, worst = 1e6 * float(np.median(times)), 1e6 * float(np.max(times))
    return [
        _claim(
            "giusti.control_time",
            "fwd-ID/PB control step time",
            "0.14 ms (max, 1.8 GHz i5)",
            med,
            "us",
            at_most(med, "140", unit=" (median)"),
            f"Median over {len(times)} sampled fwd-ID/PB steps through Drake (Python + "
            f"numba, this machine); the maximum was {worst:.0f} us, while the paper "
            "reports its maximum on the robot's PC.",
            details="One step: the controller's periodic update after a root-context "
            "time change, so the measured state, the desired trajectory and the Kalman "
            "estimate are re-evaluated too; 7-DoF arm, Table IV diagram.",
        )
    ]


#: The paper, as the report names it.
TITLE = (
    "Giusti, Malzahn, Tsagarakis, Althoff (T-RO), combined inverse-dynamics/passivity-based control"
)
#: The set-up every claim shares (the report says it once, in the paper's section).
MODEL = (
    "centauro_arm, a CENTAURO-like 7-DoF stand-in: elastic joints 1-4 with Table I's "
    "actuators, rigid joints 5-7 as virtual elastic joints (100 Nm/rad, 1e-3 kg m^2); link "
    "data and motor friction are estimates, no link-side damping (see docs/models.md and "
    "docs/papers/giusti.md in the repository). Sampled runs are the paper's 1 kHz loop: a "
    "kinematic Kalman filter (+ 5 rad/s low-pass) on the noisy motor position and velocity, "
    "motor-velocity feedback on the elastic joints (Sec. IV-C). The paper's gains with the "
    "printed K_CB1 and K_CB3 rows swapped (as printed, cb_j has poles near -0.017 rad/s). "
    "giusti_readings.md compares the motor and the link readings of every sampled loop (a "
    "diagnostic)."
)

_PHRASES = {
    "giusti.exact_convergence": lambda c: "with the exact model ID/PB and fwd-ID/PB converge",
    "giusti.fast_fwd_best": lambda c: (
        "on the fast trajectory fwd-ID/PB tracks best, then ID/PB, then PDFC"
    ),
    "giusti.payload_bounded": lambda c: "with unknown 2 and 4 kg payloads both stay bounded",
    "giusti.id_vs_idpb_mismatch": lambda c: (
        f"classical ID errs {c.measured:.2g} times more than ID/PB with 4 kg"
    ),
    "giusti.sawing_pd_degrades": lambda c: (
        f"PDFC's sawing oscillation grows x{c.measured:.2g} when Lambda drops to 25 % (paper x1.6)"
    ),
    "giusti.sawing_fwd_robust": lambda c: (
        "fwd-ID/PB's sawing error barely grows and stays below half of PDFC's"
    ),
    "giusti.friction_id": lambda c: f"friction is identified within {c.measured:.2g} %",
    "giusti.control_time": lambda c: f"a control step takes {c.measured:.0f} us (paper 140 us)",
}


def summary(claims: List[Claim]) -> str:
    """The report's plain-language summary of Giusti's claims."""
    from ej_drake.papers.claims import failed_sentences, held_sentence

    return " ".join(
        s
        for s in (
            held_sentence(
                claims, "On a CENTAURO-like 7-DoF arm with four elastic joints at 1 kHz, ", _PHRASES
            ),
            failed_sentences(
                claims, {"giusti.sawing_fwd_robust": "fwd-ID/PB's robustness to lower gains"}
            ),
            "The arm's data are estimates, so the numbers compare with the paper's orderings and "
            "ratios rather than with its curves.",
        )
        if s
    )


def run_giusti(out: Path, progress=False) -> List[Claim]:
    """Run every Giusti experiment; figures into ``out``; returns the claims.
    ``progress``: a function of one message (each step's wall time), True to print
    them to stderr, False for none (:func:`ej_drake.progress.progress_logger`)."""
    from ej_drake.papers.giusti import readings as giusti_readings
    from ej_drake.progress import progress_logger

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say = progress_logger(progress)
    claims: List[Claim] = []
    steps = [
        ("exact_convergence", exact_convergence),
        ("fast", lambda: fast(out)),
        ("payload", lambda: payload(out)),
        ("sawing", lambda: sawing(out)),
        ("friction_id", friction_identification),
        ("control_time", control_time),
        ("readings", lambda: giusti_readings.readings(out)),
    ]
    for name, step in steps:
        t0 = time.perf_counter()
        new = step()
        claims.extend(new)
        say(
            f"giusti {name}: {time.perf_counter() - t0:.0f} s"
            + "".join(
                f"; {c.id} {c.measured:.4g} {c.unit} ({'holds' if c.holds else 'fails'})"
                for c in new
            )
        )
    return claims


#: Camera (position, target; world, m) of Giusti's replays: 1 m from the middle of
#: the left arm's workspace, in front of and left of the torso, so the arm (on the
#: torso's +y side) is never behind it and its whole motion fills the frame.
GIUSTI_CAMERA = ([0.48, 0.88, 0.17], [-0.12, 0.12, -0.08])


def replays() -> List[ReplaySpec]:
    """The replay ``ej-drake reproduce`` records: the fast trajectory under
    fwd-ID/PB (first 4 s)."""

    return [
        ReplaySpec(
            "giusti_fast_fwd_idpb",
            "giusti_fast_fwd_idpb",
            duration=4.0,
            camera=GIUSTI_CAMERA,
            caption="Giusti Table IV fast trajectory, fwd-ID/PB (first 4 s)",
        )
    ]
