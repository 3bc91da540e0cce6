"""The fingers as simulation models: MJCF (MuJoCo) for the coupled finger and the spatial hand.

Pure Python and numpy: the XML is built as text (:mod:`xml.etree.ElementTree`), nothing here
imports MuJoCo. Lengths in the files are metres, masses kilograms, angles radians (the SI units
MuJoCo expects); the core's millimetres are converted once, with
:data:`kinematics.conventions.M_PER_MM`.

* :func:`coupled_finger_mjcf` -- the Escorcia-Hernandez coupled finger: base, rotator (q0), the
  three phalanges (q1, q2, q3), a ``fingertip`` site, and the mechanical coupling q3 = kq q2
  (Eq 3) as a joint equality ``polycoef="0 kq 0 0 0"``. (The URDFs in ``assets/`` carry the
  coupling as a ``<mimic>`` joint: yourdfpy honours it; MuJoCo 3.x and pybullet ignore it;
  MuJoCo 4.x turns it into a joint equality; this file states it explicitly.)
* :func:`hand_mjcf` -- the Hamon hand: the palm and three spatial fingers, every finger a closed
  multi-loop linkage. See "Spanning tree and cut joints" below.

Joint types of the real mechanism (Hamon et al. 2021, section 3.2; ``kinematics/README.md``,
"Geometric model"): revolute joints at O1 (theta1, the proximal link on the palm), at O2, O3,
O4, O5 (the spherical four-bar: four axes through the sphere centre C; theta2 at O2), at O6
(theta6) and O7 (theta7), at P1 and P6 (the crosses turning about C->P1 and C->P6), at P2 and
P5 (lever and rocker on the crosses, about the five-bar normal V: with the crosses, (P1, P2)
and (P5, P6) are universal joints), at P3 and P4 (the five-bar); spherical joints (ball and
socket) at P7 and P8 (the two ends of the RSSR rod) and at P9 and P11 (the two ends of the
actuator); the actuated prismatic joint P10 between the actuator's cylinder and rod, whose
length is d0 = |P9 P11|.

Spanning tree and cut joints (one finger; every body is a rigid link of
:data:`kinematics.spherical_finger.LINK_NAMES`, named ``finger<i>_<link>``)::

    palm --O1 theta1--> proximal --O2 theta2--> crank_1 --O3--> coupler --O6 theta6-->
             intermediate --O7 theta7--> distal
                                                    coupler --P6--> cross_6 --P5--> rocker
                                                         rocker --P4--> five_bar_coupler
                                                         rocker --P7 (ball)--> rssr_rod
                        proximal --O5--> crank_2
                        proximal --P1--> cross_1 --P2--> lever
    palm --P11 (ball)--> actuator_cylinder --P10 (slide, d0)--> actuator_rod

A finger has 15 rigid links (its part of the palm included) and 18 joints: a spanning tree
uses 14 of them, so 4 joints are cut, one per independent loop, and closed by equality
constraints between a site on each of the two bodies the joint joins:

* O4 (revolute, spherical four-bar): ``connect`` at O4 and at C, two points of its axis C->O4
  (the one at C is redundant in this spherical loop, where every body turns about C, and is
  kept so that the cut is a revolute whatever the design);
* P3 (revolute, five-bar): ``connect`` at P3 and at P3 + 10 mm along the five-bar normal V;
* P8 (ball, RSSR rod on the distal phalanx): one ``connect``;
* P9 (ball, actuator rod on the lever): one ``connect``.

Each ``connect`` names two sites (``site1``, ``site2``), so MuJoCo's residual is the distance
between two independently placed points, not zero by construction. The model's mobility is the
mechanism's: q = (theta1, theta2, theta6, theta7) plus the idle spins of the RSSR rod and of the
actuator about their own axes (6 per finger; ``tests/test_export.py`` checks the rank).

qpos0 is the project's solved pose ``q`` (home by default): every body is placed at its link
frame from :func:`kinematics.hand.hand_pose` at ``q``, so every equality holds at qpos0 to
rounding. Joint values: ``finger<i>_theta1 .. _theta7`` read the project's angles (rad, the sign
convention of ``kinematics/README.md``: positive closes), ``finger<i>_d0`` reads d0 (m), and a
passive hinge reads its turn from the home pose (0 at home), whatever pose was exported; this is
done with each joint's ``ref``. Keyframes ``home``, ``neutral``, ``cylindrical``, ``spherical``
hold the grasp presets (:func:`kinematics.hand.grasp_configuration`).

Actuation (one actuator per finger, as in the paper): ``finger<i>_stroke``, a position servo on
the P10 slide whose control is the shortening of d0 from the exported pose (m; positive pulls,
i.e. closes, the sign of f10 in ``kinematics/README.md``), or, with ``actuator="force"``,
``finger<i>_f10``, a force (N, positive pulls). Return springs (the paper's "springs will allow
the fingers to return to a neutral posture") act on theta1, theta2, theta6, theta7 with rest at
the exported pose.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kinematics._validation import as_finite_scalar, as_float_array
from kinematics.conventions import M_PER_MM
from kinematics.coupled_finger import CoupledFingerParams
from kinematics.hand import (
    FINGER_COUNT,
    GRASP_NAMES,
    HandParams,
    grasp_configuration,
    hand_pose,
)
from kinematics.link_shapes import CONTACT_LINKS, LINK_CAPSULES
from kinematics.spherical_finger import LINK_NAMES, POINT_NAMES, home_configuration

__all__ = [
    "COUPLED_FINGER_SERVO",
    "CUT_JOINTS",
    "DENSITY_KG_PER_M3",
    "MATERIAL",
    "NAMED_JOINTS",
    "TREE_JOINTS",
    "CoupledFingerDrawing",
    "HandModelSettings",
    "ServoRating",
    "coupled_finger_mjcf",
    "hand_mjcf",
    "main",
]

# --------------------------------------------------------------------------------------------
# Material, motors, drawing sizes: the numbers the simulation models add to the kinematics
# --------------------------------------------------------------------------------------------

#: The material every link is assumed to be made of (no paper gives one): solid aluminium.
MATERIAL = "aluminium alloy 6061-T6"
#: Its density, kg/m^3 (2.70 g/cm^3: ASM Handbook Vol. 2, "Properties of Wrought Aluminum
#: Alloys", 6061). Inertials of the URDFs (trimesh mass properties of the meshes) and of the
#: MJCFs (MuJoCo's, from the primitive geoms) both use it.
DENSITY_KG_PER_M3 = 2700.0


@dataclass(frozen=True)
class ServoRating:
    """A motor class the joint limits are derived from.

    Attributes:
        name: the product and its operating point.
        stall_torque: N m, the torque at which the motor stops (the URDF ``effort``).
        no_load_speed: rad/s, the speed with no load (the URDF ``velocity``).
        source: where the two numbers are printed.
    """

    name: str
    stall_torque: float
    no_load_speed: float
    source: str


#: The coupled finger's joints (q0, q1, q2 driven through cables, q3 coupled) get the limits of
#: one small smart servo per joint with a 1:1 transmission (the paper says "three electric
#: motors ... through a cable-based transmission" and names none).
COUPLED_FINGER_SERVO = ServoRating(
    name="ROBOTIS Dynamixel XM430-W350 at 12 V",
    stall_torque=4.1,
    no_load_speed=46.0 * 2.0 * math.pi / 60.0,
    source="ROBOTIS e-Manual, XM430-W350 specifications: stall torque 4.1 N m (12.0 V, 2.3 A), "
    "no-load speed 46 rev/min (12.0 V)",
)


@dataclass(frozen=True)
class CoupledFingerDrawing:
    """Sizes of the coupled finger's solids (mm): no paper gives them, they change no kinematics.

    Used by the URDF meshes (``assets/build_assets.py``) and by :func:`coupled_finger_mjcf`.
    """

    phalanx_radius: float = 6.0
    intermediate_radius: float = 5.4
    tip_radius: float = 5.0
    base_radius: float = 14.0
    base_height: float = 8.0


#: Which contact point each contact link carries.
CONTACT_POINTS = {"crank_1": "S1", "crank_2": "S2", "intermediate": "S3", "distal": "S4"}


@dataclass(frozen=True)
class HandModelSettings:
    """Everything :func:`hand_mjcf` adds to the kinematics (mm, N, s unless stated).

    None of these numbers comes from the paper (it gives no masses, springs or motor); each is a
    modelling choice, stated here once.

    Attributes:
        spring_stiffness: return springs on (theta1, theta2, theta6, theta7), N mm/rad, rest at
            the exported pose. Default 0 on theta1 (the actuator drives it) and 10 N mm/rad on
            the others: 0.01 N m/rad, a small torsion spring; with f10 = 1 N (the core's unit
            force) the actuator's torques at home (26.3, 0, 8.4, 4.4 N mm) bend a phalanx
            by a few degrees.
        joint_damping: viscous damping on theta1, theta2, theta6, theta7, N mm s/rad.
        passive_damping: on every other hinge and ball, N mm s/rad (keeps the idle spins still).
        actuator_damping: the position servo's velocity gain, N s/mm (about critical for the
            servo against the finger's inertia reflected onto d0: for the default actuator
            placement, d(d0)/dtheta1 = -26.3 mm/rad, so the reflected inertia is small and a
            larger gain, e.g. 0.2, makes MuJoCo's semi-implicit Euler step unstable).
        armature: rotor inertia added to every hinge and ball, kg mm^2 (numerical conditioning
            of the light transmission links).
        actuator_stiffness: position servo gain, N/mm of d0 error (1 N/mm: 70 times the return
            springs reflected onto d0, so the servo lags its target by about 1 %).
        max_force: N: the force actuator's control range [0, max_force] and the position
            servo's force limit (a bound that keeps the light linkage's loop closures within
            ~0.3 mm during the fastest strokes, not a motor rating).
        axis_point_offset: distance along V of the second ``connect`` of the cut P3 revolute, mm.
        timestep: s. equality_timeconst: s (MuJoCo's solref time constant, >= 2 timesteps).
        equality_impedance: MuJoCo's solimp (dmin, dmax) of the loop closures.
    """

    spring_stiffness: tuple[float, float, float, float] = (0.0, 10.0, 10.0, 10.0)
    joint_damping: float = 2.0
    passive_damping: float = 0.01
    actuator_damping: float = 0.05
    armature: float = 1.0
    actuator_stiffness: float = 1.0
    max_force: float = 10.0
    axis_point_offset: float = 10.0
    timestep: float = 2.0e-4
    equality_timeconst: float = 4.0e-4
    equality_impedance: tuple[float, float] = (0.99, 0.999)

    def __post_init__(self) -> None:
        for name in (
            "actuator_stiffness", "max_force",
            "axis_point_offset", "timestep", "equality_timeconst",
        ):  # fmt: skip
            value = as_finite_scalar(f"HandModelSettings.{name}", getattr(self, name))
            if not value > 0.0:
                raise ValueError(f"HandModelSettings.{name} must be > 0; got {value!r}")
        for name in ("joint_damping", "passive_damping", "actuator_damping", "armature"):
            value = as_finite_scalar(f"HandModelSettings.{name}", getattr(self, name))
            if value < 0.0:
                raise ValueError(f"HandModelSettings.{name} must be >= 0; got {value!r}")
        stiffness = as_float_array(
            "HandModelSettings.spring_stiffness", self.spring_stiffness, (4,)
        )
        if stiffness.ndim != 1 or np.any(stiffness < 0.0):
            raise ValueError(
                "HandModelSettings.spring_stiffness must be 4 values >= 0 (N mm/rad, for theta1, "
                f"theta2, theta6, theta7); got {self.spring_stiffness!r}"
            )
        low, high = (float(v) for v in self.equality_impedance)
        if not 0.0 < low <= high < 1.0:
            raise ValueError(
                "HandModelSettings.equality_impedance must be (dmin, dmax) with "
                f"0 < dmin <= dmax < 1; got {self.equality_impedance!r}"
            )
        if self.equality_timeconst < 2.0 * self.timestep:
            raise ValueError(
                "HandModelSettings.equality_timeconst must be >= 2 timesteps (MuJoCo clamps it "
                f"otherwise); got {self.equality_timeconst!r} s with timestep {self.timestep!r} s"
            )


# --------------------------------------------------------------------------------------------
# The spanning tree of one spatial finger (structure only; geometry comes from hand_pose)
# --------------------------------------------------------------------------------------------

#: The four joints whose values are the project's q, by index into q = (theta1, theta2, theta6,
#: theta7).
NAMED_JOINTS: dict[str, int] = {"theta1": 0, "theta2": 1, "theta6": 2, "theta7": 3}


@dataclass(frozen=True)
class TreeJoint:
    """A joint of the spanning tree: ``child`` hangs from ``parent`` through it.

    Attributes:
        child, parent: link names (:data:`LINK_NAMES`).
        name: the joint's name (``finger<i>_`` is prefixed in the file): theta1.. for the four
            joints of q, otherwise the paper's point where the joint sits.
        kind: "hinge", "ball" or "slide".
        point: the named point the joint sits at.
        axis: for a hinge, ``(from, to)``: the axis runs along ``to - from`` (points, or "V"
            for the five-bar normal); for the slide, the points it slides along.
    """

    child: str
    parent: str
    name: str
    kind: str
    point: str
    axis: tuple[str, str] | None = None


#: The spanning tree, parents before children. Axes: theta1 about O2->O5 (the O1 axis, +y of B
#: at home), theta2 about O2->C, theta6 and theta7 about O3->O4: the senses of
#: ``kinematics/README.md`` (positive closes). Passive joints' senses are free choices.
TREE_JOINTS: tuple[TreeJoint, ...] = (
    TreeJoint("proximal", "palm", "theta1", "hinge", "P1", ("O2", "O5")),
    TreeJoint("crank_1", "proximal", "theta2", "hinge", "C", ("O2", "C")),
    TreeJoint("crank_2", "proximal", "O5", "hinge", "C", ("O5", "C")),
    TreeJoint("coupler", "crank_1", "O3", "hinge", "C", ("C", "O3")),
    TreeJoint("intermediate", "coupler", "theta6", "hinge", "O6", ("O3", "O4")),
    TreeJoint("distal", "intermediate", "theta7", "hinge", "O7", ("O3", "O4")),
    TreeJoint("cross_1", "proximal", "P1", "hinge", "P1", ("P1", "C")),
    TreeJoint("lever", "cross_1", "P2", "hinge", "P2", ("C", "V")),
    TreeJoint("cross_6", "coupler", "P6", "hinge", "P6", ("P6", "C")),
    TreeJoint("rocker", "cross_6", "P5", "hinge", "P5", ("C", "V")),
    TreeJoint("five_bar_coupler", "rocker", "P4", "hinge", "P4", ("C", "V")),
    TreeJoint("rssr_rod", "rocker", "P7", "ball", "P7"),
    TreeJoint("actuator_cylinder", "palm", "P11", "ball", "P11"),
    TreeJoint("actuator_rod", "actuator_cylinder", "d0", "slide", "P10", ("P11", "P9")),
)


@dataclass(frozen=True)
class CutJoint:
    """A joint of the mechanism left out of the tree, closed by ``connect`` equalities.

    Attributes:
        name: the paper's point of the joint.
        kind: "revolute" (two connects on its axis) or "ball" (one).
        link1, link2: the two links it joins.
        points: the named points of the connects ("P3+V": P3 moved along the five-bar normal by
            :attr:`HandModelSettings.axis_point_offset`).
    """

    name: str
    kind: str
    link1: str
    link2: str
    points: tuple[str, ...]


CUT_JOINTS: tuple[CutJoint, ...] = (
    CutJoint("O4", "revolute", "crank_2", "coupler", ("O4", "C")),
    CutJoint("P3", "revolute", "lever", "five_bar_coupler", ("P3", "P3+V")),
    CutJoint("P8", "ball", "rssr_rod", "distal", ("P8",)),
    CutJoint("P9", "ball", "actuator_rod", "lever", ("P9",)),
)


# --------------------------------------------------------------------------------------------
# Small numeric and XML helpers
# --------------------------------------------------------------------------------------------


def _num(value: float) -> str:
    """A float with every digit (repr round-trips), with -0.0 written as 0."""
    value = float(value)
    return "0" if value == 0.0 else repr(value)


def _vec(values: np.ndarray) -> str:
    """Numbers separated by spaces; entries below 1e-15 in magnitude (rounding residue of the
    frame products: 1e-15 m, or 1e-15 of a unit vector) are written as 0."""
    array = np.asarray(values, dtype=float).ravel()
    return " ".join(_num(0.0 if abs(v) < 1e-15 else v) for v in array)


def _quat(rotation: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion (w, x, y, z), MuJoCo's order, of a rotation matrix (Shepperd)."""
    r = np.asarray(rotation, dtype=float)
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] >= r[1, 1] and r[0, 0] >= r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] >= r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    quat = np.array(q)
    quat /= np.linalg.norm(quat)
    return quat if quat[0] >= 0.0 else -quat


