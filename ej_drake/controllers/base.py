"""The port contract every controller follows (docs/port_contract.md).

A controller is a direct-feedthrough LeafSystem with inputs ``measured_state``
[q_m; theta; v_m; theta_dot] (2(n_m + n_e)) and ``desired`` [q_d; qd_d; qdd_d;
q3_d; q4_d] (5 n_m), optionally ``derivative_estimate`` [qdd; q3] (2 n_m), and
the output ``motor_torque`` (n_m, Nm). :func:`declare_contract_ports` declares
them the same way for every controller; sampling (ZeroOrderHold) and
saturation are added by the scenario builder, not here.
"""

from __future__ import annotations

from pydrake.systems.framework import BasicVector_


def declare_contract_ports(system, T, model, calc, derivative_estimate: bool = False):
    """Declare the contract's ports on ``system`` (a LeafSystem_[T]).

    Stores the port objects as ``system._measured_port``, ``system._desired_port``
    (and ``system._estimate_port``); ``calc(context, output)`` computes the
    motor torque. ``calc=None`` leaves ``motor_torque`` to the system (a controller
    that samples itself outputs its held torque from its own discrete state).
    """
    n_m = model.n_measured
    system._measured_port = system.DeclareVectorInputPort(
        "measured_state", BasicVector_[T](model.measured_state_size)
    )
    system._desired_port = system.DeclareVectorInputPort("desired", BasicVector_[T](5 * n_m))
    if derivative_estimate:
        system._estimate_port = system.DeclareVectorInputPort(
            "derivative_estimate", BasicVector_[T](2 * n_m)
        )
    if calc is not None:
        system.DeclareVectorOutputPort("motor_torque", n_m, calc)


def read_only(array):
    """A read-only view of ``array`` (a controller's gain or model array handed out
    by a public property: the caller sees the values the controller uses and
    cannot change them)."""
    import numpy as np

    view = np.asarray(array).view()
    view.flags.writeable = False
    return view
