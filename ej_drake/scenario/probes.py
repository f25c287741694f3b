"""Quantities of the running loop that a scenario samples (its ``probes:`` key).

``probes: [{quantity: storage, every: 10}]`` samples the controller's storage
function S (the one its registry entry declares for the energy audit, e.g.
Keppler's S = (27) + (28), Giusti's V = 1/2 r^T M r) every 10 control periods of
the run; ``plant_energy`` samples the simulated plant's total energy (J: link
and rotor kinetic, gravity and spring potentials). A probe is sampled at
t_0 + k * every * h (h the control period, or the log period under continuous
control): instants at which the integrator stops anyway (a sampled controller's
update, a log sample), so probing does not change the run. The samples come back
in ``RunLog.probes`` ({quantity: (t (K,), values (K,))}) and in ``run.npz``
(``probe_<quantity>`` and ``probe_<quantity>_t``).
"""

# No ``from __future__ import annotations``: pydrake's YAML loader reads the
# dataclass field types.

import dataclasses
from typing import Callable, Dict

__all__ = ["PROBES", "Probe", "check_probes", "probe_function", "probe_times"]


@dataclasses.dataclass
class Probe:
    """One sampled quantity (module docstring)."""

    #: One of :data:`PROBES`: ``storage`` or ``plant_energy``.
    quantity: str = "storage"
    #: Sample every this many control periods (log periods when continuous); >= 1.
    every: int = 1


def _storage(built, context) -> float:
    from ej_drake.controllers.registry import controller_entry

    entry = controller_entry(type(built.scenario.controller))
    return float(entry.storage.storage(built, context))


def _plant_energy(built, context) -> float:
    return float(built.plant.energy(context))


#: quantity -> f(built, root context) -> float.
PROBES: Dict[str, Callable] = {"storage": _storage, "plant_energy": _plant_energy}


def check_probes(probes, where) -> None:
    """Check the ``probes`` entries of the scenario file ``where``."""
    from ej_drake.errors import ScenarioError

    for i, p in enumerate(probes):
        if p.quantity not in PROBES:
            raise ScenarioError(
                f"unknown quantity '{p.quantity}'",
                file=where,
                key=f"probes[{i}].quantity",
                allowed="one of " + ", ".join(PROBES),
            )
        if not (isinstance(p.every, int) and p.every >= 1):
            raise ScenarioError(
                f"must be a whole number >= 1, got {p.every}", file=where, key=f"probes[{i}].every"
            )


def probe_function(probe: Probe, built) -> Callable:
    """f(root context) -> float of one probe of a built scenario; ScenarioError (one
    line) when the scenario cannot give it (a storage probe on a controller whose
    registry entry declares no storage function)."""
    if probe.quantity == "storage":
        from ej_drake.controllers.registry import controller_entry
        from ej_drake.errors import ScenarioError

        entry = controller_entry(type(built.scenario.controller))
        if entry is None or entry.storage is None:
            raise ScenarioError(
                f"the controller {type(built.scenario.controller).__name__} declares no "
                "storage function to probe",
                file=built.loaded.path or built.loaded.name,
                key="probes",
            )
    fn = PROBES[probe.quantity]
    return lambda context: fn(built, context)


def probe_times(probes, start: float, end: float, period: float) -> list:
    """The sorted union of every probe's sample times in [start, end] (s)."""
    import numpy as np

    times = set()
    n = int(np.floor((end - start) / period + 1e-9))
    for p in probes:
        # k h with k a whole number of periods (as Drake's periodic events).
        times.update(float(start + k * period) for k in range(0, n + 1, p.every))
    return sorted(times)
