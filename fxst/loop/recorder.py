"""What a run keeps of its trajectory: every ``record_every``-th control tick, preallocated.

The arrays (:data:`RECORDED`) are ``(K, n, N)``: ``q`` and ``q_ref`` ``(K, nq, N)`` (rad), the
others ``(K, nv, N)`` — ``v, v_ref`` rad/s, ``e`` rad, ``u`` N·m (applied), ``s`` rad/s,
``eta_hat, eta`` rad/s²; a recorder may keep some of them only (``signals``: the others are
neither kept nor computed). Their size is known before the run starts: :func:`record_bytes`
gives it, and :func:`check_memory` refuses a run whose record (plus the engine's working set)
would not fit in the memory available, naming the options that would make it fit.
"""

from __future__ import annotations

import os

import numpy as np

from fxst.errors import ScenarioError

__all__ = ["RECORDED", "Recorder", "record_bytes", "check_memory", "available_memory_bytes",
           "check_signals"]

RECORDED = ("q", "v", "q_ref", "v_ref", "e", "u", "s", "eta_hat", "eta")
#: The share of the available memory a run's record may take.
MEMORY_SHARE = 0.8


def recorded_ticks(n_ticks: int, record_every: int) -> int:
    """Ticks kept of ``n_ticks + 1`` (``k = 0 … n_ticks``) when keeping one in ``record_every``."""
    return n_ticks // record_every + 1


def record_bytes(n_ticks: int, record_every: int | None, nq: int, nv: int, n_runs: int,
                 signals: tuple[str, ...] = RECORDED) -> int:
    """Bytes of the recorded arrays of ``signals`` (``record_every = None``: nothing recorded)."""
    if record_every is None:
        return 0
    k = recorded_ticks(n_ticks, record_every)
    rows = sum(nq if key in ("q", "q_ref") else nv for key in signals)
    return 8 * k * n_runs * rows + 8 * k


def check_signals(signals: tuple[str, ...]) -> tuple[str, ...]:
    """``signals`` in the order of :data:`RECORDED`; ValueError for a name not in it (a bug of
    the caller: the signals are chosen by fxst's code)."""
    bad = [s for s in signals if s not in RECORDED]
    if bad:
        raise ValueError(f"recorded signals {bad} are not among {', '.join(RECORDED)}")
    return tuple(s for s in RECORDED if s in signals)


def available_memory_bytes() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` (bytes), or None where it cannot be read."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def check_memory(n_ticks: int, record_every: int | None, nq: int, nv: int, n_runs: int,
                 control_period_s: float, *,
                 option: str = "record_every", signals: tuple[str, ...] = RECORDED) -> None:
    """ScenarioError when the record of this run cannot fit in the memory available.

    The message gives the size, what is available, and the value of ``option`` (the setting
    that keeps one tick in so many) that would fit. The limit can be set with
    ``FXST_MAX_RECORD_BYTES`` (bytes).
    """
    need = record_bytes(n_ticks, record_every, nq, nv, n_runs, signals)
    if need == 0:
        return
    env = os.environ.get("FXST_MAX_RECORD_BYTES", "").strip()
    avail = available_memory_bytes()
    limit = int(float(env)) if env else (int(MEMORY_SHARE * avail) if avail else None)
    if limit is None or need <= limit:
        return
    assert record_every is not None
    per_tick = need / recorded_ticks(n_ticks, record_every)
    fit = max(1, int(np.ceil(n_ticks * per_tick / max(limit, 1.0))))
    raise ScenarioError(
        f"the trajectory of {n_runs} run(s) over {n_ticks} control ticks "
        f"({n_ticks * control_period_s:g} s) would take {_size(need)}, more than the "
        f"{_size(limit)} available to it; record fewer ticks ({option} >= {fit}), "
        "shorten the run, or keep no trajectory")


def _size(n_bytes: float) -> str:
    return f"{n_bytes / 2**30:.1f} GiB" if n_bytes >= 2**30 else f"{n_bytes / 2**20:.1f} MiB"


class Recorder:
    """Preallocated arrays for the ticks ``k`` with ``k % record_every == 0``.

    Args:
        nq, nv, n_runs: shapes of the signals.
        n_ticks: control ticks of the horizon (``k = 0 … n_ticks``).
        record_every: keep one tick in this many (``None``: keep nothing).
        signals: the signals kept (default every one of :data:`RECORDED`).
    """

    def __init__(self, nq: int, nv: int, n_runs: int, n_ticks: int,
                 record_every: int | None, signals: tuple[str, ...] = RECORDED) -> None:
        self.every = record_every
        self.signals = check_signals(signals)
        k = recorded_ticks(n_ticks, record_every) if record_every is not None else 0
        dims = {"q": nq, "q_ref": nq}
        self._arrays = {key: np.empty((k, dims.get(key, nv), n_runs)) for key in self.signals}
        self._t = np.empty(k)
        self._slots = tuple((RECORDED.index(key), self._arrays[key]) for key in self.signals)
        #: whether a law's signals (``s``, ``eta_hat``, ``eta``) are kept: else not computed
        self.keeps_law = bool({"s", "eta_hat", "eta"} & set(self.signals))
        self._n = 0

    def wants(self, k: int) -> bool:
        """True when tick ``k`` is to be recorded."""
        return self.every is not None and k % self.every == 0

    def record(self, t: float, *signals: np.ndarray | None) -> None:
        """Keep the signals of one tick at time ``t`` (s), given in the order of
        :data:`RECORDED` (one not kept may be None)."""
        i = self._n
        self._t[i] = t
        for j, arr in self._slots:
            arr[i] = signals[j]
        self._n = i + 1

    @property
    def t(self) -> np.ndarray:
        """Recorded times (s), ``(K,)``."""
        return self._t[:self._n]

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded arrays, ``(K, n, N)`` each (views, trimmed to the ticks recorded)."""
        return {key: arr[:self._n] for key, arr in self._arrays.items()}
