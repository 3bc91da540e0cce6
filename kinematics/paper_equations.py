"""Hamon, Chablat and Plestan (2021), the spatial finger: each printed equation, exactly as printed.

This module is the paper's text turned into numpy, and nothing else: one function per printed
equation, named ``eqNN_as_printed``, whose docstring quotes the printed form (from the OCR'd copy
in ``../shared/papers/hamon-2021-spatial-fingers.md``). No sign, root, symbol or frame is
corrected here; where the printed text leaves a choice open (a symbol it never defines, e.g.
psi1' of Eq 48), the function takes it as an argument and says so. The corrected forms live in
the models (:mod:`kinematics.spherical_finger`, route (b); :mod:`kinematics.spherical_closed_form`,
route (a)); ``tests/test_errata.py`` evaluates these printed forms on many poses against the model
and decides, per equation, whether the printed form is a printed error, a convention difference or
an OCR garble (the table is in ``kinematics/README.md``, "Errata and how they are handled").

Units: mm and rad, as everywhere in the core. Every angle argument is **in the paper's sense**,
not this project's: :func:`paper_angles` maps this project's pose ``q`` and passive angles
(``finger_geometry(q).passive_angles``) to the paper's senses in the two readings established by
the tests (see "Reading the paper's conventions" in ``kinematics/README.md``):

``reading="A"`` (the text's senses; the default). The pose angles are the project's
(theta1, theta2, theta6, theta7), all positive in the closing direction as the text below Eq 4
says; the cross and rocker angles carry the offsets and senses in which the printed loop
equations hold::

    theta1_p = theta1        theta2_p = theta2       theta3_p = theta3
    theta6_p = theta6        (home +135.968 deg; Eq 3 prints -135.968)
    theta7_p = theta7        (home 90 deg = pi - delta7, Eq 4)
    psi1_p   = psi1 + pi     (home 180 deg: Eq 21 as printed, with its P6z, gives this)
    psi6_p   = -psi6 - pi    (home -180 deg: Eq 22 psi1 = -psi6; Eq 31's printed root = open RSSR)
    psi5_p   = psi5          (the project's rocker angle, P5->C to P5->P7 about -V)
    psi2_p   = -psi2         (the sense of loop 4's d0 with lever_angle = pi)
    v1_p     = v1

``reading="B"`` (the mirrored transmission): P8 on the *palmar* side of the distal phalanx (the
mirror image of the project's default), and theta6, theta7 measured positive *opening*::

    theta6_p = -theta6       (home -135.968 deg = Eq 3 as printed)
    theta7_p = pi - theta7   (home 90 deg)
    psi1_p   = psi1 + pi,  psi6_p = -psi6 - pi,  v1_p = v1   (as in A)
    psi5_p   = -psi5,  psi2_p = psi2   (the palmar design's rocker and lever angles)

In reading B the passive angles must be those of the palmar design. For delta7 = pi/2 (Table 1)
its transmission (P5, P7, P8, the five-bar, P9) at theta7 is exactly that of the project's
``SphericalFingerParams(rssr_assembly="crossed")`` at theta7 + pi, which is how the tests evaluate
it (see :func:`palmar_transmission_pose`).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "READINGS",
    "eq01_as_printed",
    "eq02_as_printed",
    "eq03_as_printed",
    "eq04_as_printed",
    "eq06_as_printed",
    "eq07_as_printed",
    "eq08_as_printed",
    "eq09_as_printed",
    "eq10_as_printed",
    "eq11_as_printed",
    "eq12_as_printed",
    "eq13_as_printed",
    "eq14_as_printed",
    "eq15_as_printed",
    "eq18_as_printed",
    "eq19_as_printed",
    "eq20_as_printed",
    "eq21_as_printed",
    "eq22_as_printed",
    "eq23_as_printed",
    "eq24_25_as_printed",
    "eq26_28_as_printed",
    "eq29_as_printed",
    "eq30_as_printed",
    "eq31_as_printed",
    "eq33_as_printed",
    "eq34_as_printed",
    "eq35_as_printed",
    "eq37_as_printed",
    "eq38_as_printed",
    "eq39_as_printed",
    "eq40_as_printed",
    "eq41_as_printed",
    "eq42_as_printed",
    "eq43_as_printed",
    "eq44_as_printed",
    "eq45_as_printed",
    "eq46_as_printed",
    "eq47_as_printed",
    "eq48_as_printed",
    "eq49_as_printed",
    "eq50_as_printed",
    "eq51_as_printed",
    "eq52_as_printed",
    "loop4_as_printed",
    "palmar_transmission_pose",
    "paper_angles",
]

#: the two readings of the paper's angle senses established by ``tests/test_errata.py``.
READINGS = ("A", "B")


# ----------------------------------------------------------------------------------- helpers
def _rx(t: np.ndarray) -> np.ndarray:
    """Rot_x(t), right-handed, (..., 3, 3)."""
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1),
                     np.stack([z, s, c], -1)], -2)  # fmt: skip


def _ry(t: np.ndarray) -> np.ndarray:
    """Rot_y(t), right-handed, (..., 3, 3)."""
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1),
                     np.stack([-s, z, c], -1)], -2)  # fmt: skip


def _rz(t: np.ndarray) -> np.ndarray:
    """Rot_z(t), right-handed, (..., 3, 3)."""
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                     np.stack([z, z, o], -1)], -2)  # fmt: skip


def _arr(x: object) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _acos(x: np.ndarray) -> np.ndarray:
    """arccos, NaN outside [-1, 1] (a printed form that cannot be evaluated there)."""
    with np.errstate(invalid="ignore"):
        return np.arccos(x)


# ------------------------------------------------------------- the paper's senses (mapping)
def paper_angles(
    q: object, passive_angles: dict[str, object], reading: str = "A"
) -> dict[str, np.ndarray]:
    """This project's angles -> the paper's, in ``reading`` "A" or "B" (module docstring).

    Args:
        q: ``(..., 4)`` this project's (theta1, theta2, theta6, theta7), rad.
        passive_angles: ``finger_geometry(q).passive_angles`` (theta3, theta5, psi1, psi6, v1,
            psi2, psi5; each ``(...)``, rad). For reading "B", those of the palmar design (see
            :func:`palmar_transmission_pose`).
        reading: "A" (the text's senses) or "B" (mirrored transmission).

    Returns:
        dict of ``(...)`` arrays, rad: theta1, theta2, theta3, theta6, theta7, psi1, psi6, v1,
        psi5, psi2, in the paper's senses (not wrapped).
    """
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {READINGS}; got {reading!r}")
    q = _arr(q)
    a = {name: _arr(value) for name, value in passive_angles.items()}
    out = {
        "theta1": q[..., 0],
        "theta2": q[..., 1],
        "theta3": a["theta3"],
        "psi1": a["psi1"] + np.pi,
        "psi6": -a["psi6"] - np.pi,
        "v1": a["v1"],
    }
    if reading == "A":
        out.update(theta6=q[..., 2], theta7=q[..., 3], psi5=a["psi5"], psi2=-a["psi2"])
    else:
        out.update(theta6=-q[..., 2], theta7=np.pi - q[..., 3], psi5=-a["psi5"], psi2=a["psi2"])
    return out


def palmar_transmission_pose(q: object) -> np.ndarray:
    """The pose at which the project's crossed-RSSR design has the palmar design's transmission.

    The palmar design (reading B) puts P8 at O7 + c2 (cos delta7 e_d + sin delta7 n_d) instead of
    O7 + c2 (cos delta7 e_d - sin delta7 n_d). For delta7 = pi/2 (Table 1) that is the project's
    P8 with the distal phalanx turned by pi, and the reflection of P8 through the phalanx line
    swaps the RSSR's open and crossed roots; so the palmar, open design at q has the transmission
    (P5, P7, P8, P3, P4, P9, psi5, psi2, d0) of ``SphericalFingerParams(rssr_assembly="crossed")``
    at q + (0, 0, 0, pi). (``tests/test_errata.py`` checks the construction: P8 lands on the
    palmar side, P7 with it.) Returns ``(..., 4)`` rad.
    """
    q = np.array(q, dtype=float)
    q[..., 3] += np.pi
    return q


# --------------------------------------------------------------------- home pose, Eqs 1-4, 6
def eq01_as_printed(alpha: float, eta: float) -> float:
    """Eq (1): theta1 = 1/2 arccos((-sin^2(eta/2) + cos(alpha)) / cos^2(eta/2)), rad."""
    return 0.5 * float(np.arccos((-(np.sin(eta / 2) ** 2) + np.cos(alpha)) / np.cos(eta / 2) ** 2))


def eq02_as_printed(alpha: float, eta: float) -> float:
    """Eq (2): theta2 = -2 atan(sqrt((-tan(alpha/2) tan(eta/2) - 1) / (tan(alpha/2) tan(eta/2)
    - 1))), rad."""
    t = np.tan(alpha / 2) * np.tan(eta / 2)
    return -2.0 * float(np.arctan(np.sqrt((-t - 1.0) / (t - 1.0))))


def eq03_as_printed(alpha: float, eta: float) -> float:
    """Eq (3): theta6 = -1/2 arccos((2 cos(alpha) + cos(eta) - 1) / (cos(eta) + 1)) - pi/2, rad."""
    arg = (2 * np.cos(alpha) + np.cos(eta) - 1) / (np.cos(eta) + 1)
    return -0.5 * float(np.arccos(arg)) - np.pi / 2


def eq04_as_printed(delta7: float) -> float:
    """Eq (4): theta7 = pi - delta7, rad (delta7 is printed "O7" in Table 1)."""
    return np.pi - delta7


def eq06_as_printed(alpha: float, eta: float) -> tuple[float, float]:
    """Eq (6): m1 = 1/2 arccos((cos(eta) - sin^2(alpha/2)) / cos^2(alpha/2)),
    m2 = -1/2 arccos((cos(eta) - sin^2(alpha/2)) / cos^2(alpha/2)); returns (m1, m2), rad."""
    m = 0.5 * float(np.arccos((np.cos(eta) - np.sin(alpha / 2) ** 2) / np.cos(alpha / 2) ** 2))
    return m, -m


# ------------------------------------------------------------------------------ J, Eqs 7-19
def eq07_as_printed(ratio: dict[tuple[int, int], np.ndarray]) -> np.ndarray:
    """Eq (7): J = [[Theta1/f1, Theta2/f1, 0, 0], [Theta1/f2, Theta2/f2, 0, 0],
    [Theta1/f1, Theta2/f1, Theta6/f1, 0], [Theta1/f4, Theta2/f4, Theta6/f4, Theta7/f4]].

    ``ratio[(i, j)]`` is Theta_j/f_i for the printed indices i in 1..4 (contact), j in
    (1, 2, 6, 7) (joint), each ``(...)``; the printed matrix is built from them exactly as laid
    out (row 3 reads the f1 ratios; Theta6/f1 must be supplied, and is 0 for a contact on crank 1).
    Returns ``(..., 4, 4)``.
    """

    def r(i: int, j: int) -> np.ndarray:
        return _arr(ratio[(i, j)])

    zero = np.zeros_like(r(1, 1))
    rows = [
        [r(1, 1), r(1, 2), zero, zero],
        [r(2, 1), r(2, 2), zero, zero],
        [r(1, 1), r(1, 2), r(1, 6), zero],
        [r(4, 1), r(4, 2), r(4, 6), r(4, 7)],
    ]
    return np.stack([np.stack(np.broadcast_arrays(*row), -1) for row in rows], -2)


def eq08_as_printed(theta7: object, k3: float, k4: float, l2: float, delta7: float):
    """Eq (8): Theta7/f4 = k4, Theta6/f4 = k4 - l2 cos(delta7 + theta7), Theta6/f3 = k3 (mm).

    Returns (Theta7/f4, Theta6/f4, Theta6/f3), each broadcast to ``theta7``'s shape.
    """
    t7 = _arr(theta7)
    return k4 + 0 * t7, k4 - l2 * np.cos(delta7 + t7), k3 + 0 * t7


def eq09_as_printed(rho: object, eta: float, alpha: float, k1: float, k2: float, m1, m2):
    """Eq (9): Theta2/f1 = k1 sin(m1) cos(alpha/2); Theta2/f2 = (Theta2/Theta5) k2 sin(m2)
    cos(alpha/2); Theta2/Theta5 = sin(rho) / sin(rho - eta), rho "the angle between the line
    (O2C) and the intersection of planes (O2CO5) and (O3CO4)".

    rho (rad, ``(...)``) is an argument: the paper gives no sense for it. Returns
    (Theta2/f1, Theta2/f2, Theta2/Theta5) in mm, mm, 1.
    """
    r = _arr(rho)
    ratio = np.sin(r) / np.sin(r - eta)
    return (
        k1 * np.sin(m1) * np.cos(alpha / 2) + 0 * r,
        ratio * k2 * np.sin(m2) * np.cos(alpha / 2),
        ratio,
    )


def eq10_as_printed(rho_prime: object, alpha: float) -> np.ndarray:
    """Eq (10): Theta2/Theta3 = dtheta3/dtheta2 = sin(rho') / sin(rho' - alpha), rho' "the angle
    between the line (O2C) and the intersection of the planes (O2CO3) and (O4CO5)" (an argument,
    rad: no sense is printed)."""
    r = _arr(rho_prime)
    return np.sin(r) / np.sin(r - alpha)


def _coupler(theta2, theta3, alpha, eta):
    """Rot_z(theta2) Rot_x(alpha) Rot_z(theta3) Rot_x(eta/2), the common prefix of Eqs 11-15."""
    return _rz(_arr(theta2)) @ _rx(_arr(alpha)) @ _rz(_arr(theta3)) @ _rx(_arr(eta / 2))


def eq11_as_printed(theta2, theta3, theta6, alpha, eta, z1, k3, q3) -> np.ndarray:
    """Eq (11): [S3 1]^t = Rot_z(theta2) Rot_x(alpha) Rot_z(theta3) Rot_x(eta/2) Trans_z(-z1)
    Rot_y(theta6) Trans_z(k3) Trans_y(q3) [0 0 0 1]^t, in R2 (mm), ``(..., 3)``; rotations
    right-handed (Rot_x, Rot_z as Eqs 13 and 20 need them)."""
    k = _coupler(theta2, theta3, alpha, eta)
    k6 = k @ _ry(_arr(theta6))
    return -z1 * k[..., :, 2] + k3 * k6[..., :, 2] + q3 * k6[..., :, 1]


def eq12_as_printed(theta2, theta3, theta6, theta7, alpha, eta, z1, l2, k4, q4) -> np.ndarray:
    """Eq (12): [S4 1]^t = Rot_z(theta2) Rot_x(alpha) Rot_z(theta3) Rot_x(eta/2) Trans_z(-z1)
    Rot_y(theta6) Trans_z(l2) Rot_y(theta7) Trans_z(k4) Trans_y(q4) [0 0 0 1]^t, in R2 (mm),
    ``(..., 3)``."""
    k = _coupler(theta2, theta3, alpha, eta)
    k6 = k @ _ry(_arr(theta6))
    k7 = k6 @ _ry(_arr(theta7))
    return -z1 * k[..., :, 2] + l2 * k6[..., :, 2] + k4 * k7[..., :, 2] + q4 * k7[..., :, 1]


def eq13_as_printed(theta2: object, alpha: float, eta: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq (13): theta3 = -atan2(B, A) + acos(C / sqrt(A^2 + B^2)) if 0 < theta2 < pi, else
    -atan2(B, A) - acos(C / sqrt(A^2 + B^2)), with A = sin^2(alpha) cos(eta) cos(theta2) -
    sin(alpha) sin(eta) cos(alpha), B = sin^2(alpha) sin(theta2), C = (sin(alpha) cos(eta) -
    sin(eta) cos(alpha) cos(theta2)) sin(alpha).

    Returns (selected root, other root), rad, ``(...)``.
    """
    t2 = _arr(theta2)
    sa, ca, se, ce = np.sin(alpha), np.cos(alpha), np.sin(eta), np.cos(eta)
    a = sa**2 * ce * np.cos(t2) - sa * se * ca
    b = sa**2 * np.sin(t2)
    c = (sa * ce - se * ca * np.cos(t2)) * sa
    base, spread = -np.arctan2(b, a), _acos(c / np.hypot(a, b))
    upper = (t2 > 0) & (t2 < np.pi)
    return np.where(upper, base + spread, base - spread), np.where(
        upper, base - spread, base + spread
    )


