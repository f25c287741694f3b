"""Keppler's controller with an estimated tau_ext: a momentum observer (De Luca's
residual, :mod:`ej_drake.estimation.momentum_observer`) feeds the model-based link
acceleration and jerk of footnote 6, and detects the pendulum impact.

The controller as the paper implements it computes qdd, q3 from the model with
tau_ext = 0 (footnote 6); with an unmeasured tau_ext the closed loop then is not
(25)-(26) and the passivity statement (31) fails (claim keppler.passivity). Here
the controller reads the observer's residual r and its filtered rate in place of
tau_ext and tau_ext_dot (``KepplerPb.external_torque: observer``). Experiments,
fixed before the results were seen, at the observer gains K_O in :data:`GAINS`
(1/s, the same on every joint; rate gain 1000 1/s, tau_J from the deflection):

* passivity (claim keppler.passivity_observer at K_O = 100): the run and audit of
  keppler.passivity (keppler_tracking_constant.yaml, 3 Nm sines at 1-5 Hz on every
  joint, continuous control) with the controller fed by a continuous observer; S
  probed every 0.5 ms at the claim's gain, every 1 ms at the others.
* noise cost: keppler_hold.yaml at rest on the hold posture (1 ms sampling,
  modal damping, 65 Nm saturation) with the default sensor noise (1e-4 rad,
  2e-3 rad/s, seed 1), 1.5 s, statistics over [0.5, 1.5] s: the residual's std
  per joint (sampled observers reading the noisy measured state, the controller
  not fed) and the applied motor torque's std with the controller fed by the
  observer at each K_O, against not fed.
* impact (claim keppler.collision_detected at K_O = 100): the
  keppler.impact_settling set-up (the 3 kg rope pendulum hits the holding arm;
  the paper's controller, not fed) with sensor noise (seed 0) and sampled
  observers at every K_O as monitors, the plant state logged every 0.1 ms; the true
  tau_ext is Drake's generalized contact torque on the arm's joints
  (:func:`ej_drake.analysis.contact.contact_joint_torques`); "first contact" is
  the first 0.1 ms sample with a nonzero contact torque. The detection threshold
  is :data:`SIGMAS` times the residual's std per joint from the noise run (another
  noise seed); false alarms: :data:`FALSE_ALARM_RULE`.
* a diagnostic: the frequency passivity test of the linearized loop at the hold
  with and without the estimate (:func:`frequency_test`).

Figures: ``keppler_observer_gain.png`` (margin, noise cost, detection delay and
the frequency test against K_O) and ``keppler_observer_impact.png`` (residuals
against Drake's contact torque).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Dict, List

import numpy as np

from ej_drake.analysis.contact import (
    detection_time,
    distance_to,
    first_contact,
    first_order_filter,
    robot_contact_torque,
    sampled_filter,
)
from ej_drake.estimation.momentum_observer import MomentumObserverSpec
from ej_drake.estimation.noise import SensorNoise
from ej_drake.papers.claims import Claim, all_of, at_most, condition
from ej_drake.papers.keppler.setup import (
    hold_traj,
    passivity_run,
)
from ej_drake.scenario.builder import build_scenario
from ej_drake.scenario.changes import with_changes
from ej_drake.scenario.run import advance, collect_log

__all__ = ["GAINS", "observer_claims"]

#: Observer gains K_O (1/s) of the study; CLAIM_GAIN is the one the claims state.
GAINS = (10.0, 30.0, 100.0, 300.0)
CLAIM_GAIN = 100.0
#: Detection threshold in residual standard deviations (per joint).
SIGMAS = 5.0
NOISE_SEED, IMPACT_SEED = 1, 0
NOISE_DURATION, NOISE_WINDOW = 1.5, (0.5, 1.5)
FINE_STEP = 1e-4  # s, the contact torque's sampling near a contact
NEAR = 0.02  # m, "near": the pendulum within this of the arm
IMPACT_DURATION = 2.0


def _monitors() -> list:
    """One logged observer per gain of :data:`GAINS` (scenario key observer_monitors)."""
    return [MomentumObserverSpec(gain=[K]) for K in GAINS]


def _residuals(built, context) -> dict:
    """{K_O: (sample times, residuals (N, n))} of the monitors' loggers."""
    out = {}
    for spec, (_, sink) in zip(built.scenario.observer_monitors, built.monitors):
        lg = sink.FindLog(context)
        out[spec.gain[0]] = (lg.sample_times(), lg.data().T)
    return out