def _angle_about(rotation: np.ndarray, axis: np.ndarray) -> tuple[float, float]:
    """(phi, deviation): the angle of ``rotation`` about the unit ``axis`` (right-handed) and the
    largest entry of ``rotation - Rot(axis, phi)`` (0 when it is a pure turn about ``axis``)."""
    r = np.asarray(rotation, dtype=float)
    sin_phi = 0.5 * float(
        (r[2, 1] - r[1, 2]) * axis[0]
        + (r[0, 2] - r[2, 0]) * axis[1]
        + (r[1, 0] - r[0, 1]) * axis[2]
    )
    cos_phi = 0.5 * (float(np.trace(r)) - 1.0)
    phi = math.atan2(sin_phi, cos_phi)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    turn = np.eye(3) + math.sin(phi) * k + (1.0 - math.cos(phi)) * (k @ k)
    return phi, float(np.max(np.abs(r - turn)))


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def _sub(parent: ET.Element, tag: str, **attributes: str) -> ET.Element:
    return ET.SubElement(parent, tag, {k.rstrip("_"): v for k, v in attributes.items()})


def _to_text(root: ET.Element, comment: str) -> str:
    ET.indent(root, space="  ")
    return f"<!-- {comment} -->\n" + ET.tostring(root, encoding="unicode") + "\n"


