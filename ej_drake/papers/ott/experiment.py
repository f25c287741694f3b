"""Ott, Albu-Schaeffer, Hirzinger (IROS 2006) Sec. IV reproduced on ``flexible_base_arm``.

Experiments (scenario files ``diagrams/ott_*.yaml``; K_d = diag(100, 100, 50),
D_d = diag(20, 20, 10), continuous control):

* move (Figs. 4-7): the virtual equilibrium moves 0.5 m along x through
  1/(s^2 + 2 s + 1), with 3 and 5 iterations of Ott (9) and with the reference
  controller (x_b-bar = 0);
* torque (Figs. 8-9): from the final configuration of the matching move run, an
  end-effector torque filtered by 1/(s^2 + 2 s + 1) to 5 Nm (wired here to the
  plant's ``external_torque`` as tau_ext = J_angle^T 5 Nm, Ott (2));
* passivity: the 5-iteration controller at the final pose under a random smooth
  generalized tau_ext (seeded cubic spline on every joint, base included);
* stability: Drake ``Linearize`` of the continuous closed loop of the 3-iteration
  move at its final equilibrium.

:func:`run_ott` runs them, writes Figs. 4-9 (``fig4_*.png`` ... ``fig9_*.png``)
and ``ott_results.json`` into ``out`` and returns the seven claims of issue 6.
Steady-state numbers are read at the end of each 25 s run; the notes add the
exact closed-loop rest point (Newton on the static equilibrium equations) for comparison.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path
from typing import List

import numpy as np

from ej_drake.papers.claims import Claim, all_of, at_least, at_most, below
from ej_drake.papers.ott.figures import figures
from ej_drake.papers.ott.setup import EE_TORQUE, PAPER_STIFFNESS_DEFLECTION, OttRun
from ej_drake.papers.paper import ReplaySpec
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.disturbance import (
    EndEffectorTorque,
    RandomSmoothTorque,
    external_torque_function,
)

PAPER = "ott"
#: Seed and size of the random smooth tau_ext of the passivity run.
PASSIVITY_SEED = 2006
PASSIVITY_DURATION = 10.0
PASSIVITY_KNOT_SPACING = 0.2
PASSIVITY_AMPLITUDE = np.array([40.0, 6.0, 4.0, 2.0])  # Nm on base, joint1..3

MOVES = {"3iter": "ott_move_3iter", "5iter": "ott_move_5iter", "reference": "ott_move_reference"}
TORQUES = {
    "3iter": "ott_torque_3iter",
    "5iter": "ott_torque_5iter",
    "reference": "ott_torque_reference",
}


def ee_torque(controller) -> EndEffectorTorque:
    """The 5 Nm end-effector torque of Figs. 8-9 as a scenario entry: about the
    plane normal (the task's angle axis; the arm's joints turn about world -y), on
    the controller's task frame, through 1/(s^2 + 2 s + 1) from t = 0."""
    return EndEffectorTorque(
        magnitude=EE_TORQUE, start=0.0, frame=controller.task.frame_name, axis=[0.0, -1.0, 0.0]
    )


def random_torque(n: int) -> RandomSmoothTorque:
    """The seeded smooth random tau_ext of the passivity run on n joints (cubic
    spline through knots every PASSIVITY_KNOT_SPACING s, zero at both ends)."""
    amp = PASSIVITY_AMPLITUDE[:n] if n <= len(PASSIVITY_AMPLITUDE) else np.ones(n)
    return RandomSmoothTorque(
        seed=PASSIVITY_SEED, knot_spacing=PASSIVITY_KNOT_SPACING, amplitude=[float(a) for a in amp]
    )


def _tau_ext(loaded):
    """tau_ext(t) of the scenario's external_torque entry (for the post-processing)."""
    from ej_drake.controllers.model import ControllerModel
    from ej_drake.scenario.robots import scenario_robots

    model = ControllerModel.from_robot(scenario_robots(loaded)[1])
    sc = loaded.scenario
    return external_torque_function(sc.external_torque, model, sc.duration)


