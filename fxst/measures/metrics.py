"""The metrics of a run: their definitions as plain functions over a trajectory, and the
immutable result.

These functions are the *definitions*; a run's metrics are accumulated online, tick by tick,
by :class:`fxst.measures.running_metrics.RunningMetrics` (whatever is recorded) and equal these
functions applied to the trajectory sampled at every control tick (to rounding: sums are taken in
another order). ``t`` is ``(K,)`` in s, ``e`` ``(K, n)`` in rad, ``u`` ``(K, n)`` in N·m (the
applied torque, ``u[k]`` held over ``[t[k], t[k+1])``); ``K`` control ticks, ``t[0] = 0``,
``t[-1]`` the horizon. The error is measured at every tick; the torque metrics use the torques
applied, ``u[0] … u[K−2]``: the last tick's torque is held over no period (the run ends) and is
in none of them. The paper defines none of them; each is a [choice] of ``docs/metrics.md``:

- convergence time (s): the last tick at which ``|e_i| > tol`` (``0`` if never; ``inf`` if the
  last tick still exceeds it);
- accuracy (rad): ``max |e_i|`` over the final ``window`` fraction of the run;
- energy (N²·m²·s): ``∫ u_i² dt`` of the held torque, ``Σ_{k<K−1} u_i[k]² (t[k+1] − t[k])``;
- peak torque (N·m): ``max |u_i|`` over the applied torques;
- chattering index (N·m): RMS of the second difference ``u_i[k+1] − 2 u_i[k] + u_i[k−1]`` of the
  applied torques in the final window;
- IAE (rad·s) ``∫|e_i| dt``, ISE (rad²·s) ``∫e_i² dt``, ITAE (rad·s²) ``∫ t |e_i| dt``
  (trapezoidal rule over the ticks);
- RMSE (rad): ``sqrt(mean_k e_i[k]²)`` over the ticks; max error (rad): ``max_k |e_i[k]|``;
- total variation (N·m): ``Σ_k |u_i[k] − u_i[k−1]|`` over the applied torques;
- the same IAE, ISE, ITAE, RMSE and max error on the error norm ``‖e[k]‖₂`` (one number a run).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from fxst.errors import ScenarioError

__all__ = ["Metrics", "compute_metrics", "check_settings", "convergence_time", "accuracy",
           "energy", "peak", "chattering_index", "iae", "ise", "itae", "rmse", "max_abs_error",
           "total_variation", "DEFINITIONS"]


def convergence_time(t: np.ndarray, e: np.ndarray, tol: float = 1e-3) -> np.ndarray:
    """Last time ``|e_i| > tol`` (s), ``(n,)``; ``t`` ``(K,)``, ``e`` ``(K, n)``."""
    over = np.abs(e) > tol
    out = np.zeros(e.shape[1])
    for i in range(e.shape[1]):
        idx = np.flatnonzero(over[:, i])
        if idx.size:
            out[i] = np.inf if idx[-1] == len(t) - 1 else t[idx[-1]]
    return out


def in_window(t: np.ndarray, window: float) -> np.ndarray:
    """The ticks in the final ``window`` fraction of ``[t[0], t[-1]]``, ``(K,)`` bool."""
    return t >= t[-1] - window * (t[-1] - t[0]) - 1e-12


def accuracy(t: np.ndarray, e: np.ndarray, window: float = 0.2) -> np.ndarray:
    """``max |e_i|`` over the final ``window`` fraction of the run (rad), ``(n,)``."""
    return np.abs(e[in_window(t, window)]).max(axis=0)


def _trapezoid(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``∫ f dt`` by the trapezoidal rule over the ticks, ``(n,)``."""
    return (0.5 * (f[1:] + f[:-1]) * np.diff(t)[:, None]).sum(axis=0)


