"""An LCM bus: the ``lcm`` package's LCM object with a wait that returns when a
message arrived or a deadline passed (``select`` on its file descriptor)."""

from __future__ import annotations

import select
import time

import lcm

from ej_drake.errors import ScenarioError


def connect(url: str, where="--lcm"):
    """An ``lcm.LCM`` on ``url`` ("" = Drake's default bus); a URL LCM refuses is a
    ScenarioError naming ``where``."""
    from ej_drake.hardware.contract import default_url

    url = url or default_url()
    try:
        return lcm.LCM(url)
    except Exception as err:
        raise ScenarioError(f"LCM refuses '{url}': {err}", file=url, key=where) from None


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
