"""The metrics of :mod:`fxst.metrics`, accumulated online over ``N`` columns: the one metric
path of every run, whatever is recorded.

The loop feeds :meth:`RunningMetrics.update` the true error ``e`` (rad) and the applied torque
``u`` (N·m) at every control tick; the ticks are buffered in blocks of :data:`BLOCK` ticks and
each full block is reduced with numpy at once (a few array operations per block, not per tick).
The result equals :func:`fxst.metrics.compute_metrics` on the trajectory sampled at every tick,
to rounding (the sums are pairwise within a block, sequential across blocks). The block length
is fixed, so a column's numbers do not depend on how many columns run beside it. Memory is
``O(BLOCK · nv · N)``, whatever the duration.
"""

from __future__ import annotations

import numpy as np

from fxst.metrics import Metrics, check_settings

__all__ = ["RunningMetrics", "BLOCK"]

#: Control ticks buffered before a reduction (fixed: the order of the sums depends on it).
BLOCK = 256


class RunningMetrics:
    """Per-column metrics accumulated online.

    Args:
        nv, n_runs: joints and columns (arrays passed to :meth:`update` are ``(nv, n_runs)``).
        duration: the run's horizon (s): the final window starts at ``(1 − window) · duration``.
        tol: convergence tolerance (rad, > 0).
        window: the accuracy / chattering window, a fraction of the run in ``(0, 1]``.
    """

    def __init__(self, nv: int, n_runs: int, duration: float, tol: float = 1e-3,
                 window: float = 0.2) -> None:
        check_settings(tol, window)
        self.nv, self.n_runs = nv, n_runs
        self.tol, self.window, self.duration = float(tol), float(window), float(duration)
        # the test of fxst.metrics.in_window, with t[0] = 0 and t[-1] = duration
        self.window_start = self.duration - self.window * self.duration - 1e-12
        shape = (nv, n_runs)
        self._e = np.empty((BLOCK, nv, n_runs))
        self._u = np.empty((BLOCK, nv, n_runs))
        self._t = np.empty(BLOCK)
        self._n = 0                                # ticks in the buffer
        self._prev: tuple[float, np.ndarray, np.ndarray] | None = None  # last reduced tick
        self._last_over = np.zeros(shape)         # s
        self._over_now = np.zeros(shape, bool)    # |e| > tol at the latest tick
        self._acc = np.zeros(shape)               # rad
        self._max_e = np.zeros(shape)             # rad
        self._peak = np.zeros(shape)              # N·m
        self._sums = {k: np.zeros(shape) for k in ("energy", "iae", "ise", "itae", "e2", "tv")}
        self._norm = {k: np.zeros((1, n_runs)) for k in ("iae", "ise", "itae", "e2", "max")}
        self._d2_sq = np.zeros(shape)             # Σ (Δ²u)² over the window, N²m²
        self._n_d2 = 0
        self._w_tail = np.zeros((0, nv, n_runs))  # the last (≤ 2) window torques
        self.ticks = 0

    def update(self, k: int, t: float, e: np.ndarray, u: np.ndarray) -> None:
        """Take in control tick ``k`` at time ``t`` (s): error ``e`` (rad), applied torque ``u``
        (N·m), both ``(nv, N)``. Ticks must come in order, once each."""
        i = self._n
        self._e[i] = e
        self._u[i] = u
        self._t[i] = t
        self._n = i + 1
        self.ticks += 1
        if self._n == BLOCK:
            self._reduce()

    def _reduce(self) -> None:
        """Fold the buffered ticks into the running sums and extrema."""
        n = self._n
        if n == 0:
            return
        # (nv, N, n) with time last and contiguous: each sum is a pairwise sum along a row
        e = np.ascontiguousarray(self._e[:n].transpose(1, 2, 0))
        u = np.ascontiguousarray(self._u[:n].transpose(1, 2, 0))
        t = self._t[:n].copy()
        abs_e = np.abs(e)
        norm = np.sqrt((e * e).sum(axis=0))[None]             # (1, N, n)
        over = abs_e > self.tol
        any_over = over.any(axis=2)
        last = n - 1 - over[:, :, ::-1].argmax(axis=2)
        np.copyto(self._last_over, t[last], where=any_over)
        self._over_now = over[:, :, -1]
        np.maximum(self._peak, np.abs(u).max(axis=2), out=self._peak)
        np.maximum(self._max_e, abs_e.max(axis=2), out=self._max_e)
        np.maximum(self._norm["max"], norm.max(axis=2), out=self._norm["max"])
        win = t >= self.window_start
        if win.any():
            np.maximum(self._acc, abs_e[:, :, win].max(axis=2), out=self._acc)
            w = np.concatenate((self._w_tail, self._u[:n][win]), axis=0)  # (c + nw, nv, N)
            if len(w) >= 3:
                d2 = np.ascontiguousarray((w[2:] - 2.0 * w[1:-1] + w[:-2]).transpose(1, 2, 0))
                self._d2_sq += (d2 * d2).sum(axis=2)
                self._n_d2 += len(w) - 2
            self._w_tail = w[-2:].copy()
        s = self._sums
        s["e2"] += (e * e).sum(axis=2)
        self._norm["e2"] += (norm * norm).sum(axis=2)
        # trapezoids and differences need the tick before the block
        if self._prev is not None:
            t0, e0, u0 = self._prev
            tt = np.concatenate(([t0], t))
            ee = np.concatenate((e0[:, :, None], e), axis=2)
            uu = np.concatenate((u0[:, :, None], u), axis=2)
        else:
            tt, ee, uu = t, e, u
        if len(tt) >= 2:
            dt = np.diff(tt)
            ae = np.abs(ee)
            nn = np.sqrt((ee * ee).sum(axis=0))[None]
            u2 = uu * uu

            def trap(f: np.ndarray) -> np.ndarray:
                return (0.5 * (f[:, :, 1:] + f[:, :, :-1]) * dt).sum(axis=2)

            s["energy"] += trap(u2)
            s["iae"] += trap(ae)
            s["ise"] += trap(ee * ee)
            s["itae"] += trap(tt * ae)
            s["tv"] += np.abs(np.diff(uu, axis=2)).sum(axis=2)
            self._norm["iae"] += trap(nn)
            self._norm["ise"] += trap(nn * nn)
            self._norm["itae"] += trap(tt * nn)
        self._prev = (float(t[-1]), e[:, :, -1].copy(), u[:, :, -1].copy())
        self._n = 0

    def finish(self) -> None:
        """Fold in the ticks still buffered (call once, after the last tick)."""
        self._reduce()

    def convergence_time_s(self) -> np.ndarray:
        """``(nv, N)``: last time ``|e_i| > tol`` (s); 0 if never, ``inf`` if at the end."""
        self._reduce()
        return np.where(self._over_now, np.inf, self._last_over)

    def metrics(self, j: int, saturated_s: np.ndarray | None = None) -> Metrics:
        """Column ``j`` as a :class:`fxst.metrics.Metrics`; ``saturated_s`` ``(nv,)`` (s)."""
        self._reduce()

        def col(a: np.ndarray) -> tuple[float, ...]:
            return tuple(float(x) for x in a[:, j])

        n_ticks = max(self.ticks, 1)
        chat = (np.sqrt(self._d2_sq / self._n_d2) if self._n_d2 >= 1
                else np.full_like(self._d2_sq, np.nan))
        s, nrm = self._sums, self._norm
        return Metrics(
            col(self.convergence_time_s()), col(self._acc), col(s["energy"]), col(self._peak),
            col(chat), col(s["iae"]), col(s["ise"]), col(s["itae"]),
            col(np.sqrt(s["e2"] / n_ticks)), col(self._max_e), col(s["tv"]),
            float(nrm["iae"][0, j]), float(nrm["ise"][0, j]), float(nrm["itae"][0, j]),
            float(np.sqrt(nrm["e2"][0, j] / n_ticks)), float(nrm["max"][0, j]),
            self.tol, self.window,
            tuple(float(x) for x in saturated_s) if saturated_s is not None else None)
