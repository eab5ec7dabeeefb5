"""Joint dynamics the rigid-body model leaves out: joint friction and rotor inertia (armature).

**Friction.** The torque a joint's friction applies (N·m, ``(nv, N)``), a smooth model:

    τ_f(v) = −b ⊙ v − f_c ⊙ tanh(v / v_s)

with ``b`` the viscous coefficients (N·m·s/rad; N·s/m for a prismatic joint), ``f_c`` the
Coulomb levels (N·m) and ``v_s`` (rad/s) the velocity over which the Coulomb term rises from 0
to ``±f_c`` (``tanh(1) = 76 %`` of it at ``v = v_s``). Optionally a sigmoid term, the friction
model identified on a real Panda by Gaz et al. (2019, :mod:`fxst.plants.identified`; spec
``gaz2019``):

    τ_f(v) −= φ1 ⊙ (σ(φ2 ⊙ (v + φ3)) − σ(φ2 ⊙ φ3)),   σ(x) = 1 / (1 + e^(−x)) = (1 + tanh(x/2)) / 2

(φ1 N·m, φ2 s/rad, φ3 rad/s; zero at rest, its slope at most ``φ1 φ2 / 4``). It is a
function of ``v`` alone, so the plant stays an ODE that the loop's RK4 integrates. What the
smoothing changes against exact stick–slip (set-valued Coulomb friction, ``|τ_f| ≤ f_c`` at
``v = 0``): a joint held by a torque below ``f_c`` does not stick, it creeps at
``|v| ≈ v_s · artanh(|τ| / f_c)``; there is no breakaway; and near ``v = 0`` the friction is a
viscous damper of ``f_c / v_s`` (stiff for a small ``v_s`` on a light joint: the RK4 step must
keep ``dt · f_c / (v_s I) ≲ 2.8``). MuJoCo's own integrator with ``frictionloss``
(``fxst.plants.mujoco_plant``, ``--plant mujoco-native``) gives the exact, set-valued model.

Pinocchio reads a URDF's ``<dynamics damping="b" friction="f_c"/>`` into ``model.damping`` and
``model.friction`` (``(nv,)``), but ``pin.aba`` and ``pin.rnea`` ignore both: this module is what
applies them (:meth:`JointFriction.from_model`).

**Armature** (rotor inertia reflected through the gear, kg·m²): ``model.armature`` ``(nv,)`` is
added to the diagonal of ``M(q)`` by Pinocchio's ABA and CRBA. :func:`with_armature` sets it on a
*copy* of a model (the plant's; the nominal model keeps its own).

Catalogue arms whose URDF has joint dynamics (example-robot-data 6, after locking): xarm7
(damping 10/10/5/5/5/2/2, friction 1 N·m each), z1 (damping 1/2/1/1/1/1, friction 1/2/1/1/1/1),
talos_arm (1 and 1), baxter arms (damping 0.7), panda (damping 0.003), the double pendulums
(damping 0.05); the others (two_link, ur*, kinova, so100/so101, asr_twodof, finger_edu) none.
The default is ``none`` for every arm, also those: the paper's scenario has no friction, and a
URDF's ``<dynamics>`` values are simulator settings rather than identified parameters; ``urdf``
(``--friction urdf``) applies them.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from fxst.errors import ScenarioError
from fxst.plants.identified import GAZ2019_PHI1_NM, GAZ2019_PHI2_S_RAD, GAZ2019_PHI3_RAD_S

__all__ = ["JointFriction", "DEFAULT_V_SMOOTH_RAD_S", "FRICTION_SPECS", "friction_from_spec",
           "with_armature", "armature_from_spec", "friction_rate_s_inv", "check_rk4_step",
           "RK4_REAL_STABILITY", "NominalWithFriction"]

#: RK4's stability limit on the negative real axis, ``|λ dt| ≤ 2.785``
RK4_REAL_STABILITY = 2.785

#: default smoothing velocity ``v_s`` of the Coulomb term (rad/s)
DEFAULT_V_SMOOTH_RAD_S = 0.05

#: the forms :func:`friction_from_spec` accepts
FRICTION_SPECS = {
    "none": "no joint friction (the default)",
    "urdf": "the URDF's <dynamics damping friction> (Pinocchio's model.damping, model.friction)",
    "urdf*K": "the URDF's values times K >= 0 (also urdf×K, urdfxK): an uncertainty",
    "B,F": "viscous B (N·m·s/rad) and Coulomb F (N·m), one value or one per joint joined by /",
    "gaz2019": "the sigmoid friction identified on a real Panda (Gaz et al. 2019), 7 joints; "
               "gaz2019*K scales it",
}


def _vector(values: np.ndarray | float | tuple | list, nv: int, what: str) -> np.ndarray:
    """``values`` as a finite, non-negative ``(nv,)`` array (a scalar is broadcast)."""
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(nv, float(arr[0]))
    if arr.size != nv:
        raise ScenarioError(f"{what} has {arr.size} values; the robot has {nv} joints (give one "
                            "value or one per joint)")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ScenarioError(f"{what} {arr.tolist()} must be finite and >= 0")
    return arr


@dataclass(frozen=True)
class JointFriction:
    """Smooth viscous + Coulomb joint friction, ``τ_f = −b v − f_c tanh(v / v_s)``.

    Attributes:
        viscous_Nms_rad: ``b``, ``(nv,)`` N·m·s/rad (N·s/m prismatic), ≥ 0.
        coulomb_Nm: ``f_c``, ``(nv,)`` N·m (N prismatic), ≥ 0.
        v_smooth_rad_s: ``v_s`` > 0 (rad/s), the Coulomb term's smoothing velocity.
        sigmoid_phi1_Nm, sigmoid_phi2_s_rad, sigmoid_phi3_rad_s: the sigmoid term's ``φ1`` (≥ 0),
            ``φ2`` (≥ 0), ``φ3``, ``(nv,)`` each, or all three empty (no sigmoid term).
    """

    viscous_Nms_rad: tuple[float, ...]
    coulomb_Nm: tuple[float, ...]
    v_smooth_rad_s: float = DEFAULT_V_SMOOTH_RAD_S
    sigmoid_phi1_Nm: tuple[float, ...] = ()
    sigmoid_phi2_s_rad: tuple[float, ...] = ()
    sigmoid_phi3_rad_s: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        b = _vector(self.viscous_Nms_rad, len(self.viscous_Nms_rad), "viscous friction")
        f = _vector(self.coulomb_Nm, len(b), "Coulomb friction")
        vs = float(self.v_smooth_rad_s)
        if not (math.isfinite(vs) and vs > 0):
            raise ScenarioError(f"friction smoothing velocity {self.v_smooth_rad_s!r} must be "
                                "> 0 rad/s")
        object.__setattr__(self, "viscous_Nms_rad", tuple(map(float, b)))
        object.__setattr__(self, "coulomb_Nm", tuple(map(float, f)))
        object.__setattr__(self, "v_smooth_rad_s", vs)
        object.__setattr__(self, "_minus_b", -b[:, None])
        object.__setattr__(self, "_f", f[:, None])
        sig = (self.sigmoid_phi1_Nm, self.sigmoid_phi2_s_rad, self.sigmoid_phi3_rad_s)
        if not any(len(x) for x in sig):
            object.__setattr__(self, "_sigmoid", None)
            return
        p1 = _vector(sig[0], len(b), "sigmoid friction phi1")
        p2 = _vector(sig[1], len(b), "sigmoid friction phi2")
        p3 = np.asarray(sig[2], dtype=float).reshape(-1)
        if p3.size != len(b) or not np.all(np.isfinite(p3)):
            raise ScenarioError(f"sigmoid friction phi3 {p3.tolist()} must be {len(b)} finite "
                                "numbers (rad/s)")
        for name, arr in (("sigmoid_phi1_Nm", p1), ("sigmoid_phi2_s_rad", p2),
                          ("sigmoid_phi3_rad_s", p3)):
            object.__setattr__(self, name, tuple(map(float, arr)))
        half_p1, half_p2 = 0.5 * p1[:, None], 0.5 * p2[:, None]
        object.__setattr__(self, "_sigmoid", (half_p1, half_p2, p3[:, None],
                                              np.tanh(half_p2 * p3[:, None])))

    @classmethod
    def of(cls, viscous_Nms_rad: np.ndarray | float | tuple | list,
           coulomb_Nm: np.ndarray | float | tuple | list, nv: int, *,
           v_smooth_rad_s: float = DEFAULT_V_SMOOTH_RAD_S) -> JointFriction:
        """From scalars or ``(nv,)`` arrays (a scalar serves every joint); ScenarioError on a
        negative, non-finite or wrongly sized value."""
        return cls(tuple(_vector(viscous_Nms_rad, nv, "viscous friction")),
                   tuple(_vector(coulomb_Nm, nv, "Coulomb friction")), v_smooth_rad_s)

    @classmethod
    def from_model(cls, model: pin.Model, *, scale: float = 1.0,
                   v_smooth_rad_s: float = DEFAULT_V_SMOOTH_RAD_S) -> JointFriction:
        """The URDF's ``<dynamics damping friction>`` as Pinocchio read them (``model.damping``,
        ``model.friction``), times ``scale`` ≥ 0."""
        k = float(scale)
        if not (math.isfinite(k) and k >= 0):
            raise ScenarioError(f"friction scale {scale!r} must be a finite number >= 0")
        return cls.of(k * np.asarray(model.damping), k * np.asarray(model.friction), model.nv,
                      v_smooth_rad_s=v_smooth_rad_s)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return len(self.viscous_Nms_rad)

    @property
    def is_zero(self) -> bool:
        """True when every coefficient is 0 (no friction at all)."""
        return not (any(self.viscous_Nms_rad) or any(self.coulomb_Nm)
                    or (any(self.sigmoid_phi1_Nm) and any(self.sigmoid_phi2_s_rad)))

    @property
    def has_sigmoid(self) -> bool:
        """True when the sigmoid term is set (MuJoCo's native integrator cannot apply it)."""
        return bool(self.sigmoid_phi1_Nm)

    def max_slope_Nms_rad(self) -> np.ndarray:
        """The largest ``−∂τ_f/∂v`` of each joint over ``v``, ``(nv,)`` (N·m·s/rad):
        ``b + f_c / v_s + φ1 φ2 / 4`` (the RK4 stiffness check's damping)."""
        slope = np.asarray(self.viscous_Nms_rad) + np.asarray(self.coulomb_Nm) / self.v_smooth_rad_s
        if self.has_sigmoid:
            slope = slope + 0.25 * np.asarray(self.sigmoid_phi1_Nm) * np.asarray(
                self.sigmoid_phi2_s_rad)
        return slope

    def scaled(self, factor: float) -> JointFriction:
        """Every coefficient times ``factor`` ≥ 0."""
        k = float(factor)
        if not (math.isfinite(k) and k >= 0):
            raise ScenarioError(f"friction scale {factor!r} must be a finite number >= 0")
        return JointFriction(tuple(k * b for b in self.viscous_Nms_rad),
                             tuple(k * f for f in self.coulomb_Nm), self.v_smooth_rad_s,
                             tuple(k * p for p in self.sigmoid_phi1_Nm), self.sigmoid_phi2_s_rad,
                             self.sigmoid_phi3_rad_s)

    def torque(self, v: np.ndarray) -> np.ndarray:
        """The friction torque (N·m) at joint velocities ``v`` (rad/s), ``(nv, N)`` → ``(nv, N)``.

        The one expression of the law: every plant and backend calls it, so a column gets the
        same bits alone or in a batch (numpy's ``tanh`` is not ``math.tanh`` to the last bit).
        """
        minus_b, f = self._minus_b, self._f  # type: ignore[attr-defined]
        sigmoid = self._sigmoid  # type: ignore[attr-defined]
        if sigmoid is None:
            return minus_b * v - f * np.tanh(v / self.v_smooth_rad_s)
        half_p1, half_p2, p3, at_rest = sigmoid
        return (minus_b * v - f * np.tanh(v / self.v_smooth_rad_s)
                - half_p1 * (np.tanh(half_p2 * (v + p3)) - at_rest))

    def to_dict(self) -> dict:
        """As a JSON-ready dict."""
        d: dict[str, Any] = {"viscous_Nms_rad": list(self.viscous_Nms_rad),
                             "coulomb_Nm": list(self.coulomb_Nm),
                             "v_smooth_rad_s": self.v_smooth_rad_s}
        if self.has_sigmoid:
            d.update(sigmoid_phi1_Nm=list(self.sigmoid_phi1_Nm),
                     sigmoid_phi2_s_rad=list(self.sigmoid_phi2_s_rad),
                     sigmoid_phi3_rad_s=list(self.sigmoid_phi3_rad_s))
        return d

    @classmethod
    def from_dict(cls, d: dict) -> JointFriction:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(d["viscous_Nms_rad"]), tuple(d["coulomb_Nm"]),
                   float(d.get("v_smooth_rad_s", DEFAULT_V_SMOOTH_RAD_S)),
                   tuple(d.get("sigmoid_phi1_Nm", ())), tuple(d.get("sigmoid_phi2_s_rad", ())),
                   tuple(d.get("sigmoid_phi3_rad_s", ())))


