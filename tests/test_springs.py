"""Springs: Keppler (3)-(5), Assumption 1, inverse psi^-1, AutoDiffXd, factory."""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd

from ej_drake.robot.spec import Cubic, Fsj, Linear, make_spring
from ej_drake.springs import (
    FSJ_C3,
    FSJ_MAX_TORQUE,
    FSJ_SIGMA_MAX,
    CubicSpring,
    FsjSpring,
    LinearSpring,
    ScaledSpring,
    Spring,
    fsj_k0,
)

SIGMAS_DEG = [0.0, 2.5, 5.0, 7.5, 10.0]


def all_springs():
    springs = [LinearSpring(6000.0, max_torque=147.0), LinearSpring(100.0, max_deflection=0.3)]
    springs += [FsjSpring(math.radians(s)) for s in SIGMAS_DEG]
    springs += [CubicSpring(300.0, 1e4, max_deflection=0.4)]
    # softening, accepted on a working range inside phi* = sqrt(k1 / (3 |k3|)) = 0.408 rad
    springs += [CubicSpring(100.0, -200.0, max_deflection=0.35)]
    springs += [FsjSpring(math.radians(5.0)).scaled(f) for f in (10.0, 100.0, 1000.0)]
    springs += [ScaledSpring(FsjSpring(math.radians(7.5)), 10.0)]
    return springs


def dense_grid(spring, num=4001):
    d = spring.max_deflection
    g = np.linspace(-d, d, num)
    # the extremes and values near zero, down to tiny deflections
    tiny = np.array([1e-300, 1e-200, 1e-12, 1e-9, 1e-6, 1e-3]) * d
    return np.concatenate([g, tiny, -tiny, [d, -d]])


@pytest.mark.parametrize("spring", all_springs(), ids=repr)
def test_inverse_round_trip_whole_range(spring):
    phi = dense_grid(spring)
    back = spring.deflection(spring.torque(phi))
    np.testing.assert_allclose(
        back, phi, rtol=1e-12, atol=0, err_msg=f"{spring!r}: psi^-1(psi(phi)) != phi"
    )
    # and the other way round over the whole torque range, scalar path too
    tau = np.linspace(-spring.max_torque, spring.max_torque, 1001)
    np.testing.assert_allclose(
        spring.torque(spring.deflection(tau)),
        tau,
        rtol=1e-12,
        atol=1e-13 * spring.max_torque,
        err_msg=f"{spring!r}: psi(psi^-1(tau)) != tau",
    )
    for t in [spring.max_torque, -0.3 * spring.max_torque, 1e-10]:
        phi_s = spring.deflection(float(t))
        assert isinstance(phi_s, float), f"{spring!r}: scalar deflection not a float"
        np.testing.assert_allclose(
            spring.torque(phi_s), t, rtol=1e-13, err_msg=f"{spring!r}: scalar inverse at tau = {t}"
        )


def test_inverse_far_outside_working_range():
    s = FsjSpring(math.radians(5.0))
    for tau in [1e3, -1e5, 1e8, 1e-300, -1e-250]:
        phi = s.deflection(tau)
        np.testing.assert_allclose(
            s.torque(phi), tau, rtol=1e-14, err_msg=f"cubic inverse at tau = {tau}"
        )


def test_generic_newton_inverse_matches_closed_form():
    s = FsjSpring(math.radians(2.5))
    tau = np.linspace(-3 * s.max_torque, 3 * s.max_torque, 301)
    generic = Spring._deflection_float(s, tau)
    np.testing.assert_allclose(
        generic,
        s.deflection(tau),
        rtol=2e-15,
        atol=1e-300,
        err_msg="safeguarded Newton vs closed-form cubic inverse",
    )


