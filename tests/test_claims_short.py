"""Shortened versions of the papers' claims, for the fast suite.

tests/test_claims.py runs the three papers' experiments at full length (``-m slow``;
.ci/run runs it after the fast suite, ``ej-drake reproduce`` runs the same code).
Here every claim's scenario runs again, shorter (a shorter duration, fewer
variants, a coarser probe), and each test asserts the claim's property with a
threshold fixed before the shortened run was first simulated. Each threshold's
reasoning is written next to it; where the property does not depend on the run's
length (an identity, a passivity inequality, an ordering) the threshold is the
claim's own. A shortened run is never a replacement of a full one: the full one is
still in ``-m slow``.

Which mutations of the code these tests catch, as the full-length claims do: the
table at the end of this file.

Claims not shortened (their scenario runs at full length here too, it is cheap):
keppler.torque_limit (the peak torque may fall in any of the tracking run's
segments), giusti.fast_fwd_best (the ordering of max |e| over the whole fast
trajectory) and giusti.friction_id (the least-squares fit needs the 6 s of data).
giusti.control_time is a wall-clock claim: here the step is run and its times
checked for sanity only (the suite never asserts on wall-clock time); its 140 us
bound is checked by the full claim in ``-m slow``.
"""

import math

import numpy as np
import pytest

#: As tests/test_claims.py: a paper's module fixture runs several simulations, about
#: 30 s of one core; the default 300 s limit was hit on a loaded shared machine.
pytestmark = pytest.mark.timeout(900)


def _group(paper):
    """One xdist group per paper (tests/conftest.py; Keppler's and Giusti's in two
    each, sharing no fixture across them): a module fixture is computed once, on the one worker
    that runs its group, and the groups spread over the workers."""
    return pytest.mark.xdist_group(f"claims_short_{paper}")


# ---------------------------------------------------------------------------- Ott
#: Simulated time of the shortened move and torque runs (the claims': 25 s). The
#: set point's filter 1/(s+1)^2 is at 1 - 11 e^-10 = 99.95 % of its step at 10 s.
OTT_T = 10.0
#: Simulated time of the shortened passivity run (the claim's: 10 s).
OTT_PASSIVITY_T = 3.0


@pytest.fixture(scope="module")
def ott_short():
    """The shortened Ott experiment: the three 0.5 m moves and the 3- and
    5-iteration torque runs for OTT_T s (the reference torque run is only in a
    claim's details: left out), the passivity run for OTT_PASSIVITY_T s, and the
    exact closed-loop rest point (Newton) and linearization of each run."""
    from ej_drake.papers.ott.experiment import (
        MOVES,
        TORQUES,
        _simulate,
        _tau_ext,
        ee_torque,
        exact_equilibrium,
        random_torque,
        storage_function,
    )
    from ej_drake.scenario.changes import with_changes

    moves = {k: _simulate(f"move/{k}", with_changes(n, duration=OTT_T)) for k, n in MOVES.items()}
    torques = {}
    for k in ("3iter", "5iter"):
        m = moves[k]
        q_final = list(map(float, m.log.q[-1, m.log.measured]))
        loaded = with_changes(
            TORQUES[k],
            initial_offset=q_final,
            duration=OTT_T,
            external_torque=ee_torque(m.built.controller),
        )
        torques[k] = _simulate(f"torque/{k}", loaded, tau_ext=_tau_ext(loaded))
    m5 = moves["5iter"]
    q5 = list(map(float, m5.log.q[-1, m5.log.measured]))
    pas_loaded = with_changes(
        "ott_torque_5iter",
        initial_offset=q5,
        duration=OTT_PASSIVITY_T,
        log_period=0.002,
        external_torque=random_torque(m5.built.plant.layout.n),
    )
    pas = _simulate("passivity/5iter", pas_loaded, tau_ext=_tau_ext(pas_loaded))
    eq = {f"move/{k}": exact_equilibrium(r) for k, r in moves.items()}
    eq.update({f"torque/{k}": exact_equilibrium(r) for k, r in torques.items()})
    return {"moves": moves, "torques": torques, "S": storage_function(pas), "eq": eq}


