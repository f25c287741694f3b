"""Giusti, Malzahn, Tsagarakis, Althoff (IEEE T-RO): combined inverse-dynamics /
passivity-based control of elastic-joint robots. ``PAPER`` is its reproduction
(:mod:`.experiment`: the runs and claims; :mod:`.setup`: what they share;
:mod:`.readings`: the motor- against link-side readings; :mod:`.figures`: Figs.
4-6)."""

from ej_drake.papers.giusti import experiment
from ej_drake.papers.paper import Paper

PAPER = Paper(
    name="giusti",
    title=experiment.TITLE,
    run=experiment.run_giusti,
    model=experiment.MODEL,
    summary=experiment.summary,
    replays=experiment.replays,
)
