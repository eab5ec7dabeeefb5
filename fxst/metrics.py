"""Metrics over a recorded trajectory, as plain functions, and their immutable result.

Definitions (the paper defines none; these are the [choice]s of EQUATIONS.md):

- convergence time (s): the last recorded time at which ``|e_i| > tol`` (``0`` if never;
  ``inf`` if the last sample still exceeds it);
- accuracy (rad): ``max |e_i|`` over the final ``window`` fraction of the run;
- energy (N²·m²·s): ``∫ u_i² dt`` over the whole run (trapezoidal rule);
- peak torque (N·m): ``max |u_i|``;
- chattering index (N·m): RMS of the second difference ``u_i[k+1] − 2 u_i[k] + u_i[k−1]`` over
  the final window, with ``u`` at the control period. A smooth torque gives ~``T_c² ü``; a
  torque that flips every sample gives ~4× its amplitude.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Metrics", "compute_metrics", "check_settings", "convergence_time", "accuracy", "energy",
           "peak", "chattering_index"]


def convergence_time(t: np.ndarray, e: np.ndarray, tol: float = 1e-3) -> np.ndarray:
    """Last time ``|e_i| > tol`` (s), ``(n,)``; ``t`` ``(K,)``, ``e`` ``(K, n)``."""
    over = np.abs(e) > tol
    out = np.zeros(e.shape[1])
    for i in range(e.shape[1]):
        idx = np.flatnonzero(over[:, i])
        if idx.size:
            out[i] = np.inf if idx[-1] == len(t) - 1 else t[idx[-1]]
    return out


def _window(t: np.ndarray, window: float) -> np.ndarray:
    return t >= t[-1] - window * (t[-1] - t[0]) - 1e-12


def accuracy(t: np.ndarray, e: np.ndarray, window: float = 0.2) -> np.ndarray:
    """``max |e_i|`` over the final ``window`` fraction of the run (rad), ``(n,)``."""
    return np.abs(e[_window(t, window)]).max(axis=0)


def energy(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``∫ u_i² dt`` (N²·m²·s), ``(n,)``, trapezoidal rule."""
    u2 = u ** 2
    return (0.5 * (u2[1:] + u2[:-1]) * np.diff(t)[:, None]).sum(axis=0)


def peak(u: np.ndarray) -> np.ndarray:
    """``max |u_i|`` (N·m), ``(n,)``."""
    return np.abs(u).max(axis=0)


def chattering_index(t: np.ndarray, u: np.ndarray, window: float = 0.2) -> np.ndarray:
    """RMS of ``Δ²u_i`` over the final window (N·m), ``(n,)``."""
    w = u[_window(t, window)]
    if len(w) < 3:
        return np.full(u.shape[1], np.nan)
    d2 = w[2:] - 2.0 * w[1:-1] + w[:-2]
    return np.sqrt((d2 ** 2).mean(axis=0))


@dataclass(frozen=True)
class Metrics:
    """Per-joint metrics of one run (tuples of length n) and the definitions used."""

    convergence_time_s: tuple[float, ...]
    accuracy_rad: tuple[float, ...]
    energy_N2m2s: tuple[float, ...]
    peak_torque_Nm: tuple[float, ...]
    chattering_index_Nm: tuple[float, ...]
    convergence_tol_rad: float
    accuracy_window_fraction: float
    saturated_time_s: tuple[float, ...] | None = None

    def to_dict(self) -> dict:
        """JSON-ready dict with the definitions (inf written as None)."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple | list):
                d[k] = [None if not np.isfinite(x) else float(x) for x in v]
        d["definitions"] = {
            "convergence_time_s": f"last time |e_i| > {self.convergence_tol_rad:g} rad "
                                  "(null: not converged by the end)",
            "accuracy_rad": f"max |e_i| over the final {self.accuracy_window_fraction:.0%} "
                            "of the run",
            "energy_N2m2s": "integral of u_i^2 dt over the run (trapezoidal)",
            "peak_torque_Nm": "max |u_i| over the run",
            "chattering_index_Nm": "RMS of the second difference of u_i (at the control "
                                   f"period) over the final {self.accuracy_window_fraction:.0%}",
            "saturated_time_s": "time the torque of joint i was clipped at its URDF effort "
                                "limit (null: no saturation applied)",
        }
        return d


def check_settings(tol: float, window: float) -> None:
    """ValueError unless ``tol > 0`` (rad) and ``window`` is a fraction in ``(0, 1]``."""
    if not (tol > 0):
        raise ValueError(f"convergence tolerance {tol!r} must be > 0 rad")
    if not (0 < window <= 1):
        raise ValueError(f"accuracy window {window!r} must be a fraction in (0, 1]")


def compute_metrics(t: np.ndarray, e: np.ndarray, u: np.ndarray, tol: float = 1e-3,
                    window: float = 0.2, saturated_s: np.ndarray | None = None) -> Metrics:
    """All metrics of one run; ``t`` ``(K,)``, ``e`` and ``u`` ``(K, n)``; ``saturated_s``
    ``(n,)`` the time each joint was saturated (s), if saturation was applied."""
    check_settings(tol, window)

    def tup(a: np.ndarray) -> tuple[float, ...]:
        return tuple(float(x) for x in a)

    return Metrics(tup(convergence_time(t, e, tol)), tup(accuracy(t, e, window)),
                   tup(energy(t, u)), tup(peak(u)), tup(chattering_index(t, u, window)),
                   float(tol), float(window),
                   tup(saturated_s) if saturated_s is not None else None)