def eq14_as_printed(theta2, theta3, theta6, alpha, eta) -> np.ndarray:
    """Eq (14): [f3 1]^t = Rot_z(theta2) Rot_x(alpha) Rot_z(theta3) Rot_x(eta/2) Rot_y(theta6)
    [1 0 0 0]^t (unit, in R2), ``(..., 3)``."""
    return (_coupler(theta2, theta3, alpha, eta) @ _ry(_arr(theta6)))[..., :, 0]


def eq15_as_printed(theta2, theta3, theta6, theta7, alpha, eta) -> np.ndarray:
    """Eq (15): [f4 1]^t = Rot_z(theta2) Rot_x(alpha) Rot_z(theta3) Rot_x(eta/2) Rot_y(theta6)
    Rot_y(theta7) [1 0 0 0]^t (unit, in R2), ``(..., 3)``."""
    k = _coupler(theta2, theta3, alpha, eta) @ _ry(_arr(theta6)) @ _ry(_arr(theta7))
    return k[..., :, 0]


def eq18_as_printed(s: object, f: object) -> np.ndarray:
    """Eqs (18)-(19): Theta1/f_i = S_ix f_iz - S_iz f_ix, with S_i and f_i "in R1" (the frame at
    P1 with y = P1 -> O5, z = P1 -> C; its x is garbled in the OCR, "R2x = R1x" is legible).

    ``s``, ``f``: ``(..., 3)`` components in R1. Returns ``(...)`` mm.
    """
    s, f = _arr(s), _arr(f)
    return s[..., 0] * f[..., 2] - s[..., 2] * f[..., 0]