def _hold(seed, **changes):
    return with_changes(
        "keppler_hold",
        trajectory=hold_traj(),
        initial_offset=[],
        sensor_noise=SensorNoise(seed=seed),
        **changes,
    )


def _window(t, lo, hi):
    return (t >= lo - 1e-12) & (t <= hi + 1e-12)


def noise_costs() -> dict:
    """The noise run (module docstring): {"residual_std": {K: (n,)}, "torque_std":
    {K: (n,)}, "torque_std_none": (n,)}, stds in Nm."""
    loaded = _hold(NOISE_SEED, observer_monitors=_monitors())
    built = build_scenario(loaded, duration=NOISE_DURATION)
    _, ctx, _ = advance(built, NOISE_DURATION)
    log = collect_log(built, ctx)
    w = _window(log.t, *NOISE_WINDOW)
    out = {"residual_std": {}, "torque_std": {}, "torque_std_none": log.motor_torque[w].std(axis=0)}
    for K, (t, r) in _residuals(built, ctx).items():
        out["residual_std"][K] = r[_window(t, *NOISE_WINDOW)].std(axis=0)
    for K in GAINS:
        spec = dataclasses.replace(loaded.scenario.controller, external_torque="observer")
        fed = _hold(NOISE_SEED, controller=spec, observer=MomentumObserverSpec(gain=[K]))
        b = build_scenario(fed, duration=NOISE_DURATION)
        lg = collect_log(b, advance(b, NOISE_DURATION)[1])
        out["torque_std"][K] = lg.motor_torque[_window(lg.t, *NOISE_WINDOW)].std(axis=0)
    return out