def _m(value_mm: float) -> str:
    return _num(float(value_mm) * M_PER_MM)


# --------------------------------------------------------------------------------------------
# The coupled finger
# --------------------------------------------------------------------------------------------


def coupled_finger_mjcf(
    params: CoupledFingerParams | None = None,
    *,
    drawing: CoupledFingerDrawing = CoupledFingerDrawing(),
    name: str = "coupled_finger",
) -> str:
    """The coupled finger as an MJCF document (text), metres and radians.

    The same kinematics as ``assets/coupled_finger/*/coupled_finger.urdf`` and
    :func:`kinematics.coupled_finger.forward_kinematics` (Eq 1 / Eq 19 corrected): q0 about +z
    at the base; q1 at j1 = (l1h, 0, l1v) in the rotator, q2 at l2 and q3 at l3 along the
    previous phalanx, q1..q3 about -y (a positive turn lifts the link's +x towards +z); the site
    ``fingertip`` at l4 along the distal phalanx. The coupling q3 = kq q2 (Eq 3) is the joint
    equality ``q3 = 0 + kq q2`` (``polycoef="0 kq 0 0 0"``). Solids: capsules along the links
    and a disc for the base (:class:`CoupledFingerDrawing`), of :data:`MATERIAL`, so MuJoCo
    computes the inertias. Joint ranges are the parameters' limits; each of q0, q1, q2 has a
    torque motor limited to the stall torque of :data:`COUPLED_FINGER_SERVO`.

    Args:
        params: the design (Table I by default).
        drawing: the solids' sizes, mm.
        name: the model name.

    Returns:
        The MJCF text.

    Raises:
        TypeError: ``params`` is not a :class:`CoupledFingerParams`.
    """
    params = CoupledFingerParams() if params is None else params
    if not isinstance(params, CoupledFingerParams):
        raise TypeError(f"params must be a CoupledFingerParams; got {type(params).__name__}")
    d = drawing
    root = ET.Element("mujoco", model=name)
    _sub(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="true")
    _sub(root, "option", timestep="0.001", integrator="implicitfast")
    default = _sub(root, "default")
    _sub(default, "geom", density=_num(DENSITY_KG_PER_M3), rgba="0.3 0.55 0.85 1")
    _sub(default, "joint", damping="0.01", armature="0.0001")
    world = _sub(root, "worldbody")
    _sub(world, "light", pos="0 -0.3 0.4", dir="0 0.6 -0.8")
    base = _sub(world, "body", name="base_link")
    _sub(
        base, "geom", name="base_link", type="cylinder",
        size=f"{_m(d.base_radius)} {_m(d.base_height / 2.0)}",
        pos=f"0 0 {_m(-d.base_height / 2.0)}", rgba="0.35 0.37 0.4 1",
    )  # fmt: skip
    limits = {
        "q0": params.q0_limits, "q1": params.q1_limits,
        "q2": params.q2_limits, "q3": params.q3_limits,
    }  # fmt: skip

    def joint(body: ET.Element, joint_name: str, axis: str) -> None:
        low, high = limits[joint_name]
        _sub(
            body,
            "joint",
            name=joint_name,
            type="hinge",
            axis=axis,
            range=f"{_num(low)} {_num(high)}",
        )

    rotator = _sub(base, "body", name="rotator")
    joint(rotator, "q0", "0 0 1")
    _sub(
        rotator, "geom", name="rotator_post", type="capsule", size=_m(d.phalanx_radius),
        fromto=f"0 0 0 0 0 {_m(params.l1v)}", rgba="0.55 0.57 0.6 1",
    )  # fmt: skip
    if params.l1h > 0.0:
        _sub(
            rotator, "geom", name="rotator_arm", type="capsule", size=_m(d.phalanx_radius),
            fromto=f"0 0 {_m(params.l1v)} {_m(params.l1h)} 0 {_m(params.l1v)}",
            rgba="0.55 0.57 0.6 1",
        )  # fmt: skip
    parent = rotator
    chain = (
        ("proximal", "q1", f"{_m(params.l1h)} 0 {_m(params.l1v)}", params.l2, d.phalanx_radius),
        ("intermediate", "q2", f"{_m(params.l2)} 0 0", params.l3, d.intermediate_radius),
        ("distal", "q3", f"{_m(params.l3)} 0 0", params.l4, d.tip_radius),
    )
    for link, joint_name, pos, length, radius in chain:
        body = _sub(parent, "body", name=link, pos=pos)
        joint(body, joint_name, "0 -1 0")
        _sub(
            body, "geom", name=link, type="capsule", size=_m(radius),
            fromto=f"0 0 0 {_m(length)} 0 0",
        )  # fmt: skip
        parent = body
    _sub(parent, "site", name="fingertip", pos=f"{_m(params.l4)} 0 0", size="0.002")
    equality = _sub(root, "equality")
    _sub(
        equality, "joint", name="q3_coupling", joint1="q3", joint2="q2",
        polycoef=f"0 {_num(params.kq)} 0 0 0",
    )  # fmt: skip
    actuator = _sub(root, "actuator")
    torque = COUPLED_FINGER_SERVO.stall_torque
    for joint_name in ("q0", "q1", "q2"):
        _sub(
            actuator, "motor", name=f"{joint_name}_motor", joint=joint_name,
            ctrlrange=f"{_num(-torque)} {_num(torque)}",
        )  # fmt: skip
    comment = (
        "Generated by kinematics.export.coupled_finger_mjcf from CoupledFingerParams "
        f"(l1h={params.l1h:g}, l1v={params.l1v:g}, l2={params.l2:g}, l3={params.l3:g}, "
        f"l4={params.l4:g} mm, kq={params.kq:g}); metres, radians; q3 = kq q2 is a joint "
        f"equality; motors: {COUPLED_FINGER_SERVO.name}; material {MATERIAL}"
    )
    return _to_text(root, comment)


