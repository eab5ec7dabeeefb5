"""The metrics of :mod:`fxst.metrics`, accumulated tick by tick over ``N`` columns.

A sweep keeps no trajectory: :class:`RunningMetrics` is fed ``(t, e, u)`` at every control tick
(``fxst.loop.run_loop(on_tick=...)``) and gives, at the end, what
:func:`fxst.metrics.compute_metrics` gives on a trajectory recorded at every control tick —
the same definitions (see that module), to rounding (sums are taken in a different order):

- convergence time (s): the last tick with ``|e_i| > tol`` (``inf`` if it is the final one);
- accuracy (rad): ``max |e_i|`` over the final ``window`` fraction of ``[0, duration]``;
- energy (N²·m²·s): trapezoidal ``∫ u_i² dt``;
- peak torque (N·m): ``max |u_i|``;
- chattering index (N·m): RMS of ``u_i[k+1] − 2 u_i[k] + u_i[k−1]`` over the final window.

Memory is ``O(nv · N)``, whatever the duration.
"""

from __future__ import annotations

import numpy as np

from fxst.metrics import Metrics, check_settings

__all__ = ["RunningMetrics"]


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
        self.tol, self.window, self.duration = float(tol), float(window), float(duration)
        # the test of fxst.metrics._window, with t[0] = 0 and t[-1] = duration
        self.window_start = self.duration - self.window * self.duration - 1e-12
        shape = (nv, n_runs)
        self._last_over = np.zeros(shape)        # s
        self._over_now = np.zeros(shape, bool)   # |e| > tol at the latest tick
        self._acc = np.zeros(shape)              # rad
        self._energy = np.zeros(shape)           # N²m²s
        self._peak = np.zeros(shape)             # N·m
        self._d2_sq = np.zeros(shape)            # Σ (Δ²u)² over the window, N²m²
        self._n_window = 0
        self._prev_u2: np.ndarray | None = None
        self._prev_t = 0.0
        self._u1: np.ndarray | None = None       # u at the previous window tick
        self._u2: np.ndarray | None = None       # u two window ticks back
        self.ticks = 0

    def update(self, k: int, t: float, e: np.ndarray, u: np.ndarray) -> None:
        """Take in control tick ``k`` at time ``t`` (s): error ``e`` (rad), applied torque ``u``
        (N·m), both ``(nv, N)``. Ticks must come in order, once each."""
        abs_e = np.abs(e)
        over = abs_e > self.tol
        self._over_now = over
        np.copyto(self._last_over, t, where=over)
        u2 = u * u
        if self._prev_u2 is not None:
            self._energy += 0.5 * (u2 + self._prev_u2) * (t - self._prev_t)
        self._prev_u2, self._prev_t = u2, t
        np.maximum(self._peak, np.abs(u), out=self._peak)
        if t >= self.window_start:
            np.maximum(self._acc, abs_e, out=self._acc)
            if self._u2 is not None:
                d2 = u - 2.0 * self._u1 + self._u2
                self._d2_sq += d2 * d2
            self._u2, self._u1 = self._u1, np.array(u, dtype=float)
            self._n_window += 1
        self.ticks += 1

    def convergence_time_s(self) -> np.ndarray:
        """``(nv, N)``: last time ``|e_i| > tol`` (s); 0 if never, ``inf`` if at the end."""
        return np.where(self._over_now, np.inf, self._last_over)

    def accuracy_rad(self) -> np.ndarray:
        """``(nv, N)``: ``max |e_i|`` over the final window (rad)."""
        return self._acc.copy()

    def energy_N2m2s(self) -> np.ndarray:
        """``(nv, N)``: ``∫ u_i² dt`` (N²·m²·s)."""
        return self._energy.copy()

    def peak_torque_Nm(self) -> np.ndarray:
        """``(nv, N)``: ``max |u_i|`` (N·m)."""
        return self._peak.copy()

    def chattering_index_Nm(self) -> np.ndarray:
        """``(nv, N)``: RMS of the second difference of ``u_i`` over the final window (N·m);
        NaN with fewer than 3 ticks in the window."""
        n = self._n_window - 2
        if n < 1:
            return np.full_like(self._d2_sq, np.nan)
        return np.sqrt(self._d2_sq / n)

    def metrics(self, j: int, saturated_s: np.ndarray | None = None) -> Metrics:
        """Column ``j`` as a :class:`fxst.metrics.Metrics`; ``saturated_s`` ``(nv,)`` (s)."""
        def col(a: np.ndarray) -> tuple[float, ...]:
            return tuple(float(x) for x in a[:, j])

        return Metrics(col(self.convergence_time_s()), col(self.accuracy_rad()),
                       col(self.energy_N2m2s()), col(self.peak_torque_Nm()),
                       col(self.chattering_index_Nm()), self.tol, self.window,
                       tuple(float(x) for x in saturated_s) if saturated_s is not None else None)
