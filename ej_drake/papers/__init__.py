"""The papers' reproductions: one package per paper (``keppler``, ``ott``,
``giusti``), each exposing one :class:`~ej_drake.papers.paper.Paper` as ``PAPER``
(its runs, claims, figures and replays), which ``ej-drake reproduce``
(:mod:`ej_drake.report.reproduce`) runs; :mod:`ej_drake.papers.claims` is the claims
format they share."""