def impact_run() -> dict:
    """The impact run with monitors (module docstring). Drake's contact torque is
    read from the live simulation every 0.1 ms while the pendulum is within
    :data:`NEAR` of the arm and every control period otherwise (it moves less than 2
    mm per period, so no contact starts unseen). Returns the sample times and
    contact torques there, the residuals per gain at the control samples (their
    loggers), the control period and the run's log."""
    loaded = with_changes(
        "keppler_impact",  # the hold, the rope pendulum (environment: !RopePendulum)
        sensor_noise=SensorNoise(seed=IMPACT_SEED),
        observer_monitors=_monitors(),
    )
    period = loaded.scenario.control_period
    built = build_scenario(loaded, duration=IMPACT_DURATION)
    body = built.plant.plant.GetBodyByName("rope_pendulum")
    coarse = int(round(period / FINE_STEP))
    end = int(round(IMPACT_DURATION / FINE_STEP))
    ticks = [None]  # the tick the run stops at next (None: not started)
    times, taus = [], []

    def next_stop(ctx):
        """The next tick: every FINE_STEP near a contact, else the next control
        sample (the filters' interval means need every control sample)."""
        if ticks[0] is None:  # the initialized state at t = 0
            ticks[0] = 0
            times.append(0.0)
            taus.append(robot_contact_torque(built, ctx))
        if ticks[0] >= end:
            return None
        near = distance_to(built, ctx, body, NEAR) < NEAR
        k = ticks[0]
        ticks[0] = min(k + 1 if near else (k // coarse + 1) * coarse, end)
        return ticks[0] * FINE_STEP

    def at_stop(ctx):
        times.append(ticks[0] * FINE_STEP)
        taus.append(robot_contact_torque(built, ctx))

    _, ctx, _ = advance(
        built,
        until=end * FINE_STEP,
        stops=next_stop,
        at_stop=at_stop,
    )
    r = _residuals(built, ctx)
    return {
        "t": np.array(times),
        "tau_c": np.array(taus),
        "r": r,
        "period": period,
        "log": collect_log(built, ctx),
    }


def _ticks(t, period):
    return np.nonzero(np.abs(t / period - np.round(t / period)) < 1e-6)[0]


def frequency_test(gains=GAINS) -> dict:
    """Diagnostic: the frequency passivity test of the linearized continuous loop at
    the hold (keppler_hold.yaml, port tau_ext -> q~dot, as ``ej-drake check``)
    without the estimate (key None) and with the controller fed by a continuous
    observer at each gain, all scaled with the first loop's normalization so the
    minimum Hermitian eigenvalues compare. {gain: (min eig, at w rad/s)}."""
    from ej_drake.analysis.linearize import linearize_continuous
    from ej_drake.analysis.loop import (
        INPUT_PORT,
        OUTPUT_PORT,
        build_analysis_loop,
        equilibrium_of,
        set_equilibrium,
    )
    from ej_drake.analysis.passivity import (
        DEFAULT_GRID,
        frequency_grid,
        frequency_response,
        normalize,
    )

    base = with_changes("keppler_hold")

    def lin(loaded):
        b = build_analysis_loop(loaded, "tracking_error_velocity")
        ctx = b.diagram.CreateDefaultContext()
        set_equilibrium(b, ctx, equilibrium_of(loaded, b.plant.layout.n_measured))
        return linearize_continuous(b.diagram, ctx, INPUT_PORT, OUTPUT_PORT)

    l0 = lin(base)
    nm = normalize(l0.A, l0.B, l0.C, l0.D)
    w = frequency_grid(l0.A, *DEFAULT_GRID)
    out = {}
    for K in (None,) + tuple(gains):
        if K is None:
            lk = l0
        else:
            spec = dataclasses.replace(base.scenario.controller, external_torque="observer")
            lk = lin(
                with_changes(
                    "keppler_hold", controller=spec, observer=MomentumObserverSpec(gain=[K])
                )
            )
        G = frequency_response(
            lk.A,
            lk.B * nm.S[None, :],
            nm.S[:, None] * lk.C / nm.gamma,
            nm.S[:, None] * lk.D * nm.S[None, :] / nm.gamma,
            w,
        )
        lam = np.linalg.eigvalsh(0.5 * (G + np.conj(np.transpose(G, (0, 2, 1)))))[:, 0]
        i = int(np.argmin(lam))
        out[K] = (float(lam[i]), float(w[i]))
    return out


def impact_metrics(imp: dict, noise: dict) -> dict:
    """Detection and residual accuracy per gain from :func:`impact_run` and
    :func:`noise_costs` (module docstring; the false-alarm rule is
    :data:`FALSE_ALARM_RULE`)."""
    t, tau_c, period = imp["t"], imp["tau_c"], imp["period"]
    t_c = first_contact(t, tau_c)
    m = {
        "t_c": t_c,
        "delay": {},
        "false_alarms": {},
        "threshold": {},
        "error": {},
        "contact_error": {},
        "continuous_gap": {},
    }
    ticks = _ticks(t, period)
    for K in GAINS:
        tk, rk = imp["r"][K]
        thr = SIGMAS * noise["residual_std"][K]
        t_ref, ref = sampled_filter(t, tau_c, K, period)
        assert np.allclose(t_ref, tk), "sampled filter ticks differ from the residual's"
        alarm = np.any(np.abs(rk) > thr, axis=1)
        quiet = np.all(np.abs(ref) < 0.5 * thr, axis=1)  # no contact in the residual
        td = detection_time(tk, rk, thr)
        m["threshold"][K] = thr
        m["delay"][K] = float("inf") if td is None or t_c is None else td - t_c
        m["false_alarms"][K] = int(np.count_nonzero(alarm & quiet))
        peak = np.max(np.abs(ref))
        m["error"][K] = float(np.max(np.abs(rk - ref)) / peak)
        during = _window(tk, t_c, t_c + 0.02) if t_c is not None else np.zeros(len(tk), bool)
        m["contact_error"][K] = float(np.max(np.abs(rk - ref)[during], initial=0.0) / peak)
        lpf = first_order_filter(t, tau_c, K)[ticks]
        m["continuous_gap"][K] = float(np.max(np.abs(ref - lpf)) / np.max(np.abs(lpf)))
    return m


#: A false alarm (documented rule): an alarm at a 1 ms sample where the noise-free
#: residual, Drake's contact torque through the observer's exact sampled filter, is
#: below half the threshold on every joint (no contact in the residual).
FALSE_ALARM_RULE = (
    "an alarm at a 1 ms sample where Drake's contact torque through the "
    "observer's exact sampled filter (the noise-free residual) is below half "
    "the threshold on every joint"
)


def observer_claims(out, say, passivity: Dict[str, float]) -> List[Claim]:
    """Run the observer experiments, write the two figures into out, return the
    claims keppler.passivity_observer and keppler.collision_detected.
    passivity: {"none": margin, "known": margin} of keppler.passivity."""
    out = Path(out)
    margins, injected, smax = {}, {}, {}
    for K in GAINS:
        # The claim's gain with keppler.passivity's own 0.5 ms probes, the others 1 ms.
        dt = 0.0005 if K == CLAIM_GAIN else 0.001
        margins[K], smax[K], injected[K] = passivity_run(False, observer_gain=K, dt=dt)
        say(f"keppler.passivity_observer K_O = {K:g}: margin {margins[K]:.3e}")
    noise = noise_costs()
    say("keppler.observer noise runs done")
    freq = frequency_test()
    say(
        "keppler.observer frequency test: "
        + ", ".join(f"{'none' if g is None else f'K_O {g:g}'} {v[0]:+.2e}" for g, v in freq.items())
    )
    imp = impact_run()
    m = impact_metrics(imp, noise)
    say(
        f"keppler.collision_detected delay {1e3 * m['delay'][CLAIM_GAIN]:.1f} ms, "
        f"{m['false_alarms'][CLAIM_GAIN]} false alarm(s)"
    )
    _figure_gain(out, margins, passivity, noise, m["delay"], freq)
    _figure_impact(out, imp, m["t_c"], noise)
    K = CLAIM_GAIN
    table = "; ".join(
        f"K_O {g:g}: margin {margins[g]:.3g} (max S {smax[g]:.3g} J, max of S - S(0) - supply "
        f"+ dissipation {injected[g]:.3g} J), motor torque noise std "
        f"{np.max(noise['torque_std'][g]):.3g} Nm, residual noise std "
        f"{np.max(noise['residual_std'][g]):.3g} Nm"
        for g in GAINS
    )
    fr = ", ".join(f"{g:g}: {freq[g][0]:+.2e} at {freq[g][1]:.3g} rad/s" for g in GAINS)
    claims = [
        Claim.of(
            "keppler.passivity_observer",
            "keppler",
            "With a momentum observer's estimate of tau_ext and its rate (K_O = 100 1/s) in the "
            "model-based qdd, q3 (footnote 6), S(t) - S(0) <= int q~dot' tau_ext (31) on the "
            "keppler.passivity run",
            "passive tau_ext -> q~dot",
            margins[K],
            "relative to max S",
            at_most(margins[K], "1e-2"),
            "The keppler.passivity run with the controller fed by a continuous momentum observer "
            f"(its residual for tau_ext): margin {margins[K]:.2g}, against "
            f"{passivity['none']:.2g} without the estimate. The price is noise: at rest the motor "
            f"torque's std is {np.max(noise['torque_std'][K]):.2g} Nm, against "
            f"{np.max(noise['torque_std_none']):.2g} Nm without the estimate.",
            details="The run and audit of keppler.passivity (S = (27) + (28) with eta_dot along "
            "Drake's plant, supply trapezoid every 0.5 ms; 3 Nm sines at 1-5 Hz, seed 0; constant "
            "D = 10, K_D = 20) with the controller fed by a continuous observer "
            "(KepplerPb.external_torque observer: r in place of tau_ext, its filtered rate "
            "(rate_gain 1000 1/s) in place of tau_ext_dot; tau_J = psi(theta - q) from the "
            f"measured deflection). Margin with tau_ext known (audit) {passivity['known']:.2e}. "
            f"Per K_O (other gains probed every 1 ms): {table}. Noise: keppler_hold at rest with "
            "sensor noise (1e-4 rad, 2e-3 rad/s, seed 1), std over 0.5-1.5 s, max over joints. S "
            "is the paper's storage, without the observer's states. The loop linearized at the "
            "hold (keppler_hold.yaml; the frequency test of ej-drake check: min Hermitian "
            "eigenvalue of the scaled G(jw), passive if >= -1e-3): without the estimate "
            f"{freq[None][0]:+.2e} at {freq[None][1]:.3g} rad/s; with it, per K_O {fr}.",
        )
    ]
    t_c = "never" if m["t_c"] is None else f"at t = {m['t_c']:.4f} s"
    claims.append(
        Claim.of(
            "keppler.collision_detected",
            "keppler",
            "In the pendulum impact with sensor noise, a threshold of 5 standard deviations on "
            "|r| (K_O = 100 1/s, 1 ms) detects the impact within 10 ms of the first contact, with "
            "no false alarm over the 2 s run",
            None,
            m["delay"][K],
            "s",
            all_of(
                at_most(m["delay"][K], "0.01"),
                condition("no false alarm", m["false_alarms"][K] == 0),
                sep=", ",
            ),
            f"First contact (Drake's contact torque on the arm, 0.1 ms samples) {t_c}; the "
            "threshold is 5 standard deviations of the residual in a contact-free hold with the "
            f"same noise; {m['false_alarms'][K]} false alarm(s).",
            details="The delay is to the first 1 ms observer sample with |r_j| over its threshold "
            "on some joint; first contact: the first 0.1 ms state sample with a nonzero contact "
            "torque (MultibodyPlant's generalized contact forces on the arm's joints); thresholds "
            f"{np.round(m['threshold'][K], 3).tolist()} Nm per joint (noise seed 1; this run seed "
            f"0); false alarm: {FALSE_ALARM_RULE}. The paper's controller (not fed) holds the arm; "
            "the observer monitors. Per K_O "
            + ", ".join(
                f"{g:g}: delay {1e3 * m['delay'][g]:.1f} ms, {m['false_alarms'][g]} false alarm(s)"
                for g in GAINS
            )
            + ". Residual against Drake's contact torque through the exact sampled filter "
            "(max over the run / peak): "
            + ", ".join(f"{m['error'][g]:.2g}" for g in GAINS)
            + " (in the 20 ms after the first contact: "
            + ", ".join(f"{m['contact_error'][g]:.2g}" for g in GAINS)
            + "; the differences are the sensor noise); the sampled and the continuous filter "
            "differ by "
            + ", ".join(f"{m['continuous_gap'][g]:.2g}" for g in GAINS)
            + " of the peak. Peak contact torque "
            + f"{np.round(np.abs(imp['tau_c']).max(0), 1).tolist()}"
            f" Nm, peak residual at K_O 100 {np.round(np.abs(imp['r'][K][1]).max(0), 1).tolist()} "
            "Nm.",
        )
    )
    return claims


def _figure(rows, cols=1, height=2.4, width=8.0):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height * rows), layout="constrained")
    return fig, fig.subplots(rows, cols, squeeze=False)