def energy(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``∫ u_i² dt`` (N²·m²·s), ``(n,)``, of the torque held over each period:
    ``Σ_{k<K−1} u_i[k]² (t[k+1] − t[k])`` (the last tick's torque is never applied)."""
    return ((u[:-1] ** 2) * np.diff(t)[:, None]).sum(axis=0)


def peak(u: np.ndarray) -> np.ndarray:
    """``max |u_i|`` over the applied torques ``u[0] … u[K−2]`` (N·m), ``(n,)``; 0 for one
    tick."""
    return np.abs(u[:-1]).max(axis=0, initial=0.0)


def chattering_index(t: np.ndarray, u: np.ndarray, window: float = 0.2) -> np.ndarray:
    """RMS of ``Δ²u_i`` of the applied torques (``u[0] … u[K−2]``) in the final window (N·m),
    ``(n,)``; NaN with fewer than 3 of them."""
    w = u[:-1][in_window(t, window)[:-1]]
    if len(w) < 3:
        return np.full(u.shape[1], np.nan)
    d2 = w[2:] - 2.0 * w[1:-1] + w[:-2]
    return np.sqrt((d2 ** 2).mean(axis=0))


def iae(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of the absolute error ``∫|e_i| dt`` (rad·s), ``(n,)``, trapezoidal rule."""
    return _trapezoid(t, np.abs(e))


def ise(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of the squared error ``∫e_i² dt`` (rad²·s), ``(n,)``, trapezoidal rule."""
    return _trapezoid(t, e ** 2)


def itae(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of time times the absolute error ``∫ t |e_i| dt`` (rad·s²), ``(n,)``."""
    return _trapezoid(t, t[:, None] * np.abs(e))


def rmse(e: np.ndarray) -> np.ndarray:
    """Root mean square error over the ticks (rad), ``(n,)``."""
    return np.sqrt((e ** 2).mean(axis=0))


def max_abs_error(e: np.ndarray) -> np.ndarray:
    """``max_k |e_i[k]|`` over the whole run (rad), ``(n,)``."""
    return np.abs(e).max(axis=0)


def total_variation(u: np.ndarray) -> np.ndarray:
    """``Σ_k |u_i[k] − u_i[k−1]|`` over the applied torques ``u[0] … u[K−2]`` (N·m), ``(n,)``."""
    return np.abs(np.diff(u[:-1], axis=0)).sum(axis=0)


#: Each metric field's definition (``metrics.json`` carries them; ``docs/metrics.md``).
DEFINITIONS = {
    "convergence_time_s": "last control tick with |e_i| > {tol:g} rad (0: never; \"inf\": "
                          "still above it at the end)",
    "accuracy_rad": "max |e_i| over the final {window:.0%} of the run",
    "energy_N2m2s": "integral of u_i^2 dt over the run, u_i held over each control period "
                    "(the torque of the last tick, applied over no period, not counted)",
    "peak_torque_Nm": "max |u_i| over the torques applied (all ticks but the last)",
    "chattering_index_Nm": "RMS of the second difference of the applied u_i (at the control "
                           "period) over the final {window:.0%}",
    "iae_rad_s": "IAE: integral of |e_i| dt (trapezoidal over the control ticks)",
    "ise_rad2_s": "ISE: integral of e_i^2 dt (trapezoidal)",
    "itae_rad_s2": "ITAE: integral of t |e_i| dt (trapezoidal)",
    "rmse_rad": "RMSE: sqrt of the mean of e_i^2 over the control ticks",
    "max_abs_error_rad": "max |e_i| over the whole run",
    "total_variation_Nm": "total variation of the applied torque: sum over ticks of "
                          "|u_i[k] - u_i[k-1]| (the last tick's torque not counted)",
    "iae_norm_rad_s": "IAE of the error norm ||e||_2",
    "ise_norm_rad2_s": "ISE of the error norm (the sum of the joints' ISE, to rounding)",
    "itae_norm_rad_s2": "ITAE of the error norm",
    "rmse_norm_rad": "RMS of ||e||_2 over the control ticks",
    "max_error_norm_rad": "max ||e||_2 over the run",
    "saturated_time_s": "time the applied torque of joint i was clipped at its URDF effort "
                        "limit, periods held (null: no saturation applied)",
}


@dataclass(frozen=True)
class Metrics:
    """The metrics of one run (see the module docstring): per-joint tuples of length n, scalars
    on the error norm, and the settings of the definitions (tolerance rad, window fraction).

    A failed run has NaN everywhere (its metrics are not defined).
    """

    convergence_time_s: tuple[float, ...]
    accuracy_rad: tuple[float, ...]
    energy_N2m2s: tuple[float, ...]
    peak_torque_Nm: tuple[float, ...]
    chattering_index_Nm: tuple[float, ...]
    iae_rad_s: tuple[float, ...]
    ise_rad2_s: tuple[float, ...]
    itae_rad_s2: tuple[float, ...]
    rmse_rad: tuple[float, ...]
    max_abs_error_rad: tuple[float, ...]
    total_variation_Nm: tuple[float, ...]
    iae_norm_rad_s: float
    ise_norm_rad2_s: float
    itae_norm_rad_s2: float
    rmse_norm_rad: float
    max_error_norm_rad: float
    convergence_tol_rad: float
    accuracy_window_fraction: float
    saturated_time_s: tuple[float, ...] | None = None

    @classmethod
    def undefined(cls, nv: int, tol: float, window: float, saturate: bool = False) -> Metrics:
        """The metrics of a failed run: NaN everywhere."""
        nan = tuple([math.nan] * nv)
        n = math.nan
        return cls(nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, n, n, n, n, n,
                   float(tol), float(window), nan if saturate else None)

    @property
    def ok(self) -> bool:
        """False for the metrics of a failed run (NaN accuracy)."""
        return not any(math.isnan(x) for x in self.accuracy_rad)

    def to_dict(self) -> dict:
        """JSON-ready dict with the definitions: ``inf`` written as the string ``"inf"``, NaN
        (a failed run) as ``null``."""
        def enc(x: float) -> float | str | None:
            if math.isnan(x):
                return None
            return float(x) if math.isfinite(x) else ("inf" if x > 0 else "-inf")

        d: dict = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, tuple):
                d[f.name] = [enc(x) for x in v]
            else:
                d[f.name] = enc(v) if f.name in DEFINITIONS and v is not None else v
        d["definitions"] = {k: v.format(tol=self.convergence_tol_rad,
                                        window=self.accuracy_window_fraction)
                            for k, v in DEFINITIONS.items()}
        return d


def check_settings(tol: float, window: float) -> None:
    """ScenarioError unless ``tol > 0`` (rad) and ``window`` is a fraction in ``(0, 1]``."""
    if not (tol > 0 and math.isfinite(tol)):
        raise ScenarioError(f"convergence tolerance {tol!r} must be a finite number > 0 rad")
    if not (0 < window <= 1):
        raise ScenarioError(f"accuracy window {window!r} must be a fraction in (0, 1]")


def compute_metrics(t: np.ndarray, e: np.ndarray, u: np.ndarray, tol: float = 1e-3,
                    window: float = 0.2, saturated_s: np.ndarray | None = None) -> Metrics:
    """Every metric of one run from its trajectory at every control tick: ``t`` ``(K,)``,
    ``e`` and ``u`` ``(K, n)`` (``u[K−1]``, never applied, is in no torque metric);
    ``saturated_s`` ``(n,)`` the time each joint was saturated (s),
    if saturation was applied. The reference definition of what the loop accumulates."""
    check_settings(tol, window)

    def tup(a: np.ndarray) -> tuple[float, ...]:
        return tuple(float(x) for x in a)

    norm = np.linalg.norm(e, axis=1)[:, None]
    return Metrics(
        tup(convergence_time(t, e, tol)), tup(accuracy(t, e, window)), tup(energy(t, u)),
        tup(peak(u)), tup(chattering_index(t, u, window)), tup(iae(t, e)), tup(ise(t, e)),
        tup(itae(t, e)), tup(rmse(e)), tup(max_abs_error(e)), tup(total_variation(u)),
        float(iae(t, norm)[0]), float(ise(t, norm)[0]), float(itae(t, norm)[0]),
        float(rmse(norm)[0]), float(max_abs_error(norm)[0]), float(tol), float(window),
        tup(saturated_s) if saturated_s is not None else None)