@pytest.mark.parametrize("spring", all_springs(), ids=repr)
def test_autodiff_deflection_derivative_is_inverse_stiffness(spring):
    for frac in [-1.0, -0.5, 0.0, 1e-7, 0.3, 1.0]:
        tau_val = frac * spring.max_torque
        tau = AutoDiffXd(tau_val, np.array([1.0, -2.0]))
        phi = spring.deflection(tau)
        assert isinstance(phi, AutoDiffXd), f"{spring!r}: AutoDiffXd in, {type(phi)} out"
        np.testing.assert_allclose(
            phi.value(),
            spring.deflection(tau_val),
            rtol=1e-15,
            atol=1e-300,
            err_msg=f"{spring!r}: AD value at {tau_val}",
        )
        k = spring.stiffness(phi.value())
        np.testing.assert_allclose(
            phi.derivatives(),
            np.array([1.0, -2.0]) / k,
            rtol=1e-12,
            err_msg=f"{spring!r}: d psi^-1/d tau != 1/kappa at {tau_val}",
        )
    # object arrays elementwise
    arr = np.array(
        [
            AutoDiffXd(0.1 * spring.max_torque, np.array([1.0])),
            AutoDiffXd(-0.2 * spring.max_torque, np.array([1.0])),
        ],
        dtype=object,
    )
    out = spring.deflection(arr)
    assert out.dtype == object and out.shape == (2,)


@pytest.mark.parametrize("spring", all_springs(), ids=repr)
def test_derivatives_against_finite_differences(spring):
    d = spring.max_deflection
    phi = np.linspace(-0.95 * d, 0.95 * d, 37)
    h = 1e-5 * d
    pairs = [
        (spring.torque, spring.stiffness, "kappa = dpsi/dphi"),
        (spring.stiffness, spring.stiffness_derivative, "dkappa/dphi"),
        (spring.stiffness_derivative, spring.stiffness_second_derivative, "d2kappa/dphi2"),
        (spring.potential, spring.torque, "dU/dphi = psi (Keppler (3))"),
    ]
    for f, df, what in pairs:
        fd = (np.asarray(f(phi + h)) - np.asarray(f(phi - h))) / (2 * h)
        scale = np.max(np.abs(np.asarray(df(phi)) * np.ones_like(phi))) + 1e-300
        np.testing.assert_allclose(
            np.asarray(df(phi)) * np.ones_like(phi),
            fd,
            rtol=1e-7,
            atol=1e-8 * scale,
            err_msg=f"{spring!r}: {what}",
        )
    assert spring.potential(0.0) == 0.0, f"{spring!r}: U(0) != 0"


@pytest.mark.parametrize("spring", all_springs(), ids=repr)
def test_autodiff_through_torque_gives_stiffness(spring):
    phi = AutoDiffXd(0.37 * spring.max_deflection, np.array([1.0]))
    for f, df in [
        (spring.torque, spring.stiffness),
        (spring.stiffness, spring.stiffness_derivative),
        (spring.stiffness_derivative, spring.stiffness_second_derivative),
    ]:
        y = f(phi)
        np.testing.assert_allclose(
            y.derivatives()[0],
            float(df(phi.value())),
            rtol=1e-13,
            err_msg=f"{spring!r}: AutoDiffXd derivative of {f.__name__}",
        )


@pytest.mark.parametrize("spring", all_springs(), ids=repr)
def test_assumption_1_and_working_range(spring):
    g = spring.working_range_grid(2001)
    k = np.asarray(spring.stiffness(g)) * np.ones_like(g)
    assert spring.min_stiffness > 0
    np.testing.assert_allclose(
        k.min(), spring.min_stiffness, rtol=1e-9, err_msg=f"{spring!r}: min_stiffness"
    )
    np.testing.assert_allclose(
        k.max(), spring.max_stiffness, rtol=1e-9, err_msg=f"{spring!r}: max_stiffness"
    )
    np.testing.assert_allclose(
        spring.torque(spring.max_deflection),
        spring.max_torque,
        rtol=1e-12,
        err_msg=f"{spring!r}: max_torque = psi(max_deflection)",
    )
    U = spring.potential(g)
    assert np.all(U[g != 0] > 0), f"{spring!r}: U not positive definite"
    assert spring.check_assumption_1() > 0


