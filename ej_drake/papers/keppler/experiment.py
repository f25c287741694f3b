"""Keppler et al. (CDC 2016) reproduced on the Hand-Arm-like arm: claims and figures.

Scenarios (fixed before the results were seen):

* tracking (Fig. 4): ``diagrams/keppler_tracking.yaml``, septic 0.6 s segments,
  peak desired speeds [190, 73, 103, 114] deg/s, modal damping (xi_D 0.5, xi_KD
  0.7), K_P = diag(1000, 900, 750, 750), 1 ms sampling, 65 Nm saturation; the
  same with continuous control for the (6) audit.
* Lyapunov / passivity: ``diagrams/keppler_tracking_constant.yaml`` (constant
  D = 10, K_D = 20 Nms/rad, initial offset, continuous control, no saturation);
  passivity adds tau_ext = sum of sines (seed 0, 3 Nm, 1-5 Hz) on every joint.
* impact (Fig. 5): hold at [0.3, 0.2, 0, 1.3] rad; a 3 kg sphere (r = 0.06 m)
  on a 0.6 m rigid rope (revolute joint about world x) released from 45 deg
  swings through its lowest point (0.26 m clear of the hand) and hits the hand
  head on at -25 deg on its upswing, then bounces away
  (:func:`~ej_drake.papers.keppler.setup.impact_geometry`);
  Drake point contact (Hunt-Crossley, 2e5 N/m and 0.2 s/m combined) between the
  pendulum sphere and the arm's collision geometry. Keppler controller vs the
  baseline motor PD of ``diagrams/hand_arm_hold.yaml`` (kp 300, kd 20, gravity
  compensation by the motor set-point shift). At rest (rope vertical) the sphere is
  clear of the hand, so it does not keep pressing on the arm after the hit.
* rigid limit (IV-D): the constant-damping tracking run with every transmission
  spring (plant and controller model) scaled by 1, 10, 100, 1000
  (``Scenario.spring_scale``); Keppler's u against PD+ at the same states.
* passivity (31): storage S with eta_dot taken along the plant; the controller
  as implemented (footnote 6, tau_ext unmeasured) and, as a diagnostic, the
  audit-only controller given tau_ext (``KepplerPb.known_external_torque``).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import List

import numpy as np

from ej_drake.analysis.contact import contact_episodes, logged_contact, settling_time
from ej_drake.analysis.keppler_residuals import residual_link
from ej_drake.controllers.keppler import keppler_torque
from ej_drake.controllers.keppler.closed_loop import lyapunov, lyapunov_rate
from ej_drake.papers.claims import Claim, all_of, at_least, at_most, decreasing
from ej_drake.papers.keppler.figures import figure_impact, figure_tracking
from ej_drake.papers.keppler.setup import (
    CONTACT_DISSIPATION,
    CONTACT_STIFFNESS,
    PEND_MASS,
    PEND_RADIUS,
    ROPE,
    hold_traj,
    passivity_run,
    run_with_probe,
)
from ej_drake.papers.paper import ReplaySpec
from ej_drake.scenario.builder import build_scenario
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.environment import RopePendulum

__all__ = ["run_keppler"]


def _impact_run(name, T=2.0, plant="continuous"):
    """(log, contact episodes, built) of the impact run (``plant`` continuous, as the
    claims, or discrete: the benchmark's fast figure)."""
    return impact_run(with_changes(name, trajectory=hold_traj(), initial_offset=[], plant=plant), T)


def impact_run(loaded, T=2.0, mass: float = PEND_MASS):
    """(log, contact episodes [(t_start, t_end)], built) of a scenario on hand_arm
    holding the Fig. 5 posture while the rope pendulum (``mass`` kg) swings into
    its hand, simulated for T s: the scenario with ``environment: !RopePendulum``
    (:mod:`ej_drake.scenario.environment`, placed from q_d(0)), unless it has one."""
    if loaded.scenario.environment is None:
        loaded = with_changes(loaded, environment=RopePendulum(mass=float(mass)))
    built = build_scenario(loaded)
    log, _, ctx = run_with_probe(built, T, T, None)
    return log, contact_episodes(log.t, logged_contact(built, ctx)), built


def run_keppler(out, progress=True) -> List[Claim]:
    """Run the Keppler experiments; write figures into out; return the claims.
    ``progress``: a function of one message (each step's numbers), True to print
    them to stderr, False for none (:func:`ej_drake.progress.progress_logger`)."""
    from ej_drake.progress import progress_logger

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    claims: List[Claim] = []
    say = progress_logger(progress)
    t_start = time.perf_counter()

    # -- desired link dynamics (6), continuous tracking run --------------------
    b = build_scenario(with_changes("keppler_tracking", control_period=0.0, saturate=False))
    _, res, _ = run_with_probe(b, 2.5, 0.01, lambda p, t: residual_link(p))
    rel = max(r for r, _ in res) / max(s for _, s in res)
    per_state = max(r / s for r, s in res if s > 0)
    claims.append(
        Claim.of(
            "keppler.desired_dynamics",
            "keppler",
            "Along the tracking run (continuous control, tau_ext = 0) the link dynamics are "
            "the desired dynamics (6)",
            "identity by construction (7)",
            float(rel),
            "relative",
            at_most(rel, "1e-6"),
            "Largest residual |M q~dd + C q~d + D q~d - psi(eta - q~)| over the run, divided by "
            "the run's largest term; qdd from Drake's MultibodyPlant.",
            details="251 states, every 10 ms, modal D. Largest per-state ratio (0/0 at the "
            f"initial rest state): {per_state:.3g}.",
        )
    )
    say(f"keppler.desired_dynamics {rel:.3e} ({time.perf_counter() - t_start:.1f} s)")

    # -- torque limit, sampled tracking run (commanded torque) -----------------
    b = build_scenario(with_changes("keppler_tracking", log_commanded_torque=True))
    log, _, _ = run_with_probe(b, 2.5, 2.5, None)
    u_cmd = log.commanded_torque
    umax = float(np.max(np.abs(u_cmd)))
    vmax = np.degrees(np.abs(log.v).max(axis=0))
    claims.append(
        Claim.of(
            "keppler.torque_limit",
            "keppler",
            "With K_P = diag(1000, 900, 750, 750) the tracking run's motor torques stay within "
            "65 Nm",
            "<= 65 Nm",
            umax,
            "Nm",
            at_most(umax, "65"),
            f"Largest commanded |u| of the 1 ms sampled run; the links reach peak speeds of "
            f"{np.round(vmax).astype(int).tolist()} deg/s (paper [190, 73, 103, 114]). Our model "
            "is exact and friction is compensated, while the paper's error is dominated by "
            "unmodelled friction.",
            details=f"Max commanded |u| per joint {np.round(np.abs(u_cmd).max(0), 1).tolist()} Nm; "
            f"max |q~| per joint {np.round(np.degrees(np.abs(log.error).max(0)), 3).tolist()} "
            "deg.",
        )
    )
    figure_tracking(log, u_cmd, out)
    say(f"keppler.torque_limit {umax:.2f} Nm ({time.perf_counter() - t_start:.1f} s)")

    # -- Lyapunov (32)-(33), constant D and K_D --------------------------------
    b = build_scenario(with_changes("keppler_tracking_constant"))

    _, L, _ = run_with_probe(b, 2.5, 0.005, _lyap_probe)
    V = np.array([v[0] for v in L])
    Vd_fd = np.array([v[1] for v in L])
    Vd_33 = np.array([v[2] for v in L])
    incr = float(np.max(np.diff(V)))
    rate_err = float(np.max(np.abs(Vd_fd - Vd_33)) / np.max(np.abs(Vd_33)))
    claims.append(
        Claim.of(
            "keppler.lyapunov",
            "keppler",
            "With constant D, K_D, V (32) never increases and V-dot equals (33)",
            "V-dot = -q~d' D q~d - eta_d' K_D eta_d",
            rate_err,
            "relative",
            all_of(
                at_most(rate_err, "1e-4"),
                at_most(incr, 1e-6 * V.max(), what="max increase of V", shown="1e-6 max V"),
                aside=True,
            ),
            "Relative difference between V-dot by central differences along Drake's plant "
            "derivative and (33), every 5 ms of the constant-gain tracking run.",
            details=f"Max V increase between 5 ms samples {incr:.3e} J (V(0) = {V[0]:.4g} J, max "
            f"{V.max():.4g} J).",
        )
    )
    say(
        f"keppler.lyapunov rate_err {rate_err:.3e} incr {incr:.3e} "
        f"({time.perf_counter() - t_start:.1f} s)"
    )

    # -- passivity (31) ----------------------------------------------------------
    passivity = {}
    claims.append(_passivity(passivity))
    say(
        f"keppler.passivity margin {claims[-1].measured:.3g}, audit with tau_ext known "
        f"{passivity['known']:.3g} ({time.perf_counter() - t_start:.1f} s)"
    )

    # -- impact -----------------------------------------------------------------
    logk, epk, _ = _impact_run("keppler_hold")
    wall_k = logk.wall_time
    logp, epp, _ = _impact_run("hand_arm_hold")

    def episode(log, eps):
        """(settling s, impact time, peak error deg, text of the contact episodes)."""
        if not eps:
            return float("nan"), None, float("nan"), "no contact"
        t_imp = eps[0][0]
        t_next = eps[1][0] if len(eps) > 1 else None
        s_ = settling_time(log, t_imp, t_next)
        win = log.t >= t_imp
        peak = float(np.degrees(np.abs(log.error[win])).max())
        txt = (
            f"impact at t = {t_imp:.3f} s, contact for {1e3 * (eps[0][1] - t_imp):.0f} ms, "
            f"{len(eps)} contact episode(s)"
            + (
                f", window ends at the next contact t = {t_next:.3f} s"
                if t_next
                else f", no further contact until t = {log.t[-1]:.2f} s"
            )
            + f"; peak error after impact {peak:.2f} deg"
        )
        return s_, t_imp, peak, txt

    sk, tk, peak_k, txt_k = episode(logk, epk)
    sp, tp, peak_p, txt_p = episode(logp, epp)
    figure_impact(logk, tk, logp, tp, out, sk, sp)
    band = (
        "the +-1 deg band is checked from the first contact to the next one or the end "
        "of the 2 s run"
    )
    claims.append(
        Claim.of(
            "keppler.impact_settling",
            "keppler",
            "After the 3 kg pendulum hits the holding arm, every link error is within +-1 deg "
            "no later than 0.3 s after the impact",
            "about 0.2 s",
            sk,
            "s",
            at_most(sk, "0.3"),
            (
                f"First contact at t = {tk:.3f} s, peak link error {peak_k:.1f} deg; {band}."
                if tk is not None
                else "The pendulum never touched the arm."
            ),
            details=f"{txt_k}. Keppler modal damping (xi_D 0.5, xi_KD 0.7), 1 ms sampling, 65 Nm "
            f"saturation. Pendulum: a {PEND_MASS:g} kg sphere (r {PEND_RADIUS:g} m) on a rigid "
            f"{ROPE:g} m rope (revolute about world x), released from 45 deg, touches the hand "
            "head on at -25 deg on its upswing; at rest (rope vertical) it is 0.26 m clear of the "
            f"hand. Drake point contact (Hunt-Crossley), {CONTACT_STIFFNESS:.0e} N/m and "
            f"{CONTACT_DISSIPATION} s/m per geometry (2e5 N/m combined), mu 0.5. 2 s simulated in "
            f"{wall_k:.2f} s wall (realtime factor {logk.t[-1] / wall_k:.1f} this run, load "
            "dependent).",
        )
    )
    claims.append(
        Claim.of(
            "keppler.impact_vs_pd",
            "keppler",
            "The motor PD needs at least twice as long to enter the +-1 deg band (or never does)",
            "PD oscillates (Fig. 5)",
            sp,
            "s",
            at_least(sp, 2 * sk, shown="2 x Keppler"),
            f"The baseline motor PD under the same pendulum (peak error {peak_p:.1f} deg) against "
            f"Keppler's {sk:.3f} s.",
            details=f"MotorPd kp 300, kd 20 Nms/rad with gravity compensation (motor set point "
            f"shifted by psi^-1(g(q_d)), hand_arm_hold.yaml); {txt_p}.",
        )
    )
    say(
        f"keppler.impact settling: Keppler {sk:.3f} s, motor PD {sp:.3f} s "
        f"({time.perf_counter() - t_start:.1f} s)"
    )

    claims.append(_rigid_limit(say))

    # -- momentum observer: estimated tau_ext and impact detection (issue 18) ------
    from ej_drake.papers.keppler.observer import observer_claims

    t_obs = time.perf_counter()
    claims.extend(observer_claims(out, say, passivity))
    say(f"keppler observer experiments took {time.perf_counter() - t_obs:.1f} s")
    say(f"keppler experiments took {time.perf_counter() - t_start:.1f} s")
    return claims


#: The paper, as the report names it.
TITLE = (
    "Keppler, Lakatos, Ott, Albu-Schäffer (CDC 2016), passivity-based tracking with "
    "nonlinear springs"
)
#: The set-up every claim shares (the report says it once, in the paper's section).
MODEL = (
    "hand_arm, a DLR Hand-Arm-like 4-joint arm with Floating Spring Joints at sigma = 5 deg "
    "(the FSJ curve family and the link data are estimates: see docs/models.md and "
    "docs/papers/keppler.md in the repository). The paper's gains (K_P = diag(1000, 900, 750, "
    "750), modal damping xi_D 0.5, xi_KD 0.7), 1 ms sampling, 65 Nm saturation, friction "
    "compensated with the exact model. The audits of (6) and (31)-(33) and the rigid limit "
    "(IV-D) use continuous control, all but (6) with constant D = 10, K_D = 20 Nms/rad. "
    "Impact: a 3 kg sphere on a rigid 0.6 m rope, released from 45 deg, hits the hand head "
    "on (Drake point contact, continuous plant); the baseline is a gravity-compensated motor "
    "PD (kp 300, kd 20 Nms/rad)."
)

_PHRASES = {
    "keppler.desired_dynamics": lambda c: "the link dynamics are the desired ones (6)",
    "keppler.torque_limit": lambda c: f"tracking needs {c.measured:.0f} of the 65 Nm",
    "keppler.lyapunov": lambda c: "V (32) never increases",
    "keppler.passivity": lambda c: "passivity (31) holds",
    "keppler.impact_settling": lambda c: (
        f"the arm is back within +-1 deg {c.measured:.2f} s "
        "after a 3 kg pendulum hits it (paper: about 0.2 s)"
    ),
    "keppler.impact_vs_pd": lambda c: f"a motor PD takes {c.measured:.2f} s",
    "keppler.rigid_limit": lambda c: "the torques approach PD+ as the springs stiffen",
    "keppler.passivity_observer": lambda c: (
        "passivity holds once a momentum observer's estimate of tau_ext feeds the controller"
    ),
    "keppler.collision_detected": lambda c: (
        f"that observer detects the impact {1e3 * c.measured:.1f} ms after the first contact"
    ),
}


def summary(claims: List[Claim]) -> str:
    """The report's plain-language summary of Keppler's claims (what holds, what
    does not and why)."""
    from ej_drake.papers.claims import failed_sentences, held_sentence

    return " ".join(
        s
        for s in (
            held_sentence(claims, "On a Hand-Arm-like arm with nonlinear springs, ", _PHRASES),
            failed_sentences(claims, {"keppler.passivity": "Passivity (31)"}),
        )
        if s
    )


RIGID_SCALES = (1.0, 10.0, 100.0, 1000.0)


def pd_plus_torque(model, KP, KD_total, x, desired):
    """PD+ (Paden and Panja; Keppler IV-D) for the rigid robot the elastic one tends
    to as kappa -> infinity (theta -> q, so the link carries the rotor inertia B):

        u = (M(q) + B) qdd_d + C(q, qd) qd_d + g(q) + D_l qd - K_P q~ - K_D' q~dot

    with K_D' = D + K_D: eliminating psi(eta - q~) between (6) and (21) with
    eta -> q~ and A -> I gives (M + B) q~dd + C q~d = -(D + K_D) q~d - K_P q~.
    No friction compensation (compared against Keppler's u without it)."""
    from ej_drake.dynamics import ne_star

    q, _, qd, _ = model.split_measured(x)
    q_d, qd_d, qdd_d = desired[0], desired[1], desired[2]
    tree = model.tree
    ff = ne_star(tree, q, qd, qd_d, qdd_d, gravity=True, damping=False)
    ff = ff + np.asarray(tree.damping, float) * qd + model.motor_inertia * qdd_d
    return ff - KP @ (q - q_d) - KD_total @ (qd - qd_d)


def _rigid_limit(say) -> Claim:
    """Keppler IV-D: the tracking run with constant D, K_D at stiffness x1 (reference),
    x10, x100, x1000 (plant and controller model scaled alike, Scenario.spring_scale);
    along each run, u (17)-(20) without friction compensation vs PD+ at the same
    measured states, every 5 ms."""
    rel, walls = {}, {}
    for f in RIGID_SCALES:
        b = build_scenario(with_changes("keppler_tracking_constant", spring_scale=f))

        def probe(p, t):
            u, terms, KD = keppler_torque(
                p.model, p.ctrl.KP, p.ctrl.damping, p.x, np.concatenate(p.desired), False
            )
            u_pd = pd_plus_torque(p.model, p.ctrl.KP, terms.D + KD, p.x, p.desired)
            return float(np.max(np.abs(u - u_pd))), float(np.max(np.abs(u_pd)))

        t0 = time.perf_counter()
        _, P, _ = run_with_probe(b, b.scenario.duration, 0.005, probe)
        walls[f] = time.perf_counter() - t0
        rel[f] = max(d for d, _ in P) / max(m for _, m in P)
        say(
            f"keppler.rigid_limit x{f:g}: max |u - u_PD+| / max |u_PD+| = {rel[f]:.3e} "
            f"({walls[f]:.1f} s)"
        )
    steps = [rel[f] for f in RIGID_SCALES[1:]]
    factors = f"{rel[10.0] / rel[100.0]:.2g} and {rel[100.0] / rel[1000.0]:.2g}"
    return Claim.of(
        "keppler.rigid_limit",
        "keppler",
        "With spring stiffness scaled by 10, 100, 1000 the torques approach PD+ (IV-D)",
        "PD+ in the limit",
        float(rel[1000.0]),
        "relative (x1000)",
        decreasing(steps),
        "max |u - u_PD+| / max |u_PD+| along the constant-gain tracking run at stiffness x1 / "
        "x10 / x100 / x1000: "
        + " / ".join(f"{rel[f]:.3g}" for f in RIGID_SCALES)
        + f", a factor {factors} per decade, slower than 1/kappa.",
        details="keppler_tracking_constant.yaml (constant D = 10, K_D = 20 Nms/rad, continuous "
        "control, no saturation, RK3 accuracy 1e-7, error controlled); the springs of plant "
        "and controller scaled alike (Scenario.spring_scale); PD+ = (M + B) qdd_d + C qd_d + g "
        "- K_P q~ - (D + K_D) q~dot at the same measured states every 5 ms, both without "
        "friction compensation. Wall time per scale "
        + " / ".join(f"{walls[f]:.0f}" for f in RIGID_SCALES)
        + " s (this run).",
    )


def _lyap_probe(p, t):
    _, terms, KD = p.terms()
    V = lyapunov(p.model, p.ctrl.KP, p.x, terms)
    h = 1e-6
    Vp = lyapunov(p.model, p.ctrl.KP, p.x + h * p.xdot, p.terms(h)[1])
    Vm = lyapunov(p.model, p.ctrl.KP, p.x - h * p.xdot, p.terms(-h)[1])
    return V, (Vp - Vm) / (2 * h), lyapunov_rate(terms, KD)


def _passivity(results=None) -> Claim:
    """The keppler.passivity claim; results (a dict) receives the margins "none"
    (the controller as implemented) and "known" (the audit-only one)."""
    margin, smax, inj = passivity_run(False)
    m_k, s_k, inj_k = passivity_run(True)
    if results is not None:
        results.update(none=margin, known=m_k)
    check = at_most(margin, "1e-6")
    if check.passed:
        note = "S - S(0) stays below the supplied energy along the whole run."
    elif m_k > 1e-6:
        note = (
            f"Fails (margin {margin:.2g}), and also for the audit-only controller given "
            f"tau_ext and its rate (margin {m_k:.2g})."
        )
    else:
        note = (
            "The controller as the paper implements it takes qdd and q3 from its model "
            "(footnote 6), which lacks the unmeasured tau_ext; the resulting error in a_dot "
            f"(18) injects up to {inj:.2g} J. Given tau_ext and its rate (an audit-only "
            f"controller), the margin is {m_k:.2g}."
        )
    return Claim.of(
        "keppler.passivity",
        "keppler",
        "With a random smooth tau_ext, S(t) - S(0) <= int q~dot' tau_ext (31)",
        "passive tau_ext -> q~dot",
        margin,
        "relative to max S",
        check,
        note,
        details="Margin = max over t of (S(t) - S(0) - supply(t)) / max S, S = (27) + (28) with "
        "eta_dot the rate of eta (7) along Drake's plant, supply int q~dot' tau_ext (trapezoid, "
        "0.5 ms); tau_ext = 3 Nm sines at 1-5 Hz (seed 0) on every joint, constant D = 10, "
        "K_D = 20. The controller measures tau_e = psi(theta - q), but its link model "
        "M qdd = tau_e + tau_ext - ... lacks tau_ext, so its qdd and q3 (hence a_dot in (18) "
        "and eta_dot) omit tau_ext and tau_ext_dot, and the closed loop is not (26): "
        "M_eta eta_dd + C_eta eta_d + psi = A'u_bar + A'B(a_dot_model - a_dot_true). Injected "
        f"energy (S - S(0) - supply + dissipation) up to {inj:.3g} J, max S {smax:.3g} J. "
        "Audit (KepplerPb.known_external_torque: exact qdd, q3 from the given tau_ext and its "
        f"rate): margin {m_k:.2e}, injected {inj_k:.2e} J, max S {s_k:.3g} J.",
    )


def replays() -> List[ReplaySpec]:
    """Keppler's Fig. 4 tracking run and the Fig. 5 impact (the 3 kg rope pendulum
    swinging into the hand), from the Keppler experiment's own impact set-up
    (:mod:`ej_drake.papers.keppler.setup`), for ``ej-drake reproduce``."""
    from ej_drake.controllers.model import ControllerModel
    from ej_drake.papers.keppler import setup as keppler

    specs = [
        ReplaySpec(
            "keppler_tracking",
            "keppler_tracking",
            caption="Keppler Fig. 4 run: septic tracking, modal damping",
        )
    ]
    hand = keppler.hand_position(ControllerModel.from_robot("hand_arm"))
    specs.append(
        ReplaySpec(
            "keppler_impact",
            "keppler_impact",  # the hold and the pendulum (environment: !RopePendulum)
            duration=2.0,
            camera=([hand[0] + 0.9, hand[1] - 0.9, hand[2] + 0.3], list(hand)),
            caption="Keppler Fig. 5: 3 kg rope pendulum hits the hand while the arm holds",
        )
    )
    return specs
