"""The fixed-step closed loop: RK4 plant, zero-order-hold control, controller state on the
control clock.

One plant step is ``dt`` (s); the control period is ``m · dt`` for an integer ``m ≥ 1``. At each
control tick ``t_k = k m dt`` the controller measures ``(q, v)``, returns ``u_k``, and its own
state advances by explicit Euler, ``x_{k+1} = x_k + m dt ẋ_k``; ``u_k`` is held while the true
(perturbed, disturbed) plant is integrated over ``m`` RK4 steps, the perturbation and ``d(t)``
evaluated at each RK4 stage time. Configurations are advanced with ``pin.integrate``.

Everything is column-batched: ``N`` runs advance in lock-step (``N = 1`` for one run). A column
whose state diverges (non-finite, or ``|v|`` above ``v_max``) or whose controller fails is
frozen and marked failed with its reason and time; the others go on.

Backends (:mod:`fxst.dynamics`): one run calls ``pin.aba`` / ``pin.rnea`` directly; a batch
(``N > 1``) goes through ``pin.abaInParallel`` / ``pin.rneaInParallel`` over a ``pin.ModelPool``
for the plant and for the nominal model. The perturbation depends on ``t`` only, so at each RK4
stage the perturbed inertials are copied into every model of the plant's pool and serve all
``N`` columns. Both backends run ABA in the ``WORLD`` convention (that of ``abaInParallel``),
so a batch column and the same run alone are the same computation: equal to 1e-12 in the tests,
bit for bit with the shipped controllers (whose numpy arithmetic is column by column).

Recorded at every ``record_every``-th tick (shapes ``(K, n, N)``): ``q, v, q_ref, v_ref, e, u,
s, eta_hat, eta`` with ``η = aba_true(q, v, u + d) − aba_nominal(q, v, u)``, the lumped
uncertainty of (2) computed from the true plant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from fxst.clock import control_ticks, steps_per_period
from fxst.controllers.base import Controller, ControllerError, ControlOutput
from fxst.disturbance import Disturbance
from fxst.dynamics import ABA_CONVENTION, Dynamics, PoolDynamics, default_threads
from fxst.perturbation import Perturbation, PerturbedModel
from fxst.reference import Reference

__all__ = ["LoopResult", "run_loop"]

RECORDED = ("q", "v", "q_ref", "v_ref", "e", "u", "s", "eta_hat", "eta")
#: Default OpenMP threads of a batch: one per this many columns, up to the cores (measured on
#: 2 cores: 2 threads on 16 columns ran 5-10x slower than 1 while another process was busy).
COLUMNS_PER_THREAD = 128


@dataclass(frozen=True)
class LoopResult:
    """Raw output of :func:`run_loop` (arrays ``(K, n, N)``, ``t`` ``(K,)``).

    ``failed[j]`` is the reason column ``j`` failed ("" when it did not), ``t_fail[j]`` the time
    (s, NaN when it did not); ``saturated_s`` ``(nv, N)`` the time (s) each joint's torque was
    clipped (None without an effort limit).
    """

    t: np.ndarray
    arrays: dict[str, np.ndarray]
    failed: tuple[str, ...]
    t_fail: np.ndarray
    saturated_s: np.ndarray | None = None


def run_loop(model: pin.Model, controller: Controller, reference: Reference,
             perturbation: Perturbation, disturbance: Disturbance, theta0: np.ndarray,
             v0: np.ndarray, duration: float, dt: float, control_period: float,
             record_every: int = 1, v_max: float = 1e4,
             effort_limit: np.ndarray | None = None, *, record: bool = True,
             on_tick: Callable[[int, float, np.ndarray, np.ndarray], None] | None = None,
             backend: str = "auto", threads: int | None = None) -> LoopResult:
    """Simulate ``N`` closed-loop runs in lock-step.

    Args:
        model: the nominal Pinocchio model (the controller's); the plant is a perturbed copy.
        theta0: initial tangent coordinates at neutral (rad), ``(nv, N)``; ``q0 = neutral ⊕ θ0``.
        v0: initial velocity (rad/s), ``(nv, N)``.
        duration, dt, control_period: horizon, plant step, control period (s).
        record_every: keep one control tick in this many.
        v_max: a column with ``max |v|`` above this (rad/s) is marked diverged.
        effort_limit: if given, ``(nv,)`` torque limits (N·m): the applied torque is the law's
            clipped to ``±effort_limit`` (recorded ``u`` is the applied one), and the time each
            joint spends saturated is counted in ``LoopResult.saturated_s``.
        record: False records nothing (``LoopResult.arrays`` are empty): for sweeps that keep
            only :class:`fxst.running_metrics.RunningMetrics` fed through ``on_tick``.
        on_tick: called at every control tick ``k`` (time ``t`` s) as ``on_tick(k, t, e, u)``
            with the error ``e`` (rad) and the applied torque ``u`` (N·m), ``(nv, N)`` each.
        backend: ``"serial"`` (``pin.aba`` / ``pin.rnea`` per column), ``"pool"``
            (:class:`fxst.dynamics.PoolDynamics`), or ``"auto"``: serial for ``N = 1``, pool
            for ``N > 1``.
        threads: OpenMP threads of the pool backend (default: the cores, but at most one per
            ``COLUMNS_PER_THREAD`` columns — smaller batches lose more to the threads'
            spin-waiting than they gain).
    """
    m = steps_per_period(dt, control_period)
    n_ticks = control_ticks(duration, control_period)
    nv = model.nv
    theta0 = np.asarray(theta0, dtype=float).reshape(nv, -1)
    n_runs = theta0.shape[1]
    if backend not in ("auto", "serial", "pool"):
        raise ValueError(f"backend {backend!r} is not one of 'auto', 'serial', 'pool'")
    use_pool = backend == "pool" or (backend == "auto" and n_runs > 1)
    if use_pool and threads is None:
        threads = min(default_threads(), max(1, n_runs // COLUMNS_PER_THREAD))
    nominal = PoolDynamics(model, threads) if use_pool else Dynamics(model)
    v = np.array(np.broadcast_to(np.asarray(v0, dtype=float).reshape(nv, -1), (nv, n_runs)))
    neutral = pin.neutral(model)[:, None]
    q = nominal.integrate(np.repeat(neutral, n_runs, axis=1), theta0)

    plant = PerturbedModel(model, perturbation)
    true = PoolDynamics(plant.model, threads) if use_pool else Dynamics(plant.model)
    perturbed = not perturbation.is_zero
    if len(disturbance.terms) != nv:
        raise ValueError(f"disturbance has {len(disturbance.terms)} terms; the robot has {nv} "
                         "joints")
    if reference.nv != nv:
        raise ValueError(f"reference has {reference.nv} joints; the robot has {nv}")

    # everything that depends on t alone is sampled once, up front
    n_steps = n_ticks * m
    t_half = np.arange(2 * n_steps + 1) * (dt / 2.0)         # plant stage times, index 2i (+1)
    d_half = (disturbance.sample(t_half) if not disturbance.is_zero
              else np.zeros((len(t_half), nv)))[:, :, None]
    th, dth, ddth = reference.sample(t_half[::2 * m])         # control ticks
    if nominal.euclidean:
        q_ref = th[:, :, None] + neutral[None]
    else:
        q_ref = np.stack([nominal.integrate(neutral, x[:, None]) for x in th])
    v_ref, a_ref = dth[:, :, None], ddth[:, :, None]

    if perturbed:
        plant.precompute(t_half)

    at_index = plant.at_index if perturbed else (lambda h: None)
    if use_pool:
        # one perturbed model per stage time serves every column: copy it into the pool
        joint_ids = tuple(plant.model.getJointId(lp.joint) for lp in perturbation.links)
        pool_aba, sync, synced = true.aba, true.sync_inertias, [-1]

        def accel(h: int, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
            """True acceleration at half-step index ``h`` (time ``h dt / 2``)."""
            if perturbed and h != synced[0]:  # RK4's two mid-point stages share h
                at_index(h)
                sync(joint_ids)
                synced[0] = h
            return pool_aba(q, v, u + d_half[h])
    elif n_runs == 1:  # the same call as Dynamics.aba, without its dispatch (hot path)
        aba, true_model, true_data, world = pin.aba, true.model, true.data, ABA_CONVENTION

        def accel(h: int, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
            """True acceleration at half-step index ``h`` (time ``h dt / 2``)."""
            at_index(h)
            return aba(true_model, true_data, q, v, u + d_half[h], world)[:, None]
    else:
        def accel(h: int, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
            """True acceleration at half-step index ``h`` (time ``h dt / 2``)."""
            at_index(h)
            return true.aba(q, v, u + d_half[h])

    integrate = (lambda q, dv: q + dv) if nominal.euclidean else nominal.integrate
    rec: dict[str, list] = {k: [] for k in RECORDED}
    t_rec: list[float] = []
    failed = [""] * n_runs
    t_fail = np.full(n_runs, np.nan)
    alive = np.ones(n_runs, dtype=bool)
    frozen: tuple[np.ndarray, np.ndarray] | None = None

    def fail(cols: np.ndarray, reason: str, t: float) -> None:
        nonlocal frozen
        for j in np.flatnonzero(cols & alive):
            failed[j] = reason
            t_fail[j] = t
        alive[cols] = False
        frozen = (q_good.copy(), v_good.copy())

    e = nominal.difference(q_ref[0], q)
    name = getattr(controller, "name", type(controller).__name__)
    try:
        x = controller.reset(nominal, q, v, e, v - v_ref[0])
    except ControllerError:
        raise  # a gain this robot does not accept: bad input, not a failed run
    except Exception as exc:  # a user controller may raise anything: every run fails at t = 0
        reason = f"controller {name!r} raised {type(exc).__name__} in reset: {exc}"
        return LoopResult(t=np.zeros(0), arrays={k: np.zeros((0, nv, n_runs)) for k in RECORDED},
                          failed=(reason,) * n_runs, t_fail=np.zeros(n_runs))
    h2, h6 = dt / 2.0, dt / 6.0
    zeros = np.zeros((nv, n_runs))  # the torque of a failed law; the signal a law lacks
    q_good, v_good = q, v
    limit = None
    if effort_limit is not None:
        limit = np.asarray(effort_limit, dtype=float).reshape(nv, 1)
        saturated = np.zeros((nv, n_runs))
    for k in range(n_ticks + 1):
        i0 = k * m
        t = t_half[2 * i0]
        qr, vr, ar = q_ref[k], v_ref[k], a_ref[k]
        if k:
            e = nominal.difference(qr, q)
        de = v - vr
        try:
            out = controller.law(t, q, v, e, de, ar, x)
            u = out.u
            if getattr(u, "shape", None) != (nv, n_runs):
                raise ValueError(f"torque has shape {getattr(u, 'shape', None)}, expected "
                                 f"{(nv, n_runs)}")
        except Exception as exc:  # a user controller may raise anything: the run is failed
            fail(alive, f"controller {name!r} raised {type(exc).__name__}: {exc}", t)
            out = ControlOutput(u=zeros)
            u = zeros
        if limit is not None and (clipped := np.abs(u) > limit).any():
            bad = ~np.isfinite(u).all(axis=0)
            if bad.any():  # clipping would hide it: a non-finite torque fails its column
                fail(bad, f"controller {name!r} returned a non-finite torque", t)
                u = np.where(bad, 0.0, u)
            u = np.clip(u, -limit, limit)
            if k < n_ticks:
                saturated += control_period * clipped
        a1 = accel(2 * i0, q, v, u)
        if on_tick is not None:
            on_tick(k, t, e, u)
        if record and k % record_every == 0:
            a_nom = (out.a_cmd if out.a_cmd is not None and u is out.u
                     else nominal.aba(q, v, u))
            for key, val in (("q", q), ("v", v), ("q_ref", qr), ("v_ref", vr), ("e", e),
                             ("u", u), ("s", out.s), ("eta_hat", out.eta_hat),
                             ("eta", a1 - a_nom)):
                rec[key].append(zeros if val is None else val)
            t_rec.append(t)
        if k == n_ticks:
            break
        q_good, v_good = q, v
        try:
            x = x + control_period * controller.derivative(t, q, v, e, de, u, x, out)
        except Exception as exc:
            fail(alive, f"controller {name!r} raised {type(exc).__name__}: {exc}", t)
        for j in range(m):
            h = 2 * (i0 + j)
            if j:
                a1 = accel(h, q, v, u)
            v2 = v + h2 * a1
            a2 = accel(h + 1, integrate(q, h2 * v), v2, u)
            v3 = v + h2 * a2
            a3 = accel(h + 1, integrate(q, h2 * v2), v3, u)
            v4 = v + dt * a3
            a4 = accel(h + 2, integrate(q, dt * v3), v4, u)
            q = integrate(q, h6 * (v + 2.0 * (v2 + v3) + v4))
            v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
        if not np.abs(v).max() < v_max and (
                diverged := ~(np.abs(v).max(axis=0) < v_max) & alive).any():
            bad_u = diverged & ~np.isfinite(u).all(axis=0)
            if bad_u.any():
                fail(bad_u, f"controller {name!r} returned a non-finite torque", t)
            fail(diverged, f"state diverged (|v| > {v_max:g} rad/s or not finite)",
                 t_half[2 * (i0 + m)])
        if frozen is not None:
            q[:, ~alive] = frozen[0][:, ~alive]
            v[:, ~alive] = frozen[1][:, ~alive]
        if frozen is not None and not alive.any():
            break  # every column failed: keep what was recorded so far
    arrays = {k: np.array(v_list) if v_list else np.zeros((0, nv, n_runs))
              for k, v_list in rec.items()}
    return LoopResult(t=np.array(t_rec), arrays=arrays, failed=tuple(failed), t_fail=t_fail,
                      saturated_s=saturated if limit is not None else None)