def test_fsj_family_numbers():
    np.testing.assert_allclose(
        [fsj_k0(math.radians(s)) for s in SIGMAS_DEG],
        [800.0, 400.0, 200.0, 100.0, 50.0],
        rtol=1e-12,
        err_msg="geometric sigma -> k0 map",
    )
    soft = FsjSpring(FSJ_SIGMA_MAX)
    np.testing.assert_allclose(
        soft.max_deflection, 0.26, rtol=1e-12, err_msg="softest max deflection"
    )
    np.testing.assert_allclose(FSJ_MAX_TORQUE, 67.4856, rtol=1e-12, err_msg="max torque")
    mid = FsjSpring(math.radians(5.0))
    assert mid.k0 == pytest.approx(200.0) and mid.c3 == FSJ_C3
    # stiffer settings deflect less under the same torque (Keppler Fig. 1c ordering)
    defl = [FsjSpring(math.radians(s)).deflection(50.0) for s in SIGMAS_DEG]
    assert np.all(np.diff(defl) > 0), defl


def test_invalid_springs_name_the_parameter():
    with pytest.raises(ValueError, match=r"k3 = -100.*non-convex.*phi = \+/-0\.8\d* rad"):
        CubicSpring(200.0, -100.0)
    with pytest.raises(ValueError, match=r"k3 = -2000.*\|phi\| <= 0\.3 rad.*phi = \+/-0\.129"):
        make_spring(Cubic(linear=100.0, cubic=-2000.0, max_deflection=0.3))
    with pytest.raises(ValueError, match=r"Assumption 1"):
        make_spring(Cubic(linear=100.0, cubic=-2000.0, max_deflection=0.3))
    with pytest.raises(ValueError, match=r"peak torque"):
        CubicSpring(100.0, -200.0, max_deflection=0.35).deflection(30.0)
    with pytest.raises(ValueError, match=r"stiffness = -5"):
        LinearSpring(-5.0)
    with pytest.raises(ValueError, match=r"stiffness = 0"):
        LinearSpring(0.0)
    with pytest.raises(ValueError, match=r"k1 = -1.*phi = 0 rad"):
        CubicSpring(-1.0, 10.0)
    with pytest.raises(ValueError, match=r"sigma = .*\[0, 0\.174533\] rad = \[0, 10\] deg"):
        FsjSpring(math.radians(11.0))
    with pytest.raises(ValueError, match=r"sigma"):
        FsjSpring(-0.01)
    with pytest.raises(ValueError, match=r"factor"):
        FsjSpring(0.0).scaled(-1.0)
    with pytest.raises(ValueError, match=r"sigma"):
        make_spring(Fsj(sigma=1.0))
    with pytest.raises(ValueError, match=r"stiffness"):
        make_spring(Linear(stiffness=0.0))


def test_factory_and_scaling():
    s = make_spring(Linear(stiffness=6000.0))
    assert isinstance(s, LinearSpring) and s.stiffness_constant == 6000.0
    f = make_spring(Fsj())
    assert isinstance(f, FsjSpring) and f.k0 == pytest.approx(200.0)
    assert make_spring(f) is f
    c = make_spring(Cubic(linear=100.0, cubic=2000.0, max_deflection=0.2))
    assert isinstance(c, CubicSpring) and c.max_deflection == 0.2 and c.min_stiffness == 100.0
    with pytest.raises(TypeError):
        make_spring("Linear")
    for factor in (10.0, 100.0, 1000.0):
        sc = f.scaled(factor)
        phi = np.linspace(-f.max_deflection, f.max_deflection, 11)
        np.testing.assert_allclose(
            sc.torque(phi), factor * f.torque(phi), rtol=1e-14, err_msg=f"scaled({factor}) torque"
        )
        assert sc.max_deflection == pytest.approx(f.max_deflection)
        assert sc.max_torque == pytest.approx(factor * f.max_torque)
        assert sc.min_stiffness == pytest.approx(factor * f.min_stiffness)
    np.testing.assert_allclose(
        ScaledSpring(f, 3.0).scaled(2.0).torque(0.1),
        6.0 * f.torque(0.1),
        rtol=1e-14,
        err_msg="scaled of scaled",
    )


