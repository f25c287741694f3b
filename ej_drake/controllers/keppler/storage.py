"""Keppler's storage S = (27) + (28) for the energy audit (see
:mod:`ej_drake.controllers.storage`)."""

from __future__ import annotations

from ej_drake.controllers.keppler.closed_loop import keppler_storage as _closed_loop_storage
from ej_drake.controllers.storage import StorageFunction


# -- Keppler, Lakatos, Ott, Albu-Schaeffer (CDC 2016) ---------------------------------------
def keppler_storage(built, context) -> float:
    """Keppler's S = (27) + (28) (controllers/keppler/), supply q~dot^T tau_ext (31):
    the one implementation in
    :func:`ej_drake.controllers.keppler.closed_loop.keppler_storage` (also used by
    the keppler.passivity claim), eta_dot along the plant.

    Keppler's Proposition 1 assumes the exact link acceleration and jerk in a_dot
    (18). The implemented controller computes them from the model with tau_ext = 0
    (footnote 6; tau_ext is not measured), so under an external torque the loop is
    (26) plus A^T B (a_dot_model - a_dot_true) and the audit measures how much
    energy that term injects; the audit-only ``known_external_torque`` variant
    (given tau_ext and its rate) satisfies (31) up to integration error."""
    return _closed_loop_storage(built, context)


KEPPLER_STORAGE = StorageFunction(
    keppler_storage,
    port="tracking_error_velocity",
    along_trajectory=True,
    reference="Keppler S = (27) + (28), eta_dot along the plant",
    supply="q~dot^T tau_ext (Keppler (31))",
)