# --------------------------------------------------------------------------------------------
# The hand
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Pose:
    """One hand posture, read from the public functions: frames (3, L, 4, 4) and points
    (3, N, 3) in the palm frame H (mm), d0 (3,) mm."""

    q: np.ndarray
    frames: np.ndarray
    points: np.ndarray
    d0: np.ndarray


def _pose(q: np.ndarray, hand: HandParams) -> _Pose:
    pose = hand_pose(q, hand)
    bad = np.flatnonzero(~pose.ok)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"q[{i}] = {np.array2string(q[i], precision=6)} rad must be a pose where finger {i} "
            f"assembles (hand_pose status ok); status {pose.status[i]}: {pose.reason[i]}"
        )
    p9 = pose.points[:, POINT_NAMES.index("P9")]
    p11 = pose.points[:, POINT_NAMES.index("P11")]
    return _Pose(
        q=q, frames=np.array(pose.link_frames), points=np.array(pose.points),
        d0=np.linalg.norm(p9 - p11, axis=-1),
    )  # fmt: skip


def _point(pose: _Pose, finger: int, name: str, offset_mm: float) -> np.ndarray:
    """A named point of finger ``finger`` in H (mm); "V" is C + the five-bar normal (unit),
    "P3+V" is P3 + offset V."""
    points = pose.points[finger]

    def get(n: str) -> np.ndarray:
        return points[POINT_NAMES.index(n)]

    if name in ("V", "P3+V"):
        c = get("C")
        normal = _unit(np.cross(get("P6") - c, get("P1") - c))
        return c + normal if name == "V" else get("P3") + offset_mm * normal
    return get(name)


