"""The Franka Emika Panda as identified on a real arm: the link inertials and joint friction of

    C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic Identification of
    the Franka Emika Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based
    Optimization", IEEE Robotics and Automation Letters 4(4), 2019 (their Supplementary
    Material, revised version of October 15, 2019: Tables I, VIII and IX; the same numbers are
    in their repository ``marcocognetti/FrankaEmikaPandaDynModel``,
    ``matlab/ConvertDynPars2VREP/DynPars2VREP.m`` and ``cpp/.../franka_model.h``).

**Frames.** Their link frames are those of the modified (Craig) Denavit–Hartenberg table of the
Panda (``a = 0, 0, 0, 0.0825, −0.0825, 0, 0.088`` m, ``d = 0.333, 0, 0.316, 0, 0.384, 0, 0``
m, ``α = 0, −π/2, π/2, π/2, −π/2, π/2, π/2``; the flange at ``d = 0.107`` m on frame 7). Frame
``i`` of that table is the frame of example-robot-data's ``panda_link{i}`` (the joint
``panda_joint{i}``'s frame): the URDF writes each Craig step ``RotX(α) TransX(a) RotZ(q)
TransZ(d)`` as the joint origin ``xyz``/``rpy`` and the axis ``z`` (tests/test_identified.py
checks the two forward kinematics agree at random ``q``). So the mapping is the identity:
each link's mass, centre of mass ``c`` (m, in link frame ``i``) and inertia about the centre
of mass in link frame ``i``'s axes (kg·m², ``[Ixx, Ixy, Ixz, Iyy, Iyz, Izz]``) go into the
URDF's ``<inertial>`` of ``panda_link{i}`` with ``origin xyz = c``, ``rpy = 0``.

``c1z`` is not identifiable (joint 1's axis is vertical): the paper leaves it open ("*" in
Table VIII); :func:`identified_panda_urdf` keeps the URDF's value. Their model is the arm
to the flange (link 7's 0.736 kg with its centre of mass 0.045 m short of the flange); the
Franka Hand of example-robot-data's URDF (0.73 kg, fingers 2 × 0.015 kg) stays on top of it.

**Friction** (Table I), per joint ``j``, the torque the motor spends on friction (N·m):

    τ_f,j(q̇) = φ1,j / (1 + exp(−φ2,j (q̇_j + φ3,j))) − φ1,j / (1 + exp(−φ2,j φ3,j))

(φ1 in N·m, φ2 in s/rad, φ3 in rad/s; zero at rest). fxst's plant gets its negative
(:class:`fxst.plants.joint_friction.JointFriction`, spec ``gaz2019``): the torque friction applies.

This module is numbers and the URDF text; it imports nothing of fxst's dynamics.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

__all__ = ["PAPER", "GAZ2019_MASS_KG", "GAZ2019_COM_M", "GAZ2019_INERTIA_KGM2",
           "GAZ2019_PHI1_NM", "GAZ2019_PHI2_S_RAD", "GAZ2019_PHI3_RAD_S", "PANDA_MDH",
           "PANDA_FLANGE_D_M", "IDENTIFIED_PANDA", "identified_panda_urdf", "gaz2019_friction_Nm"]

#: the source of every number in this module
PAPER = ("C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, 'Dynamic "
         "Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters "
         "Using Penalty-Based Optimization', IEEE RA-L 4(4), 2019, Supplementary Material")

#: link masses m1..m7 (kg), Table VIII (p̂)
GAZ2019_MASS_KG = (4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 7.35522e-01)

#: centres of mass (m) in link frames 1..7, Table VIII; c1z is not identifiable ("*"): None
GAZ2019_COM_M: tuple[tuple[float, float, float | None], ...] = (
    (3.875e-03, 2.081e-03, None),
    (-3.141e-03, -2.872e-02, 3.495e-03),
    (2.7518e-02, 3.9252e-02, -6.6502e-02),
    (-5.317e-02, 1.04419e-01, 2.7454e-02),
    (-1.1953e-02, 4.1065e-02, -3.8437e-02),
    (6.0149e-02, -1.4117e-02, -1.0517e-02),
    (1.0517e-02, -4.252e-03, 6.1597e-02),
)

#: inertia about the centre of mass in link frame i's axes (kg·m²), Table IX:
#: ``(Ixx, Ixy, Ixz, Iyy, Iyz, Izz)``
GAZ2019_INERTIA_KGM2 = (
    (7.0337e-01, -1.3900e-04, 6.7720e-03, 7.0661e-01, 1.9169e-02, 9.1170e-03),
    (7.9620e-03, -3.9250e-03, 1.0254e-02, 2.8110e-02, 7.0400e-04, 2.5995e-02),
    (3.7242e-02, -4.7610e-03, -1.1396e-02, 3.6155e-02, -1.2805e-02, 1.0830e-02),
    (2.5853e-02, 7.7960e-03, -1.3320e-03, 1.9552e-02, 8.6410e-03, 2.8323e-02),
    (3.5549e-02, -2.1170e-03, -4.0370e-03, 2.9474e-02, 2.2900e-04, 8.6270e-03),
    (1.9640e-03, 1.0900e-04, -1.1580e-03, 4.3540e-03, 3.4100e-04, 5.4330e-03),
    (1.2516e-02, -4.2800e-04, -1.1960e-03, 1.0027e-02, -7.4100e-04, 4.8150e-03),
)

#: friction φ1 (N·m), φ2 (s/rad), φ3 (rad/s) per joint, Table I
GAZ2019_PHI1_NM = (0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489)
GAZ2019_PHI2_S_RAD = (5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336)
GAZ2019_PHI3_RAD_S = (0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526)

#: the Panda's modified (Craig) DH table: per joint ``(a_{i-1} m, α_{i-1} rad, d_i m)``
PANDA_MDH = ((0.0, 0.0, 0.333), (0.0, -math.pi / 2, 0.0), (0.0, math.pi / 2, 0.316),
             (0.0825, math.pi / 2, 0.0), (-0.0825, -math.pi / 2, 0.384),
             (0.0, math.pi / 2, 0.0), (0.088, math.pi / 2, 0.0))
#: the flange's offset along frame 7's z (m)
PANDA_FLANGE_D_M = 0.107

#: the identified Panda's URDF, shipped in the project's ``robots/`` folder
#: (:func:`fxst.robots.robot.robots_dir`): the name ``--plant-urdf`` takes for it
IDENTIFIED_PANDA = "panda_identified"


def gaz2019_friction_Nm(v_rad_s: float, joint: int) -> float:
    """Their friction torque ``τ_f,j(q̇)`` (N·m, the motor's side: positive for ``q̇ > 0``)
    of joint ``joint`` (0-based) at velocity ``v_rad_s`` (rad/s), in their form."""
    p1, p2, p3 = GAZ2019_PHI1_NM[joint], GAZ2019_PHI2_S_RAD[joint], GAZ2019_PHI3_RAD_S[joint]
    return p1 / (1.0 + math.exp(-p2 * (v_rad_s + p3))) - p1 / (1.0 + math.exp(-p2 * p3))


def _fmt(x: float) -> str:
    return repr(float(x))


def identified_panda_urdf(base_urdf: str | Path) -> str:
    """The text of ``base_urdf`` (example-robot-data's ``panda.urdf``) with the
    ``<inertial>`` of ``panda_link1`` … ``panda_link7`` set to the paper's (module docstring:
    mass, ``origin xyz`` = the centre of mass, ``rpy = 0``, the inertia about it); ``c1z`` and
    everything else (joints, limits, the hand, meshes) as in ``base_urdf``."""
    tree = ET.parse(str(base_urdf))
    root = tree.getroot()
    links = {link.get("name"): link for link in root.findall("link")}
    for i in range(7):
        name = f"panda_link{i + 1}"
        link = links.get(name)
        if link is None:
            raise ValueError(f"{base_urdf}: no link {name!r}; expected example-robot-data's "
                             "panda.urdf")
        inertial = link.find("inertial")
        if inertial is None:
            inertial = ET.SubElement(link, "inertial")
        origin = inertial.find("origin")
        old_z = 0.0
        if origin is not None:
            old_z = float(origin.get("xyz", "0 0 0").split()[2])
            inertial.remove(origin)
        for tag in ("mass", "inertia"):
            el = inertial.find(tag)
            if el is not None:
                inertial.remove(el)
        cx, cy, cz = GAZ2019_COM_M[i]
        ET.SubElement(inertial, "origin", {
            "rpy": "0 0 0", "xyz": " ".join(_fmt(c) for c in (cx, cy, old_z if cz is None
                                                                 else cz))})
        ET.SubElement(inertial, "mass", {"value": _fmt(GAZ2019_MASS_KG[i])})
        ixx, ixy, ixz, iyy, iyz, izz = GAZ2019_INERTIA_KGM2[i]
        ET.SubElement(inertial, "inertia", {
            "ixx": _fmt(ixx), "ixy": _fmt(ixy), "ixz": _fmt(ixz), "iyy": _fmt(iyy),
            "iyz": _fmt(iyz), "izz": _fmt(izz)})
    root.insert(0, ET.Comment(
        " panda_link1..7 <inertial>: identified on a real Panda by " + PAPER
        + " (Tables VIII, IX; c1z not identifiable, kept from example-robot-data). Generated by "
        # the shipped file's bytes are in the suite hash, so its text keeps the module's old path
        "fxst.identified.identified_panda_urdf from example-robot-data's panda.urdf; friction "
        "(Table I): the friction spec gaz2019 of fxst. "))
    ET.indent(tree, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"