def test_array_and_type_preservation():
    f = FsjSpring(math.radians(5.0))
    phi = np.linspace(-0.1, 0.1, 5)
    for m in (
        f.torque,
        f.stiffness,
        f.stiffness_derivative,
        f.stiffness_second_derivative,
        f.potential,
    ):
        assert np.shape(m(phi)) == (5,), m.__name__
        assert isinstance(m(AutoDiffXd(0.1, np.array([1.0]))), AutoDiffXd), m.__name__
    lin = LinearSpring(10.0)
    assert np.shape(lin.stiffness(phi)) == (5,)
    assert math.isinf(lin.max_deflection)


def test_transmission_terms_one_source_for_every_scalar():
    """The cubic spring's psi, kappa, dkappa, psi^-1 and the motor side's tau_e and
    friction: the numba twins equal the generic functions on floats (bit for bit but
    for tanh's last bit), and
    the generic functions take AutoDiffXd (derivatives by the chain rule) and
    symbolic Expressions (the discrete plant's Coulomb system)."""
    from pydrake.symbolic import Variable

    from ej_drake.springs import motor_side as ms
    from ej_drake.springs import polynomial as pl

    rng = np.random.default_rng(4)
    for k1, k3 in [(200.0, 3100.0), (100.0, -200.0), (6000.0, 0.0)]:
        for phi in rng.uniform(-0.3, 0.3, 20):
            for name in ("cubic_torque", "cubic_stiffness", "cubic_stiffness_derivative"):
                f, f_nb = getattr(pl, name), getattr(pl, name + "_nb")
                assert f(phi, k1, k3) == f_nb(phi, k1, k3), (name, k1, k3, phi)
            tau = pl.cubic_torque(phi, k1, k3)
            assert pl.cubic_deflection(tau, k1, k3) == pytest.approx(phi, rel=1e-13, abs=1e-300)
            assert pl.cubic_deflection_nb(tau, k1, k3) == pytest.approx(phi, rel=1e-13, abs=1e-300)
    assert math.isnan(pl.cubic_deflection_nb(30.0, 100.0, -200.0)), "beyond the peak torque"
    assert math.isnan(pl.cubic_deflection(30.0, 100.0, -200.0))
    for w in rng.uniform(-2.0, 2.0, 20):
        # tanh: numpy's and the compiled libm's may differ in the last bit
        f, f_nb = (
            ms.smoothed_friction(w, 0.3, 2.0, 0.05),
            ms.smoothed_friction_nb(w, 0.3, 2.0, 0.05),
        )
        assert f == pytest.approx(f_nb, rel=1e-15, abs=0)
        tr = ms.transmitted_torque(1.5, w, 0.05)
        assert tr == ms.transmitted_torque_nb(1.5, w, 0.05) == 1.5 + 0.05 * w
    w_ad = AutoDiffXd(0.02, np.array([1.0]))
    f_ad = ms.smoothed_friction(w_ad, 0.3, 2.0, 0.05)
    assert f_ad.value() == pytest.approx(0.3 * 0.02 + 2.0 * math.tanh(0.4), rel=1e-15)
    slope = 0.3 + (2.0 / 0.05) * (1.0 - math.tanh(0.4) ** 2)
    assert f_ad.derivatives()[0] == pytest.approx(slope, rel=1e-14)
    x = Variable("x")
    e = ms.smoothed_friction(x, 0.0, 2.0, 0.05)
    assert e.Evaluate({x: 0.02}) == pytest.approx(2.0 * math.tanh(0.4), rel=1e-15)
    psi_ad = pl.cubic_torque(AutoDiffXd(0.1, np.array([1.0])), 200.0, 3100.0)
    assert psi_ad.derivatives()[0] == pytest.approx(pl.cubic_stiffness(0.1, 200.0, 3100.0))
