"""The baseline motor PD: compiled float path = generic path = closed form."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd

from ej_drake.controllers.baseline import MotorPdController
from ej_drake.controllers.model import ControllerModel
from ej_drake.dynamics import gravity
from ej_drake.springs.polynomial import cubic_deflection_nb


@pytest.mark.parametrize(
    "robot", ["single_joint_fsj", "hand_arm", "centauro_arm", "flexible_base_arm"]
)
def test_compiled_motor_pd_equals_generic_and_closed_form(robot):
    model = ControllerModel.from_robot(robot)
    lay = model.layout
    n_m, n_e = lay.n_measured, lay.n_elastic
    kp = np.linspace(50, 400, n_m)
    kd = np.linspace(5, 40, n_m)
    pd = MotorPdController(model, kp, kd)
    assert pd._fast is not None, f"{robot}: shipped springs should take the compiled path"
    ad = pd.ToAutoDiffXd()
    rng = np.random.default_rng(7)
    ctx, actx = pd.CreateDefaultContext(), ad.CreateDefaultContext()
    for _ in range(3):
        x = rng.uniform(-1, 1, 2 * (n_m + n_e))
        d = rng.uniform(-1, 1, 5 * n_m)
        pd.GetInputPort("measured_state").FixValue(ctx, x)
        pd.GetInputPort("desired").FixValue(ctx, d)
        fast = pd.GetOutputPort("motor_torque").Eval(ctx).copy()
        ad.GetInputPort("measured_state").FixValue(actx, [AutoDiffXd(v) for v in x])
        ad.GetInputPort("desired").FixValue(actx, [AutoDiffXd(v) for v in d])
        generic = np.array([v.value() for v in ad.GetOutputPort("motor_torque").Eval(actx)])
        # Closed form, independently: g(q_d) from the dynamics core, psi^-1 by the springs.
        q_d, qd_d = d[:n_m], d[n_m : 2 * n_m]
        g = gravity(model.tree, model.full_q(q_d))[lay.measured]
        pos, vel = x[:n_m].copy(), x[n_m + n_e : 2 * n_m + n_e].copy()
        ie = lay.elastic_in_measured
        pos[ie], vel[ie] = x[n_m : n_m + n_e], x[2 * n_m + n_e :]
        target = q_d.copy()
        target[ie] += [s.deflection(t) for s, t in zip(model.springs, g[ie])]
        expected = g + kp * (target - pos) + kd * (qd_d - vel)
        np.testing.assert_allclose(fast, expected, rtol=1e-12, atol=1e-10, err_msg=f"{robot} fast")
        np.testing.assert_allclose(generic, expected, rtol=1e-12, atol=1e-10, err_msg=f"{robot} ad")


def test_cubic_inverse_full_range():
    for k1, k3 in [(200.0, 3100.0), (50.0, 3100.0), (6000.0, 0.0)]:
        for tau in np.linspace(-70, 70, 57):
            phi = cubic_deflection_nb(tau, k1, k3)
            np.testing.assert_allclose(
                phi * (k1 + k3 * phi * phi),
                tau,
                rtol=1e-13,
                atol=1e-12,
                err_msg=f"k1={k1} k3={k3} tau={tau}",
            )