def eq19_as_printed(theta2, m1, m2, alpha, eta, k1, k2):
    """Eq (19): f1, S1, f2, S2 (x and z components in R1) and theta5, exactly as printed::

        f1x = sin(m1) cos(theta2) + sin(theta2) cos(alpha/2) cos(m1)
        f1z = (sin(alpha/2) cos(eta/2) + sin(eta/2) cos(alpha/2) cos(theta2)) cos(m1)
              - sin(eta/2) sin(m1) sin(theta2)
        S1x = -k1 sin(alpha/2) sin(theta2)
        S1z = k1 (-sin(alpha/2) sin(eta/2) cos(theta2) + cos(alpha/2) cos(eta/2))
        f2x = sin(m2) cos(theta5) + sin(theta5) cos(alpha/2) cos(m2)
        f2z = (sin(alpha/2) cos(eta/2) - sin(eta/2) cos(alpha/2) cos(theta5)) cos(m2)
              + sin(eta/2) sin(m2) sin(theta5)
        S2x = -k2 sin(alpha/2) sin(theta5)
        S2z = k2 (sin(alpha/2) sin(eta/2) cos(theta5) + cos(alpha/2) cos(eta/2))
        theta5 = -atan2(B, A) - acos(C / sqrt(A^2 + B^2)) if 0 < theta2, else
                 -atan2(B, A) + acos(C / sqrt(A^2 + B^2))   (A, B, C of Eq 13)

    Returns a dict of ``(...)`` arrays: f1x, f1z, S1x, S1z, f2x, f2z, S2x, S2z, theta5 (mm, rad).
    """
    t2 = _arr(theta2)
    sa2, ca2, se2, ce2 = np.sin(alpha / 2), np.cos(alpha / 2), np.sin(eta / 2), np.cos(eta / 2)
    sa, ca, se, ce = np.sin(alpha), np.cos(alpha), np.sin(eta), np.cos(eta)
    a = sa**2 * ce * np.cos(t2) - sa * se * ca
    b = sa**2 * np.sin(t2)
    c = (sa * ce - se * ca * np.cos(t2)) * sa
    spread = _acos(c / np.hypot(a, b))
    t5 = np.where(t2 > 0, -np.arctan2(b, a) - spread, -np.arctan2(b, a) + spread)
    return {
        "f1x": np.sin(m1) * np.cos(t2) + np.sin(t2) * ca2 * np.cos(m1),
        "f1z": (sa2 * ce2 + se2 * ca2 * np.cos(t2)) * np.cos(m1) - se2 * np.sin(m1) * np.sin(t2),
        "S1x": -k1 * sa2 * np.sin(t2),
        "S1z": k1 * (-sa2 * se2 * np.cos(t2) + ca2 * ce2),
        "f2x": np.sin(m2) * np.cos(t5) + np.sin(t5) * ca2 * np.cos(m2),
        "f2z": (sa2 * ce2 - se2 * ca2 * np.cos(t5)) * np.cos(m2) + se2 * np.sin(m2) * np.sin(t5),
        "S2x": -k2 * sa2 * np.sin(t5),
        "S2z": k2 * (sa2 * se2 * np.cos(t5) + ca2 * ce2),
        "theta5": t5,
    }


