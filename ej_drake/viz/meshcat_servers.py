"""The process's Meshcat servers: made on the main thread, kept until the process exits.

Drake's ``Meshcat`` is bound to the thread that constructed it: every method called
on another thread fails an assertion (which pydrake raises as ``SystemExit``), and
its destructor, run on another thread, fails one that cannot be caught at all
(``terminate``: the interpreter aborts, exit code 134). Python's garbage collector
frees objects in reference cycles on whichever thread happens to trigger it, so a
Meshcat that is only referenced from a cycle (a replay's diagram, a notebook
object) may be destroyed on an ipykernel or dask thread. See
docs/pydrake_pitfalls.md.

ej-drake therefore never lets a Meshcat die early:

* :func:`shared_meshcat` returns one server per *purpose* (``"offline"`` for the
  recordings of :mod:`ej_drake.viz.replay`, ``"live"`` for
  :func:`ej_drake.viz.live.start_live_meshcat`), made on the first call and
  cleared (:func:`clear_meshcat`) on every later one, so that a recording holds only
  its own run.
* :func:`keep_until_exit` holds any other Meshcat ej-drake is given (pydrake's
  ``StartMeshcat()`` in the tutorials, passed to ``run_live``).

Both keep the server in this module's registry until the interpreter's teardown,
which runs on the main thread; the garbage collector can drop other references to
it on any thread without destroying it. Both refuse to work on any thread but the
main one (:class:`MeshcatThreadError`): a server made on another thread could not
be destroyed safely even at exit, and one made on the main thread cannot be used
from another.
"""

from __future__ import annotations

import contextlib
import logging
import threading
from typing import Optional

#: Purpose of the server that offline recordings (replay.html) draw into.
OFFLINE = "offline"
#: Purpose of the server of a live session that a browser watches.
LIVE = "live"

#: (purpose, host, port) -> the shared Meshcat of that purpose.
_SHARED: dict = {}
#: Every Meshcat this process keeps alive until exit (the shared ones included).
_KEPT: list = []


@contextlib.contextmanager
def drake_info_silenced():
    """Drake's ``INFO`` messages off inside the block (warnings still shown).

    pydrake forwards Drake's C++ log to the Python logger ``"drake"`` and follows its
    level; the block raises it to WARNING and restores the previous level after."""
    logger = logging.getLogger("drake")
    previous = logger.level
    if logger.getEffectiveLevel() < logging.WARNING:
        logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(previous)


class MeshcatThreadError(RuntimeError):
    """A Meshcat was asked for, or handed to ej-drake, on a thread other than the
    main one."""


def check_main_thread(action: str) -> None:
    """Raise :class:`MeshcatThreadError` unless this is the process's main thread.

    ``action`` names what was refused (e.g. "record a Meshcat replay")."""
    here = threading.current_thread()
    if here is threading.main_thread():
        return
    raise MeshcatThreadError(
        f"cannot {action} on thread {here.name!r}: ej-drake makes and uses Meshcat "
        "servers on the main thread only (Drake's Meshcat is bound to the thread that "
        "made it and aborts the process if destroyed on another). Call it from the "
        "main thread, or run the work in a separate process "
        "(e.g. `ej-drake reproduce --jobs N`)"
    )


def keep_until_exit(meshcat):
    """Hold ``meshcat`` (a ``pydrake.geometry.Meshcat``) until the process exits, so
    that it is never destroyed by the garbage collector on another thread. Returns
    ``meshcat``. Main thread only; a Meshcat already held is not added twice."""
    check_main_thread("keep a Meshcat server")
    if not any(m is meshcat for m in _KEPT):
        _KEPT.append(meshcat)
    return meshcat


def kept_meshcats() -> tuple:
    """The Meshcat servers held until exit, oldest first."""
    return tuple(_KEPT)


def clear_meshcat(meshcat) -> None:
    """Return ``meshcat`` to a blank scene: no objects (``Delete()``), no recording
    (``DeleteRecording()``), no published animation (an empty one replaces it), no
    sliders or buttons, and Drake's default camera, background, grid and axes
    (``ResetRenderMode()``). Its ``StaticHtml()`` then shows nothing of what was
    drawn before. Main thread only."""
    from pydrake.geometry import MeshcatAnimation

    check_main_thread("clear a Meshcat server")
    meshcat.Delete()
    meshcat.DeleteRecording()
    meshcat.SetAnimation(MeshcatAnimation())
    meshcat.DeleteAddedControls()
    meshcat.ResetRenderMode()


def shared_meshcat(
    purpose: str = OFFLINE,
    *,
    host: str = "localhost",
    port: Optional[int] = 0,
    quiet: bool = True,
):
    """The process's one Meshcat server for ``purpose``, on ``host``.

    ``port``: 0 = any free port; None = Drake's default (7000, or the next free one
    up to 7099). The first call makes the server (``quiet``: without Drake's
    "Meshcat listening for connections" line); a later call with the same purpose,
    host and port returns the same server, cleared with :func:`clear_meshcat`.
    The server is held until the process exits (:func:`keep_until_exit`).
    Main thread only (:class:`MeshcatThreadError`)."""
    check_main_thread(f"make the {purpose!r} Meshcat server")
    key = (purpose, host, port)
    meshcat = _SHARED.get(key)
    if meshcat is not None:
        clear_meshcat(meshcat)
        return meshcat
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.host = host
    if port is not None:
        params.port = port
    if quiet:
        with drake_info_silenced():
            meshcat = Meshcat(params)
    else:
        meshcat = Meshcat(params)
    _SHARED[key] = meshcat
    return keep_until_exit(meshcat)
