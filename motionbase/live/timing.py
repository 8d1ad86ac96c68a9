"""The live loop's clock: one clock, sub-millisecond sleeps, and real-time scheduling on request."""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = [
    "LOOP_CLOCK",
    "REALTIME_SPIN_S",
    "SENDER_SPIN_S",
    "SPIN_S",
    "loop_spin_s",
    "reduce_timer_slack",
    "set_realtime_priority",
    "sleep_until",
]

#: The one clock of the loop, its sources and its statistics.
LOOP_CLOCK = time.perf_counter


#: Sleep until this long before a deadline, then spin.  A sleeping thread wakes late by the kernel's
#: timer slack plus the scheduler's (and, in a VM, the hypervisor's) wake-up latency: measured on a
#: 2-vCPU cloud VM, 114 µs at the median, 270 µs at p99 and 2.4 ms at p99.9 for a 0.6 ms sleep.  A
#: 1 kHz loop that slept until 0.2 ms before each deadline therefore missed about one tick in a
#: hundred (p99 jitter 250 µs); spinning through the last millisecond gives p99 jitter of a few µs.
#: The cost: at 1 kHz the loop holds one core (a motion rig's control loop usually does); at 500 Hz
#: and below it sleeps through the rest of each period.
SPIN_S = 0.001


#: The spin under real-time scheduling (SCHED_FIFO/RR, ``--priority``): a real-time thread is woken
#: ahead of every ordinary one, and Linux throttles a real-time thread that never sleeps (by default it
#: may run 950 ms in every second, then nothing for 50 ms), so it must sleep through most of each period.
REALTIME_SPIN_S = 0.0002

#: The spin of a sender that paces packets (``motionbase stream``): it needs no tick-exact timing, and a
#: shorter spin leaves the CPU and the GIL to a loop in the same process.
SENDER_SPIN_S = 0.0002


def sleep_until(deadline: float, clock: Callable[[], float] = time.perf_counter, spin_s: float = SPIN_S) -> None:
    """Sleep most of the way, then spin for the last ``spin_s``: sub-millisecond wake-ups without a
    real-time kernel."""
    while True:
        remaining = deadline - clock()
        if remaining <= 0:
            return
        if remaining > spin_s + 0.0001:
            time.sleep(remaining - spin_s)


def loop_spin_s() -> float:
    """How long the loop spins before a deadline: :data:`REALTIME_SPIN_S` under real-time scheduling,
    else :data:`SPIN_S`."""
    import os

    try:
        realtime = os.sched_getscheduler(0) in (os.SCHED_FIFO, os.SCHED_RR)
    except (AttributeError, OSError):
        realtime = False
    return REALTIME_SPIN_S if realtime else SPIN_S


def reduce_timer_slack() -> bool:
    """Ask Linux for a 1 ns timer slack for this thread (the default 50 µs delays every sleep's wake-up).

    Returns True if the kernel accepted; elsewhere (or if refused) False and nothing changes.
    """
    import ctypes
    import sys

    if not sys.platform.startswith("linux"):
        return False
    try:
        pr_set_timerslack = 29
        return ctypes.CDLL(None, use_errno=True).prctl(pr_set_timerslack, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def set_realtime_priority(priority: int | None) -> str | None:
    """Ask the OS for SCHED_FIFO at ``priority`` (Linux; needs root or CAP_SYS_NICE).

    Returns None on success (or when not asked), else why it was refused — the
    loop still runs, with ordinary scheduling.
    """
    if priority is None:
        return None
    import os

    if not hasattr(os, "sched_setscheduler"):
        return "real-time scheduling is not available on this OS"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except (OSError, ValueError) as err:
        return f"SCHED_FIFO priority {priority} refused: {err}"
    return None