# --------------------------------------------------------- loop 1, the virtual mechanism (20-28)
def eq20_as_printed(theta2, theta3, alpha: float, eta: float) -> dict[str, np.ndarray]:
    """Eq (20): P6 (unit sphere) and v1, exactly as printed::

        P6x = -(cos(eta) + 1) cos(alpha) / 2 + sin(alpha) sin(eta) cos(theta3) / 2
        P6y = ((cos^2(eta) + 1) sin(alpha) + sin(eta) cos(alpha) cos(theta3)) cos(theta2) / 2
              - sin(eta) sin(theta2) sin(theta3) / 2
        P6z = -((cos(eta) + 1) sin(alpha) + sin(eta) cos(alpha) cos(theta3)) sin(theta2) / 2
              - sin(eta) sin(theta3) cos(theta2) / 2
        v1 = arccos((-P6y sin(eta/2) + P6x cos(eta/2)) / cos(eta/2))

    Returns a dict of ``(...)`` arrays: P6x, P6y, P6z (unit sphere), v1 (rad; NaN where the
    arccos argument leaves [-1, 1]).
    """
    t2, t3 = _arr(theta2), _arr(theta3)
    sa, ca, se, ce = np.sin(alpha), np.cos(alpha), np.sin(eta), np.cos(eta)
    p6x = -(ce + 1) * ca / 2 + sa * se * np.cos(t3) / 2
    p6y = ((ce**2 + 1) * sa + se * ca * np.cos(t3)) * np.cos(t2) / 2 - se * np.sin(t2) * np.sin(
        t3
    ) / 2
    p6z = (
        -((ce + 1) * sa + se * ca * np.cos(t3)) * np.sin(t2) / 2 - se * np.sin(t3) * np.cos(t2) / 2
    )
    v1 = _acos((-p6y * np.sin(eta / 2) + p6x * np.cos(eta / 2)) / np.cos(eta / 2))
    return {"P6x": p6x, "P6y": p6y, "P6z": p6z, "v1": v1}


