"""Real-time loops in Python: the cyclic garbage collector kept out of them
(:class:`QuietCollector`) and their scheduling (:class:`Scheduling`).

A controller process holds some 150 000 objects the collector tracks (Drake's
systems, numpy, numba); a full collection scans them all and took 90-360 ms on
the 2-core machine, and one of the young generations up to 16 ms: at 1 kHz that
is a stall of up to 360 control periods, and the robot's watchdog trips after 20.
:class:`QuietCollector` is what long-running Python services do around a hot loop:
after the warm-up it collects once, freezes every survivor into the permanent
generation (``gc.freeze``: never scanned again), and turns the automatic collector
off. The loop calls :meth:`QuietCollector.slack` where it would wait anyway (a
command published, the next status not yet due), which collects the generations
Python's own thresholds say are due, now only the objects made since the freeze.
Reference counting still frees everything that is not in a cycle at once, so the
process's memory stays flat.
"""

from __future__ import annotations

import gc
import os
import time


class QuietCollector:
    """The collector off in the loop, run in its slack (module docstring)."""

    def __init__(self):
        self.active = False
        self.collections = [0, 0, 0]

    def start(self) -> None:
        """Collect everything, freeze the survivors, turn automatic collection off."""
        gc.collect()
        gc.freeze()
        gc.disable()
        self.active = True

    def slack(self) -> None:
        """Collect what Python's thresholds (700, 10, 10) say is due."""
        if not self.active:
            return
        counts, limits = gc.get_count(), gc.get_threshold()
        if counts[0] < limits[0]:
            return
        generation = 0
        if counts[1] >= limits[1]:
            generation = 2 if counts[2] >= limits[2] else 1
        gc.collect(generation)
        self.collections[generation] += 1

    def stop(self) -> None:
        """Automatic collection back on (the frozen objects stay frozen)."""
        if self.active:
            gc.enable()
            self.active = False


#: SCHED_FIFO priority of the real-time loops (libfranka's is the highest, 99; a
#: robot server and a controller on one host share the cores, so both take 50).
PRIORITY = 50
#: Above this fraction of a second on the CPU, a loop leaves SCHED_FIFO: it is
#: slower than real time and would otherwise hold a core.
BUSY_LIMIT = 0.8


class Scheduling:
    """A loop's real-time scheduling (docs/hardware.md). :meth:`enter` puts the
    calling thread and the bus's receive thread under SCHED_FIFO at ``priority``
    (what libfranka does before its 1 kHz loop: a 1 ms deadline cannot be met
    behind the time slices of other processes), the receive thread one above; without the permission
    (CAP_SYS_NICE) it stays under normal scheduling and says so in :attr:`policy`.
    :meth:`check` (once a period) leaves SCHED_FIFO when the thread was on the CPU
    more than BUSY_LIMIT of the last second, so a loop slower than real time never
    holds a core; :meth:`leave` restores normal scheduling."""

    def __init__(self, priority: int = PRIORITY):
        self.priority = int(priority)
        self.active = False
        self.policy = "normal (SCHED_OTHER)"
        self.note = ""
        self._mark = None
        self._threads = []

    def enter(self, threads=()) -> str:
        """SCHED_FIFO for the calling thread and, one priority higher, ``threads``
        (ids: the bus's receive thread, :func:`~ej_drake.hardware.bus.receive_threads`)."""
        if self.priority <= 0:
            self.policy = "normal (SCHED_OTHER): real-time priority off"
            return self.policy
        self._threads = [0, *threads]
        try:
            for tid in self._threads:
                # the receive threads one above the loop: a loop that polls (bus.wait's
                # spin window) must not keep them from handing it the message
                level = self.priority if tid == 0 else min(self.priority + 1, 99)
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(level))
        except (OSError, AttributeError) as err:
            self.leave(force=True)
            self.policy = f"normal (SCHED_OTHER): SCHED_FIFO refused ({err})"
            return self.policy
        self.active = True
        self.policy = f"SCHED_FIFO {self.priority}"
        self._mark = (time.perf_counter(), time.thread_time())
        return self.policy

    def check(self) -> None:
        if not self.active:
            return
        wall, cpu = time.perf_counter(), time.thread_time()
        if wall - self._mark[0] < 1.0:
            return
        busy = (cpu - self._mark[1]) / (wall - self._mark[0])
        self._mark = (wall, cpu)
        if busy > BUSY_LIMIT:
            self.leave()
            self.note = f"left SCHED_FIFO: the loop was on the CPU {100 * busy:.0f} % of a second"
            self.policy = f"SCHED_FIFO {self.priority}, then normal ({self.note})"

    def leave(self, force: bool = False) -> None:
        if self.active or force:
            for tid in self._threads:
                try:
                    os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
                except (OSError, AttributeError):
                    pass
            self.active = False
