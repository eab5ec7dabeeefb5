"""How many OpenMP threads a batch gets: the cores that are free, not the cores there are.

Pinocchio's batch calls (``pin.abaInParallel``) run on an OpenMP team whose threads spin
between parallel regions. On this project's 2-core machine, a 256-run batch with 2 threads ran
at 1.8 µs per run-step quiet and at 4.0 beside one busy process; with 1 thread, 2.6 quiet and
2.8 busy (a fair share). Sleeping threads (``OMP_WAIT_POLICY=passive``) cost a fair share
under load too but 3.3–3.7 µs quiet: each region then waits for its threads to wake. So fxst
leaves the wait policy alone and gives a batch as many threads as there are cores *not busy
with other work* when it starts (:func:`batch_threads`), at most one per
:data:`COLUMNS_PER_THREAD` columns. A column's numbers do not depend on its threads.

The cores a process may run on (:func:`available_cores`) are the fewer of its CPU affinity
(``os.sched_getaffinity``: ``taskset``, a cpuset) and its cgroup CPU quota
(:func:`cgroup_cpu_quota`: ``docker --cpus``, a Kubernetes CPU limit, systemd ``CPUQuota``),
so that a container limited to 2 CPUs on a 64-core host gets 2 threads, not 64 throttled ones.
"""

from __future__ import annotations

import math
import os
import statistics
import time
from pathlib import Path

__all__ = ["COLUMNS_PER_THREAD", "CGROUP_ROOT", "PROC_CGROUP", "available_cores",
           "cgroup_cpu_quota", "busy_elsewhere", "batch_threads"]

#: Where the cgroup file systems are mounted (v2: one tree; v1: one per controller).
CGROUP_ROOT = Path("/sys/fs/cgroup")
#: This process's cgroup membership (``hierarchy:controllers:path`` lines).
PROC_CGROUP = Path("/proc/self/cgroup")

#: One thread per this many columns at most (smaller batches lose more to the team's waits).
COLUMNS_PER_THREAD = 128


def _quota_v2(path: Path) -> float | None:
    """Cores of a cgroup v2 ``cpu.max`` (``"QUOTA PERIOD"`` in µs, ``"max …"`` = no limit)."""
    try:
        fields = path.read_text().split()
        if fields[0] == "max":
            return None
        return int(fields[0]) / int(fields[1])
    except (OSError, IndexError, ValueError, ZeroDivisionError):
        return None


def _quota_v1(folder: Path) -> float | None:
    """Cores of a cgroup v1 ``cpu.cfs_quota_us`` / ``cpu.cfs_period_us`` (quota -1 = none)."""
    try:
        quota = int((folder / "cpu.cfs_quota_us").read_text())
        period = int((folder / "cpu.cfs_period_us").read_text())
    except (OSError, ValueError):
        return None
    return quota / period if quota > 0 and period > 0 else None


def _with_ancestors(base: Path, cgroup: str) -> list[Path]:
    """``base/a/b``, ``base/a``, ``base`` for the cgroup path ``/a/b`` (a limit on any
    ancestor holds for its descendants)."""
    parts = [p for p in cgroup.strip().split("/") if p and p != ".."]
    return [base.joinpath(*parts[:i]) for i in range(len(parts), -1, -1)]


def cgroup_cpu_quota(root: str | os.PathLike = CGROUP_ROOT,
                     proc_cgroup: str | os.PathLike = PROC_CGROUP) -> float | None:
    """The CPU quota of this process's cgroup in cores (quota / period, e.g. 1.5), or None.

    cgroup v2: ``cpu.max`` of the process's cgroup (``0::/path`` in ``proc_cgroup``) and of its
    ancestors under ``root``; cgroup v1: ``cpu.cfs_quota_us`` / ``cpu.cfs_period_us`` under
    ``root/cpu`` (or ``root/cpu,cpuacct``) likewise. The smallest quota found counts; None when
    every level says "max" / -1 or nothing can be read (no cgroup, not Linux).

    Args:
        root: the cgroup mount point (a test passes a folder of fake files).
        proc_cgroup: the file listing this process's cgroups.
    """
    root = Path(root)
    try:
        lines = Path(proc_cgroup).read_text().splitlines()
    except OSError:
        lines = []
    quotas: list[float] = []
    for line in lines or ["0::/"]:
        hierarchy, _, rest = line.partition(":")
        controllers, _, cgroup = rest.partition(":")
        if hierarchy == "0" and controllers == "":  # the v2 unified tree
            quotas += [q for d in _with_ancestors(root, cgroup)
                       if (q := _quota_v2(d / "cpu.max")) is not None]
        elif "cpu" in controllers.split(","):
            for mount in dict.fromkeys((root / "cpu", root / controllers)):
                quotas += [q for d in _with_ancestors(mount, cgroup)
                           if (q := _quota_v1(d)) is not None]
    return min(quotas) if quotas else None


def available_cores(root: str | os.PathLike = CGROUP_ROOT,
                    proc_cgroup: str | os.PathLike = PROC_CGROUP) -> int:
    """``OMP_NUM_THREADS`` if set, else the cores this process may run on: the fewer of its CPU
    affinity (``os.sched_getaffinity``) and its cgroup CPU quota rounded down
    (:func:`cgroup_cpu_quota`; a quota of 1.5 cores gives 1 thread, since spinning OpenMP
    threads beyond the quota are throttled), at least 1.

    Args:
        root, proc_cgroup: as :func:`cgroup_cpu_quota` (for tests).
    """
    env = os.environ.get("OMP_NUM_THREADS", "").split(",")[0].strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    quota = cgroup_cpu_quota(root, proc_cgroup)
    if quota is not None:
        cores = min(cores, math.floor(quota))
    return max(1, cores)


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
