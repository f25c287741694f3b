"""Ott, Albu-Schaeffer, Hirzinger (IROS 2006): Cartesian compliance for an arm on
an unmeasured flexible base (``!OttCompliance``).

Modules: ``law`` (the scenario entry, the task and the controller system, Ott
(8)-(12)), ``assumptions`` (the contraction and convexity assumptions of Ott
Sec. III, checked on samples), ``storage`` (Ott's storage V and the potential Q).
"""

from ej_drake.controllers.ott.law import (
    OttCompliance,
    OttComplianceController_,
    OttTask,
    build_ott,
)
from ej_drake.controllers.ott.storage import (
    OTT_STORAGE,
    ott_base_estimate,
    ott_potential,
    ott_storage,
)
from ej_drake.scalars import float_classes

__all__ = [
    "OTT_STORAGE",
    "OttCompliance",
    "OttComplianceController",
    "OttComplianceController_",
    "OttTask",
    "build_ott",
    "ott_base_estimate",
    "ott_potential",
    "ott_storage",
]


# The float class, made on first use (ej_drake.scalars).
__getattr__, __dir__ = float_classes(globals(), OttComplianceController=OttComplianceController_)
