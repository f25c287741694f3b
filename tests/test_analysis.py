"""Analysis: linearization, KYP/frequency passivity, energy audits, `ej-drake check`.

The checks must be able to fail: an analytic mass-spring-damper (passive from
force to velocity, not from force to position), the negative controls in
diagrams/negative/, and a wrong storage function that the audit must reject.
"""

import json

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LinearSystem, MatrixGain

from ej_drake.analysis.check import check_scenario
from ej_drake.analysis.energy import StorageFunction, audit_energy
from ej_drake.analysis.linearize import SampledLoopError, linearize_continuous, modal_summary
from ej_drake.analysis.passivity import frequency_response, passivity
from ej_drake.cli.main import main
from ej_drake.scenario import build_scenario, load_scenario, scenarios_dir
from ej_drake.scenario.changes import with_changes

# m x_dd + c x_d + k x = f
M, C_DAMP, K = 2.0, 0.6, 50.0


def _msd_diagram():
    """x = [position; velocity], input 'force', outputs 'velocity' and 'position'."""
    A = np.array([[0.0, 1.0], [-K / M, -C_DAMP / M]])
    B = np.array([[0.0], [1.0 / M]])
    b = DiagramBuilder()
    msd = b.AddNamedSystem("msd", LinearSystem(A, B, np.eye(2), np.zeros((2, 1))))
    b.ExportInput(msd.get_input_port(), "force")
    for name, row in (("position", [[1.0, 0.0]]), ("velocity", [[0.0, 1.0]])):
        sel = b.AddNamedSystem(name, MatrixGain(np.array(row)))
        b.Connect(msd.get_output_port(), sel.get_input_port())
        b.ExportOutput(sel.get_output_port(), name)
    return b.Build(), A, B


def test_mass_spring_damper_analytic():
    diagram, A, B = _msd_diagram()
    ctx = diagram.CreateDefaultContext()
    lin_v = linearize_continuous(diagram, ctx, "force", "velocity")
    np.testing.assert_allclose(lin_v.A, A, atol=1e-12, err_msg="Linearize A of the MSD")
    np.testing.assert_allclose(lin_v.B, B, atol=1e-12, err_msg="Linearize B of the MSD")
    modal = modal_summary(lin_v.A)
    wn, zeta = np.sqrt(K / M), C_DAMP / (2 * np.sqrt(K * M))
    np.testing.assert_allclose(modal.natural_frequencies, [wn, wn], rtol=1e-12)
    np.testing.assert_allclose(modal.damping_ratios, [zeta, zeta], rtol=1e-12)
    assert modal.hurwitz

    w = np.array([0.1, wn, 30.0])
    G = frequency_response(lin_v.A, lin_v.B, lin_v.C, lin_v.D, w)[:, 0, 0]
    np.testing.assert_allclose(G, 1j * w / (K - M * w**2 + 1j * C_DAMP * w), rtol=1e-12)

    vel = passivity(lin_v.A, lin_v.B, lin_v.C, lin_v.D)
    assert vel.sdp.passive, f"force -> velocity must be passive: {vel.sdp.verdict}"
    assert vel.frequency.passive, vel.frequency
    # The storage is unique here (P B = C^T, A^T P + P A <= 0): the energy diag(k, m).
    np.testing.assert_allclose(
        vel.sdp.storage,
        np.diag([K, M]),
        rtol=2e-3,
        atol=0.02 * M,
        err_msg="KYP storage of force -> velocity is the energy",
    )

    lin_p = linearize_continuous(diagram, ctx, "force", "position")
    pos = passivity(lin_p.A, lin_p.B, lin_p.C, lin_p.D)
    assert not pos.sdp.passive and pos.sdp.margin < 0, pos.sdp.verdict
    assert pos.sdp.storage is None
    assert not pos.frequency.passive
    # Analytic: Re 1/(k - m w^2 + j c w) < 0 above resonance; its minimum over w.
    ww = np.logspace(-3, 4, 200001)
    re_min = np.min(np.real(1.0 / (K - M * ww**2 + 1j * C_DAMP * ww)))
    scale = pos.normalized.S[0] ** 2 / pos.normalized.gamma
    assert pos.frequency.min_hermitian_eig == pytest.approx(re_min * scale, rel=1e-3)