def _simulate(key: str, loaded, tau_ext=None, say=None) -> OttRun:
    """Build and simulate one run; ``say(message)`` receives its final errors."""
    from ej_drake.scenario import build_scenario, simulate

    t0 = time.perf_counter()
    built = build_scenario(loaded)
    log = simulate(built)
    run = _post(key, built, log, tau_ext)
    if say is not None:
        say(
            f"ott {key}: {loaded.scenario.duration:.1f} s simulated in "
            f"{time.perf_counter() - t0:.1f} s: e_t(T) = {run.e_t[-1]:.3e} m, "
            f"e_r(T) = {run.e_r[-1]:.3e} rad"
        )
    return run


def _post(key, built, log, tau_ext=None) -> OttRun:
    """Task error, base deflection and estimate along a log."""
    c = built.controller
    task, cfg = c.task, c.config
    sp = c.set_point
    n_task = task.n_task
    f0 = sp[None, :] + log.desired[:, :n_task]
    E = np.zeros((len(log.t), n_task))
    XB = np.zeros((len(log.t), len(task.passive)))
    for k in range(len(log.t)):
        q = log.q[k]
        E[k] = task.evaluate(q, f0[k])[0]
        if not cfg.reference:
            XB[k] = task.base_estimate(
                q[task.measured], f0[k], c.K_d, cfg.iterations, cfg.tolerance
            )
    if tau_ext is None:
        tau = np.zeros_like(log.q)
    else:
        tau = np.array([np.asarray(tau_ext(t), float).reshape(-1) for t in log.t])
    return OttRun(
        name=key,
        built=built,
        log=log,
        f0=f0,
        e=E,
        x_b=log.q[:, task.passive],
        x_bar=XB,
        tau_ext=tau,
    )


# -- analysis -------------------------------------------------------------------
def static_equilibrium(
    controller, q_guess, f0, tau_ext, iterations: int = 20, tol: float = 1e-12
) -> tuple:
    """Closed-loop rest point of Ott (1) with (10)-(14): q (n) with
    g(q) = [-K_b x_b; tau(theta)] + tau_ext (theta_dot = 0, the controller's own k
    iterations), by Newton with a central-difference Jacobian. Uses the
    controller's model (here the simulated robot itself). Returns (q, max abs(residual) Nm)."""
    task = controller.task
    cfg = controller.config
    ip, im = task.passive, task.measured
    tau_ext = np.asarray(tau_ext, float)

    def residual(q):
        theta = q[im]
        if cfg.reference:
            x_bar = np.zeros(len(ip))
        else:
            x_bar = task.base_estimate(theta, f0, controller.K_d, cfg.iterations, cfg.tolerance)
        tau, _ = task.torque(x_bar, theta, np.zeros(len(im)), f0, controller.K_d, controller.D_d)
        u = np.zeros(len(q))
        u[ip] = -task.K_b @ q[ip]
        u[im] = tau
        return task.evaluate(q, f0)[2] - u - tau_ext

    q = np.asarray(q_guess, float).copy()
    r = residual(q)
    h = 1e-6
    for _ in range(iterations):
        if np.max(np.abs(r)) <= tol:
            break
        J = np.zeros((len(q), len(q)))
        for j in range(len(q)):
            d = np.zeros(len(q))
            d[j] = h
            J[:, j] = (residual(q + d) - residual(q - d)) / (2 * h)
        q = q - np.linalg.solve(J, r)
        r = residual(q)
    return q, float(np.max(np.abs(r)))


def exact_equilibrium(run: OttRun) -> dict:
    """The closed loop's rest point near the run's final state (set point and
    filtered torque frozen at the final time; :func:`static_equilibrium`), the
    task error there, and Drake ``Linearize`` of the continuous loop at it (A and
    its modal summary)."""
    from ej_drake.analysis.linearize import linearize_continuous, modal_summary

    built = run.built
    q, res = static_equilibrium(built.controller, run.log.q[-1], run.f0[-1], run.tau_ext[-1])
    diagram = built.diagram
    context = diagram.CreateDefaultContext()
    context.SetTime(float(run.t[-1]))
    built.plant.set_state(context, q)
    e = built.controller.task.evaluate(q, run.f0[-1])[0]
    lin = linearize_continuous(diagram, context)
    modes = modal_summary(lin.A, lin.state_names)
    return {
        "q": q,
        "residual": res,
        "e": e,
        "A": lin.A,
        "modes": modes,
        "xdot_residual": lin.residual,
    }


