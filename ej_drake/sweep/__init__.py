"""Robustness sweeps: many runs of one scenario with fields varied, on dask.

``ej-drake sweep FILE --out DIR`` loads a sweep file (:mod:`ej_drake.sweep.spec`,
:func:`load_sweep`), expands its points (:mod:`ej_drake.sweep.points`), runs each
as a dask task (:mod:`ej_drake.sweep.driver`, :func:`ej_drake.sweep.run.run_point`)
and writes a table (Parquet + CSV), figures and a report section.

    from ej_drake.sweep import load_sweep, run_sweep
    info = run_sweep(load_sweep("giusti_payload_mass_error"), "results/sweeps/giusti")

The names below are imported on first use (dask and pyarrow load only for sweeps).
"""

__all__ = ["LoadedSweep", "load_sweep", "run_sweep", "sweep_files"]


def __getattr__(name):
    if name == "run_sweep":
        from ej_drake.sweep.driver import run_sweep

        return run_sweep
    if name in ("LoadedSweep", "load_sweep", "sweep_files"):
        from ej_drake.sweep import load

        return getattr(load, name)
    raise AttributeError(f"module 'ej_drake.sweep' has no attribute {name!r}")
