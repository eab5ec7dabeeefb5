"""How far the Panda URDF's torques are from the identified model's, along the bench's reference.

Along the suite's panda reference (``robot_defaults``' sinusoids, 1 s at the suite's ``dt``),
the inverse-dynamics torque ``τ = M(q) q̈ + h(q, q̇) − τ_f(q̇)`` of each plant against the
controller's URDF (``τ_URDF``, no friction): RMS per joint over the samples, N·m and % of the
joint's effort limit. Plants:

- ``identified``: the suite's ``identified`` condition — robots/panda_identified (Gaz et al.
  2019's link inertials) with their friction (``gaz2019``);
- ``their model + hand`` (with ``--gaz-model EXE``): the authors' own published model (their
  identified dynamic coefficients, C++ ``MassMatrix``/``CoriolisMatrix``/``GravityVector``/
  ``Friction``, g0 = 9.80665) built outside fxst into ``EXE``, a driver that reads ``q q̇`` (14
  numbers) per line on stdin and prints ``M`` (49), ``C q̇`` (7), ``g`` (7), ``τ_f`` (7) per line
  (tests/data/gaz2019_reference.json says how it was built), plus the URDF's hand, which their
  model does not have;
- ``every link ×1.2``: the extreme of the ``random20`` condition;
- ``1 kg payload``: the ``payload`` condition (at the end-effector).

    python benchmarks/identified_torques.py [--gaz-model /path/to/driver]
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from fxst.bench.tasks.suite import load_suite
from fxst.plants.joint_friction import friction_from_spec
from fxst.plants.payload import Payload
from fxst.plants.plant_urdf import load_plant_model, plant_urdf_path
from fxst.robots.catalog import load_robot
from fxst.scenario import robot_defaults


def _rnea(model: pin.Model, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    data = model.createData()
    return np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(len(q))])


def _hand_torque(robot, q, v, a) -> np.ndarray:
    """The URDF hand's (and fingers') share of ``τ_URDF``: rnea is linear in the inertials."""
    root = ET.parse(plant_urdf_path("panda_identified")).getroot()
    for link in root.findall("link"):
        if link.get("name") in ("panda_hand", "panda_leftfinger", "panda_rightfinger"):
            inertial = link.find("inertial")
            inertial.find("mass").set("value", "0")
            for key in inertial.find("inertia").attrib:
                inertial.find("inertia").set(key, "0")
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
        f.write(ET.tostring(root, encoding="unicode"))
    no_hand = load_plant_model(robot, f.name)
    return _rnea(robot.model, q, v, a) - _rnea(no_hand, q, v, a)


def _their_model(exe: str, q, v, a) -> np.ndarray:
    text = "\n".join(" ".join(repr(float(x)) for x in np.r_[qk, vk])
                     for qk, vk in zip(q, v, strict=True))
    out = subprocess.run([exe], input=text, capture_output=True, text=True, check=True)
    rows = [np.array(line.split(), dtype=float) for line in out.stdout.strip().splitlines()]
    tau = []
    for x, ak in zip(rows, a, strict=True):
        mass, c, g, f = x[:49].reshape(7, 7), x[49:56], x[56:63], x[63:70]
        tau.append(mass @ ak + c + g + f)
    return np.array(tau)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--gaz-model", metavar="EXE", help="the authors' model, built outside fxst")
    args = ap.parse_args()
    suite = load_suite()
    robot = load_robot("panda")
    reference = robot_defaults(robot)["reference"]
    t = np.arange(0.0, suite.duration("panda") + 0.5 * suite.dt_s, suite.dt_s)
    q, v, a = reference.sample(t)
    tau_urdf = _rnea(robot.model, q, v, a)
    ident = load_plant_model(robot, "panda_identified")
    friction = friction_from_spec("gaz2019", ident)
    assert friction is not None
    tau_f = -friction.torque(v.T).T  # the torque the motors spend on friction
    cols = {"identified": _rnea(ident, q, v, a) + tau_f}
    if args.gaz_model:
        cols["their model + hand"] = _their_model(args.gaz_model, q, v, a) + _hand_torque(
            robot, q, v, a)
    heavy = pin.Model(robot.model)
    for j in range(1, heavy.njoints):
        heavy.inertias[j] = pin.Inertia.FromDynamicParameters(
            1.2 * heavy.inertias[j].toDynamicParameters())
    cols["every link ×1.2"] = _rnea(heavy, q, v, a)
    payload = Payload(1.0).applied(robot.model)
    cols["1 kg payload"] = _rnea(payload, q, v, a)
    limit = np.asarray(robot.model.effortLimit)
    rms_urdf = np.sqrt((tau_urdf ** 2).mean(axis=0))
    head = "| joint | effort limit (N·m) | RMS τ_URDF (N·m) | " + " | ".join(
        f"{k}: RMS Δτ N·m (% limit)" for k in cols) + " |"
    print(f"panda, the bench's reference, {t[-1]:g} s at dt = {suite.dt_s:g} s "
          f"({len(t)} samples)\n")
    print(head)
    print("|" + "---|" * (3 + len(cols)))
    for j, name in enumerate(robot.joint_names):
        cells = []
        for tau in cols.values():
            rms = float(np.sqrt(((tau[:, j] - tau_urdf[:, j]) ** 2).mean()))
            cells.append(f"{rms:.3f} ({100 * rms / limit[j]:.2f} %)")
        print(f"| {name} | {limit[j]:g} | {rms_urdf[j]:.2f} | " + " | ".join(cells) + " |")
    inertial = np.abs(_rnea(ident, q, v, a) - tau_urdf).max()
    print(f"\nidentified plant's inertial part − URDF: max |Δτ| = {inertial:.3g} N·m "
          "(the same link inertials)")


if __name__ == "__main__":
    main()