def storage_function(run: OttRun, tolerance: float = 1e-14) -> dict:
    """Ott's pseudo energy V = V_kin + V_k(x_b) + V_g(x_b, theta) - V_0(x_b-bar(theta), theta)
    (Sec. III-B) along the run, with the exact fixed point x_b-bar (Ott (9) to
    ``tolerance``), the supplied work int qd^T tau_ext and the dissipation
    int theta_dot^T D(theta) theta_dot + x_b_dot^T D_b x_b_dot of (23) (J). V_0 is
    :func:`ej_drake.controllers.ott.storage.ott_potential`, as in the energy audit's
    :func:`~ej_drake.controllers.ott.storage.ott_storage` (which takes the controller's
    own k-step x_b-bar instead of the exact one)."""
    from ej_drake.controllers.ott import ott_potential

    c = run.built.controller
    task = c.task
    model = task.model
    plant = model.plant
    ctx = plant.CreateDefaultContext()
    ip, im = task.passive, task.measured
    D_b = np.diag([model.layout.specs[i].damping for i in ip])
    cfg = c.config
    N = len(run.t)
    V = np.zeros(N)
    diss_rate = np.zeros(N)
    supply_rate = np.zeros(N)
    for k in range(N):
        q, v, f0 = run.log.q[k], run.log.v[k], run.f0[k]
        theta = q[im]
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        kin = 0.5 * v @ plant.CalcMassMatrix(ctx) @ v
        x_b = q[ip]
        V_g = plant.CalcPotentialEnergy(ctx)
        V_k = 0.5 * x_b @ task.K_b @ x_b
        x_bar = task.base_estimate(theta, f0, c.K_d, 200, tolerance)
        # V_0 = the controller's potential Q at the exact x_b-bar (the one formula,
        # shared with the energy audit's storage ott_storage)
        V_0 = ott_potential(c, theta, f0, x_bar, ctx)
        V[k] = kin + V_k + V_g - V_0
        # D(theta) of (14) at the controller's own estimate (what it applies)
        x_k = task.base_estimate(theta, f0, c.K_d, cfg.iterations, cfg.tolerance)
        Jm = task.evaluate(task.assemble(x_k, theta), f0)[1][:, im]
        w = Jm @ v[im]
        diss_rate[k] = w @ (c.D_d * w) + v[ip] @ D_b @ v[ip]
        supply_rate[k] = v @ run.tau_ext[k]
    supply = _cumtrapz(supply_rate, run.t)
    diss = _cumtrapz(diss_rate, run.t)
    return {"V": V, "supply": supply, "dissipation": diss}