def _axis(pose: _Pose, finger: int, joint: TreeJoint) -> np.ndarray:
    """(3,) unit: the joint's axis in H, along ``to - from`` of ``joint.axis``."""
    start, end = joint.axis
    return _unit(_point(pose, finger, end, 0.0) - _point(pose, finger, start, 0.0))


def _local(frame: np.ndarray, point_h: np.ndarray) -> np.ndarray:
    """H point (mm) -> the frame's coordinates (mm)."""
    return frame[:3, :3].T @ (point_h - frame[:3, 3])


def _relative(frames: np.ndarray, finger: int, parent: str, child: str) -> np.ndarray:
    """The child link's frame in the parent's, (4, 4)."""
    tp = frames[finger, LINK_NAMES.index(parent)]
    tc = frames[finger, LINK_NAMES.index(child)]
    return np.linalg.inv(tp) @ tc


@dataclass(frozen=True)
class _JointValues:
    """Per tree joint of one finger: its ref (qpos at the exported placement) and its value in
    each keyframe; hinge axes in the child's frame; the largest off-axis deviation met."""

    ref: dict[str, float]
    keys: dict[str, dict[str, np.ndarray]]
    axes: dict[str, np.ndarray]
    deviation: float


def _joint_values(
    finger: int, pose: _Pose, home: _Pose, keys: dict[str, _Pose], offset_mm: float
) -> _JointValues:
    """refs so that named joints read q, passive hinges read their turn from home, the slide
    reads d0 (m); and each keyframe's qpos."""
    ref: dict[str, float] = {}
    axes: dict[str, np.ndarray] = {}
    values: dict[str, dict[str, np.ndarray]] = {name: {} for name in keys}
    deviation = 0.0
    for joint in TREE_JOINTS:
        at_pose = _relative(pose.frames, finger, joint.parent, joint.child)
        child_frame = pose.frames[finger, LINK_NAMES.index(joint.child)]
        if joint.kind == "hinge":
            axis = child_frame[:3, :3].T @ _axis(pose, finger, joint)
            axes[joint.name] = axis
            home_value = (
                float(_home_value(home, finger, joint.name)) if joint.name in NAMED_JOINTS else 0.0
            )
            phi, dev = _angle_about(
                at_pose[:3, :3].T
                @ _relative(home.frames, finger, joint.parent, joint.child)[:3, :3],
                axis,
            )
            deviation = max(deviation, dev)
            ref[joint.name] = home_value - phi
            for key, key_pose in keys.items():
                turn = (
                    at_pose[:3, :3].T
                    @ _relative(key_pose.frames, finger, joint.parent, joint.child)[:3, :3]
                )
                phi_k, dev_k = _angle_about(turn, axis)
                deviation = max(deviation, dev_k)
                values[key][joint.name] = np.array([ref[joint.name] + phi_k])
        elif joint.kind == "ball":
            for key, key_pose in keys.items():
                turn = (
                    at_pose[:3, :3].T
                    @ _relative(key_pose.frames, finger, joint.parent, joint.child)[:3, :3]
                )
                values[key][joint.name] = _quat(turn)
        else:  # the P10 slide: qpos = d0 (m)
            ref[joint.name] = float(pose.d0[finger]) * M_PER_MM
            for key, key_pose in keys.items():
                values[key][joint.name] = np.array([float(key_pose.d0[finger]) * M_PER_MM])
    return _JointValues(ref=ref, keys=values, axes=axes, deviation=deviation)


def _home_value(home: _Pose, finger: int, joint_name: str) -> float:
    """The home value of a named joint (theta1, theta2, theta6, theta7), rad."""
    return float(home.q[finger, NAMED_JOINTS[joint_name]])


def _joint_ranges(hand: HandParams) -> np.ndarray:
    """(4, 2) rad: the model's joint ranges: the hand's joint stops, ``HandParams.joint_limits``."""
    return np.array(hand.joint_limits)


def _check_q(q: object, hand: HandParams, settings: HandModelSettings) -> np.ndarray:
    if q is None:
        return grasp_configuration("neutral", hand)
    q = as_float_array("q", q, (FINGER_COUNT, 4))
    if q.shape != (FINGER_COUNT, 4):
        raise ValueError(f"q must have shape (3, 4), one pose per finger; got shape {q.shape}")
    limits = _joint_ranges(hand)
    names = ("theta1", "theta2", "theta6", "theta7")
    for i in range(FINGER_COUNT):
        for j in range(4):
            low, high = limits[j]
            if not low - 1e-12 <= q[i, j] <= high + 1e-12:
                rule = "HandParams.joint_limits"
                raise ValueError(
                    f"q[{i}, {j}] ({names[j]} of finger {i}) = {q[i, j]!r} rad must lie within "
                    f"[{low!r}, {high!r}] rad ({rule}: the model's joint range)"
                )
    return q