def test_unstable_is_not_passive_even_with_positive_real_part():
    """m x_dd + c x_d - k x = f has Re G(jw) >= 0 on the axis but is unstable."""
    A = np.array([[0.0, 1.0], [K / M, -C_DAMP / M]])
    B = np.array([[0.0], [1.0 / M]])
    res = passivity(A, B, np.array([[0.0, 1.0]]), np.zeros((1, 1)))
    assert res.frequency.min_hermitian_eig >= -1e-12
    assert not res.frequency.passive and not res.frequency.hurwitz
    assert not res.sdp.passive and res.sdp.margin <= 0, res.sdp.verdict


def test_sampled_loop_is_refused_without_ending_the_process():
    loaded = load_scenario(scenarios_dir() / "single_joint_step.yaml")
    assert loaded.scenario.control_period > 0
    for stack, name in (("modular", "zero_order_hold"), ("auto", "control_stack")):
        sampled = with_changes(loaded, control_stack=stack)
        built = build_scenario(sampled)  # with its ZeroOrderHold, or the fused stack
        ctx = built.diagram.CreateDefaultContext()
        with pytest.raises(SampledLoopError, match=name):
            linearize_continuous(built.diagram, ctx)
    # Still here; the continuous version of the same loop linearizes.
    cont = build_scenario(loaded, control_period=0.0)
    ctx = cont.diagram.CreateDefaultContext()
    cont.set_initial_conditions(ctx)
    lin = linearize_continuous(cont.diagram, ctx)
    assert lin.A.shape == (4, 4) and lin.residual < 1e-9


NEGATIVE = sorted((scenarios_dir() / "negative").glob("*.yaml"))


def test_negative_controls_are_shipped():
    assert len(NEGATIVE) >= 2, NEGATIVE
    for path in NEGATIVE:
        assert load_scenario(path).scenario.description.startswith("NEGATIVE"), path


def test_negative_unstable_pd_fails_every_check():
    r = check_scenario(
        load_scenario(scenarios_dir() / "negative/single_joint_inverted_soft_pd.yaml")
    )
    assert r["hurwitz"] is False and r["slowest_eigenvalue"]["real"] > 0, r["slowest_eigenvalue"]
    assert r["passive_sdp"] is False and r["passive_frequency"] is False
    assert r["energy"]["holds"] is False and r["energy_margin"] < -0.1, r["energy"]
    assert not r["passed"]


def test_negative_position_port_is_stable_but_not_passive():
    r = check_scenario(load_scenario(scenarios_dir() / "negative/hand_arm_hold_position_port.yaml"))
    assert r["port"] == "link_position"
    assert r["hurwitz"] is True
    assert r["passive_sdp"] is False and r["passive_frequency"] is False, (r["sdp"], r["frequency"])
    assert r["energy"] is None and not r["passed"]


@pytest.mark.parametrize(
    "name", ["single_joint_step", "flexible_base_arm_hold", "ott_torque_reference"]
)
def test_shipped_loops_pass(name):
    """Motor PD at its hold, and Ott's reference controller at its final equilibrium."""
    path = scenarios_dir() / f"{name}.yaml"
    assert path.is_file(), f"{name}.yaml is not shipped"
    r = check_scenario(load_scenario(path), audit_duration=1.0)
    assert r["equilibrium"]["converged"], r["equilibrium"]
    assert r["hurwitz"] and r["passive_sdp"] and r["passive_frequency"], (r["sdp"], r["frequency"])
    assert r["energy"] is not None and r["energy"]["holds"], r["energy"]
    assert r["passed"]