_SCALE = re.compile(r"^(?P<base>.*?)\s*[*×xX]\s*(?P<k>[^*×xX]+)$")


def _split_scale(spec: str) -> tuple[str, float]:
    """``"urdf*2"`` → ``("urdf", 2.0)``; no scale → factor 1."""
    m = _SCALE.match(spec)
    if m is None or not m.group("base"):
        return spec, 1.0
    try:
        k = float(m.group("k"))
    except ValueError:
        raise ScenarioError(f"friction {spec!r}: scale {m.group('k')!r} is not a number") from None
    if not (math.isfinite(k) and k >= 0):
        raise ScenarioError(f"friction {spec!r}: scale {k:g} must be >= 0")
    return m.group("base").strip(), k


def _numbers(text: str, spec: str, what: str) -> list[float]:
    try:
        return [float(x) for x in text.split("/")]
    except ValueError:
        raise ScenarioError(f"friction {spec!r}: {what} {text!r} is not a number or a "
                            "/-separated list of numbers") from None


def friction_from_spec(spec: str, model: pin.Model, *,
                       v_smooth_rad_s: float = DEFAULT_V_SMOOTH_RAD_S) -> JointFriction | None:
    """The friction of ``fxst run --friction SPEC`` for ``model`` (None for ``none``).

    Accepted (:data:`FRICTION_SPECS`): ``none``; ``urdf``; ``urdf*K`` (also ``×K``, ``xK``);
    ``gaz2019`` (``*K``: the Panda's identified sigmoid friction, :mod:`fxst.plants.identified`);
    ``B,F`` with ``B`` and ``F`` a number or one per joint joined by ``/``
    (``10/10/5/5/5/2/2,1``); ``B,F*K`` scales them. ScenarioError names a bad value.
    """
    text = spec.strip()
    if text.lower() == "none":
        return None
    base, k = _split_scale(text)
    if base.lower() == "urdf":
        return JointFriction.from_model(model, scale=k, v_smooth_rad_s=v_smooth_rad_s)
    if base.lower() == "gaz2019":
        if model.nv != len(GAZ2019_PHI1_NM):
            raise ScenarioError(f"friction {spec!r} is the Panda's, identified on its "
                                f"{len(GAZ2019_PHI1_NM)} joints; this robot has {model.nv}")
        zero = (0.0,) * model.nv
        return JointFriction(zero, zero, v_smooth_rad_s, GAZ2019_PHI1_NM, GAZ2019_PHI2_S_RAD,
                             GAZ2019_PHI3_RAD_S).scaled(k)
    parts = base.split(",")
    if len(parts) != 2:
        raise ScenarioError(f"unknown friction {spec!r}; accepted: "
                            + "; ".join(f"{key} ({v})" for key, v in FRICTION_SPECS.items()))
    b = _numbers(parts[0], spec, "viscous")
    f = _numbers(parts[1], spec, "Coulomb")
    return JointFriction.of(b, f, model.nv, v_smooth_rad_s=v_smooth_rad_s).scaled(k)


