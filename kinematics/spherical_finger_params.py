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

from kinematics._validation import as_finite_scalar, require_in_range, require_positive

_DEG = math.pi / 180.0

#: the assembly modes the transmission loops can be put together in at home (see the fields).
ASSEMBLY_MODES = ("open", "crossed")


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
        lever_angle: angle on the psi2 link from ray P2->P3 to ray P2->P9, measured in the
            psi2 sense. pi (P9 on the ray opposite P3) is the only placement for which the
            printed d0 formula (loop 4) holds with theta1 and psi2 as defined in the text.
        rocker_angle: angle on the rocker from ray P5->P7 to ray P5->P4; 0 (same ray).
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
    lever_angle: float = math.pi
    rocker_angle: float = 0.0
    rssr_assembly: str = "open"
    five_bar_assembly: str = "open"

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
        # The loops must close at home; derive_constants raises naming the loop otherwise.
        derive_constants(self)

    def replace(self, **changes: float | str) -> SphericalFingerParams:
        """A copy with ``changes`` applied (validated); k1..k4 are kept as they are."""
        return replace(self, **changes)  # type: ignore[arg-type]


def home_angles(params: SphericalFingerParams) -> dict[str, float]:
    """Closed forms of the home pose, rad: theta1, theta2, theta6, theta7, m1, m2, theta3.

    Eq (1): theta1 = 1/2 acos((cos(alpha) - sin^2(eta/2)) / cos^2(eta/2)), which equals
    asin(sin(alpha/2) / cos(eta/2)) (half the angle P1 C P6 of the spherical rectangle).
    Eq (2): theta2 = -2 atan(sqrt((-t - 1)/(t - 1))), t = tan(alpha/2) tan(eta/2); equivalently
    cos(theta2) = -t with theta2 < 0 (printed sign kept: the R2 frame of the model is chosen so).
    Eq (3): printed theta6 = -theta1 - pi/2; **sign corrected** to +theta1 + pi/2: with the
    right-handed Rot_y of Eq (11) the finger is straight at +135.97 deg, and increasing theta6
    then closes the finger as the text requires ("positive in the closing direction").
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

    theta1, theta2 and theta7 are the printed values; theta6 is Eq (3) with its sign corrected
    (see :func:`home_angles`). For Table 1: (45.968, -109.482, 135.968, 90.000) deg.
    """
    params = SphericalFingerParams() if params is None else params
    h = home_angles(params)
    return np.array([h["theta1"], h["theta2"], h["theta6"], h["theta7"]])


@dataclass(frozen=True)
class _Constants:
    """Pose-independent quantities of one design (proximal frame F = base frame at home)."""

    radius: float  # R, sphere radius
    z1: float  # |C P1| = |C P6|, Eq (40)
    half_eta_chord: float  # rho = R sin(eta/2)
    home: np.ndarray  # (4,)
    p1: np.ndarray  # P1 in F
    u2: np.ndarray  # C -> O2 (unit) in F
    u5: np.ndarray  # C -> O5 (unit) in F
    r2_in_f: np.ndarray  # (3, 3) columns x2, y2, z2 of the paper's frame R2, in F
    c_hat1: np.ndarray  # P1 -> C (unit)
    n1_local: np.ndarray  # n1 in the crank-1 body frame [u2, p3, u2 x p3]
    n2_local: np.ndarray  # n2 in the crank-2 body frame [u5, p4, u5 x p4]
    p11: np.ndarray  # P11 in the base (palm) frame
    sigma_rssr: float  # +-1 root of the RSSR closure
    sigma_five_bar: float  # +-1 root of the five-bar closure


@lru_cache(maxsize=64)
def derive_constants(params: SphericalFingerParams) -> _Constants:
    """Compute (and cache) the design's constants; raise ValueError if home cannot assemble."""
    from kinematics import spatial_point_model as model  # local: model imports this module

    return model.derive_constants(params)
