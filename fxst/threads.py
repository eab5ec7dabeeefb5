"""How many OpenMP threads a batch gets: the cores that are free, not the cores there are.

Pinocchio's batch calls (``pin.abaInParallel``) run on an OpenMP team whose threads spin
between parallel regions. On this project's 2-core machine, a 256-run batch with 2 threads ran
at 1.8 µs per run-step quiet and at 4.0 beside one busy process; with 1 thread, 2.6 quiet and
2.8 busy (a fair share). Sleeping threads (``OMP_WAIT_POLICY=passive``) cost a fair share
under load too but 3.3–3.7 µs quiet: each region then waits for its threads to wake. So fxst
leaves the wait policy alone and gives a batch as many threads as there are cores *not busy
with other work* when it starts (:func:`batch_threads`), at most one per
:data:`COLUMNS_PER_THREAD` columns. A column's numbers do not depend on its threads.
"""

from __future__ import annotations

import os
import statistics
import time

__all__ = ["COLUMNS_PER_THREAD", "available_cores", "busy_elsewhere", "batch_threads"]

#: One thread per this many columns at most (smaller batches lose more to the team's waits).
COLUMNS_PER_THREAD = 128


def available_cores() -> int:
    """``OMP_NUM_THREADS`` if set, else the cores this process may run on."""
    env = os.environ.get("OMP_NUM_THREADS", "").split(",")[0].strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def busy_elsewhere(samples: int = 5, interval_s: float = 0.002) -> int:
    """Runnable tasks other than the caller, now: the median over ``samples`` readings of
    ``/proc/loadavg``'s running count minus one (0 where it cannot be read)."""
    counts = []
    for i in range(samples):
        try:
            with open("/proc/loadavg") as f:
                running = int(f.read().split()[3].split("/")[0])
        except (OSError, IndexError, ValueError):
            return 0
        counts.append(max(0, running - 1))
        if i + 1 < samples:
            time.sleep(interval_s)
    return int(statistics.median(counts))


def batch_threads(n_runs: int) -> int:
    """Threads for a batch of ``n_runs`` columns: the free cores, at most one per
    :data:`COLUMNS_PER_THREAD` columns, at least 1."""
    if n_runs < 2 * COLUMNS_PER_THREAD:
        return 1
    free = available_cores() - busy_elsewhere()
    return max(1, min(free, n_runs // COLUMNS_PER_THREAD))