def _eq_e_t(eq):
    return float(np.hypot(*eq["e"][:2]))


@_group("ott")
def test_ott_position_accuracy_short(ott_short):
    """ott.position_accuracy (steady-state e_t of the 3-iteration move < 1.8e-5 m).
    The steady state is the exact rest point of the closed loop (Newton from the
    10 s run's final state, the set point frozen there): the claim's threshold,
    1.8e-5 m. The 10 s run itself must have converged to 1e-3 m: its remaining
    lag is about D/K |f0_dot(10 s)| = 0.2 s x 2.3e-4 m/s = 5e-5 m, 20x below."""
    eq = ott_short["eq"]["move/3iter"]
    assert eq["residual"] < 1e-9, eq["residual"]
    assert _eq_e_t(eq) < 1.8e-5
    assert ott_short["moves"]["3iter"].e_t[-1] < 1e-3


@_group("ott")
def test_ott_reference_error_short(ott_short):
    """ott.reference_error: the reference controller's steady-state error >= 100 x
    the 3-iteration one's, both at their exact rest points (the claim's 100)."""
    eq = ott_short["eq"]
    assert _eq_e_t(eq["move/reference"]) >= 100 * _eq_e_t(eq["move/3iter"])
    assert ott_short["moves"]["reference"].e_t[-1] < 1e-1  # the run is bounded


@_group("ott")
def test_ott_stiffness_short(ott_short):
    """ott.stiffness: under the filtered 5 Nm torque e_r -> 0.1 rad within 1 % and
    e_t <= 1e-4 m (3 iterations), at the exact rest point with the torque frozen at
    10 s (4.9975 Nm: e_r 5e-5 rad short of 0.1, 1/20 of the 1e-3 band): the claim's
    thresholds. The 10 s run itself within 10 % of 0.1 rad (the 50 Nm/rad, 10
    Nms/rad rotational mode settles in about a second)."""
    eq = ott_short["eq"]["torque/3iter"]
    assert abs(float(eq["e"][2]) - 0.1) <= 1e-3
    assert _eq_e_t(eq) <= 1e-4
    assert abs(float(ott_short["torques"]["3iter"].e_r[-1]) - 0.1) <= 1e-2


@_group("ott")
def test_ott_iterations_short(ott_short):
    """ott.iterations: 5 iterations leave a smaller steady-state e_t than 3 in the
    torque test (exact rest points; the claim's ratio < 1)."""
    eq = ott_short["eq"]
    assert _eq_e_t(eq["torque/5iter"]) < _eq_e_t(eq["torque/3iter"])


@_group("ott")
def test_ott_estimate_tracks_base_short(ott_short):
    """ott.estimate_tracks_base: at the steady state of the 5-iteration move (its
    exact rest point) |x_b-bar(theta) - x_b| <= 1e-6 rad (the claim's)."""
    eq = ott_short["eq"]["move/5iter"]
    c = ott_short["moves"]["5iter"].built.controller
    task, cfg = c.task, c.config
    q = eq["q"]
    f0 = ott_short["moves"]["5iter"].f0[-1]
    x_bar = task.base_estimate(q[task.measured], f0, c.K_d, cfg.iterations, cfg.tolerance)
    assert float(np.max(np.abs(x_bar - q[task.passive]))) <= 1e-6


@_group("ott")
def test_ott_passivity_short(ott_short):
    """ott.passivity: V(T) - V(0) <= supplied work along a 3 s seeded random
    tau_ext (the claim's 10 s; the inequality holds at every T: threshold 0)."""
    S = ott_short["S"]
    assert S["V"][-1] - S["V"][0] - S["supply"][-1] <= 0.0
    assert S["dissipation"][-1] > 0.0


@_group("ott")
def test_ott_asymptotic_stability_short(ott_short):
    """ott.asymptotic_stability: the linearized loop at the 3-iteration move's exact
    rest point is Hurwitz (the claim's max Re lambda < 0)."""
    assert float(ott_short["eq"]["move/3iter"]["modes"].slowest.real) < 0.0