def hand_mjcf(
    hand: HandParams | None = None,
    q: object = None,
    *,
    actuator: str = "position",
    settings: HandModelSettings = HandModelSettings(),
    name: str = "fingerviz_hand",
) -> str:
    """The Hamon hand as an MJCF document (text): the palm and three closed-loop spatial fingers.

    Every finger is the spanning tree :data:`TREE_JOINTS` of its rigid links, with the joints
    :data:`CUT_JOINTS` closed by ``connect`` equalities between site pairs (module docstring),
    placed at the project's solved pose ``q`` (:func:`kinematics.hand.hand_pose`), so that qpos0
    satisfies every equality. Named elements (``i`` = 1, 2, 3, the paper's finger numbers; finger
    i is row i - 1 of ``q``):

    * bodies ``palm`` (frame H of :mod:`kinematics.hand`) and ``finger<i>_<link>`` for every
      link of :data:`LINK_NAMES` (``finger<i>_palm`` is finger i's mount, frame B_i, fixed to
      the palm);
    * joints ``finger<i>_theta1``, ``_theta2``, ``_theta6``, ``_theta7`` (qpos = q, rad),
      ``finger<i>_d0`` (the P10 slide, qpos = d0 in m), passive joints named by their point
      (``finger<i>_O3``, ``_O5``, ``_P1``, ``_P2``, ``_P4``, ``_P5``, ``_P6``: hinges reading
      their turn from home; ``_P7``, ``_P11``: balls);
    * equalities ``finger<i>_O4_O4``, ``finger<i>_O4_C``, ``finger<i>_P3_P3``,
      ``finger<i>_P3_P3_V``, ``finger<i>_P8_P8``, ``finger<i>_P9_P9``, each between sites
      ``<equality name>_<link>`` on the two links;
    * sites ``finger<i>_tip`` (the fingertip) and ``finger<i>_S1`` .. ``_S4`` (the contact
      points);
    * actuator ``finger<i>_stroke`` (position servo, ctrl = shortening of d0 from the exported
      pose, m, in [0, the shortening met while theta1 turns to its upper stop], force limited
      to ``settings.max_force``) or, with ``actuator="force"``, ``finger<i>_f10`` (N,
      positive pulls);
    * keyframes ``home`` and the grasp presets ``neutral``, ``cylindrical``, ``spherical``.

    Joint ranges: theta2 within ``hand.theta2_range``, theta6 and theta7 within the flexion
    limits (:attr:`HandParams.joint_limits`, theta1 included)
    (the hand fixes theta1 only for its IK). Gravity is MuJoCo's default, -9.81 m/s^2 along
    -z of the palm frame.

    Args:
        hand: the hand (``HandParams()`` by default).
        q: ``(3, 4)`` rad, the pose to export (qpos0); the neutral preset (home) by default.
            Within the joint ranges above; every finger must assemble there.
        actuator: "position" or "force".
        settings: masses, springs, damping, gains and solver settings.
        name: the model name.

    Returns:
        The MJCF text.

    Raises:
        ValueError: ``q`` of the wrong shape, non-finite, outside the joint ranges or at a
            pose where a finger does not assemble; an unknown ``actuator``.
        RuntimeError: a tree joint's relative rotation is not a turn about its axis (the link
            frames and :data:`TREE_JOINTS` disagree: a defect, not a caller's mistake).
        TypeError: ``hand`` or ``settings`` of the wrong type.
    """
    hand = HandParams() if hand is None else hand
    if not isinstance(hand, HandParams):
        raise TypeError(f"hand must be a HandParams; got {type(hand).__name__}")
    if not isinstance(settings, HandModelSettings):
        raise TypeError(f"settings must be a HandModelSettings; got {type(settings).__name__}")
    if actuator not in ("position", "force"):
        raise ValueError(f"actuator must be 'position' or 'force'; got {actuator!r}")
    q = _check_q(q, hand, settings)
    ranges = _joint_ranges(hand)
    s = settings
    pose = _pose(q, hand)
    home_q = np.tile(home_configuration(hand.finger), (FINGER_COUNT, 1))
    home = _pose(home_q, hand)
    keys = {"home": home, **{k: _pose(grasp_configuration(k, hand), hand) for k in GRASP_NAMES}}
    values = [_joint_values(i, pose, home, keys, s.axis_point_offset) for i in range(FINGER_COUNT)]
    worst = max(v.deviation for v in values)
    if worst > 1e-9:  # a link frame that does not turn about its joint axis: a model defect
        raise RuntimeError(
            f"a tree joint's relative rotation leaves its axis by {worst:.3g} (> 1e-9): the link "
            "frames of hand_pose and the joint axes of TREE_JOINTS disagree"
        )

    root = ET.Element("mujoco", model=name)
    _sub(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="true")
    _sub(
        root, "option", timestep=_num(s.timestep), integrator="implicitfast", solver="Newton",
        iterations="100", tolerance="1e-12",
    )  # fmt: skip
    visual = _sub(root, "visual")
    _sub(visual, "global", offwidth="1280", offheight="960")
    # The viewer's initial camera: centred on the hand, framing every point of the pose.
    every = pose.points.reshape(-1, 3)
    centre = 0.5 * (every.min(axis=0) + every.max(axis=0))
    extent = float(np.max(np.linalg.norm(every - centre, axis=-1)))
    _sub(
        root,
        "statistic",
        center=_vec(centre * M_PER_MM),
        extent=_m(1.5 * max(extent, hand.palm_radius)),
    )
    defaults = _sub(root, "default")
    _sub(
        defaults, "geom", density=_num(DENSITY_KG_PER_M3), contype="0", conaffinity="0",
        rgba="0.55 0.6 0.7 1",
    )  # fmt: skip
    _sub(defaults, "site", size="0.0015", rgba="1 0.4 0.1 1", group="3")
    _sub(
        defaults, "joint", armature=_num(s.armature * M_PER_MM**2),
        damping=_num(s.passive_damping * M_PER_MM),
    )  # fmt: skip
    solimp = f"{_num(s.equality_impedance[0])} {_num(s.equality_impedance[1])} 0.001 0.5 2"
    _sub(defaults, "equality", solref=f"{_num(s.equality_timeconst)} 1", solimp=solimp)
    contact = _sub(defaults, "default", class_="contact")
    _sub(contact, "geom", contype="2", conaffinity="1", rgba="0.25 0.55 0.85 1")

    world = _sub(root, "worldbody")
    _sub(world, "light", pos="0 -0.4 0.6", dir="0 0.55 -0.83")
    palm = _sub(world, "body", name="palm")
    _sub(
        palm, "geom", name="palm", class_="contact", type="cylinder",
        size=f"{_m(hand.palm_radius)} {_m(hand.palm_thickness / 2.0)}",
        pos=f"0 0 {_m(-hand.palm_thickness / 2.0)}", rgba="0.35 0.37 0.4 1",
    )  # fmt: skip

    stiffness = np.asarray(s.spring_stiffness, dtype=float)
    equality = ET.Element("equality")
    actuators = ET.Element("actuator")
    strokes = _strokes(q, pose, hand, float(ranges[0, 1]))
    for i in range(FINGER_COUNT):
        prefix = f"finger{i + 1}_"
        v = values[i]
        bodies: dict[str, ET.Element] = {}
        frames = pose.frames[i]
        mount = frames[LINK_NAMES.index("palm")]
        bodies["palm"] = _sub(
            palm, "body", name=prefix + "palm", pos=_vec(mount[:3, 3] * M_PER_MM),
            quat=_vec(_quat(mount[:3, :3])),
        )  # fmt: skip
        _add_geoms(bodies["palm"], "palm", i, pose, s, prefix)
        for joint in TREE_JOINTS:
            relative = _relative(pose.frames, i, joint.parent, joint.child)
            body = _sub(
                bodies[joint.parent], "body", name=prefix + joint.child,
                pos=_vec(relative[:3, 3] * M_PER_MM), quat=_vec(_quat(relative[:3, :3])),
            )  # fmt: skip
            bodies[joint.child] = body
            child_frame = frames[LINK_NAMES.index(joint.child)]
            pos = _local(child_frame, _point(pose, i, joint.point, s.axis_point_offset))
            attributes = {"name": prefix + joint.name, "pos": _vec(pos * M_PER_MM)}
            if joint.kind == "hinge":
                attributes.update(type="hinge", axis=_vec(v.axes[joint.name]))
                attributes["ref"] = _num(v.ref[joint.name])
                if joint.name in NAMED_JOINTS:
                    j = NAMED_JOINTS[joint.name]
                    attributes["damping"] = _num(s.joint_damping * M_PER_MM)
                    attributes["stiffness"] = _num(stiffness[j] * M_PER_MM)
                    attributes["springref"] = _num(q[i, j])
                    low, high = ranges[j]
                    attributes["range"] = f"{_num(low)} {_num(high)}"
            elif joint.kind == "ball":
                attributes["type"] = "ball"
            else:
                attributes.update(
                    type="slide", axis=_vec(child_frame[:3, :3].T @ _axis(pose, i, joint)),
                    ref=_num(v.ref[joint.name]), damping="0", armature="0",
                )  # fmt: skip
            _sub(body, "joint", **attributes)
            _add_geoms(body, joint.child, i, pose, s, prefix)
        distal = frames[LINK_NAMES.index("distal")]
        _sub(
            bodies["distal"], "site", name=f"{prefix}tip", group="0", size="0.002",
            pos=_vec(_local(distal, _point(pose, i, "tip", 0.0)) * M_PER_MM),
        )  # fmt: skip
        for link, contact_point in CONTACT_POINTS.items():
            frame = frames[LINK_NAMES.index(link)]
            _sub(
                bodies[link], "site", name=prefix + contact_point, group="0",
                pos=_vec(_local(frame, _point(pose, i, contact_point, 0.0)) * M_PER_MM),
            )  # fmt: skip
        for cut in CUT_JOINTS:
            for point in cut.points:
                eq_name = f"{prefix}{cut.name}_{point.replace('+', '_')}"
                point_h = _point(pose, i, point, s.axis_point_offset)
                sites = []
                for link in (cut.link1, cut.link2):
                    frame = frames[LINK_NAMES.index(link)]
                    site_name = f"{eq_name}_{link}"
                    _sub(
                        bodies[link], "site", name=site_name,
                        pos=_vec(_local(frame, point_h) * M_PER_MM),
                    )  # fmt: skip
                    sites.append(site_name)
                _sub(equality, "connect", name=eq_name, site1=sites[0], site2=sites[1])
        slide = prefix + "d0"
        if actuator == "position":
            kp = s.actuator_stiffness / M_PER_MM  # N/m
            kv = s.actuator_damping / M_PER_MM  # N s/m
            d0_ref = v.ref["d0"]
            _sub(
                actuators, "general", name=f"{prefix}stroke", joint=slide,
                ctrlrange=f"0 {_num(strokes[i] * M_PER_MM)}", gaintype="fixed",
                gainprm=_num(-kp), biastype="affine",
                biasprm=f"{_num(kp * d0_ref)} {_num(-kp)} {_num(-kv)}",
                forcerange=f"{_num(-s.max_force)} {_num(s.max_force)}",
            )  # fmt: skip
        else:
            _sub(
                actuators, "motor", name=f"{prefix}f10", joint=slide, gear="-1",
                ctrlrange=f"0 {_num(s.max_force)}",
            )  # fmt: skip
    root.append(equality)
    root.append(actuators)
    _add_keyframes(root, values, keys, pose, actuator)
    comment = (
        "Generated by kinematics.export.hand_mjcf from HandParams and the pose q (rad) = "
        + np.array2string(q, precision=17, separator=", ").replace("\n", "")
        + f"; metres, kilograms, radians; material {MATERIAL}; spanning tree and cut joints: "
        "see kinematics/README.md, section Export"
    )
    return _to_text(root, comment)