def test_sliding_linearization_exposes_a_loop_the_coulomb_slope_locks():
    """Giusti's PDFC at the paper's gains with the link velocity fed back
    (measurement: link): stable at rest only because the smoothed Coulomb friction's
    slope (640 Nms/rad) locks the motors; without it (the motors sliding) the
    non-collocated link-side PD is unstable, and the check fails. The shipped
    scenario feeds back the motor velocity (Giusti IV-C) and passes both."""
    import copy

    from ej_drake.scenario.schema import LoadedScenario

    shipped = load_scenario(scenarios_dir() / "giusti_sawing_pdfc.yaml")
    link = copy.deepcopy(shipped.scenario)
    link.controller.measurement = "link"
    r = check_scenario(LoadedScenario(link, shipped.path), audit=False)
    assert r["hurwitz"] is True, r["slowest_eigenvalue"]
    assert r["hurwitz_sliding"] is False, r["sliding"]
    assert r["sliding"]["slowest_eigenvalue"]["real"] > 0, r["sliding"]
    assert not r["passed"]
    motor = check_scenario(shipped, audit=False)
    assert motor["hurwitz"] and motor["hurwitz_sliding"] is True, motor["sliding"]
    assert motor["sliding"]["slowest_eigenvalue"]["real"] < 0, motor["sliding"]
    # A motor-side PD hold on the same arm is stable sliding too.
    ok = check_scenario(load_scenario(scenarios_dir() / "centauro_arm_hold.yaml"), audit=False)
    assert ok["hurwitz"] and ok["hurwitz_sliding"] is True, ok["sliding"]
    # No Coulomb friction: no sliding linearization, none needed.
    sj = check_scenario(load_scenario(scenarios_dir() / "single_joint_step.yaml"), audit=False)
    assert sj["sliding"] is None and sj["hurwitz_sliding"] is None


def test_robot_map_reaches_plant_and_controller():
    from ej_drake.analysis.loop import build_analysis_loop

    loaded = load_scenario(scenarios_dir() / "centauro_arm_hold.yaml")
    built = build_analysis_loop(loaded, "link_velocity", robot_map=lambda r: r.without_coulomb())
    assert not built.plant.robot.has_coulomb
    assert np.all(built.controller_model.motor_coulomb == 0)
    assert build_analysis_loop(loaded, "link_velocity").plant.robot.has_coulomb


def test_energy_audit_rejects_a_wrong_storage():
    """Plant energy alone (without the PD's virtual spring) is not a storage."""
    loaded = load_scenario(scenarios_dir() / "single_joint_step.yaml")
    wrong = StorageFunction(lambda built, ctx: built.plant.energy(ctx), reference="plant only")
    audit = audit_energy(loaded, wrong, np.array([1.0]), duration=1.0)
    assert not audit.holds and audit.relative_violation > 1e-2, audit