# ------------------------------------------------------------------------ Keppler
#: Simulated time of the shortened tracking runs (the claims': 2.5 s): the first two
#: 0.6 s septic segments of keppler_tracking's trajectory.
KEPPLER_T = 1.2
#: Simulated time of the shortened impact runs (the claims': 2 s). The pendulum,
#: released from 45 deg on a 0.6 m rope, touches the hand at -25 deg on its first
#: swing, about 0.5 s in; Keppler's 0.3 s settling and the 2 x bound for the motor
#: PD (0.6 s) both end before 1.5 s.
KEPPLER_IMPACT_T = 1.5


@_group("keppler")
def test_keppler_desired_dynamics_short():
    """keppler.desired_dynamics: the link dynamics are (6) (an identity: the
    claim's 1e-6 relative residual), over 1.2 s probed every 10 ms."""
    from ej_drake.analysis.keppler_residuals import residual_link
    from ej_drake.papers.keppler.setup import run_with_probe
    from ej_drake.scenario.builder import build_scenario
    from ej_drake.scenario.changes import with_changes

    b = build_scenario(with_changes("keppler_tracking", control_period=0.0, saturate=False))
    _, res, _ = run_with_probe(b, KEPPLER_T, 0.01, lambda p, t: residual_link(p))
    assert len(res) == 121
    rel = max(r for r, _ in res) / max(s for _, s in res)
    assert rel <= 1e-6


@_group("keppler")
def test_keppler_torque_limit():
    """keppler.torque_limit, not shortened (the peak may be in any segment of the
    2.5 s run): the commanded |u| stays within the claim's 65 Nm."""
    from ej_drake.papers.keppler.setup import run_with_probe
    from ej_drake.scenario.builder import build_scenario
    from ej_drake.scenario.changes import with_changes

    b = build_scenario(with_changes("keppler_tracking", log_commanded_torque=True))
    log, _, _ = run_with_probe(b, 2.5, 2.5, None)
    u_cmd = log.commanded_torque
    assert log.t[-1] == pytest.approx(2.5)
    assert float(np.max(np.abs(u_cmd))) <= 65.0


@_group("keppler")
def test_keppler_lyapunov_short():
    """keppler.lyapunov: V (32) never increases and V-dot is (33), along 1.2 s of the
    constant-gain run probed every 5 ms: the claim's thresholds (1e-4 relative rate
    error, increase <= 1e-6 max V), which do not depend on the length."""
    from ej_drake.papers.keppler.experiment import _lyap_probe
    from ej_drake.papers.keppler.setup import run_with_probe
    from ej_drake.scenario.builder import build_scenario
    from ej_drake.scenario.changes import with_changes

    b = build_scenario(with_changes("keppler_tracking_constant"))
    _, L, _ = run_with_probe(b, KEPPLER_T, 0.005, _lyap_probe)
    V = np.array([v[0] for v in L])
    Vd_fd = np.array([v[1] for v in L])
    Vd_33 = np.array([v[2] for v in L])
    assert float(np.max(np.abs(Vd_fd - Vd_33)) / np.max(np.abs(Vd_33))) <= 1e-4
    assert float(np.max(np.diff(V))) <= 1e-6 * V.max()
    assert V[-1] < V[0]


@_group("keppler")
@pytest.mark.xfail(
    strict=True,
    reason="keppler.passivity does not hold (tests/test_claims.py FAIL): the model-based "
    "qdd, q3 lack tau_ext; over 1.2 s as over 2.5 s",
)
def test_keppler_passivity_short():
    """keppler.passivity (a claim that does not hold: a strict xfail, as the full one)
    over 1.2 s of the 2.5 s run: margin <= 1e-6 (the claim's)."""
    from ej_drake.papers.keppler.setup import passivity_run

    margin, _, _ = passivity_run(False, duration=KEPPLER_T)
    assert math.isfinite(margin)
    assert margin <= 1e-6


@pytest.fixture(scope="module")
def keppler_impacts():
    """Settling time and impact time of Keppler's controller and the motor PD under
    the pendulum, KEPPLER_IMPACT_T s each."""
    from ej_drake.analysis.contact import impact_settling
    from ej_drake.papers.keppler.experiment import _impact_run

    out = {}
    for name in ("keppler_hold", "hand_arm_hold"):
        log, eps, _ = _impact_run(name, T=KEPPLER_IMPACT_T)
        out[name] = impact_settling(log, eps)
    return out


