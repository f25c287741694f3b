"""What the Giusti experiment (:mod:`ej_drake.papers.giusti.experiment`) and its readings
diagnostic (:mod:`ej_drake.papers.giusti.readings`) share: a shipped loop with
the controller law switched (:func:`variant`) and the rightmost eigenvalue of a
loop's continuous counterpart (:func:`worst_mode`). Both modules import this one;
it imports neither."""

from __future__ import annotations

import dataclasses

import numpy as np

from ej_drake.controllers import giusti as gm

__all__ = ["LAWS", "variant", "worst_mode"]

#: The laws a variant can switch to (name -> controller spec class); all take the
#: fields of :class:`ej_drake.controllers.giusti.config.IdPb`.
LAWS = {"pdfc": gm.Pdfc, "idpb": gm.IdPb, "fwd_idpb": gm.FwdIdPb, "id": gm.ClassicalId}


def variant(loaded, law: str, controller=None, **changes):
    """``loaded`` with the controller law switched to ``law`` (a key of :data:`LAWS`;
    the gains kept), the controller fields in the dict ``controller`` changed, and
    the other fields changed by ``changes`` (keywords of
    :func:`ej_drake.scenario.changes.with_changes`, e.g. ``payload__mass=4.0``).
    PDFC reads no derivatives: its ``derivatives`` is set to ``model``."""
    from ej_drake.scenario.changes import with_changes

    current = loaded.scenario.controller
    fields = {f.name: getattr(current, f.name) for f in dataclasses.fields(gm.IdPb)}
    fields.update(controller or {})
    spec = LAWS[law](**fields)
    if law == "pdfc":
        spec = dataclasses.replace(spec, derivatives="model")
    return with_changes(loaded, controller=spec, **changes)


def worst_mode(loaded, sliding=False, plant_robot=None):
    """``(Re, |Im|)`` of the rightmost eigenvalue of the continuous counterpart of the
    closed loop, linearized at the start state (t = 0, at rest on q_d(0)). The
    counterpart is ``ej-drake check``'s (:func:`ej_drake.analysis.loop.analysis_scenario`):
    control_period 0, no sensor noise, the sampled Kalman filter replaced by its
    continuous-time equivalent (same poles up to O(T)).

    At rest the plant's smoothed Coulomb friction beta_c tanh(w / w_c) has the
    slope beta_c / w_c (640 Nms/rad on joints 1-4), which locks the motors in the
    linearization; while a motor slides that slope is zero. ``sliding=True``
    linearizes the plant without the Coulomb term (the controller unchanged): the
    loop as it is during a motion. ``plant_robot`` (a Robot -> Robot map) alters
    the simulated robot further, after the Coulomb term is removed (the
    sensitivity diagnostic)."""
    from pydrake.systems.framework import InputPortSelection, OutputPortSelection
    from pydrake.systems.primitives import Linearize

    from ej_drake.analysis.loop import analysis_scenario
    from ej_drake.scenario import build_scenario

    def simulated(robot):
        robot = robot.without_coulomb() if sliding else robot
        return plant_robot(robot) if plant_robot is not None else robot

    built = build_scenario(analysis_scenario(loaded), control_period=0.0, plant_robot=simulated)
    ctx = built.diagram.CreateDefaultContext()
    built.set_initial_conditions(ctx)
    # Never Linearize a mixed diagram (see docs/pydrake_pitfalls.md).
    if ctx.num_discrete_state_groups():
        raise RuntimeError("continuous counterpart still has discrete state")
    # The trajectory is at rest at t = 0, but friction feedforward and the
    # initial virtual-motor state leave residuals: linearize anyway (a Jacobian).
    lin = Linearize(
        built.diagram,
        ctx,
        InputPortSelection.kNoInput,
        OutputPortSelection.kNoOutput,
        equilibrium_check_tolerance=1e12,
    )
    eig = np.linalg.eigvals(lin.A())
    k = int(np.argmax(eig.real))
    return float(eig[k].real), float(abs(eig[k].imag))