def eq21_as_printed(p6y, p6z, v1, eta: float) -> np.ndarray:
    """Eq (21): if P6y > 0, psi1 = -acos(-P6z / (sin(v1) cos(eta/2))); else psi1 = acos(...).

    ``p6y``, ``p6z`` (unit sphere) and ``v1`` as Eq 20 gives them (pass the corrected P6 to test
    the branch rule alone). Returns ``(...)`` rad.
    """
    spread = _acos(-_arr(p6z) / (np.sin(_arr(v1)) * np.cos(eta / 2)))
    return np.where(_arr(p6y) > 0, -spread, spread)


def eq22_as_printed(psi1: object) -> np.ndarray:
    """Eq (22): psi1 = -psi6; returns psi6 = -psi1 (rad)."""
    return -_arr(psi1)


def eq23_as_printed(dp6x, dp6y, eta: float) -> np.ndarray:
    """Eq (23): N1/Theta2 = -asin((P6x' cos(eta/2) - P6y' sin(eta/2)) / cos(eta/2)), P6' the
    theta2-rate of Eq 20's P6. Returns ``(...)``."""
    with np.errstate(invalid="ignore"):
        return -np.arcsin(
            (_arr(dp6x) * np.cos(eta / 2) - _arr(dp6y) * np.sin(eta / 2)) / np.cos(eta / 2)
        )


