"""``ej-drake reproduce`` and its report: runs the papers (:mod:`ej_drake.papers`),
records their replays and Diagram pictures (:mod:`.artifacts`), assembles
``report.md`` and ``claims.json`` (:mod:`.assemble`) with the sweeps' sections, and
writes one scenario run's files (:mod:`.run_files`). The top layer below the
command line: nothing but ``ej_drake.cli`` imports it."""
