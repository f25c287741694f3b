"""The papers' reproductions: one package per paper (``keppler``, ``ott``,
``giusti``), each exposing one :class:`~ej_drake.papers.paper.Paper` as ``PAPER``
(its runs, claims, figures and replays), which ``ej-drake reproduce``
(:mod:`ej_drake.report.reproduce`) runs; :mod:`ej_drake.papers.claims` is the claims
format they share."""

#: The papers' names, in the order ``ej-drake reproduce`` runs them: the keys of
#: :data:`ej_drake.report.reproduce.PAPERS`, here so that the command line can name
#: them without importing the papers (their systems and kernels).
NAMES = ("ott", "keppler", "giusti")
