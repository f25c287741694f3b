"""Controllers registered by installed packages: the ``ej_drake.controllers``
entry-point group (see :mod:`ej_drake.scenario.plugins`), loaded once, before the
first scenario is read (:func:`ej_drake.scenario.schema.load_scenario`)."""

from __future__ import annotations

#: Entry-point group whose callables register controllers.
ENTRY_POINT_GROUP = "ej_drake.controllers"

_entry_points_loaded = False


def load_entry_points() -> None:
    """Run every ``ej_drake.controllers`` entry point once. A
    refused registration is re-raised naming the entry point and its distribution;
    anything else a plugin raises is passed on as it is (a bug of the plugin)."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    from importlib.metadata import entry_points

    from ej_drake.errors import PluginError

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()()
        except PluginError as err:  # one line naming the plugin too (exit 2 in the CLI)
            dist = getattr(ep, "dist", None)
            where = f" of {dist.name}" if dist is not None else ""
            new = type(err)(
                f"{ENTRY_POINT_GROUP} entry point '{ep.name} = {ep.value}'{where}: {err}"
            )
            raise new from err
