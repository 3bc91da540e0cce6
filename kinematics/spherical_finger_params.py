"""Design parameters of the Hamon spatial finger (Table 1) and its home configuration.

Everything here is in mm and rad. ``SphericalFingerParams()`` is Table 1 as reconstructed in
``../shared/papers/READING-NOTES.md`` (section B); every geometric choice the paper leaves open is
a named field below, documented where it is declared. The frame conventions (finger base frame,
signs of the joint angles) are stated once, in :mod:`kinematics.spherical_finger`'s docstring and in
``kinematics/README.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import lru_cache

import numpy as np

from kinematics import paper_equations as pe
from kinematics._validation import as_finite_scalar, require_in_range, require_positive
from kinematics.spherical_finger_loops import HomeAssembly, assemble_at_home

_DEG = math.pi / 180.0

#: the assembly modes the transmission loops can be put together in at home (see the fields).
ASSEMBLY_MODES = ("open", "crossed")
#: the sides of the distal phalanx P8 can sit on (see ``p8_side``).
P8_SIDES = ("dorsal", "palmar")

#: The default actuator placement (rad): the lever angle at which the model's home d0 equals the
#: value of the paper's printed chain at its printed home pose, d0 = 106.16 mm (Eqs 1-4, 29-31,
#: 42, 50, 51 and loop 4 evaluated literally, psi1 = 180 deg, psi6 = -180 deg; then
#: |d(d0)/dtheta1| = 26.28 mm/rad there, the printed F10/Theta1), on the side where a pulling
#: actuator closes the finger. Derived by
#: :func:`kinematics.spherical_finger_model.lever_angle_for_printed_home` (a test re-derives it):
#: the lever is a bell crank whose arm to P9 stands 98.03 deg from its arm to P3, so that P9 hangs
#: 100 mm below the O1 axis and the actuator runs into the palm (``kinematics/README.md``).
LEVER_ANGLE_PRINTED_HOME: float = 1.7109140787880872
#: The earlier placement (issue 3): P9 on the ray opposite P3 (a straight lever through P2), for
#: which the printed loop-4 d0 formula holds with psi1 measured from 0 at home. It puts home 3.05
#: deg from the actuator's dead centre (forces about 22 times smaller, all flipping sign 3 deg
#: below home theta1); kept for comparison as ``SphericalFingerParams.straight_lever()``.
LEVER_ANGLE_STRAIGHT: float = math.pi


@dataclass(frozen=True)
class SphericalFingerParams:
    """Table 1 of Hamon et al. (2021) plus the choices the paper leaves open.

    Lengths in mm, angles in rad. Defaults reproduce Table 1 as reconstructed in the reading
    notes. ``__post_init__`` validates every field and checks that the spherical mechanism, the
    RSSR, the five-bar and the actuator can all be assembled at the home pose; a violation
    raises ``ValueError`` naming the field, its value and the rule.

    Table 1 fields:
        l1: chord of the alpha-links O2O3 and O4O5, and |P1P6| at home (the "proximal
            phalanx"); sets the sphere radius R = l1 / (2 sin(alpha/2)).
        l2: intermediate phalanx O6O7.  l3: distal phalanx O7 -> fingertip.
        a0: |O1 P9| on the psi2 link (lever).  c0: |O1 P11| on the palm.
        a1: |P2 P3| (five-bar input crank).  b1: |P3 P4|.  c1: |P5 P4| (rocker arm).
        a2: |P5 P7| (rocker arm of the RSSR).  b2: |P7 P8| (RSSR rod).  c2: |O7 P8|.
        k1, k2: distance of S1 from O2 along the chord O2O3 (of S2 from O5 along O5O4);
            Table 1: l1/2, the chord midpoints.
        k3: S3 from O6 along the intermediate phalanx (l2/2).  k4: S4 from O7 (l3/2).
        q3, q4: offsets of S3, S4 along the joint axis (Trans_y of Eqs 11-12); Table 1: 0.
        delta7: angle at O7 between the distal phalanx axis and O7P8 (printed "O7" in Table 1).
        alpha: arc of the cranks O2O3, O4O5 (85 deg).  eta: arc of ground O2O5 and coupler O3O4
            (40 deg, the value whose label was lost). a3, b3, c3 of Table 1 enter no equation
            and are not fields.

    Choices the paper leaves open (defaults = the reading that fits the printed equations):
        lever_angle: angle on the psi2 link (the lever, pivot P2) from ray P2->P3 to ray P2->P9,
            turning about the five-bar normal (+y at home). Default
            :data:`LEVER_ANGLE_PRINTED_HOME` (98.03 deg): the placement that reproduces the
            printed chain's home actuator, d0 = 106.16 mm and |d(d0)/dtheta1| = 26.28 mm/rad.
            :data:`LEVER_ANGLE_STRAIGHT` (pi) is the earlier straight lever (3.05 deg from
            dead centre at home).
        rocker_angle: angle on the rocker from ray P5->P7 to ray P5->P4; 0 (same ray).
        p8_side: which side of the distal phalanx carries P8, at delta7 from its axis:
            "dorsal" (away from the contact normal n4: the whole transmission lies behind the
            finger, and theta6, theta7 grow as the finger closes, as the text says below Eq 4)
            or "palmar" (the mirror image: in the paper's own angle senses Eq 3's printed
            theta6 = -135.968 deg then holds, but theta6 and theta7 decrease as the finger
            closes; ``kinematics/README.md``).
        rssr_assembly: "open" (P7 on the same side of the intermediate phalanx as P8 at home;
            |dpsi5/dtheta7| = 0.5227 at home, the planar ratio of the notes) or "crossed". (In
            route (a)'s angle senses the printed -acos root of Eq 31 gives the crossed mode:
            ``tests/test_spherical_routes.py::test_printed_roots_give_the_crossed_assemblies``.)
        five_bar_assembly: "open" (P3 on the same side of P1P6 as P4 at home; dpsi2/dpsi5 =
            0.3208 at home, the planar ratio of the notes) or "crossed" (Eq 43's printed root
            gives the crossed mode in route (a)'s senses, as for Eq 31).
    """

    l1: float = 61.0
    l2: float = 41.0
    l3: float = 38.0
    a0: float = 100.0
    a1: float = 38.0
    a2: float = 38.0
    b1: float = 58.0
    b2: float = 58.0
    c0: float = 28.0
    c1: float = 16.0
    c2: float = 16.0
    k1: float = 30.5
    k2: float = 30.5
    k3: float = 20.5
    k4: float = 19.0
    q3: float = 0.0
    q4: float = 0.0
    delta7: float = math.pi / 2.0
    alpha: float = 85.0 * _DEG
    eta: float = 40.0 * _DEG
    lever_angle: float = LEVER_ANGLE_PRINTED_HOME
    rocker_angle: float = 0.0
    rssr_assembly: str = "open"
    five_bar_assembly: str = "open"
    p8_side: str = "dorsal"

    @classmethod
    def table_1(cls, **overrides: float | str) -> SphericalFingerParams:
        """Table 1 with ``overrides``; k1..k4 follow the lengths (k1 = k2 = l1/2, k3 = l2/2,
        k4 = l3/2) unless given explicitly. Use this, not ``dataclasses.replace``, when editing a
        length in a design review, so that the contacts stay at mid-link as in Table 1."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ValueError(f"unknown SphericalFingerParams field(s): {unknown}")
        base = dict(overrides)
        l1 = float(base.get("l1", cls.l1))
        base.setdefault("k1", l1 / 2.0)
        base.setdefault("k2", l1 / 2.0)
        base.setdefault("k3", float(base.get("l2", cls.l2)) / 2.0)
        base.setdefault("k4", float(base.get("l3", cls.l3)) / 2.0)
        return cls(**base)  # type: ignore[arg-type]

    @classmethod
    def straight_lever(cls, **overrides: float | str) -> SphericalFingerParams:
        """Table 1 with the earlier straight lever (``lever_angle = pi``, P9 opposite P3)."""
        return cls.table_1(**{"lever_angle": LEVER_ANGLE_STRAIGHT, **overrides})

    def __post_init__(self) -> None:
        for name in ("l1", "l2", "l3", "a0", "a1", "a2", "b1", "b2", "c0", "c1", "c2"):
            require_positive(name, getattr(self, name))
        for name in ("q3", "q4", "lever_angle", "rocker_angle"):
            as_finite_scalar(name, getattr(self, name))
        require_in_range(
            "alpha", self.alpha, 0.0, math.pi, low_inclusive=False, high_inclusive=False, unit="rad"
        )
        require_in_range(
            "eta", self.eta, 0.0, math.pi, low_inclusive=False, high_inclusive=False, unit="rad"
        )
        if not self.alpha + self.eta < math.pi:
            raise ValueError(
                "alpha + eta must be < pi rad (180 deg): the home pose is a spherical rectangle "
                "with sides alpha, eta, alpha, eta, which exists only then (Eqs 1, 2, 6 are real "
                f"only then); got alpha = {self.alpha!r}, eta = {self.eta!r}, "
                f"sum = {self.alpha + self.eta!r} rad"
            )
        require_in_range(
            "delta7",
            self.delta7,
            0.0,
            math.pi,
            low_inclusive=False,
            high_inclusive=False,
            unit="rad",
        )
        require_in_range("k1", self.k1, 0.0, self.l1, unit="mm (0 <= k1 <= l1: S1 on the chord)")
        require_in_range("k2", self.k2, 0.0, self.l1, unit="mm (0 <= k2 <= l1: S2 on the chord)")
        require_in_range("k3", self.k3, 0.0, self.l2, unit="mm (0 <= k3 <= l2: S3 on the phalanx)")
        require_in_range("k4", self.k4, 0.0, self.l3, unit="mm (0 <= k4 <= l3: S4 on the phalanx)")
        for name in ("rssr_assembly", "five_bar_assembly"):
            value = getattr(self, name)
            if value not in ASSEMBLY_MODES:
                raise ValueError(f"{name} must be one of {ASSEMBLY_MODES}; got {value!r}")
        if self.p8_side not in P8_SIDES:
            raise ValueError(f"p8_side must be one of {P8_SIDES}; got {self.p8_side!r}")
        # The loops must close at home; raises naming the loop and the rule otherwise.
        home_assembly(self)

    def replace(self, **changes: float | str) -> SphericalFingerParams:
        """A copy with ``changes`` applied (validated); k1..k4 are kept as they are."""
        return replace(self, **changes)  # type: ignore[arg-type]


def home_angles(params: SphericalFingerParams) -> dict[str, float]:
    """Closed forms of the home pose, rad: theta1, theta2, theta6, theta7, m1, m2, theta3.

    Eq (1): theta1 = 1/2 acos((cos(alpha) - sin^2(eta/2)) / cos^2(eta/2)), which equals
    asin(sin(alpha/2) / cos(eta/2)) (half the angle P1 C P6 of the spherical rectangle).
    Eq (2): theta2 = -2 atan(sqrt((-t - 1)/(t - 1))), t = tan(alpha/2) tan(eta/2); equivalently
    cos(theta2) = -t with theta2 < 0 (printed sign kept: the R2 frame of the model is chosen so).
    Eq (3): printed theta6 = -theta1 - pi/2 = -135.968 deg; here +theta1 + pi/2. A convention
    difference (``kinematics/README.md``, "Reading the paper's conventions"): Eq 3 holds in the
    paper's reading B (P8 palmar, theta6 measured the other way round); in this project's
    reading A the right-handed Rot_y of Eq (11) makes the finger straight at +135.968 deg, and
    increasing theta6 then closes the finger as the text requires ("positive in the closing
    direction").
    Eq (4): theta7 = pi - delta7, as printed.
    Eq (6): m1 = -m2 = 1/2 acos((cos(eta) - sin^2(alpha/2)) / cos^2(alpha/2)),
    i.e. sin(m1) = sin(eta/2) / cos(alpha/2).
    theta3 (chain of Eq 11) at home = pi + theta2 (the interior angle is -theta2).
    """
    a, e = params.alpha, params.eta
    theta1 = math.asin(math.sin(a / 2.0) / math.cos(e / 2.0))
    theta2 = -math.acos(-math.tan(a / 2.0) * math.tan(e / 2.0))
    m1 = math.asin(math.sin(e / 2.0) / math.cos(a / 2.0))
    return {
        "theta1": theta1,
        "theta2": theta2,
        "theta6": theta1 + math.pi / 2.0,
        "theta7": math.pi - params.delta7,
        "m1": m1,
        "m2": -m1,
        "theta3": math.pi + theta2,
    }


def home_configuration(params: SphericalFingerParams | None = None) -> np.ndarray:
    """Home pose q = (theta1, theta2, theta6, theta7), rad, shape (4,): Eqs (1)-(4).

    theta1, theta2 and theta7 are the printed values; theta6 is Eq (3) in this project's sense
    (Eq 3 prints the other sense; see :func:`home_angles`). For Table 1: (45.968, -109.482,
    135.968, 90.000) deg.
    """
    params = SphericalFingerParams() if params is None else params
    h = home_angles(params)
    return np.array([h["theta1"], h["theta2"], h["theta6"], h["theta7"]])


@lru_cache(maxsize=256)
def home_assembly(params: SphericalFingerParams) -> HomeAssembly:
    """The design put together at home (constants and assembly modes), cached per design.

    Raises ``ValueError`` naming the loop and the rule when a loop cannot close at home
    (:func:`kinematics.spherical_finger_loops.assemble_at_home`).
    """
    h = home_angles(params)
    return assemble_at_home(params, (h["theta1"], h["theta2"], h["theta6"], h["theta7"]))


def printed_home_actuator(params: SphericalFingerParams | None = None) -> dict[str, float]:
    """The paper's printed chain evaluated literally at its printed home pose (mm, rad).

    The inputs are the printed home angles (Eq 1: theta1; Eq 3 as printed: theta6 = -theta1 -
    pi/2 = -135.968 deg; Eq 4: theta7 = pi - delta7) and the paper's own senses of the crosses at
    home, psi1 = pi and psi6 = -pi; v1 from Eqs 40-41 with l1' = l1 at home (the spherical
    rectangle). Then, exactly as printed (the functions of :mod:`kinematics.paper_equations`):

    * Eq (29): M_O75 with s11 = -cos theta6, s12 = -sin theta6 cos psi6, s21 = sin theta6,
      s22 = -cos psi6 cos theta6, X01 = l2;
    * Eq (31): psi5 = atan2(e, d) - acos(f / sqrt(d^2 + e^2)) with the printed d, e, f;
    * Eq (42): psi5' = -v1/2 - psi5;
    * Eq (51): psi2' = atan(B/A) - acos(C / sqrt(A^2 + B^2)), A = 2 a1 c1 cos psi5' - 2 a1 l1,
      B = 2 a1 c1 sin psi5', C = a1^2 - b1^2 + c1^2 - 2 c1 l1 cos psi5' + l1^2;
    * Eq (50): psi2 = psi2' - v1/2;
    * loop 4: d0 = sqrt(a0^2 + 2 a0 c0 (sin psi2 sin theta1 cos psi1 + cos psi2 cos theta1) + c0^2)
      and F10/Theta1 = a0 c0 (sin psi2 cos psi1 cos theta1 - sin theta1 cos psi2) / d0.

    For Table 1: psi5 = -113.006 deg, psi2 = -130.986 deg, d0 = 106.162 mm, F10/Theta1 = +26.275
    mm/rad. The default actuator placement (:data:`LEVER_ANGLE_PRINTED_HOME`) reproduces this d0
    and |F10/Theta1| at this project's home pose. (Evaluated with theta6 = +135.968 deg, the sign
    under which theta6 grows as the finger closes, the same chain gives d0 = 109.27 mm;
    ``kinematics/README.md`` explains both readings.)

    Returns:
        dict with psi5, psi5_prime, psi2_prime, psi2, v1 (rad), d0 (mm), dd0_dtheta1 (mm/rad).
    """
    p = SphericalFingerParams() if params is None else params
    th1 = pe.eq01_as_printed(p.alpha, p.eta)
    th6 = pe.eq03_as_printed(p.alpha, p.eta)  # -135.968 deg for Table 1
    th7 = pe.eq04_as_printed(p.delta7)
    psi1, psi6 = math.pi, -math.pi
    z1 = pe.eq40_as_printed(p.l1, p.alpha, p.eta)
    v1 = 2.0 * math.acos(p.l1 / (2.0 * z1))  # Eq 41 with l1' = l1 at home
    psi5 = float(pe.eq31_as_printed(th6, th7, psi6, p.a2, p.b2, p.c2, p.l2)[0])
    psi5p = float(pe.eq42_as_printed(v1, psi5))
    psi2p = float(pe.eq51_as_printed(psi5p, p.l1, p.a1, p.b1, p.c1))
    psi2 = float(pe.eq50_as_printed(psi2p, v1))
    loop4 = pe.loop4_as_printed(th1, psi1, psi2, p.a0, p.c0)
    d0, dd0 = float(loop4["d0"]), float(loop4["F10/Theta1"])
    return {
        "psi5": psi5, "psi5_prime": psi5p, "psi2_prime": psi2p, "psi2": psi2, "v1": v1,
        "d0": d0, "dd0_dtheta1": dd0,
    }  # fmt: skip
