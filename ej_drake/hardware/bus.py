"""An LCM bus with a wait that returns when a message arrived or a deadline passed
(``select`` on its file descriptor).

A udpm URL gets :class:`~ej_drake.hardware.udpm.UdpmBus`: LCM's wire format on
LCM's multicast group, each datagram read by the loop that waits for it. Any other
URL (``memq://``, ``file://``, ...) gets the ``lcm`` package's LCM object; its udpm
provider would receive in a thread of its own, which LCM starts at the first
subscription and which hands each datagram to the fd ``select`` waits on; a
real-time loop raises such threads with itself (:func:`receive_threads`), or every
message waits behind the other processes' time slices on a loaded machine.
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
    if url.startswith("udpm://"):  # received in the loop's own thread (udpm.py)
        from ej_drake.hardware.udpm import UdpmBus

        try:
            bus = UdpmBus(url)
        except (ValueError, OSError) as err:
            raise ScenarioError(f"LCM refuses '{url}': {err}", file=url, key=where) from None
        _RECEIVERS[bus.fileno()] = []
        return bus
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


def wait(bus, until: float, spin=None) -> bool:
    """Handle the first message that arrives before ``time.perf_counter()`` reaches
    ``until``; True if one was. ``spin`` = (from, to): between those instants the
    wait polls instead of sleeping (:func:`spin_window`); outside them it sleeps in
    ``select``."""
    fd = bus.fileno()
    while True:
        now = time.perf_counter()
        if spin is not None and spin[0] <= now < spin[1] and now < until:
            end = min(spin[1], until)
            while time.perf_counter() < end:
                if select.select([fd], [], [], 0.0)[0]:
                    bus.handle()
                    return True
            continue
        stop = until if spin is None or now >= spin[0] else min(until, spin[0])
        ready, _, _ = select.select([fd], [], [], max(0.0, stop - now))
        if ready:
            bus.handle()
            return True
        if stop >= until:
            return False


def spin_window(expected: float, period: float):
    """The instants around a message ``expected`` at (perf_counter seconds) between
    which a real-time loop polls for it: from SPIN_BEFORE periods before to
    SPIN_AFTER after. A sleeping thread woke 0.1-5 ms late on the 2-core machine
    (an idle virtual CPU is halted and rescheduled); a polling one sees the message
    within microseconds (docs/hardware.md, "Real time in Python")."""
    return (expected - SPIN_BEFORE * period, expected + SPIN_AFTER * period)


#: The polling window around an expected message, in control periods.
SPIN_BEFORE, SPIN_AFTER = 0.2, 0.5


def drain(bus) -> int:
    """Handle every message already waiting; returns how many."""
    n = 0
    while select.select([bus.fileno()], [], [], 0.0)[0]:
        bus.handle()
        n += 1
    return n