@_group("keppler")
def test_keppler_impact_settling_short(keppler_impacts):
    """keppler.impact_settling: within +-1 deg 0.3 s after the impact (the claim's
    threshold; the impact is near 0.5 s, the run ends at 1.5 s)."""
    sk, t_imp, _ = keppler_impacts["keppler_hold"]
    assert 0.2 < t_imp < KEPPLER_IMPACT_T - 0.6
    assert sk <= 0.3


@_group("keppler")
def test_keppler_impact_vs_pd_short(keppler_impacts):
    """keppler.impact_vs_pd: the motor PD needs at least twice Keppler's settling
    time, or never settles within the run (inf): the claim's factor 2."""
    sk = keppler_impacts["keppler_hold"][0]
    sp, t_imp, _ = keppler_impacts["hand_arm_hold"]
    assert math.isfinite(t_imp)
    assert sp >= 2 * sk


@_group("keppler_b")
def test_keppler_rigid_limit_short():
    """keppler.rigid_limit: max |u - u_PD+| / max |u_PD+| decreases over stiffness
    x10, x100, x1000 (the claim's check; x1 is only in its note: left out), along
    1.2 s of the constant-gain run probed every 10 ms."""
    from ej_drake.controllers.keppler import keppler_torque
    from ej_drake.papers.keppler.experiment import pd_plus_torque
    from ej_drake.papers.keppler.setup import run_with_probe
    from ej_drake.scenario.builder import build_scenario
    from ej_drake.scenario.changes import with_changes

    def probe(p, t):
        u, terms, KD = keppler_torque(
            p.model, p.ctrl.KP, p.ctrl.damping, p.x, np.concatenate(p.desired), False
        )
        u_pd = pd_plus_torque(p.model, p.ctrl.KP, terms.D + KD, p.x, p.desired)
        return float(np.max(np.abs(u - u_pd))), float(np.max(np.abs(u_pd)))

    rel = []
    for f in (10.0, 100.0, 1000.0):
        b = build_scenario(with_changes("keppler_tracking_constant", spring_scale=f))
        _, P, _ = run_with_probe(b, KEPPLER_T, 0.01, probe)
        rel.append(max(d for d, _ in P) / max(m for _, m in P))
    assert rel[0] > rel[1] > rel[2], rel


@_group("keppler_b")
def test_keppler_passivity_observer_short():
    """keppler.passivity_observer: with the observer's estimate (K_O = 100, the
    claim's gain; the other gains are only in its details) the margin is <= 1e-2
    (the claim's), over 1.2 s of the run, probed every 0.5 ms as the claim."""
    from ej_drake.papers.keppler.observer import CLAIM_GAIN
    from ej_drake.papers.keppler.setup import passivity_run

    margin, smax, _ = passivity_run(False, observer_gain=CLAIM_GAIN, dt=0.0005, duration=KEPPLER_T)
    assert smax > 0
    assert margin <= 1e-2


@_group("keppler_b")
def test_keppler_collision_detected_short(monkeypatch):
    """keppler.collision_detected: at K_O = 100 (the claim's gain alone) the 5-sigma
    threshold detects the impact within 10 ms of the first contact, no false alarm
    (the claim's), over 1.2 s of the impact run (the claim's 2 s; the impact is near
    0.5 s). The threshold's noise run is the claim's (1.5 s, statistics over
    0.5-1.5 s), without the runs of the controller fed by the observer (a note's)."""
    from ej_drake.papers.keppler import observer as obs
    from ej_drake.scenario.builder import build_scenario
    from ej_drake.scenario.run import advance, collect_log

    monkeypatch.setattr(obs, "GAINS", (obs.CLAIM_GAIN,))
    monkeypatch.setattr(obs, "IMPACT_DURATION", 1.2)
    loaded = obs._hold(obs.NOISE_SEED, observer_monitors=obs._monitors())
    built = build_scenario(loaded, duration=obs.NOISE_DURATION)
    _, ctx, _ = advance(built, obs.NOISE_DURATION)
    noise = {"residual_std": {}}
    for K, (t, r) in obs._residuals(built, ctx).items():
        noise["residual_std"][K] = r[obs._window(t, *obs.NOISE_WINDOW)].std(axis=0)
    assert collect_log(built, ctx).t[-1] == pytest.approx(obs.NOISE_DURATION)
    m = obs.impact_metrics(obs.impact_run(), noise)
    K = obs.CLAIM_GAIN
    assert m["t_c"] is not None
    assert m["delay"][K] <= 0.01
    assert m["false_alarms"][K] == 0