def eq24_25_as_printed(n1, p6y, p6z, dp6z, v1, eta: float) -> np.ndarray:
    """Eqs (24)-(25): Gamma1/Theta2 = Gamma6/Theta2 = -(N1 P6z cos(v1) - P6z' sin(v1)) /
    (sin^2(v1) cos(eta/2) sqrt(-P6z^2 / (sin^2(v1) cos^2(eta/2)) + 1)) if P6y > 0, else the same
    without the leading minus. ``n1`` is N1/Theta2. Returns ``(...)`` (NaN/inf where 0/0)."""
    n1, p6z, dp6z, v1 = _arr(n1), _arr(p6z), _arr(dp6z), _arr(v1)
    ce2 = np.cos(eta / 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        value = (n1 * p6z * np.cos(v1) - dp6z * np.sin(v1)) / (
            np.sin(v1) ** 2 * ce2 * np.sqrt(-(p6z**2) / (np.sin(v1) ** 2 * ce2**2) + 1)
        )
    return np.where(_arr(p6y) > 0, -value, value)


def eq26_28_as_printed(theta2, theta3, dtheta3, alpha, eta, z1) -> np.ndarray:
    """Eqs (26)-(28): dP6/dtheta2 (mm), exactly as printed::

        P6x' = -z1((-t3' s2 s3 c_a + t3' c2 c3 - s2 s3 + c_a c2 c3) s(eta/2) + s_a c(eta/2) c2)
        P6y' = -z1((t3' s2 c3 + t3' s3 c_a c2 + s2 c_a c3 + s3 c2) s(eta/2) + s_a s2 c(eta/2))
        P6z' = -z1 t3' s_a s(eta/2) s3

    (t3' = dtheta3/dtheta2, s2 = sin(theta2), c_a = cos(alpha), ...). Returns ``(..., 3)``.
    """
    t2, t3, d3 = _arr(theta2), _arr(theta3), _arr(dtheta3)
    s2, c2, s3, c3 = np.sin(t2), np.cos(t2), np.sin(t3), np.cos(t3)
    sa, ca, se2, ce2 = np.sin(alpha), np.cos(alpha), np.sin(eta / 2), np.cos(eta / 2)
    x = -z1 * ((-d3 * s2 * s3 * ca + d3 * c2 * c3 - s2 * s3 + ca * c2 * c3) * se2 + sa * ce2 * c2)
    y = -z1 * ((d3 * s2 * c3 + d3 * s3 * ca * c2 + s2 * ca * c3 + s3 * c2) * se2 + sa * s2 * ce2)
    z = -z1 * d3 * sa * se2 * s3
    return np.stack(np.broadcast_arrays(x, y, z), -1)


# ------------------------------------------------------------------------ loop 2, RSSR (29-39)
def eq29_as_printed(theta6, psi6, l2: float) -> dict[str, np.ndarray]:
    """Eq (29): M_O75 = [[-cos(theta6), -sin(theta6) cos(psi6), sin(psi6) sin(theta6), l2],
    [sin(theta6), -cos(psi6) cos(theta6), sin(psi6) cos(theta6), 0], [0, sin(psi6), cos(psi6),
    0], [0, 0, 0, 1]] = [[s11, s12, s13, X01], [s21, s22, s23, Y01], [s31, s32, s33, Z01], ...].

    Returns a dict of the entries s11 .. s33, X01 (``(...)``).
    """
    t6, p6 = _arr(theta6), _arr(psi6)
    c6, s6, cp, sp = np.cos(t6), np.sin(t6), np.cos(p6), np.sin(p6)
    zero = 0 * t6 * p6
    return {
        "s11": -c6 + zero, "s12": -s6 * cp, "s13": sp * s6,
        "s21": s6 + zero, "s22": -cp * c6, "s23": sp * c6,
        "s31": zero, "s32": sp + zero, "s33": cp + zero, "X01": l2 + zero,
    }  # fmt: skip


def _eq31_def(theta6, theta7, psi6, a2, b2, c2, l2):
    m = eq29_as_printed(theta6, psi6, l2)
    t7 = _arr(theta7)
    s7, c7 = np.sin(t7), np.cos(t7)
    x01 = m["X01"]
    d = -2 * a2 * c2 * m["s21"] * s7 + 2 * a2 * m["s11"] * (x01 - c2 * c7)
    e = -2 * a2 * c2 * m["s22"] * s7 + 2 * a2 * m["s12"] * (x01 - c2 * c7)
    f = -(x01**2) + 2 * x01 * c2 * c7 - a2**2 + b2**2 - c2**2
    return m, d, e, f


def eq31_as_printed(theta6, theta7, psi6, a2: float, b2: float, c2: float, l2: float):
    """Eq (31): psi5 = atan2(e, d) - acos(f / sqrt(d^2 + e^2)), with
    d = -2 a2 c2 s21 sin(theta7) + 2 a2 s11 (X01 - c2 cos(theta7)),
    e = -2 a2 c2 s22 sin(theta7) + 2 a2 s12 (X01 - c2 cos(theta7)),
    f = -X01^2 + 2 X01 c2 cos(theta7) - a2^2 + b2^2 - c2^2 (s_ij, X01 of Eq 29).

    Returns (psi5, d, e, f), ``(...)`` each (psi5 in rad, NaN where the loop cannot close).
    """
    _, d, e, f = _eq31_def(theta6, theta7, psi6, a2, b2, c2, l2)
    return np.arctan2(e, d) - _acos(f / np.hypot(d, e)), d, e, f


def eq30_as_printed(theta6, theta7, psi6, psi5, a2: float, b2: float, c2: float, l2: float):
    """Eq (30): Gamma5/Theta7 = (d' cos(psi5) + e' sin(psi5) - f') / (d sin(psi5) - e cos(psi5)),
    d' = 2 a2 c2 s11 sin(theta7) - 2 a2 c2 s21 cos(theta7), e' = 2 a2 c2 s12 sin(theta7) -
    2 a2 c2 s22 cos(theta7), f' = -2 X01 c2 sin(theta7); d, e of Eq 31. Returns ``(...)``."""
    m, d, e, _ = _eq31_def(theta6, theta7, psi6, a2, b2, c2, l2)
    t7, p5 = _arr(theta7), _arr(psi5)
    s7, c7 = np.sin(t7), np.cos(t7)
    dp = 2 * a2 * c2 * m["s11"] * s7 - 2 * a2 * c2 * m["s21"] * c7
    ep = 2 * a2 * c2 * m["s12"] * s7 - 2 * a2 * c2 * m["s22"] * c7
    fp = -2 * m["X01"] * c2 * s7
    return (dp * np.cos(p5) + ep * np.sin(p5) - fp) / (d * np.sin(p5) - e * np.cos(p5))


def eq33_as_printed(theta7, c2: float, l2: float) -> np.ndarray:
    """Eq (33): l2' = sqrt(c2^2 - 2 c2 l2 cos(theta7) + l2^2), mm."""
    return np.sqrt(c2**2 - 2 * c2 * l2 * np.cos(_arr(theta7)) + l2**2)


def eq34_as_printed(theta7, l2p, c2: float, l2: float) -> np.ndarray:
    """Eq (34): theta6' = arccos((l2^2 + l2'^2 - c2^2) / (2 l2 l2')) if pi < theta7 < 2 pi, else
    -arccos(...) (theta7 taken as printed, not wrapped). Returns ``(...)`` rad."""
    t7, l2p = _arr(theta7), _arr(l2p)
    spread = _acos((l2**2 + l2p**2 - c2**2) / (2 * l2 * l2p))
    return np.where((t7 > np.pi) & (t7 < 2 * np.pi), spread, -spread)


def eq35_as_printed(theta6, theta6p, l2p, psi6, psi5, a2: float) -> np.ndarray:
    """Eq (35): Gamma5/Theta6 = (-d' cos(psi5) - e' sin(psi5)) / (d sin(psi5) - e cos(psi5)),
    with d' = 2 a2 l2' sin(theta6 + theta6'), e' = -2 a2 l2' cos(psi6) cos(theta6 + theta6'),
    d = -2 a2 l2' cos(theta6 + theta6'), e = -2 a2 l2' cos(psi6) sin(theta6 + theta6').
    Returns ``(...)``."""
    t = _arr(theta6) + _arr(theta6p)
    l2p, cp, p5 = _arr(l2p), np.cos(_arr(psi6)), _arr(psi5)
    dp = 2 * a2 * l2p * np.sin(t)
    ep = -2 * a2 * l2p * cp * np.cos(t)
    d = -2 * a2 * l2p * np.cos(t)
    e = -2 * a2 * l2p * cp * np.sin(t)
    return (-dp * np.cos(p5) - ep * np.sin(p5)) / (d * np.sin(p5) - e * np.cos(p5))


def eq37_as_printed(theta6, theta7, c2: float, l2: float) -> np.ndarray:
    """Eq (37): l2'' = c2 sin(theta6 + theta7) - l2 sin(theta6), mm."""
    t6, t7 = _arr(theta6), _arr(theta7)
    return c2 * np.sin(t6 + t7) - l2 * np.sin(t6)


def eq38_as_printed(theta6, theta7, c2: float, l2: float) -> np.ndarray:
    """Eq (38): Z_P6P8 = c2 sin(theta6 + theta7) - l2 sin(theta6), mm (identical to Eq 37)."""
    t6, t7 = _arr(theta6), _arr(theta7)
    return c2 * np.sin(t6 + t7) - l2 * np.sin(t6)


def eq39_as_printed(l2pp, z_p6p8, psi6, a2: float, b2: float) -> np.ndarray:
    """Eq (39): Gamma5/Gamma6 = d e' / (d^2 + e^2) - d' e' f / ((d^2 + e^2) sqrt(d^2 + e^2 - f^2)),
    d' = 2 a2 l2'' cos(psi6), e' = -2 a2 l2'' sin(psi6), d = 2 Z_P6P8 a2, e = 2 a2 l2'' cos(psi6),
    f = -Z_P6P8^2 - a2^2 + b2^2 - l2''^2. Returns ``(...)``."""
    l2pp, z, p6 = _arr(l2pp), _arr(z_p6p8), _arr(psi6)
    dp = 2 * a2 * l2pp * np.cos(p6)
    ep = -2 * a2 * l2pp * np.sin(p6)
    d = 2 * z * a2
    e = 2 * a2 * l2pp * np.cos(p6)
    f = -(z**2) - a2**2 + b2**2 - l2pp**2
    r2 = d * d + e * e
    with np.errstate(invalid="ignore"):
        return d * ep / r2 - dp * ep * f / (r2 * np.sqrt(r2 - f * f))


# -------------------------------------------------------------------- loop 3, five-bar (40-51)
def eq40_as_printed(l1: float, alpha: float, eta: float) -> float:
    """Eq (40): z1 = l1 cos(eta/2) / (2 sin(alpha/2)), mm."""
    return l1 * np.cos(eta / 2) / (2 * np.sin(alpha / 2))


def eq41_as_printed(z1: float, v1) -> np.ndarray:
    """Eq (41): l1' = 2 z1 cos(v1/2), mm."""
    return 2 * z1 * np.cos(_arr(v1) / 2)


def eq42_as_printed(v1, psi5) -> np.ndarray:
    """Eq (42): psi5' = -v1/2 - psi5, rad."""
    return -_arr(v1) / 2 - _arr(psi5)


def _four_bar_root(a, b, c):
    """atan2(B, A) - acos(C / sqrt(A^2 + B^2)), the printed root of Eqs 43 and 47."""
    return np.arctan2(b, a) - _acos(c / np.hypot(a, b))


def eq43_as_printed(psi5p, l1p, a1: float, b1: float, c1: float) -> np.ndarray:
    """Eq (43): psi4(psi5') = atan2(B, A) - acos(C / sqrt(A^2 + B^2)), A = 2 b1 c1 -
    2 b1 l1' cos(psi5'), B = 2 b1 l1' sin(psi5'), C = a1^2 - b1^2 - c1^2 + 2 c1 l1' cos(psi5') -
    l1'^2. Returns ``(...)`` rad."""
    p, l1p = _arr(psi5p), _arr(l1p)
    a = 2 * b1 * c1 - 2 * b1 * l1p * np.cos(p)
    b = 2 * b1 * l1p * np.sin(p)
    c = a1**2 - b1**2 - c1**2 + 2 * c1 * l1p * np.cos(p) - l1p**2
    return _four_bar_root(a, b, c)


def eq44_as_printed(psi4, psi5p, l1p, c1: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq (44): Gamma2/Gamma5 = h2 / (h2 + l1'), h2 = -c1 sin(psi4) / sin(psi4 + psi5').
    Returns (Gamma2/Gamma5, h2 in mm)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        h2 = -c1 * np.sin(_arr(psi4)) / np.sin(_arr(psi4) + _arr(psi5p))
        return h2 / (h2 + _arr(l1p)), h2


def eq45_as_printed(psi6, c1: float, z1: float) -> np.ndarray:
    """Eq (45): c1' = sqrt(c1^2 - 2 c1 z1 cos(psi6) + z1^2), mm."""
    return np.sqrt(c1**2 - 2 * c1 * z1 * np.cos(_arr(psi6)) + z1**2)


def eq46_as_printed(v1, c1p, c1: float, z1: float) -> np.ndarray:
    """Eq (46): v1' = -v1 - arccos((-c1^2 + c1'^2 + z1^2) / (2 c1' z1)) + pi, rad."""
    c1p = _arr(c1p)
    return -_arr(v1) - _acos((-(c1**2) + c1p**2 + z1**2) / (2 * c1p * z1)) + np.pi


def eq47_as_printed(v1p, c1p, z1: float, a1: float, b1: float) -> np.ndarray:
    """Eq (47): psi4'(v1') = atan2(B, A) - acos(C / sqrt(A^2 + B^2)), A = 2 b1 c1' -
    2 b1 z1 cos(v1'), B = 2 b1 z1 sin(v1'), C = a1^2 - b1^2 - c1'^2 + 2 c1' z1 cos(v1') - z1^2.
    Returns ``(...)`` rad."""
    p, c1p = _arr(v1p), _arr(c1p)
    a = 2 * b1 * c1p - 2 * b1 * z1 * np.cos(p)
    b = 2 * b1 * z1 * np.sin(p)
    c = a1**2 - b1**2 - c1p**2 + 2 * c1p * z1 * np.cos(p) - z1**2
    return _four_bar_root(a, b, c)


def eq48_as_printed(psi4p, psi1p, c1p) -> np.ndarray:
    """Eq (48): h1 = -c1' sin(psi4') / sin(psi1' + psi4'), mm.

    psi1' is defined nowhere in the paper: it is an argument here (the tests try psi1 and v1').
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return -_arr(c1p) * np.sin(_arr(psi4p)) / np.sin(_arr(psi1p) + _arr(psi4p))


def eq49_as_printed(h1, z1: float) -> np.ndarray:
    """Eq (49): Gamma2/N1 = -h1 / (h1 + z1)."""
    return -_arr(h1) / (_arr(h1) + z1)


def eq50_as_printed(psi2p, v1) -> np.ndarray:
    """Eq (50): psi2(psi5') = psi2'(psi5') - v1/2, rad."""
    return _arr(psi2p) - _arr(v1) / 2


def eq51_as_printed(psi5p, l1: float, a1: float, b1: float, c1: float) -> np.ndarray:
    """Eq (51): psi2'(psi5') = atan(B/A) - acos(C / sqrt(A^2 + B^2)), A = 2 a1 c1 cos(psi5') -
    2 a1 l1, B = 2 a1 c1 sin(psi5'), C = a1^2 - b1^2 + c1^2 - 2 c1 l1 cos(psi5') + l1^2.

    ``l1`` is the printed symbol (Table 1's l1 = 61 mm); pass l1' (Eq 41) to test the prime.
    Returns ``(...)`` rad.
    """
    p, ll = _arr(psi5p), _arr(l1)
    a = 2 * a1 * c1 * np.cos(p) - 2 * a1 * ll
    b = 2 * a1 * c1 * np.sin(p)
    c = a1**2 - b1**2 + c1**2 - 2 * c1 * ll * np.cos(p) + ll**2
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.arctan(b / a) - _acos(c / np.hypot(a, b))


# -------------------------------------------------------------------- loop 4 and T (Eqs 52, 5)
def loop4_as_printed(theta1, psi1, psi2, a0: float, c0: float) -> dict[str, np.ndarray]:
    """Section 3.2.6 (loop 4, unnumbered): d0 and its three printed ratios::

        d0 = sqrt(a0^2 + 2 a0 c0 (sin(psi2) sin(theta1) cos(psi1) + cos(psi2) cos(theta1)) + c0^2)
        F10/Gamma2 = a0 c0 (sin(psi2) cos(theta1) - sin(theta1) cos(psi1) cos(psi2)) / d0
        F10/Gamma1 = -a0 c0 sin(psi1) sin(psi2) sin(theta1) / d0
        F10/Theta1 = a0 c0 (sin(psi2) cos(psi1) cos(theta1) - sin(theta1) cos(psi2)) / d0

    ("We derive d0 according to psi2, psi1 and theta1 to obtain F10/Gamma2, F10/Gamma1,
    F10/Theta1.") Returns a dict of ``(...)``: d0 (mm), F10/Gamma2, F10/Gamma1, F10/Theta1 (mm/rad).
    """
    t1, p1, p2 = _arr(theta1), _arr(psi1), _arr(psi2)
    s1, c1 = np.sin(t1), np.cos(t1)
    sp1, cp1 = np.sin(p1), np.cos(p1)
    sp2, cp2 = np.sin(p2), np.cos(p2)
    d0 = np.sqrt(a0**2 + 2 * a0 * c0 * (sp2 * s1 * cp1 + cp2 * c1) + c0**2)
    return {
        "d0": d0,
        "F10/Gamma2": a0 * c0 * (sp2 * c1 - s1 * cp1 * cp2) / d0,
        "F10/Gamma1": -a0 * c0 * sp1 * sp2 * s1 / d0,
        "F10/Theta1": a0 * c0 * (sp2 * cp1 * c1 - s1 * cp2) / d0,
    }


def eq52_as_printed(f10_theta1, f10_theta2, g5_theta6, g5_theta7, g2_g5, f10_gamma2) -> np.ndarray:
    """Eq (52), first row as legible in the OCR (five entries for four columns; garbled)::

        T = [[-F10/Theta1, -F10/Theta2, -(Gamma2/Theta6)(Gamma2/Gamma5),
              -(Gamma5/Theta7)(Gamma2/Gamma5), F10/Gamma2], [0 1 0 0], [0 0 1 0], [0 0 0 1]]

    A 4 x 4 matrix needs a reading of the row; this returns the one reading that keeps every
    printed factor and the column count: the fifth entry F10/Gamma2 multiplies columns 3 and 4
    (Gamma2/Theta6 read as Gamma5/Theta6, the only torque ratio of that name):
    ``[-F10/Theta1, -F10/Theta2, -(G5/T6)(G2/G5)(F10/G2), -(G5/T7)(G2/G5)(F10/G2)]``, rows 2-4
    the identity. Returns ``(..., 4, 4)``.
    """
    parts = np.broadcast_arrays(
        *map(_arr, (f10_theta1, f10_theta2, g5_theta6, g5_theta7, g2_g5, f10_gamma2))
    )
    t1, t2, g56, g57, g25, fg2 = parts
    t = np.zeros((*t1.shape, 4, 4))
    t[..., 0, 0] = -t1
    t[..., 0, 1] = -t2
    t[..., 0, 2] = -g56 * g25 * fg2
    t[..., 0, 3] = -g57 * g25 * fg2
    t[..., 1, 1] = t[..., 2, 2] = t[..., 3, 3] = 1.0
    return t