def with_armature(model: pin.Model, armature_kgm2: np.ndarray | float | tuple | list
                  ) -> pin.Model:
    """A copy of ``model`` with ``model.armature`` set to ``armature_kgm2`` (kg·m², kg for a
    prismatic joint; one value or ``(nv,)``, ≥ 0). Pinocchio's ABA and CRBA add it to the
    diagonal of ``M(q)``; the model passed in is not changed."""
    a = _vector(armature_kgm2, model.nv, "armature")
    out = pin.Model(model)
    out.armature = a
    return out


def armature_from_spec(spec: str, nv: int) -> np.ndarray | None:
    """``fxst run --armature SPEC``: ``none`` (None) or a value in kg·m² for every joint, or one
    per joint joined by ``/``; ``(nv,)``. ScenarioError names a bad value."""
    text = spec.strip()
    if text.lower() == "none":
        return None
    try:
        vals = [float(x) for x in text.split("/")]
    except ValueError:
        raise ScenarioError(f"armature {spec!r} is not 'none', a number (kg·m²) or a "
                            "/-separated list of one per joint") from None
    return _vector(vals, nv, "armature")


def friction_rate_s_inv(model: pin.Model, q: np.ndarray, friction: JointFriction) -> float:
    """The fastest decay rate (1/s) friction gives the plant near ``v = 0`` at configuration
    ``q`` ``(nq,)``, or the fastest over the columns of ``q`` ``(nq, N)``: the largest
    eigenvalue of ``M(q)⁻¹ diag(b + f_c / v_s + φ1 φ2 / 4)`` (``M`` with the model's armature;
    :meth:`JointFriction.max_slope_Nms_rad`)."""
    data = model.createData()
    damping = np.diag(friction.max_slope_Nms_rad())
    qs = np.asarray(q, dtype=float).reshape(model.nq, -1)
    rate = -math.inf
    for j in range(qs.shape[1]):
        mass = pin.crba(model, data, np.ascontiguousarray(qs[:, j]))
        mass = np.triu(mass) + np.triu(mass, 1).T
        rate = max(rate, float(np.linalg.eigvals(np.linalg.solve(mass, damping)).real.max()))
    return rate


