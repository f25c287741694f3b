"""dynamics: the rigid-body core every controller uses.

A kinematic tree read from a finalized pydrake MultibodyPlant and Taylor-mode
recursive Newton-Euler: ID, NE* (Giusti (18)-(19)), their time derivatives
(EJNEA), M, C, g, and forward-dynamics derivatives (Giusti (15)-(16)).
float64 arrays run compiled (numba) kernels; object arrays (AutoDiffXd) run
the generic path. See ``api`` for the model and conventions.

Modules: ``tree`` (model extraction), ``spatial`` (6D algebra, Taylor
series), ``rnea_generic`` / ``rnea_numba`` (the two implementations of
NE*), ``forward_numba`` (CRBA, Cholesky, forward series), ``api`` and
``forward`` (the public, dispatching functions).
"""

from .api import (
    coriolis_matrix,
    coriolis_times,
    ejnea,
    gravity,
    inverse_dynamics,
    inverse_dynamics_derivatives,
    mass_matrix,
    mass_matrix_dot,
    ne_star,
    ne_star_derivatives,
)
from .forward import (
    forward_dynamics,
    forward_dynamics_derivatives,
    forward_series,
    forward_series_partitioned,
)
from .tree import KinematicTree, build_tree

__all__ = [
    "KinematicTree",
    "build_tree",
    "ne_star",
    "inverse_dynamics",
    "ne_star_derivatives",
    "inverse_dynamics_derivatives",
    "ejnea",
    "mass_matrix",
    "mass_matrix_dot",
    "gravity",
    "coriolis_times",
    "coriolis_matrix",
    "forward_dynamics",
    "forward_dynamics_derivatives",
    "forward_series",
    "forward_series_partitioned",
]
