"""Ott, Albu-Schaeffer, Hirzinger (IROS 2006): Cartesian compliance on an
unmeasured flexible base. ``PAPER`` is its reproduction (:mod:`.experiment`: the
runs and claims; :mod:`.setup`: what they share; :mod:`.figures`: Figs. 4-9)."""

from ej_drake.papers.ott import experiment
from ej_drake.papers.paper import Paper

PAPER = Paper(
    name="ott",
    title=experiment.TITLE,
    run=experiment.run_ott,
    model=experiment.MODEL,
    summary=experiment.summary,
    replays=experiment.replays,
)
