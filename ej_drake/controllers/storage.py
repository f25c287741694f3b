"""What a storage function is: :class:`StorageFunction`, and the two readings every
storage function makes of a built scenario.

Each shipped controller's package defines its storage function next to its law
(``ej_drake/controllers/<name>/storage.py``) and its entry in
:mod:`ej_drake.controllers.registry` names it: ``storage(built, context)`` gets the
BuiltScenario and the root Context of its diagram and returns S (J). The energy
audit (:func:`ej_drake.analysis.energy.audit_energy`) checks
S(t) - S(0) <= integral of y^T tau_ext along a simulation;
:mod:`ej_drake.analysis.storage` reads the storage functions from the registry.

Audit code, not part of the controller systems: a storage function reads the
built scenario (duck typed: ``built.controller``, ``built.controller_model``,
``built.plant``, ``built.source``, ``built.diagram``) at a root Context, including
the simulated plant's energy, where a controller itself only ever sees its
ports. Gains and model quantities come from the controller's public properties
(e.g. ``KepplerController.KP``, ``OttComplianceController.K_d``,
``GiustiController.kcb1``).

To give a controller a storage function: write ``def my_storage(built, context)
-> float`` and pass ``StorageFunction(my_storage, port=..., along_trajectory=...,
reference="Paper (eq)")`` as the ``storage`` of its registry entry
(:func:`ej_drake.controllers.registry.add_builder`), or call
:func:`ej_drake.analysis.storage.register_storage` for a registered controller, or
give the controller system a ``storage_function`` attribute holding one.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional

import numpy as np

__all__ = ["StorageFunction", "desired_signal", "measured_split"]


@dataclasses.dataclass
class StorageFunction:
    """A controller's storage function and the supply it is passive for.

    ``storage(built, context) -> float`` evaluates S at the root ``context`` of
    the scenario diagram ``built`` (a BuiltScenario). ``port`` names the output
    of the supply rate y^T tau_ext (see :mod:`ej_drake.analysis.loop`).
    ``along_trajectory``: False audits at the final hold (a time-invariant
    storage); True audits along the scenario's own trajectory from its initial
    conditions (a tracking storage such as Keppler's S).
    """

    storage: Callable
    port: str = "link_velocity"
    along_trajectory: bool = False
    reference: str = ""
    #: None: the supply rate is y^T tau_ext for ``port``. Else
    #: ``supply_rate(built, context, tau, tau_dot, tau_ddot) -> float`` (W), with
    #: tau_ext and its first two time derivatives at ``context`` (e.g. Giusti's
    #: r^T (K J^-1 tau_ext + tau_ext_ddot)); integrated by the trapezoid rule.
    supply_rate: Optional[Callable] = None
    #: What the supply is, for the report.
    supply: str = ""


def desired_signal(built, context) -> np.ndarray:
    """The trajectory source's ``desired`` output at the root ``context``."""
    src_ctx = built.source.GetMyContextFromRoot(context)
    return np.asarray(built.source.GetOutputPort("desired").Eval(src_ctx), float)


def measured_split(built, context):
    """(q, theta, qd, theta_dot) of the plant's ``measured_state`` at the root
    ``context``, split by the controller's model."""
    plant_ctx = built.plant.diagram.GetMyContextFromRoot(context)
    x = built.plant.diagram.GetOutputPort("measured_state").Eval(plant_ctx)
    return built.controller_model.split_measured(np.asarray(x, float))