# ------------------------------------------------------------------------- Giusti
#: The shortened exact-model runs (the claim's: the whole 11 s fast trajectory).
#: With the exact model the error obeys Giusti (13) whatever the trajectory; from
#: 0.05 rad with poles at tens of rad/s it is below 1e-5 rad in about 2 s.
GIUSTI_EXACT_T = 5.5
#: The shortened payload runs (the claim's: 20 s): the via points up to 11 s.
GIUSTI_PAYLOAD_T = 11.0
#: The shortened sawing run (the claim's: Lambda 100/50/25 % on 0-7/7-14/14-20 s):
#: the same 1 s periodic motion, Lambda switched at 3 and 6 s, 9 s; peak-to-peak
#: from 1 s after each switch as the claim (two periods per phase instead of six).
GIUSTI_SAW_PHASES = [(0.0, 3.0), (3.0, 6.0), (6.0, 9.0)]


@_group("giusti")
def test_giusti_exact_convergence_short():
    """giusti.exact_convergence: ID/PB and fwd-ID/PB with the exact model (link
    reading, the claim's; the motor reading is only in its details) end within
    1e-5 rad (the claim's threshold), max |e| over the last 20 % of 5.5 s."""
    from ej_drake.papers.giusti.experiment import _run
    from ej_drake.papers.giusti.setup import variant
    from ej_drake.scenario.schema import load_scenario

    fast = load_scenario("giusti_fast_fwd_idpb")
    for law in ("idpb", "fwd_idpb"):
        v = variant(
            fast,
            law,
            controller={"derivatives": "model", "friction": "measured", "measurement": "link"},
            control_period=0.0,
            sensor_noise=None,
            estimator=None,
            initial_offset=[0.05] * 7,
            spring_damping_scale=0.0,
            duration=GIUSTI_EXACT_T,
        )
        log, en = _run(v)
        assert log.t[-1] == pytest.approx(GIUSTI_EXACT_T)
        assert en[: len(en) // 20].max() > 0.04  # it starts 0.05 rad off
        assert en[log.t >= 0.8 * log.t[-1]].max() <= 1e-5, law


@_group("giusti")
def test_giusti_fast_fwd_best():
    """giusti.fast_fwd_best, not shortened (the ordering of max |e| over the whole
    fast trajectory): fwd-ID/PB <= ID/PB <= PDFC."""
    from ej_drake.papers.giusti.experiment import _run
    from ej_drake.papers.giusti.setup import variant
    from ej_drake.scenario.schema import load_scenario

    fast = load_scenario("giusti_fast_fwd_idpb")
    peaks = {law: _run(variant(fast, law))[1].max() for law in ("pdfc", "idpb", "fwd_idpb")}
    assert peaks["fwd_idpb"] <= peaks["idpb"] <= peaks["pdfc"], peaks


@pytest.fixture(scope="module")
def giusti_payload():
    """(max |e|, third-quarter max, last-quarter max, finite) per (law, mass) over
    GIUSTI_PAYLOAD_T s of the payload runs (the claim's: 20 s)."""
    from ej_drake.papers.giusti.experiment import _run
    from ej_drake.papers.giusti.setup import variant
    from ej_drake.scenario.schema import load_scenario

    base = load_scenario("giusti_payload_idpb")
    res = {}
    for law, mass in (("idpb", 2.0), ("fwd_idpb", 2.0), ("idpb", 4.0), ("fwd_idpb", 4.0)) + (
        ("id", 4.0),
    ):
        ctrl = {"extra_pole": [100.0]} if law == "id" else {}
        v = variant(base, law, payload__mass=mass, controller=ctrl, duration=GIUSTI_PAYLOAD_T)
        log, en = _run(v)
        half = log.t >= 0.5 * log.t[-1]
        q1 = en[half][: half.sum() // 2].max()
        q2 = en[half][half.sum() // 2 :].max()
        res[(law, mass)] = (en.max(), q1, q2, bool(np.all(np.isfinite(en))), log.t[-1])
    return res


@_group("giusti_b")
def test_giusti_payload_bounded_short(giusti_payload):
    """giusti.payload_bounded: with 2 and 4 kg, ID/PB and fwd-ID/PB keep max |e| <=
    0.1 rad and the last quarter's max <= 1.5 x the third quarter's + 1 mrad (the
    claim's rule and thresholds), over the first 11 s."""
    for key in (("idpb", 2.0), ("fwd_idpb", 2.0), ("idpb", 4.0), ("fwd_idpb", 4.0)):
        emax, q1, q2, finite, t_end = giusti_payload[key]
        assert t_end == pytest.approx(GIUSTI_PAYLOAD_T)
        assert finite and emax <= 0.1, key
        assert q2 <= 1.5 * q1 + 1e-3, key


@_group("giusti_b")
def test_giusti_id_vs_idpb_mismatch_short(giusti_payload):
    """giusti.id_vs_idpb_mismatch: with 4 kg classical ID's max |e| exceeds ID/PB's
    (the claim's ratio > 1), over the first 11 s."""
    assert giusti_payload[("id", 4.0)][0] > giusti_payload[("idpb", 4.0)][0]


@pytest.fixture(scope="module")
def giusti_sawing():
    """Peak-to-peak (largest joint) per shortened phase of PDFC and fwd-ID/PB."""
    from ej_drake.papers.giusti.experiment import _run
    from ej_drake.papers.giusti.setup import variant
    from ej_drake.scenario.schema import load_scenario

    base = load_scenario("giusti_sawing_pdfc")
    pp = {}
    for law in ("pdfc", "fwd_idpb"):
        v = variant(
            base,
            law,
            controller={"derivatives": "estimate", "lam_times": [3.0, 6.0]},
            duration=GIUSTI_SAW_PHASES[-1][1],
        )
        log, _ = _run(v)
        pp[law] = [
            float(np.max(np.ptp(log.error[(log.t >= a + 1.0) & (log.t < b)], axis=0)))
            for a, b in GIUSTI_SAW_PHASES
        ]
    return pp


@_group("giusti_b")
def test_giusti_sawing_pd_degrades_short(giusti_sawing):
    """giusti.sawing_pd_degrades: PDFC's peak-to-peak at 25 % Lambda >= 1.3 x at
    100 % (the claim's), phases of 3 s instead of 7."""
    pd = giusti_sawing["pdfc"]
    assert pd[2] >= 1.3 * pd[0], pd


@_group("giusti_b")
@pytest.mark.xfail(
    strict=True,
    reason="giusti.sawing_fwd_robust does not hold (tests/test_claims.py FAIL): "
    "fwd-ID/PB's peak-to-peak exceeds 0.5 of PDFC's in the first phase",
)
def test_giusti_sawing_fwd_robust_short(giusti_sawing):
    """giusti.sawing_fwd_robust (does not hold: a strict xfail as the full one):
    fwd-ID/PB's 25 %/100 % ratio <= 1.6 and at most 0.5 of PDFC's in every phase."""
    fwd, pd = giusti_sawing["fwd_idpb"], giusti_sawing["pdfc"]
    assert fwd[2] / fwd[0] <= 1.6
    assert max(f / p for f, p in zip(fwd, pd)) <= 0.5


@_group("giusti")
def test_giusti_friction_id():
    """giusti.friction_id, not shortened (6 s of the shipped loop, as the claim; the
    model-based holds of its details left out): within the claim's 5 %."""
    from ej_drake.papers.giusti.experiment import _identify
    from ej_drake.papers.giusti.setup import variant
    from ej_drake.scenario.schema import load_scenario

    v = variant(load_scenario("giusti_fast_fwd_idpb"), "fwd_idpb", duration=6.0)
    _, _, err, emax, _ = _identify(v)
    assert math.isfinite(emax)
    assert 100 * err <= 5.0


@_group("giusti")
def test_giusti_control_step_runs():
    """giusti.control_time's measurement, 200 steps: every step is timed (finite,
    positive). Its 140 us bound is wall-clock: only the full claim in -m slow."""
    from ej_drake.papers.giusti.experiment import control_step_times

    times = control_step_times(200)
    assert len(times) == 180
    assert np.all(np.isfinite(times)) and np.all(times > 0)


# -- Mutations tried (Dec 2026, each applied to a copy of the package, then the
# paper's tests here and its full-length claims in tests/test_claims.py -m slow run;
# the copy was thrown away). "caught" lists the tests that failed. A timeout is
# named as such (the machine was shared and loaded, 7-13 on 2 cores).
#
# M1 controllers/keppler/compiled.py, the compiled law: the motor-side damping's sign
#    flipped (pd = -(K_D eta_dot) + K_P eta).
#    full: all 8 holding Keppler claims fail (EtaSolveError, SimulationDiverged).
#    short: caught, all 8: torque_limit, impact_settling, impact_vs_pd,
#    collision_detected (EtaSolveError), lyapunov (SimulationDiverged),
#    desired_dynamics, rigid_limit, passivity_observer (timeouts at the then 300 s:
#    the diverging loop crawls).
# M2 controllers/keppler/eta.py, the eta transform (7): eta = q~ + 1.001 psi^-1(.).
#    full: keppler.lyapunov fails (rate error 9.86e-4 > 1e-4); desired_dynamics
#    holds (5.2e-10 run on its own; it timed out in the loaded suite run).
#    short: caught by test_keppler_lyapunov_short (9.86e-4 > 1e-4).
# M3 dynamics/rnea_numba.py, NE*: one of the two half gyroscopic terms dropped
#    (0.5 w x* (I v), x != qd only), run with an empty NUMBA_CACHE_DIR (a first run
#    with the copied caches was void: numba does not invalidate a cached kernel,
#    e.g. giusti_numba.py's, when a callee in another file changes).
#    full: not caught (exact_convergence 9.1e-8 rad instead of 4.8e-8, under 1e-5;
#    the other claims were not rerun). short: not caught (exact_convergence holds).
# M4 estimation/kalman.py, the kinematic Kalman filter's process noise zeroed
#    (W = 0).
#    full: all 7 holding Giusti claims fail, through the continuous counterpart of
#    the loops (the claims' details): "ContinuousAlgebraicRiccatiEquation fails".
#    short: not caught by this file (the sampled runs use the discrete filter and
#    hold); caught in the fast suite by tests/test_giusti.py's
#    test_shipped_fast_fwd_idpb_loop_is_hurwitz_sliding and test_readings_diagnostic
#    (the same Riccati error).
# M5 plant/motor_side_compiled.py, plant/transmission.py, plant/motor_side.py: the
#    spring damping d_s dropped from the transmitted torque.
#    full: not caught (exact_convergence uses the plant without spring damping;
#    4.8e-8 rad). short: not caught.
# M6 controllers/ott/: one iteration of Ott (9) less (2 instead of 3, 4 for 5).
#    full: not caught (all 7 Ott claims hold). short: not caught.
# M7 controllers/ott/: the sign of the task damping D_d flipped in Ott (13).
#    full: all 7 Ott claims fail (and both summary tests). short: caught, all 7
#    (SimulationDiverged).
# M8 controllers/ott/: the base estimate x_b-bar scaled by 0.9.
#    full: position_accuracy, reference_error, stiffness, estimate_tracks_base fail.
#    short: the same four fail; iterations, passivity, asymptotic_stability hold in
#    both.
# M9 dynamics/rnea_numba.py, NE*: the gyroscopic term v x* (I v) dropped (every
#    NE*/EJNEA pass), empty NUMBA_CACHE_DIR.
#    full: giusti.exact_convergence fails (3.8e-2 rad > 1e-5).
#    short: caught by test_giusti_exact_convergence_short (ID/PB over 1e-5).
