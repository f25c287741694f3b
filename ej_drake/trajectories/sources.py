"""Trajectory sources with the port contract output ``desired`` (5n).

``desired`` = [q_d; qd_d; qdd_d; q3_d; q4_d] (rad, rad/s, rad/s^2, rad/s^3,
rad/s^4), the port contract of docs/port_contract.md.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

__all__ = ["DESIRED_PORT", "DESIRED_ORDER", "desired_source_from_trajectory", "hold_source"]

#: Name of the trajectory output port.
DESIRED_PORT = "desired"
#: Highest derivative in ``desired`` (q4).
DESIRED_ORDER = 4


def desired_source_from_trajectory(pp: PiecewisePolynomial, name: str = "trajectory") -> Diagram:
    """A Diagram around Drake's ``TrajectorySource(pp, output_derivative_order=4)``
    whose one output port is named ``desired`` (5n, n = pp.rows()).

    All C++; converts to AutoDiffXd (Drake refuses gradients w.r.t. time: an
    AutoDiffXd context time must carry no derivatives; Linearize is fine). At a
    break the derivatives are the right-hand values (the septic's 4th
    derivative jumps at via points). Past the end of ``pp`` the output is that
    of the end point (Drake clamps time).
    """
    if pp.cols() != 1:
        raise ValueError(f"desired_source_from_trajectory: pp must be n x 1, got {pp.cols()} cols")
    builder = DiagramBuilder()
    src = builder.AddSystem(TrajectorySource(pp, output_derivative_order=DESIRED_ORDER))
    src.set_name("trajectory_source")
    builder.ExportOutput(src.get_output_port(), DESIRED_PORT)
    diagram = builder.Build()
    diagram.set_name(name)
    return diagram


def hold_source(positions, name: str = "hold") -> Diagram:
    """Constant ``desired`` = [positions; 0; 0; 0; 0] (5n), a C++ ConstantVectorSource
    in a Diagram exporting ``desired``."""
    q = np.asarray(positions, dtype=float).reshape(-1)
    builder = DiagramBuilder()
    src = builder.AddSystem(ConstantVectorSource(np.concatenate([q, np.zeros(4 * q.size)])))
    src.set_name("hold_source")
    builder.ExportOutput(src.get_output_port(), DESIRED_PORT)
    diagram = builder.Build()
    diagram.set_name(name)
    return diagram
