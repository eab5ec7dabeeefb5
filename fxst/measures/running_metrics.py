"""The metrics of :mod:`fxst.measures.metrics`, accumulated online over ``N`` columns: the one
metric path of every run, whatever is recorded.

The loop feeds :meth:`RunningMetrics.update` the true error ``e`` (rad) and the applied torque
``u`` (N·m) at every control tick; the ticks are buffered in blocks of :data:`BLOCK` ticks and
each full block is reduced with numpy at once (a few array operations per block, not per tick).
The torque of a tick counts once the next tick has come (it was held over that period): the
torque of the last tick, applied over no period, is in no torque metric.
The result equals :func:`fxst.measures.metrics.compute_metrics` on the trajectory sampled at every
tick, to rounding (the sums are pairwise within a block, sequential across blocks). The block length
is fixed, so a column's numbers do not depend on how many columns run beside it. Memory is
``O(BLOCK · nv · N)``, whatever the duration.
"""

from __future__ import annotations

import numpy as np

from fxst.measures.metrics import Metrics, check_settings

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
        # the test of fxst.measures.metrics.in_window, with t[0] = 0 and t[-1] = duration
        self.window_start = self.duration - self.window * self.duration - 1e-12
        shape = (nv, n_runs)
        self._e = np.empty((BLOCK, nv, n_runs))
        self._u = np.empty((BLOCK, nv, n_runs))
        self._t = np.empty(BLOCK)
        self._n = 0                                # ticks in the buffer
        self._prev: tuple[float, np.ndarray] | None = None  # last reduced tick: t (s), e
        self._held: tuple[float, np.ndarray] | None = None  # its t and u, not yet applied
        self._last_applied: np.ndarray | None = None  # the latest applied torque, N·m
        self._last_over = np.zeros(shape)         # s
        self._over_now = np.zeros(shape, bool)    # |e| > tol at the latest tick
        self._acc = np.zeros(shape)               # rad
        self._max_e = np.zeros(shape)             # rad
        self._peak = np.zeros(shape)              # N·m
        self._sums = {k: np.zeros(shape) for k in ("energy", "iae", "ise", "itae", "e2", "tv")}
        self._norm = {k: np.zeros((1, n_runs)) for k in ("iae", "ise", "itae", "e2", "max")}
        self._d2_sq = np.zeros(shape)             # Σ (Δ²u)² over the window, N²m²
        self._n_d2 = 0
        self._w_tail = np.zeros((0, nv, n_runs))  # the last (≤ 2) applied window torques
        self._final: tuple[np.ndarray, ...] | None = None       # set by finish()
        self._final_norm: tuple[np.ndarray, ...] | None = None
        self.ticks = 0

    def update(self, k: int, t: float, e: np.ndarray, u: np.ndarray) -> None:
        """Take in control tick ``k`` at time ``t`` (s): error ``e`` (rad), the torque ``u``
        (N·m) held from this tick on, both ``(nv, N)``. Ticks must come in order, once each;
        the last tick's ``u`` is never applied and counts in no torque metric."""
        i = self._n
        self._e[i] = e
        self._u[i] = u
        self._t[i] = t
        self._n = i + 1
        self.ticks += 1
        if self._n == BLOCK:
            self._reduce()

    def _reduce(self) -> None:
        """Fold the buffered ticks into the running sums and extrema.

        Trapezoids as weighted sums: over the block's ticks ``t_0 … t_{n−1}`` (and the interval
        from the previous block's last tick ``t_p``), ``∫f dt`` gains ``½ f_p (t_0 − t_p)`` plus
        ``Σ_k w_k f_k`` with ``w_k = ½ (t_{k+1} − t_{k−1})`` (one-sided at the block's ends).
        The torques applied here are the previous block's last one and the block's but its last
        (whose period ends in the next block, or never: the run's last tick); each held over
        ``[t_k, t_{k+1})``.
        """
        n = self._n
        if n == 0:
            return
        # (nv, N, n) with time last and contiguous: each sum is a pairwise sum along a row
        e = np.ascontiguousarray(self._e[:n].transpose(1, 2, 0))
        t = self._t[:n].copy()
        abs_e = np.abs(e)
        e2 = e * e
        norm2 = e2.sum(axis=0)[None]                          # (1, N, n)
        norm = np.sqrt(norm2)
        over = abs_e > self.tol
        any_over = over.any(axis=2)
        last = n - 1 - over[:, :, ::-1].argmax(axis=2)
        np.copyto(self._last_over, t[last], where=any_over)
        self._over_now = over[:, :, -1]
        np.maximum(self._max_e, abs_e.max(axis=2), out=self._max_e)
        np.maximum(self._norm["max"], norm.max(axis=2), out=self._norm["max"])
        win = t >= self.window_start
        if win.any():
            np.maximum(self._acc, abs_e[:, :, win].max(axis=2), out=self._acc)
        sums, nrm = self._sums, self._norm
        sums["e2"] += e2.sum(axis=2)
        nrm["e2"] += norm2.sum(axis=2)
        w = np.zeros(n)                                       # trapezoid weights (s)
        if n >= 2:
            dt = np.diff(t)
            w[:-1] += 0.5 * dt
            w[1:] += 0.5 * dt
        tw = t * w

        def wsum(f: np.ndarray, weights: np.ndarray) -> np.ndarray:
            """``Σ_k f[..., k] w_k`` along the contiguous time axis (einsum's own loop, the
            same for every row: a column's sum does not depend on the others)."""
            return np.einsum("ijk,k->ij", f, weights)

        sums["iae"] += wsum(abs_e, w)
        sums["ise"] += wsum(e2, w)
        sums["itae"] += wsum(abs_e, tw)
        nrm["iae"] += wsum(norm, w)
        nrm["ise"] += wsum(norm2, w)
        nrm["itae"] += wsum(norm, tw)
        if self._prev is not None:  # the interval from the previous block's last tick
            t_p, e_p = self._prev
            h = 0.5 * (t[0] - t_p)
            ae_p, ae_0 = np.abs(e_p), abs_e[:, :, 0]
            n_p, n_0 = np.sqrt((e_p * e_p).sum(axis=0))[None], norm[:, :, 0]
            sums["iae"] += h * (ae_p + ae_0)
            sums["ise"] += h * (e_p * e_p + e2[:, :, 0])
            sums["itae"] += h * (t_p * ae_p + t[0] * ae_0)
            nrm["iae"] += h * (n_p + n_0)
            nrm["ise"] += h * (n_p * n_p + norm2[:, :, 0])
            nrm["itae"] += h * (t_p * n_p + t[0] * n_0)
        self._prev = (float(t[-1]), e[:, :, -1].copy())
        self._reduce_torque(t)
        self._n = 0

    def _reduce_torque(self, t: np.ndarray) -> None:
        """The torque metrics of the buffered ticks (times ``t`` s, ``(n,)``): the torques
        applied are the one held from the previous block and the block's but its last, each
        over ``[t_k, t_{k+1})`` (``∫u² dt`` of the zero-order hold is exact)."""
        n = len(t)
        u_blk = self._u[:n]                                   # (n, nv, N)
        if self._held is not None:
            t_h, u_h = self._held
            u_all = np.concatenate((u_h[None], u_blk), axis=0)
            t_all = np.concatenate(([t_h], t))
        else:
            u_all, t_all = u_blk, t
        self._held = (float(t_all[-1]), u_all[-1].copy())
        if len(u_all) < 2:
            return
        applied = u_all[:-1]                                  # (a, nv, N)
        u = np.ascontiguousarray(applied.transpose(1, 2, 0))  # (nv, N, a)
        self._sums["energy"] += np.einsum("ijk,k->ij", u * u, np.diff(t_all))
        np.maximum(self._peak, np.abs(u).max(axis=2), out=self._peak)
        self._sums["tv"] += np.abs(u[:, :, 1:] - u[:, :, :-1]).sum(axis=2)
        if self._last_applied is not None:
            self._sums["tv"] += np.abs(u[:, :, 0] - self._last_applied)
        self._last_applied = u[:, :, -1].copy()
        win = t_all[:-1] >= self.window_start
        if win.any():
            w_u = np.concatenate((self._w_tail, applied[win]), axis=0)  # (c + nw, nv, N)
            if len(w_u) >= 3:
                d2 = np.ascontiguousarray((w_u[2:] - 2.0 * w_u[1:-1] + w_u[:-2])
                                          .transpose(1, 2, 0))
                self._d2_sq += (d2 * d2).sum(axis=2)
                self._n_d2 += len(w_u) - 2
            self._w_tail = w_u[-2:].copy()

    def finish(self) -> None:
        """Fold in the ticks still buffered and compute the final per-column values (call
        once, after the last tick; :meth:`metrics` calls it if needed)."""
        self._reduce()
        n_ticks = max(self.ticks, 1)
        sums, nrm = self._sums, self._norm
        chat = (np.sqrt(self._d2_sq / self._n_d2) if self._n_d2 >= 1
                else np.full_like(self._d2_sq, np.nan))
        self._final = (
            np.where(self._over_now, np.inf, self._last_over), self._acc, sums["energy"],
            self._peak, chat, sums["iae"], sums["ise"], sums["itae"],
            np.sqrt(sums["e2"] / n_ticks), self._max_e, sums["tv"])
        self._final_norm = (nrm["iae"][0], nrm["ise"][0], nrm["itae"][0],
                            np.sqrt(nrm["e2"][0] / n_ticks), nrm["max"][0])

    def convergence_time_s(self) -> np.ndarray:
        """``(nv, N)``: last time ``|e_i| > tol`` (s); 0 if never, ``inf`` if at the end."""
        if self._final is None:
            self.finish()
        assert self._final is not None
        return self._final[0]

    def metrics(self, j: int, saturated_s: np.ndarray | None = None) -> Metrics:
        """Column ``j`` as a :class:`fxst.measures.metrics.Metrics`; ``saturated_s`` ``(nv,)``
        (s)."""
        if self._final is None:
            self.finish()
        assert self._final is not None and self._final_norm is not None
        c = [tuple(float(x) for x in a[:, j]) for a in self._final]
        n = [float(a[j]) for a in self._final_norm]
        return Metrics(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10],
                       n[0], n[1], n[2], n[3], n[4], self.tol, self.window,
                       tuple(float(x) for x in saturated_s) if saturated_s is not None else None)