def _strokes(q: np.ndarray, pose: _Pose, hand: HandParams, theta1_max: float) -> np.ndarray:
    """(3,) mm: the largest shortening of d0 met while theta1 turns from ``q`` to its upper stop
    with the other joints fixed (the position servo's control range); at least 1 mm."""
    fraction = np.linspace(0.0, 1.0, 19)
    ahead = np.repeat(q[None], fraction.size, axis=0)
    ahead[..., 0] += fraction[:, None] * (theta1_max - q[:, 0])
    swept = hand_pose(ahead, hand)
    p9 = swept.points[..., POINT_NAMES.index("P9"), :]
    p11 = swept.points[..., POINT_NAMES.index("P11"), :]
    shortening = np.where(swept.ok, pose.d0 - np.linalg.norm(p9 - p11, axis=-1), 0.0)
    return np.maximum(shortening.max(axis=0), 1.0)


def _add_geoms(
    body: ET.Element, link: str, finger: int, pose: _Pose, s: HandModelSettings, prefix: str
) -> None:
    frame = pose.frames[finger, LINK_NAMES.index(link)]
    contact = link in CONTACT_LINKS
    for count, (a, b, radius) in enumerate(LINK_CAPSULES.get(link, ())):
        start = _local(frame, _point(pose, finger, a, 0.0)) * M_PER_MM
        end = _local(frame, _point(pose, finger, b, 0.0)) * M_PER_MM
        if np.linalg.norm(end - start) < 1e-9:  # a hub: the capsule of a point is a sphere
            attributes = {
                "name": f"{prefix}{link}_{count}", "type": "sphere", "size": _m(radius),
                "pos": _vec(start),
            }  # fmt: skip
        else:
            attributes = {
                "name": f"{prefix}{link}_{count}", "type": "capsule", "size": _m(radius),
                "fromto": f"{_vec(start)} {_vec(end)}",
            }  # fmt: skip
        if contact:
            attributes["class"] = "contact"
        _sub(body, "geom", **attributes)