def _figure_gain(out, margins, passivity, noise, delay, freq):
    """keppler_observer_gain.png: passivity margin, noise cost, detection delay and the
    linearized frequency test against K_O."""
    K = np.array(GAINS)
    fig, ax = _figure(4, height=2.2)
    a = ax[0, 0]
    floor = 1e-13  # a margin of 0 (S - S(0) <= supply at every probe) is drawn here
    a.loglog(
        K,
        [max(margins[g], floor) for g in GAINS],
        "o-",
        label="observer-fed controller (a margin of 0 drawn at 1e-13)",
    )
    a.axhline(passivity["none"], color="r", ls="--", lw=0.8, label="no estimate (footnote 6)")
    a.axhline(
        max(passivity["known"], floor), color="g", ls=":", lw=0.8, label="tau_ext known (audit)"
    )
    a.axhline(1e-2, color="k", lw=0.6, label="claim threshold 1e-2")
    a.set_ylabel("passivity margin\n(S - S0 - supply)/max S", fontsize=8)
    a.legend(fontsize=6)
    a = ax[1, 0]
    a.loglog(
        K,
        [np.max(noise["torque_std"][g]) for g in GAINS],
        "s-",
        label="motor torque u, fed (std, max over joints)",
    )
    a.axhline(
        np.max(noise["torque_std_none"]),
        color="k",
        ls="--",
        lw=0.8,
        label="motor torque u, not fed",
    )
    a.loglog(K, [np.max(noise["residual_std"][g]) for g in GAINS], "o-", label="residual r (std)")
    a.set_ylabel("noise std (Nm)", fontsize=8)
    a.legend(fontsize=6)
    a = ax[2, 0]
    a.semilogx(K, [1e3 * delay[g] for g in GAINS], "o-")
    a.set_ylim(bottom=0.0)
    a.set_ylabel("detection delay\n(ms)", fontsize=8)
    a = ax[3, 0]
    a.semilogx(K, [freq[g][0] for g in GAINS], "o-", label="observer-fed, linearized at hold")
    a.axhline(freq[None][0], color="r", ls="--", lw=0.8, label="no estimate")
    a.axhline(-1e-3, color="k", lw=0.6, label="tolerance")
    a.set_ylabel("min eig He G(jw)\n(scaled)", fontsize=8)
    a.set_xlabel("observer gain K_O (1/s)")
    a.legend(fontsize=6)
    for row in ax[:, 0]:
        row.grid(alpha=0.3, which="both")
    fig.suptitle("Keppler + momentum observer: the gain K_O", fontsize=10)
    fig.savefig(out / "keppler_observer_gain.png", dpi=100)