def check_rk4_step(model: pin.Model, q: np.ndarray, friction: JointFriction, dt_s: float,
                   where: str = "the robot", at: str = "home") -> float:
    """ScenarioError when the plant step ``dt_s`` (s) puts friction's fastest rate outside
    RK4's stability (``dt · rate > 2.785``, :func:`friction_rate_s_inv` at ``q``, ``(nq,)`` or
    the columns of ``(nq, N)``; ``at`` names them in the message): the run would diverge.
    Returns the rate (1/s)."""
    rate = friction_rate_s_inv(model, q, friction)
    if dt_s * rate > RK4_REAL_STABILITY:
        raise ScenarioError(
            f"friction on {where} is too stiff for RK4 at dt={dt_s:g} s (rate {rate:.3g} 1/s "
            f"at {at} needs dt <= {RK4_REAL_STABILITY / rate:.2g} s): use a smaller --dt, a "
            f"larger friction smoothing velocity (now {friction.v_smooth_rad_s:g} rad/s), or "
            "--plant mujoco-native")
    return rate


class NominalWithFriction:
    """A nominal model that knows the joint friction (``--nominal-friction``): the controller's
    ``rnea(q, v, a) = M a + h − τ_f(v)`` (the torque that also overcomes friction) and
    ``aba(q, v, u) = M⁻¹ (u + τ_f(v) − h)``; every other attribute is the wrapped model's
    (``mass_matrix``, ``gravity``, ``integrate``, ...). Shapes and units as
    :class:`fxst.robots.dynamics.Dynamics`.

    Args:
        dynamics: the nominal dynamics (a ``Dynamics`` or ``PoolDynamics``).
        friction: the friction the controller assumes.
    """

    def __init__(self, dynamics: Any, friction: JointFriction) -> None:
        self.dynamics = dynamics
        self.friction = friction

    def __getattr__(self, name: str) -> Any:
        return getattr(self.dynamics, name)

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``M a + h − τ_f(v)`` (N·m), ``(nv, N)``."""
        return self.dynamics.rnea(q, v, a) - self.friction.torque(v)

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``M⁻¹ (τ + τ_f(v) − h)`` (rad/s²), ``(nv, N)``."""
        return self.dynamics.aba(q, v, tau + self.friction.torque(v))
