"""Keppler, Lakatos, Ott, Albu-Schaeffer (CDC 2016): elastic structure preserving
control with nonlinear springs. ``PAPER`` is its reproduction (:mod:`.experiment`:
the runs and claims; :mod:`.setup`: what they share; :mod:`.observer`: the
momentum-observer study; :mod:`.figures`: Figs. 4-5)."""

from ej_drake.papers.keppler import experiment
from ej_drake.papers.paper import Paper

PAPER = Paper(
    name="keppler",
    title=experiment.TITLE,
    run=experiment.run_keppler,
    model=experiment.MODEL,
    summary=experiment.summary,
    replays=experiment.replays,
)