def _figure_impact(out, imp, t_c, noise):
    """keppler_observer_impact.png: residuals against Drake's contact torque, per joint."""
    t, tau_c = imp["t"], imp["tau_c"]
    t0 = (t_c if t_c is not None else t[len(t) // 2]) - 0.01
    w = _window(t, t0, t0 + 0.06)
    lpf = first_order_filter(t, tau_c, CLAIM_GAIN)
    names = imp["log"].joint_names
    fig, ax = _figure(tau_c.shape[1], height=1.9)
    for j in range(tau_c.shape[1]):
        a = ax[j, 0]
        a.plot(t[w], tau_c[w, j], color="k", lw=0.8, label="Drake contact torque")
        a.plot(
            t[w],
            lpf[w, j],
            color="0.5",
            ls="--",
            lw=0.8,
            label=f"K_O/(s + K_O), K_O = {CLAIM_GAIN:g}",
        )
        for g, c in zip(GAINS, ("tab:purple", "tab:blue", "tab:red", "tab:orange")):
            tk, rk = imp["r"][g]
            tw = _window(tk, t0, t0 + 0.06)
            a.step(tk[tw], rk[tw, j], where="post", color=c, lw=0.9, label=f"residual K_O = {g:g}")
        thr = SIGMAS * noise["residual_std"][CLAIM_GAIN][j]
        a.axhspan(-thr, thr, color="g", alpha=0.15)
        if t_c is not None:
            a.axvline(t_c, color="k", lw=0.5)
        a.set_ylabel(f"{names[j]}\n(Nm)", fontsize=8)
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=6, ncol=3)
    ax[-1, 0].set_xlabel("t (s)")
    fig.suptitle(
        "Pendulum impact: observer residuals and Drake's contact torque\n"
        "(green band: detection threshold at K_O = 100)",
        fontsize=10,
    )
    fig.savefig(out / "keppler_observer_impact.png", dpi=100)