def _cumtrapz(y, t):
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def run_ott(out: Path, progress=True) -> List[Claim]:
    """Run Ott's experiments, write figures into ``out`` and return the claims.
    ``progress``: a function of one message (each run's numbers), True to print them
    to stderr, False for none (:func:`ej_drake.progress.progress_logger`)."""
    from ej_drake.controllers.ott.assumptions import contraction_at
    from ej_drake.progress import progress_logger

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    say = progress_logger(progress)
    t_start = time.perf_counter()
    say("ott: 0.5 m move (Figs. 4-7)")
    moves = {k: _simulate(f"move/{k}", with_changes(name), say=say) for k, name in MOVES.items()}
    say("ott: 5 Nm end-effector torque (Figs. 8-9)")
    torques = {}
    for k, name in TORQUES.items():
        m = moves[k]
        q_final = list(map(float, m.log.q[-1, m.log.measured]))
        spec = ee_torque(m.built.controller)
        loaded = with_changes(name, initial_offset=q_final, external_torque=spec)
        torques[k] = _simulate(f"torque/{k}", loaded, tau_ext=_tau_ext(loaded), say=say)
    say("ott: passivity under a random smooth tau_ext")
    m5 = moves["5iter"]
    q5 = list(map(float, m5.log.q[-1, m5.log.measured]))
    n = m5.built.plant.layout.n
    pas_loaded = with_changes(
        "ott_torque_5iter",
        initial_offset=q5,
        duration=PASSIVITY_DURATION,
        log_period=0.002,
        external_torque=random_torque(n),
    )
    pas = _simulate("passivity/5iter", pas_loaded, tau_ext=_tau_ext(pas_loaded), say=say)
    S = storage_function(pas)
    say("ott: exact equilibria and linearization")
    eq = {f"move/{k}": exact_equilibrium(r) for k, r in moves.items()}
    eq.update({f"torque/{k}": exact_equilibrium(r) for k, r in torques.items()})

    claims = _claims(moves, torques, pas, S, eq, contraction_at)
    figures(out, moves, torques, (pas, S))
    results = {
        "wall_time_s": time.perf_counter() - t_start,
        "runs": {
            f"{kind}/{k}": {
                "e_t_final_m": float(r.e_t[-1]),
                "e_r_final_rad": float(r.e_r[-1]),
                "x_b_final": r.x_b[-1].tolist(),
                "x_bar_final": r.x_bar[-1].tolist(),
                "e_t_exact_equilibrium_m": float(np.hypot(*eq[f"{kind}/{k}"]["e"][:2])),
                "e_r_exact_equilibrium_rad": float(eq[f"{kind}/{k}"]["e"][2]),
                "equilibrium_residual_Nm": float(eq[f"{kind}/{k}"]["residual"]),
                "equilibrium_q": eq[f"{kind}/{k}"]["q"].tolist(),
                "max_real_eigenvalue": float(eq[f"{kind}/{k}"]["modes"].slowest.real),
            }
            for kind, runs in (("move", moves), ("torque", torques))
            for k, r in runs.items()
        },
        "passivity": {
            "V_T_minus_V_0": float(S["V"][-1] - S["V"][0]),
            "supply": float(S["supply"][-1]),
            "dissipation": float(S["dissipation"][-1]),
        },
        "assumptions": dataclasses.asdict(moves["3iter"].built.controller.assumptions)
        | {"worst_q_g": None, "worst_q_c": None},
    }
    (out / "ott_results.json").write_text(json.dumps(results, indent=2, default=float))
    say(f"ott: done in {time.perf_counter() - t_start:.0f} s")
    return claims


#: The paper, as the report names it.
TITLE = "Ott, Albu-Schäffer, Hirzinger (IROS 2006), Cartesian compliance on a flexible base"
#: The set-up every claim shares (the report says it once, in the paper's section).
MODEL = (
    "flexible_base_arm: a planar 3-link rigid arm on a 1-DoF rotational elastic base "
    "(K_b = 10000 Nm/rad, D_b = 1400 Nms/rad, as in Ott Sec. IV). Ott's Fig. 2 model data are "
    "not in the text; the link lengths 0.4/0.4/0.2 m, point masses 4/4/2 kg, base inertia "
    "100 kg m^2 and joint 1 0.5 m above the base axis are estimates (see docs/models.md and "
    "docs/papers/ott.md in the repository). K_d = diag(100, 100, 50), D_d = diag(20, 20, 10), "
    "continuous control. The move shifts the virtual equilibrium 0.5 m along x through "
    "1/(s^2 + 2 s + 1); the torque test then applies 5 Nm about the end effector through the "
    "same filter; steady-state numbers are read at the end of each 25 s run."
)

_PHRASES = {
    "ott.position_accuracy": lambda c: (
        f"3 iterations of (9) end the 0.5 m move "
        f"{c.measured:.1e} m from the target (paper: "
        "< 1.8e-5 m)"
    ),
    "ott.reference_error": lambda c: (
        f"a controller that ignores the base errs {c.measured:,.0f} times more"
    ),
    "ott.stiffness": lambda c: (
        f"a 5 Nm torque turns the end effector by {c.measured:.3f} rad "
        "as K_d,r = 50 Nm/rad prescribes"
    ),
    "ott.iterations": lambda c: "5 iterations shrink the residual further",
    "ott.estimate_tracks_base": lambda c: "the quasi-static estimate matches the base deflection",
    "ott.passivity": lambda c: "the storage function V is passive under a random torque",
    "ott.asymptotic_stability": lambda c: "the linearized loop is asymptotically stable",
}


def summary(claims: List[Claim]) -> str:
    """The report's plain-language summary of Ott's claims."""
    from ej_drake.papers.claims import failed_sentences, held_sentence

    return " ".join(
        s
        for s in (
            held_sentence(claims, "On a planar 3-link arm on an elastic base, ", _PHRASES),
            failed_sentences(claims),
            "The model data are estimates (Ott's Fig. 2 is not in the text) and the control is "
            "continuous, so our numbers compare with the paper's bounds, not with its curves.",
        )
        if s
    )


