"""What a paper's reproduction is, for ``ej-drake reproduce``: one :class:`Paper`
per paper package (``ej_drake.papers.keppler.PAPER``, ...), and the
:class:`ReplaySpec` of each run it records as a Meshcat replay.

A paper package (``ej_drake/papers/<paper>/``) holds its set-up (``setup.py``: the
scenarios and helpers its runs share), its runs and claims (``experiment.py``), its
figures (``figures.py``) and any further study; its imports go one way (set-up <-
runs <- the package's ``PAPER``), and it imports nothing of ``ej_drake.report``,
which runs it.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Dict, List, Optional

from ej_drake.papers.claims import Claim, default_summary


@dataclasses.dataclass
class ReplaySpec:
    """One replay of a paper experiment.

    name: file stem of the replay and diagram picture; scenario: a shipped
    scenario's name (``diagrams/<scenario>.yaml``); duration: simulated time (s,
    None = the scenario's); exaggerate: factor on passive-joint positions in the
    drawing only (Ott's 5 mrad base deflection); overrides: Scenario fields
    changed before building, as keywords of
    :func:`ej_drake.scenario.changes.with_changes` (e.g. ``{"initial_offset": [...]}``,
    ``{"simulator__accuracy": 1e-6}``);
    camera: ``(position, target)`` in world coordinates (m); caption: one line
    for the report. Bodies to hit and disturbances come from the scenario's keys.
    """

    name: str
    scenario: str
    duration: Optional[float] = None
    exaggerate: float = 1.0
    overrides: Dict[str, object] = dataclasses.field(default_factory=dict)
    camera: Optional[tuple] = None
    caption: str = ""


def no_replays() -> List[ReplaySpec]:
    return []


@dataclasses.dataclass(frozen=True)
class Paper:
    """One paper's reproduction.

    name: the ``--paper`` name and output folder; title: the paper, for the report;
    run: ``run(out: Path, progress=...) -> List[Claim]`` writes the figures into
    ``out`` and passes its messages to ``progress`` when that is a function; model:
    the set-up every claim shares, said once in the report; summary:
    ``summary(claims) -> str``, the report's plain-language summary (None:
    :func:`~ej_drake.papers.claims.default_summary`); replays: the runs to record
    as Meshcat replays, ``replays() -> List[ReplaySpec]``."""

    name: str
    title: str
    run: Callable[..., List[Claim]]
    model: str = ""
    summary: Optional[Callable[[List[Claim]], str]] = None
    replays: Callable[[], List[ReplaySpec]] = no_replays

    def summary_of(self, claims: List[Claim]) -> str:
        """The report's summary of this paper's claims."""
        return (self.summary or default_summary)(claims)