def _xml_order() -> list[TreeJoint]:
    """TREE_JOINTS in the order MuJoCo numbers them: depth first through the nested bodies,
    siblings in TREE_JOINTS order."""
    order: list[TreeJoint] = []

    def visit(link: str) -> None:
        for joint in TREE_JOINTS:
            if joint.parent == link:
                order.append(joint)
                visit(joint.child)

    visit("palm")
    return order


def _add_keyframes(
    root: ET.Element, values: list[_JointValues], keys: dict[str, _Pose], pose: _Pose, actuator
) -> None:
    """One keyframe per hand posture: qpos in MuJoCo's joint order (the tree order per finger),
    and the stroke that holds it."""
    keyframes = _sub(root, "keyframe")
    for key, key_pose in keys.items():
        qpos = []
        ctrl = []
        for i, v in enumerate(values):
            for joint in _xml_order():
                qpos.extend(v.keys[key][joint.name])
            if actuator == "position":
                ctrl.append((pose.d0[i] - key_pose.d0[i]) * M_PER_MM)
            else:
                ctrl.append(0.0)
        _sub(keyframes, "key", name=key, qpos=_vec(np.array(qpos)), ctrl=_vec(np.array(ctrl)))


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------

_PACKAGE_URI = "package://coupled_finger/"


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(f"wrote {path}")


def _copy_urdfs(out: Path, sets: list[str], absolute: bool) -> None:
    import assets  # package data (stdlib only): found through importlib.resources

    try:
        source = assets.coupled_finger_package()
    except FileNotFoundError as error:
        raise SystemExit(f"the coupled finger's URDF package is missing: {error}") from None
    target = out / "coupled_finger"
    target.mkdir(parents=True, exist_ok=True)
    for name in ("package.xml", "CMakeLists.txt"):
        shutil.copy2(source / name, target / name)
    for set_name in sets:
        shutil.copytree(source / set_name, target / set_name, dirs_exist_ok=True)
        urdf = target / set_name / "coupled_finger.urdf"
        if absolute:
            text = urdf.read_text().replace(_PACKAGE_URI, (target.resolve().as_uri() + "/"))
            urdf.write_text(text)
        print(f"wrote {urdf}")


def main(argv: list[str] | None = None) -> int:
    """``python -m kinematics.export {mjcf,coupled-mjcf,urdf} ...`` (see ``--help``)."""
    parser = argparse.ArgumentParser(
        prog="python -m kinematics.export",
        description="Write the fingers as simulation models (MJCF for MuJoCo; the coupled "
        "finger's URDF package for MuJoCo, pybullet, Gazebo and RViz).",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    hand = commands.add_parser(
        "mjcf", help="the three-finger spatial hand as MJCF (closed loops as equalities)"
    )
    hand.add_argument("--out", type=Path, required=True, help="the .xml file to write")
    hand.add_argument(
        "--preset", choices=GRASP_NAMES, default="neutral",
        help="the grasp preset whose pose is qpos0 (default: neutral = home)",
    )  # fmt: skip
    hand.add_argument(
        "--actuator", choices=("position", "force"), default="position",
        help="position: ctrl = stroke (m, shortening of d0); force: ctrl = f10 (N, pulls)",
    )  # fmt: skip
    coupled = commands.add_parser("coupled-mjcf", help="the coupled finger as MJCF")
    coupled.add_argument("--out", type=Path, required=True, help="the .xml file to write")
    coupled.add_argument(
        "--set", dest="parameter_set", choices=("table_i", "table_ii"), default="table_i",
        help="table_i: Table I (l4 = 28 mm); table_ii: l4 = 30 mm, which reproduces Table II",
    )  # fmt: skip
    urdf = commands.add_parser(
        "urdf",
        help="copy the coupled finger's URDF package (URDFs, meshes, package.xml) to a folder",
        description="Copy the generated ROS package assets/coupled_finger (written by "
        "python assets/build_assets.py, which also regenerates it) to OUT/coupled_finger. Its "
        "mesh paths are package://coupled_finger/...; --absolute-paths rewrites them to file:// "
        "paths of the copy, for tools that do not resolve ROS packages.",
    )
    urdf.add_argument("--out", type=Path, required=True, help="the folder to copy into")
    urdf.add_argument(
        "--set", dest="parameter_set", choices=("table_i", "table_ii", "all"), default="all",
        help="which parameter set(s) to copy (default: all)",
    )  # fmt: skip
    urdf.add_argument("--absolute-paths", action="store_true", help="file:// mesh paths")
    args = parser.parse_args(argv)

    if args.command == "mjcf":
        hand_params = HandParams()
        q = grasp_configuration(args.preset, hand_params)
        _write(args.out, hand_mjcf(hand_params, q, actuator=args.actuator))
    elif args.command == "coupled-mjcf":
        params = (
            CoupledFingerParams()
            if args.parameter_set == "table_i"
            else CoupledFingerParams.table_ii()
        )
        _write(args.out, coupled_finger_mjcf(params, name=f"coupled_finger_{args.parameter_set}"))
    else:
        sets = ["table_i", "table_ii"] if args.parameter_set == "all" else [args.parameter_set]
        _copy_urdfs(args.out, sets, args.absolute_paths)
    return 0


if __name__ == "__main__":
    sys.exit(main())