def _claims(moves, torques, pas, S, eq, contraction_at) -> List[Claim]:
    claims = []
    m3, m5, mr = moves["3iter"], moves["5iter"], moves["reference"]
    e3, er = float(m3.e_t[-1]), float(mr.e_t[-1])
    eq3 = float(np.hypot(*eq["move/3iter"]["e"][:2]))
    claims.append(
        Claim.of(
            id="ott.position_accuracy",
            paper=PAPER,
            statement="Steady-state translational error of the 0.5 m move with 3 iterations of (9)",
            paper_value="< 1.8e-5 m",
            measured=e3,
            unit="m",
            check=below(e3, "1.8e-5"),
            note=f"e_t at t = {m3.t[-1]:.0f} s; the exact closed-loop rest point gives "
            f"{eq3:.3g} m.",
            details=f"e_r at t = {m3.t[-1]:.0f} s: {float(m3.e_r[-1]):.3g} rad.",
        )
    )
    ratio = er / e3 if e3 > 0 else math.inf
    claims.append(
        Claim.of(
            id="ott.reference_error",
            paper=PAPER,
            statement="The reference controller's (x_b-bar = 0) steady-state error is >= 100 x "
            "the proposed controller's (3 iterations), 0.5 m move",
            paper_value="considerable vs. < 1.8e-5 m",
            measured=ratio,
            unit="-",
            check=at_least(ratio, "100"),
            note=f"e_t at t = {mr.t[-1]:.0f} s: reference {er:.3g} m, proposed {e3:.3g} m.",
            details=f"e_r: reference {float(mr.e_r[-1]):.3g} rad, proposed "
            f"{float(m3.e_r[-1]):.3g} rad.",
        )
    )
    t3, t5 = torques["3iter"], torques["5iter"]
    er3, et3 = float(t3.e_r[-1]), float(t3.e_t[-1])
    target = PAPER_STIFFNESS_DEFLECTION  # the paper's number (5 Nm on 50 Nm/rad)
    tr = torques["reference"]
    claims.append(
        Claim.of(
            id="ott.stiffness",
            paper=PAPER,
            statement="With the filtered 5 Nm end-effector torque, e_r -> 0.1 rad "
            "(K_d,r = 50 Nm/rad) "
            "within 1 % and e_t <= 1e-4 m (3 iterations)",
            paper_value="e_r = 0.1 rad, e_t ~ 0",
            measured=er3,
            unit="rad",
            check=all_of(
                at_most(abs(er3 - target), 0.01 * target, what="|e_r - 0.1|", shown="1e-3"),
                at_most(et3, "1e-4", what="e_t", unit=" m"),
            ),
            note=f"e_r at the end of the 25 s torque run; e_t there is {et3:.3g} m.",
            details=f"5 iterations: e_r = {float(t5.e_r[-1]):.6g} rad, e_t = "
            f"{float(t5.e_t[-1]):.3g} m; reference: e_r = {float(tr.e_r[-1]):.4g} rad, e_t = "
            f"{float(tr.e_t[-1]):.3g} m.",
        )
    )
    et5 = float(t5.e_t[-1])
    r35 = et5 / et3 if et3 > 0 else math.inf
    c = t3.built.controller
    q_fin = t3.log.q[-1]
    local = contraction_at(_ad_task(c), q_fin, t3.f0[-1], c.K_d)
    eq_t3 = float(np.hypot(*eq["torque/3iter"]["e"][:2]))
    eq_t5 = float(np.hypot(*eq["torque/5iter"]["e"][:2]))
    claims.append(
        Claim.of(
            id="ott.iterations",
            paper=PAPER,
            statement="5 iterations of (9) leave a smaller steady-state translational residual "
            "than "
            "3 (5 Nm torque test, Fig. 9)",
            paper_value="reduced with 5 iterations",
            measured=r35,
            unit="- (e_t(5) / e_t(3))",
            check=below(r35, "1"),
            note=f"e_t(3) = {et3:.3g} m, e_t(5) = {et5:.3g} m; the contraction factor of T at the "
            f"final state is {local:.3g} per iteration.",
            details="Per-iteration contraction (e_t(5)/e_t(3))^(1/2) = "
            f"{math.sqrt(r35) if math.isfinite(r35) else float('nan'):.3g}; local contraction "
            f"factor ||dT/dx_b||_K = {local:.3g}; exact equilibria: e_t(3) = {eq_t3:.3g} m, "
            f"e_t(5) = {eq_t5:.3g} m.",
        )
    )
    dev = float(np.max(np.abs(m5.x_bar[-1] - m5.x_b[-1])))
    claims.append(
        Claim.of(
            id="ott.estimate_tracks_base",
            paper=PAPER,
            statement="At steady state the quasi-static estimate x_b-bar(theta) (5 iterations) "
            "matches the true base deflection x_b",
            paper_value="very good estimate (Fig. 7)",
            measured=dev,
            unit="rad",
            check=at_most(dev, "1e-6"),
            note=f"|x_b-bar - x_b| at the end of the 25 s move, where x_b = "
            f"{float(m5.x_b[-1, 0]):.4g} rad; with 3 iterations "
            f"{float(np.max(np.abs(m3.x_bar[-1] - m3.x_b[-1]))):.2g} rad.",
            details=f"t = {m5.t[-1]:.0f} s: x_b = {float(m5.x_b[-1, 0]):.6g} rad, x_b-bar = "
            f"{float(m5.x_bar[-1, 0]):.6g} rad.",
        )
    )
    dV = float(S["V"][-1] - S["V"][0])
    sup = float(S["supply"][-1])
    dis = float(S["dissipation"][-1])
    claims.append(
        Claim.of(
            id="ott.passivity",
            paper=PAPER,
            statement="Along a run with a random smooth tau_ext, "
            "V(T) - V(0) <= int_0^T qd^T tau_ext "
            "(storage function V of Sec. III-B, (23))",
            paper_value="passive (Prop. 1)",
            measured=dV - sup,
            unit="J",
            check=at_most(dV - sup, "0", unit=" (V(T) - V(0) - supply)"),
            note=f"{PASSIVITY_DURATION:.0f} s of a seeded random torque on every joint (base "
            f"included), 5 iterations: V(T) - V(0) = {dV:.3g} J against a supply of {sup:.3g} J.",
            details=f"Seed {PASSIVITY_SEED}; dissipation = {dis:.4g} J; balance of (23) V(T) - "
            f"V(0) - supply + dissipation = {dV - sup + dis:.3g} J (trapezoid rule, 2 ms).",
        )
    )
    modes = eq["move/3iter"]["modes"]
    lam = float(modes.slowest.real)
    claims.append(
        Claim.of(
            id="ott.asymptotic_stability",
            paper=PAPER,
            statement="Drake Linearize of the continuous closed loop (3 iterations) at the final "
            "equilibrium of the move has all eigenvalues in the open left half-plane",
            paper_value="asymptotically stable (Prop. 1)",
            measured=lam,
            unit="1/s (max Re lambda)",
            check=below(lam, "0"),  # Hurwitz: every Re lambda < 0 (modal_summary, tol 0)
            note=f"{len(modes.eigenvalues)} states, linearized at the exact rest point; the "
            f"least damped mode has a damping ratio of {np.nanmin(modes.damping_ratios):.3g}.",
            details=f"Static residual {eq['move/3iter']['residual']:.2g} Nm, max |x_dot| = "
            f"{eq['move/3iter']['xdot_residual']:.2g}; all six runs: max Re lambda = "
            + ", ".join(f"{k} {float(v['modes'].slowest.real):.3g}" for k, v in eq.items())
            + ".",
        )
    )
    return claims


def _ad_task(controller):
    from ej_drake.controllers.ott import OttTask

    cfg = controller.config
    model = controller.task.model
    return OttTask(model, cfg.frame, cfg.task, model.plant.ToAutoDiffXd())


def replays():
    """The replays ``ej-drake reproduce`` records: the 0.5 m move with 3
    iterations; the base deflection (about 4 mrad) is drawn x100."""

    return [
        ReplaySpec(
            "ott_move_3iter",
            MOVES["3iter"],
            duration=10.0,
            exaggerate=100.0,
            camera=([0.35, -2.0, 0.7], [0.35, 0.0, 0.45]),
            caption="Ott Figs. 4-7: 0.5 m move, 3 iterations of (9)",
        )
    ]
