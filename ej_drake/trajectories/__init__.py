"""Desired trajectories with derivatives to 4th order (port ``desired``, 5n).

* Septic via-point trajectories (Giusti App. A, Tables II-IV):
  :func:`septic_via_point_trajectory`, :func:`desired_source_from_trajectory`.
* Ott's reference filter 1/(s^2 + 2 s + 1): :class:`FilteredStepSource`
  (analytic step response, float/AutoDiffXd) and :func:`ReferenceFilter`
  (LinearSystem on any input).
* Scenario dataclasses :class:`ViaPoints`, :class:`ViaPointsFile`,
  :class:`FilteredStep`, :class:`Hold` and :func:`make_trajectory_source`.
"""

from ej_drake.scalars import float_classes

from .filters import (
    FilteredStepSource_,
    ReferenceFilter,
    filtered_step_desired,
    reference_filter_matrices,
    second_order_step_response,
    set_reference_filter_state,
)
from .septic import (
    SEPTIC_COEFFS,
    evaluate_desired,
    septic_blend,
    septic_segment_coefficients,
    septic_via_point_trajectory,
)
from .sources import DESIRED_ORDER, DESIRED_PORT, desired_source_from_trajectory, hold_source
from .specs import (
    DEFAULT_HOLD_AFTER,
    FilteredStep,
    Hold,
    TrajectoryInfo,
    TrajectorySpec,
    ViaPoints,
    ViaPointsFile,
    default_trajectory,
    load_via_points_file,
    make_trajectory_source,
    resolve_data_file,
)

__all__ = [
    "SEPTIC_COEFFS",
    "septic_blend",
    "septic_segment_coefficients",
    "septic_via_point_trajectory",
    "evaluate_desired",
    "DESIRED_PORT",
    "DESIRED_ORDER",
    "desired_source_from_trajectory",
    "hold_source",
    "second_order_step_response",
    "filtered_step_desired",
    "FilteredStepSource",
    "FilteredStepSource_",
    "ReferenceFilter",
    "reference_filter_matrices",
    "set_reference_filter_state",
    "ViaPoints",
    "ViaPointsFile",
    "FilteredStep",
    "Hold",
    "TrajectorySpec",
    "default_trajectory",
    "TrajectoryInfo",
    "make_trajectory_source",
    "load_via_points_file",
    "resolve_data_file",
    "DEFAULT_HOLD_AFTER",
]


# The float class, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(globals(), FilteredStepSource=FilteredStepSource_)