def test_cli_check_writes_json_and_markdown(tmp_path, capsys):
    out = tmp_path / "neg"
    rc = main(["check", "negative/hand_arm_hold_position_port.yaml", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    data = json.loads((out / "check.json").read_text())
    for key in (
        "hurwitz",
        "slowest_eigenvalue",
        "hurwitz_sliding",
        "passive_sdp",
        "passive_frequency",
        "energy_margin",
        "passed",
    ):
        assert key in data, key
    md = (out / "check.md").read_text()
    assert "| hand_arm_hold_position_port |" in md, md
    assert (
        main(
            [
                "check",
                "negative/hand_arm_hold_position_port.yaml",
                "--out",
                str(out),
                "--strict",
                "--no-audit",
            ]
        )
        == 1
    )


def test_cli_check_bad_port_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        (scenarios_dir() / "single_joint_step.yaml").read_text() + "check: {port: torque}\n"
    )
    assert main(["check", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "check.port" in err and len(err.strip().splitlines()) == 1, err


# -- storage functions of the papers' controllers ------------------------------------------
def _keppler_constant_hold(**controller):
    import dataclasses

    loaded = load_scenario(scenarios_dir() / "keppler_hold.yaml")
    c = dataclasses.replace(loaded.scenario.controller, damping="constant", **controller)
    sc = dataclasses.replace(loaded.scenario, controller=c, control_period=0.0, saturate=False)
    return dataclasses.replace(loaded, scenario=sc)


def test_keppler_storage_audit_passes_under_its_assumption_and_rejects_a_wrong_one():
    """S = (27) + (28) with supply q~dot^T tau_ext (31) on a constant-damping hold:
    exact (within integration error) for the audit-only controller given tau_ext
    (Keppler's assumption); dropping the motor-side K_P potential is rejected."""
    import dataclasses

    from ej_drake.analysis.energy import STORAGE_FUNCTIONS
    from ej_drake.analysis.storage import keppler_storage
    from ej_drake.controllers.keppler import KepplerPb
    from ej_drake.controllers.keppler.closed_loop import closed_loop_point

    S = STORAGE_FUNCTIONS[KepplerPb]
    assert S.port == "tracking_error_velocity" and S.along_trajectory
    known = _keppler_constant_hold(known_external_torque=True)
    amps = np.full(4, 5.0)
    ok = audit_energy(known, S, amps, duration=0.3)
    assert ok.holds and ok.relative_violation < 1e-4, ok

    def wrong(built, ctx):
        p = closed_loop_point(built, ctx)
        _, terms, _ = p.terms()
        return keppler_storage(built, ctx) - 0.5 * float(terms.eta @ p.ctrl.KP @ terms.eta)

    bad = audit_energy(known, dataclasses.replace(S, storage=wrong), amps, duration=0.3)
    assert not bad.holds and bad.relative_violation > 1e-2, bad


def test_giusti_storage_nonincreasing_on_exact_idpb_hold():
    """V = 1/2 r^T M r on ID/PB with the model's own derivatives, measured friction,
    no payload, tau_ext = 0: (13), V_dot = -r^T Lambda r <= 0; -V is rejected."""
    import dataclasses

    from ej_drake.analysis.energy import STORAGE_FUNCTIONS
    from ej_drake.controllers.giusti import FwdIdPb, IdPb
    from ej_drake.trajectories import Hold

    assert STORAGE_FUNCTIONS[FwdIdPb].storage is STORAGE_FUNCTIONS[IdPb].storage
    loaded = load_scenario(scenarios_dir() / "giusti_payload_idpb.yaml")
    c = dataclasses.replace(loaded.scenario.controller, derivatives="model", friction="measured")
    sc = dataclasses.replace(
        loaded.scenario,
        payload=None,
        sensor_noise=None,
        control_period=0.0,
        controller=c,
        trajectory=Hold(positions=[0.0, 0.3927, 0.0, 0.5, 0.0, 0.3, 0.0]),
        initial_offset=[0.01] * 7,
    )
    exact = dataclasses.replace(loaded, scenario=sc)
    S = STORAGE_FUNCTIONS[IdPb]
    a = audit_energy(exact, S, np.zeros(7), duration=0.2)
    assert a.holds and a.scale > 0, a

    # A decaying transient makes many functions decrease (r without its jerk term
    # does too), so the negative here is the sign-flipped storage -V: it must fail.
    bad = audit_energy(
        exact,
        dataclasses.replace(S, storage=lambda b, c: -S.storage(b, c)),
        np.zeros(7),
        duration=0.2,
    )
    assert not bad.holds and bad.relative_violation > 0.5, bad


def test_analysis_copy_makes_the_estimator_continuous():
    """The sampled Kalman filter becomes its continuous-time equivalent (same poles
    as (log z) / T), so the Giusti loops linearize instead of being refused."""
    from ej_drake.analysis.loop import analysis_scenario, continuous_estimator
    from ej_drake.estimation.kalman import KinematicKalman, make_kinematic_kalman

    d = KinematicKalman(period=0.001, lowpass_cutoff=0.0)
    z = np.log(np.linalg.eigvals(make_kinematic_kalman(d, 1, 1).A()).astype(complex)) / 0.001
    c = np.linalg.eigvals(make_kinematic_kalman(continuous_estimator(d), 1, 1).A())
    np.testing.assert_allclose(np.sort_complex(c), np.sort_complex(z), rtol=1e-4)
    loaded = load_scenario(scenarios_dir() / "giusti_fast_fwd_idpb.yaml")
    a = analysis_scenario(loaded)
    assert a.scenario.estimator.period == 0.0 and loaded.scenario.estimator.period > 0
    built = build_scenario(a, control_period=0.0)
    ctx = built.diagram.CreateDefaultContext()
    assert ctx.num_discrete_state_groups() == 0


def test_large_models_skip_the_sdp_with_a_reason():
    """A reduced model with more than SDP_MAX_STATES states is not sent to the SDP
    solver (its cost grows like states^6): no certificate, a verdict that says why,
    and the frequency-domain test still runs."""
    from ej_drake.analysis import passivity as pa

    n = pa.SDP_MAX_STATES + 5  # n decoupled first-order lags: nothing to reduce
    A = -np.diag(np.linspace(1.0, 10.0, n))
    res = pa.passivity(A, np.eye(n), np.eye(n), np.eye(n))  # 1/(s + a_i) + 1: passive
    assert res.sdp.states > pa.SDP_MAX_STATES
    assert not res.sdp.passive and res.sdp.status == "not solved (too many states)"
    assert "not decided" in res.sdp.verdict and str(pa.SDP_MAX_STATES) in res.sdp.verdict
    assert res.frequency.passive is True
