"""An LCM bus: the ``lcm`` package's LCM object with a wait that returns when a
message arrived or a deadline passed (``select`` on its file descriptor).

A udpm bus receives in a thread of its own, which LCM starts at the first
subscription and which hands each datagram to the fd ``select`` waits on; a
real-time loop must raise that thread with itself (:func:`receive_threads`), or
every message waits behind the other processes' time slices on a loaded machine.
"""

from __future__ import annotations

import os
import select
import time

import lcm

from ej_drake.errors import ScenarioError


def connect(url: str, where="--lcm"):
    """An ``lcm.LCM`` on ``url`` ("" = Drake's default bus); a URL LCM refuses is a
    ScenarioError naming ``where``."""
    from ej_drake.hardware.contract import default_url

    url = url or default_url()
    before = _threads()
    try:
        bus = lcm.LCM(url)
    except Exception as err:
        raise ScenarioError(f"LCM refuses '{url}': {err}", file=url, key=where) from None
    bus.unsubscribe(bus.subscribe("EJ_PROBE_", _ignore))  # LCM's receive thread, now
    _RECEIVERS[bus.fileno()] = sorted(_threads() - before)
    return bus


#: fd of a bus -> ids of the threads LCM started for it.
_RECEIVERS: dict = {}


def _threads() -> set:
    try:
        return {int(t) for t in os.listdir("/proc/self/task")}
    except OSError:  # not Linux
        return set()


def _ignore(channel, data) -> None:
    return None


def receive_threads(bus) -> list:
    """The ids of the threads LCM receives in for ``bus`` (made by :func:`connect`)."""
    return list(_RECEIVERS.get(bus.fileno(), []))


def wait(bus, until: float) -> bool:
    """Handle every message that arrives until ``time.perf_counter()`` reaches
    ``until`` or one has been handled; True if one was."""
    timeout = until - time.perf_counter()
    ready, _, _ = select.select([bus.fileno()], [], [], max(0.0, timeout))
    if ready:
        bus.handle()
        return True
    return False


def drain(bus) -> int:
    """Handle every message already waiting; returns how many."""
    n = 0
    while select.select([bus.fileno()], [], [], 0.0)[0]:
        bus.handle()
        n += 1
    return n
