"""Route (a): the paper's closed-form chain of velocity ratios (Hamon et al. 2021, Eqs 7-52).

This module computes the contact Jacobian J, the transmission matrix T, the actuator torques and
the contact forces of the Hamon spatial finger from the *ratio structure* of the paper: each
sub-loop is solved in closed form for its position (angles), and each velocity/torque ratio is
an analytic formula of that sub-loop (spherical instant-centre ratios, implicit derivatives of
the RSSR closure, planar four-bar instant centres, the derivative of the loop-4 length), chained
as the paper chains them. Nothing here differentiates the point model of
:mod:`kinematics.spherical_finger_model`; that is route (b), and ``tests/test_spherical_routes.py``
checks that both agree.

Every equation is cited by its printed number. Where route (a) departs from the printed form,
the docstring of the function that implements it says **as printed**, **as implemented**, **why**
and the **kind** of the departure: a *printed error* (wrong in every convention), a *convention
difference* (right in the paper's own senses, re-expressed in this module's), an *OCR garble*, or
none (the printed form holds and is only rewritten). ``kinematics/paper_equations.py`` holds every
printed form literally and ``tests/test_errata.py`` decides each kind; the errata tables are in
``kinematics/README.md``.

The senses used here are not the paper's: this module measures psi1 and psi6 from 0 at home
(the paper: 180 deg and -180 deg) and its rocker angle psi5 about +V, the sense in which Eq 42
holds with the project's dorsal P8. Several roots and signs below differ from the printed ones
for that reason alone (README, "Reading the paper's conventions").

Geometry and conventions (the same choices as the point model, read from
``spherical_finger_loops.py``; lengths mm, angles rad, forces N):

* Everything is computed in the paper's frame R2 (origin C, z from O2 towards C, the ground link
  O2O5 in the (y, z) plane with O5 on +y). J and the torques are scalars (n . dS/dq), so the frame
  does not matter. u2 = C->O2 = (0, 0, -1), u5 = (0, sin eta, -cos eta), R = l1 / (2 sin(alpha/2)),
  z1 = R cos(eta/2) (Eq 40).
* Spherical 4R on the parallelogram mode: u3 = -Rz(theta2) Rx(alpha) z and
  u4 = -Rz(theta2) Rx(alpha) Rz(theta3) Rx(eta) z (the chain of Eq 11).
* P1 = R (u2 + u5) / 2 (chord midpoint of the ground eta-link), P6 = chord midpoint of the coupler;
  the O1 axis passes through P1 along O2 -> O5 (unit a1); theta1 turns the whole finger about it
  (right-handed), so moments about O1 use S - P1.
* The five-bar plane is (C, P1, P6) with normal v = unit(P6 x P1) (= a1 at home). psi1 is the turn
  of v about P1 -> C measured from a1; psi6 the turn of v about P6 -> C measured from the coupler's
  O3 -> O4 direction; psi2 the lever angle at P1 from P1 -> C towards (P1 -> C) x v; the model's
  rocker angle at P6 from P6 -> C towards (P6 -> C) x v is -psi5 in the sense of Eq 31 (below).
* Contacts: S1, S2 at k1, k2 along the chords O2O3, O5O4 (Table 1: the midpoints); n1, n2
  body-fixed on the cranks and parallel to n3 at home (the angle m1 = -m2 of Eq 6 to the crank
  planes); S3, S4 and n3, n4 by Eqs 11, 12, 14, 15 (corrected for theta7's offset).
* Actuator: P9 on the lever at a0 from O1 = P1, at ``lever_angle`` from P1 -> P3; P11 on the palm
  at c0 from O1, at theta1_home from P1 -> C about the O1 axis (the point model's placement, for
  which the printed loop-4 length d0(theta1, psi1, psi2) holds exactly). A positive f10 pulls
  (shortens d0): tau_j = -f10 d(d0)/dq_j.

The assembly modes of the RSSR and of the five-bar follow ``params.rssr_assembly`` and
``params.five_bar_assembly`` ("open" = the point model's default); the spherical 4R is on its
parallelogram mode. Poses where a loop cannot close give NaN in the arrays of this module (it is
a verification route; the app's status channel is :mod:`kinematics.spherical_finger`);
:func:`closed_form_chain` reports ``assembles`` for every pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kinematics.spherical_finger_params import SphericalFingerParams, home_angles

__all__ = [
    "ClosedFormChain",
    "assembly_signs",
    "closed_form_actuator_torques",
    "closed_form_chain",
    "closed_form_contact_forces",
    "closed_form_jacobian",
    "closed_form_transmission",
    "eq13_theta3",
    "eq20_v1",
    "eq21_psi1",
    "eq31_psi5",
    "eq43_psi4",
    "eq51_psi2_prime",
]


# ----------------------------------------------------------------------------- small helpers
def _rx(t: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1),
                     np.stack([z, s, c], -1)], -2)  # fmt: skip


def _ry(t: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1),
                     np.stack([-s, z, c], -1)], -2)  # fmt: skip


def _rz(t: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                     np.stack([z, z, o], -1)], -2)  # fmt: skip


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _signed_angle(frm: np.ndarray, to: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Angle from ``frm`` to ``to`` turning right-handedly about ``normal`` (all (..., 3))."""
    return np.arctan2(_dot(np.cross(frm, to), normal), _dot(frm, to))


def _acos_root(a: np.ndarray, b: np.ndarray, c: np.ndarray, sign: float) -> np.ndarray:
    """x = atan2(b, a) + sign * acos(c / sqrt(a^2 + b^2)): a root of a cos x + b sin x = c.

    NaN where |c| > sqrt(a^2 + b^2) (the loop cannot close).
    """
    r = np.hypot(a, b)
    with np.errstate(invalid="ignore"):
        return np.arctan2(b, a) + sign * np.arccos(c / r)


# ------------------------------------------------------------------ spherical 4R (Eqs 9, 10, 13)
def eq13_theta3(theta2: np.ndarray, alpha: float, eta: float, *, other: bool = False) -> np.ndarray:
    """Eq (13), corrected: theta3 (rad) of the chain of Eq 11 from theta2 (rad), shape (...,).

    As printed: theta3 = -atan2(B, A) +- acos(C / sqrt(A^2 + B^2)) (+ for 0 < theta2 < pi) with
    A = sin^2(alpha) cos(eta) cos(theta2) - sin(alpha) sin(eta) cos(alpha),
    B = sin^2(alpha) sin(theta2), C = (sin(alpha) cos(eta) - sin(eta) cos(alpha) cos(theta2))
    sin(alpha).

    As implemented: the same form with alpha and eta exchanged,
    A = sin^2(eta) cos(alpha) cos(theta2) - sin(eta) sin(alpha) cos(eta),
    B = sin^2(eta) sin(theta2), C = (sin(eta) cos(alpha) - sin(alpha) cos(eta) cos(theta2))
    sin(eta), with the printed branch rule.

    Why: substituting u4 = -Rz(theta2) Rx(alpha) Rz(theta3) Rx(eta) z (Eq 11's chain) into the
    closure u4 . u5 = cos(alpha) gives, after division by sin(eta), exactly these A, B, C; the
    printed ones are McCarthy and Soh's output-angle equation at O5 (alpha and eta exchanged). The
    printed selected root coincides with theta3 on the parallelogram mode (both signs of
    theta2), and its other root is -theta3 of the anti-parallelogram mode; with the rewritten
    A, B, C the other root (``other=True``) is +theta3 of that mode, which this route needs.
    Kind: none, the printed equation holds for the root the paper uses
    (``tests/test_errata.py::test_eq13_holds_as_printed_and_its_other_root_is_minus_the_anti_parallelogram``).
    """
    th2 = np.asarray(theta2, dtype=float)
    sa, ca, se, ce = np.sin(alpha), np.cos(alpha), np.sin(eta), np.cos(eta)
    a = se**2 * ca * np.cos(th2) - se * sa * ce
    b = se**2 * np.sin(th2)
    c = (se * ca - sa * ce * np.cos(th2)) * se
    upper = (th2 > 0.0) & (th2 < np.pi)
    sign = np.where(upper, 1.0, -1.0)
    if other:
        sign = -sign
    with np.errstate(invalid="ignore"):
        return -np.arctan2(b, a) + sign * np.arccos(np.clip(c / np.hypot(a, b), -1.0, 1.0))


def _eq10_dtheta3(u2: np.ndarray, u3: np.ndarray, u4: np.ndarray, u5: np.ndarray) -> np.ndarray:
    """Eq (10), sign corrected: dtheta3/dtheta2 (= Theta2/Theta3), shape (...,).

    As printed: Theta2/Theta3 = sin(rho') / sin(rho' - alpha), rho' the angle from line O2C to the
    intersection of the planes (O2CO3) and (O4CO5).

    As implemented: dtheta3/dtheta2 = -sin(rho') / sin(rho' - alpha), with rho' the signed angle
    from C->O2 to that intersection, positive towards C->O3 in the crank plane.

    Why: the coupler's angular velocity is w = dtheta2 (-u2) + dtheta3 (-u3) (theta2 and theta3
    turn about O2->C and O3->C, Eq 11's Rz axes); it must be parallel to the intersection p' of
    the crank planes (Kennedy's theorem on the sphere); crossing with p' gives
    sin(rho') + dtheta3/dtheta2 sin(rho' - alpha) = 0. At home the parallelogram keeps the
    coupler "parallel" to the ground, dtheta3/dtheta2 = -1; the printed sign gives +1, which the
    derivative of Eq 13's position contradicts. Kind: printed error (theta2, theta3 are fixed by
    Eqs 11 and 13, and the other sense of rho' gets the magnitude wrong;
    ``tests/test_errata.py::test_eq10_printed_sign_fails_in_both_senses_of_rho_prime``).
    """
    n_c = _unit(np.cross(u2, u3))
    pole = np.cross(n_c, np.cross(u4, u5))
    rho = _signed_angle(u2, pole, n_c)
    alpha = _signed_angle(u2, u3, n_c)
    return -np.sin(rho) / np.sin(rho - alpha)


def _eq9_dtheta5(u2: np.ndarray, u3: np.ndarray, u4: np.ndarray, u5: np.ndarray) -> np.ndarray:
    """Eq (9), rho ratio as printed: Theta2/Theta5 = sin(rho) / sin(rho - eta), shape (...,).

    rho is the signed angle from C->O2 to the intersection of the planes (O2CO5) and (O3CO4),
    positive towards C->O5; the ratio is dtheta5/dtheta2 with theta5 (like theta2) measured about
    the crank axis pointing towards C (O5 -> C). Derivation: the relative angular velocity of the
    cranks, w5 u5 - w2 u2, passes through that intersection (Kennedy), so
    w5 sin(rho - eta) = w2 sin(rho). Correct as printed with these senses; +1 at home.
    Kind: none (``tests/test_errata.py::test_eq09_holds_with_rho_from_o2_towards_o5``).
    """
    n_g = _unit(np.cross(u2, u5))
    pole = np.cross(n_g, np.cross(u3, u4))
    rho = _signed_angle(u2, pole, n_g)
    eta = _signed_angle(u2, u5, n_g)
    return np.sin(rho) / np.sin(rho - eta)


# ------------------------------------------------------------- virtual mechanism (Eqs 20-28)
def _to_printed_frame(v: np.ndarray) -> np.ndarray:
    """R2 components -> the frame of Eq 20 (x along O2->C, y = R2's y, z = -R2's x).

    The printed P6 of Eq 20 has x = P6 . z2 and y = P6 . y2 (checked term by term); its z is
    +P6 . x2, which makes the printed triad left-handed. We use the right-handed triad
    (z2, y2, -x2), i.e. the printed P6z with its sign flipped (see :func:`eq21_psi1`).
    Kind: convention difference: the printed triad is the paper's frame for P6, in which Eq 21
    gives the paper's psi1 = psi1 + pi (180 deg at home) that Eqs 22, 31 and loop 4 use; this
    module measures psi1 from 0 at home instead.
    """
    return np.stack([v[..., 2], v[..., 1], -v[..., 0]], axis=-1)


def eq20_p6_unit(theta2: np.ndarray, theta3: np.ndarray, alpha: float, eta: float) -> np.ndarray:
    """Eq (20), P6 / R (unit sphere) in the right-handed frame of :func:`_to_printed_frame`.

    As printed: P6y = ((cos^2(eta) + 1) sin(alpha) + ...) cos(theta2) / 2 - ...
    As implemented: (cos(eta) + 1) in P6y; P6x as printed; P6z with the opposite sign to the
    printed one (the printed P6z is +P6 . x2, a left-handed triad with x, y).
    Why: P6/R = (u3 + u4)/2 term by term; with cos^2(eta) |P1P6| differs from l1 at home (test).
    Kind: printed error for cos^2(eta); convention difference for P6z (:func:`_to_printed_frame`).
    Shape (..., 3).
    """
    sa, ca, se, ce = np.sin(alpha), np.cos(alpha), np.sin(eta), np.cos(eta)
    c2, s2, c3, s3 = np.cos(theta2), np.sin(theta2), np.cos(theta3), np.sin(theta3)
    x = -(ce + 1.0) * ca / 2.0 + sa * se * c3 / 2.0
    g = (ce + 1.0) * sa + se * ca * c3
    y = g * c2 / 2.0 - se * s2 * s3 / 2.0
    z = g * s2 / 2.0 + se * s3 * c2 / 2.0
    return np.stack([x, y, z], axis=-1)


def eq20_v1(p6_unit: np.ndarray, eta: float) -> np.ndarray:
    """Eq (20), v1 = acos((-P6y sin(eta/2) + P6x cos(eta/2)) / cos(eta/2)), rad, shape (...,).

    As printed (the acos form is right; the correction is in P6, :func:`eq20_p6_unit`). v1 is the
    supplement of the angle P1 C P6: cos(v1) = (P1 -> C) . (C -> P6) / z1^2, since P1 -> C is
    (cos(eta/2), -sin(eta/2), 0) in this frame and |P6| = cos(eta/2) on the unit sphere.
    """
    arg = (-p6_unit[..., 1] * np.sin(eta / 2.0) + p6_unit[..., 0] * np.cos(eta / 2.0)) / np.cos(
        eta / 2.0
    )
    with np.errstate(invalid="ignore"):
        return np.arccos(np.clip(arg, -1.0, 1.0))


def eq21_psi1(p6_unit: np.ndarray, eta: float) -> np.ndarray:
    """Eq (21), corrected: psi1 (rad), shape (...,).

    As printed: psi1 = -+acos(-P6z / (sin(v1) cos(eta/2))), the - branch if P6y > 0.
    As implemented: psi1 = atan2(sin(eta/2) P6x + cos(eta/2) P6y, -P6z) (P6 of
    :func:`eq20_p6_unit`): the turn of the five-bar normal v about P1 -> C, from the O1 axis.
    Why: v is along (P1 -> C) x P6, whose components on (O1 axis, (P1 -> C) x O1 axis) are
    (P6 . a1, -P6z) with P6 . a1 = sin(eta/2) P6x + cos(eta/2) P6y; the printed branch test uses
    P6y instead of P6 . a1 and so picks the wrong sign on a band next to home (test), and its
    sense is the opposite of the one used here (the printed branch makes psi1 < 0 when P6 leans
    to +O1; here psi1 > 0 then). The atan2 form needs no branch and no sin(v1).
    Kind: printed error for the branch rule (on (home, home + 0.751 deg) the printed psi1 jumps);
    with the printed P6z the printed form is psi1 + pi elsewhere, the paper's sense and origin
    (convention difference).
    """
    s, c = np.sin(eta / 2.0), np.cos(eta / 2.0)
    return np.arctan2(s * p6_unit[..., 0] + c * p6_unit[..., 1], -p6_unit[..., 2])


def _eq26_28_dp6(theta2, theta3, dtheta3, p: SphericalFingerParams) -> np.ndarray:
    """Eqs (26)-(28), as printed: dP6/dtheta2 in R2, mm, (..., 3).

    dP6x = -z1((-t3' s2 s3 c_a + t3' c2 c3 - s2 s3 + c_a c2 c3) s(eta/2) + s_a c(eta/2) c2),
    dP6y = -z1((t3' s2 c3 + t3' s3 c_a c2 + s2 c_a c3 + s3 c2) s(eta/2) + s_a s2 c(eta/2)),
    dP6z = -z1 t3' s_a s(eta/2) s3 (t3' = dtheta3/dtheta2 of Eq 10, s2 = sin theta2, ...).
    Correct as printed (test: equal to route (b)'s dP6/dtheta2 in R2), but in R2 and in mm,
    whereas Eq 20's P6 is on the unit sphere in the frame (z2, y2, x2): Eqs 23-25 as printed
    combine the two. Here they are mapped to Eq 20's (corrected, right-handed) frame and divided
    by R before Eqs 23-25 use them (see :func:`_to_printed_frame`). Kind: none for Eqs 26-28
    themselves; the printed error is their combination in Eqs 23-25.
    """
    z1 = p.l1 * np.cos(p.eta / 2.0) / (2.0 * np.sin(p.alpha / 2.0))
    s2, c2, s3, c3 = np.sin(theta2), np.cos(theta2), np.sin(theta3), np.cos(theta3)
    sa, ca = np.sin(p.alpha), np.cos(p.alpha)
    se2, ce2 = np.sin(p.eta / 2.0), np.cos(p.eta / 2.0)
    t3 = dtheta3
    x = -z1 * ((-t3 * s2 * s3 * ca + t3 * c2 * c3 - s2 * s3 + ca * c2 * c3) * se2 + sa * ce2 * c2)
    y = -z1 * ((t3 * s2 * c3 + t3 * s3 * ca * c2 + s2 * ca * c3 + s3 * c2) * se2 + sa * s2 * ce2)
    z = -z1 * t3 * sa * se2 * s3
    return np.stack([x, y, z], axis=-1)


def _eq23_dv1(dp6_unit: np.ndarray, v1: np.ndarray, eta: float) -> np.ndarray:
    """Eq (23), corrected: N1/Theta2 = dv1/dtheta2 = -x' / sin(v1), shape (...,).

    As printed: N1/Theta2 = -asin(x'), x' = (P6x' cos(eta/2) - P6y' sin(eta/2)) / cos(eta/2).
    As implemented: -x' / sin(v1).
    Why: v1 = acos(x) (Eq 20), so dv1 = -dx / sqrt(1 - x^2) = -dx / sin(v1); asin is not the
    derivative of acos (the printed form agrees only where x' = 0, e.g. at home; test).
    Kind: printed error.
    """
    c, s = np.cos(eta / 2.0), np.sin(eta / 2.0)
    return -((dp6_unit[..., 0] * c - dp6_unit[..., 1] * s) / c) / np.sin(v1)


def _eq24_25_dpsi1(p6_unit: np.ndarray, dp6_unit: np.ndarray, eta: float) -> np.ndarray:
    """Eqs (24)-(25), corrected: Gamma1/Theta2 = dpsi1/dtheta2, shape (...,).

    As printed: -+(N1 P6z cos(v1) - P6z' sin(v1)) / (sin^2(v1) cos(eta/2)
    sqrt(1 - P6z^2 / (sin^2(v1) cos^2(eta/2)))), the leading sign by the branch of Eq 21.
    As implemented: the derivative of Eq 21's atan2, (X Y' - Y X') / (X^2 + Y^2) with
    Y = sin(eta/2) P6x + cos(eta/2) P6y, X = -P6z.
    Why: the printed form is the derivative of the printed acos, which is 0/0 wherever psi1 = 0
    (at home: the true |dpsi1/dtheta2| there is cos(eta/2)), and its leading signs are swapped
    relative to Eq 21's branches. X^2 + Y^2 = (z1 sin(v1) / R)^2 > 0 away from the plane
    singularity, so the atan2 form is regular everywhere the five-bar plane exists.
    Kind: printed error (the printed form is minus the derivative of the printed Eq 21, in every
    convention, and 0/0 at home; its Gamma1/Theta2 = Gamma6/Theta2 contradicts Eq 22).
    """
    s, c = np.sin(eta / 2.0), np.cos(eta / 2.0)
    y = s * p6_unit[..., 0] + c * p6_unit[..., 1]
    x = -p6_unit[..., 2]
    dy = s * dp6_unit[..., 0] + c * dp6_unit[..., 1]
    dx = -dp6_unit[..., 2]
    return (x * dy - y * dx) / (x * x + y * y)


# --------------------------------------------------------------------- RSSR (Eqs 29-39, Loop 2)
def _rssr_terms(theta6, theta7, psi6, p: SphericalFingerParams):
    """d, e, f of Eqs (29)-(31) and their theta7-, theta6- and psi6-derivatives."""
    s6, c6 = np.sin(theta6), np.cos(theta6)
    s67, c67 = np.sin(theta6 + theta7), np.cos(theta6 + theta7)
    s7, c7 = np.sin(theta7), np.cos(theta7)
    cp, sp = np.cos(psi6), np.sin(psi6)
    a2, b2, c2, l2 = p.a2, p.b2, p.c2, p.l2
    # Eq (29): M_O75 (X01 = l2).
    s11, s21 = -c6, s6
    s12, s22 = -s6 * cp, -cp * c6
    x01 = l2
    d = -2 * a2 * c2 * s21 * s7 + 2 * a2 * s11 * (x01 - c2 * c7)
    e = -2 * a2 * c2 * s22 * s7 + 2 * a2 * s12 * (x01 - c2 * c7)
    f = -(x01**2) + 2 * x01 * c2 * c7 - a2**2 + b2**2 - c2**2
    # Eq (30): theta7-derivatives.
    d7 = 2 * a2 * c2 * s11 * s7 - 2 * a2 * c2 * s21 * c7
    e7 = 2 * a2 * c2 * s12 * s7 - 2 * a2 * c2 * s22 * c7
    f7 = -2 * x01 * c2 * s7
    # Eqs (33)-(35): O6 -> P8 as one link l2' at theta6 + theta6'.
    l2p = np.sqrt(c2**2 - 2 * c2 * l2 * c7 + l2**2)
    th6p = _eq34_theta6_prime(theta7, l2p, p)
    d6 = 2 * a2 * l2p * np.sin(theta6 + th6p)
    e6 = -2 * a2 * l2p * cp * np.cos(theta6 + th6p)
    # Eqs (36)-(38): the P6 frame; l2'' and Z_P6P8 (Eq 38 corrected).
    l2pp = c2 * s67 - l2 * s6
    z_p6p8 = c2 * c67 - l2 * c6
    e_psi6 = -2 * a2 * l2pp * sp
    return {
        "d": d, "e": e, "f": f, "d7": d7, "e7": e7, "f7": f7, "d6": d6, "e6": e6,
        "e_psi6": e_psi6, "psi6": psi6, "l2p": l2p, "th6p": th6p, "l2pp": l2pp, "z_p6p8": z_p6p8,
    }  # fmt: skip


def _eq34_theta6_prime(theta7, l2p, p: SphericalFingerParams):
    """Eq (34), as printed: theta6' = +acos(...) for pi < theta7 < 2 pi, else -acos(...).

    The angle at O6 from the intermediate phalanx O6 -> O7 to O6 -> P8 (turning about the O6
    axis, the sense of theta6), from the triangle (O6, O7, P8) with sides l2, c2 and l2' (Eq 33).
    """
    arg = np.clip((p.l2**2 + l2p**2 - p.c2**2) / (2 * p.l2 * l2p), -1.0, 1.0)
    t7 = np.mod(theta7, 2 * np.pi)
    return np.where((t7 > np.pi) & (t7 < 2 * np.pi), 1.0, -1.0) * np.arccos(arg)


def eq31_psi5(d, e, f, sign: float) -> np.ndarray:
    """Eq (31): psi5 = atan2(e, d) + sign acos(f / sqrt(d^2 + e^2)), rad, shape (...,).

    As printed: sign = -1. As implemented: sign = the root of the design's RSSR assembly mode
    (:func:`assembly_signs`): +1 for Table 1 with the open RSSR (the point model's default
    ``rssr_assembly``), -1 for the crossed one.
    Why: with psi6 measured from the coupler's O3 -> O4 direction (psi6 = 0 at home, this
    module's origin), the printed -acos root puts P7 on the other side of the intermediate
    phalanx (the crossed mode). The paper's psi6 is -180 deg at home (Eq 21 with its printed P6
    gives psi1 = 180 deg, Eq 22 psi6 = -psi1), and with it the printed root is the open RSSR at
    every pose, returning the model's rocker angle. psi5 here is the rocker's angle at P6 from
    P6 -> C in the sense opposite to the model's (the sense in which Eq 42 holds with the dorsal
    P8). Kind: convention difference
    (``tests/test_errata.py::test_eq31_30_33_34_hold_in_the_papers_senses``).
    """
    return _acos_root(d, e, f, sign)


def _eq30_dpsi5_dtheta7(t, c5, s5):
    """Eq (30), as printed: Gamma5/Theta7 = dpsi5/dtheta7, shape (...,).

    (d' cos psi5 + e' sin psi5 - f') / (d sin psi5 - e cos psi5): the implicit derivative
    dpsi5/dtheta7 of d cos(psi5) + e sin(psi5) = f (primes: d/dtheta7). Kind: none.
    """
    return (t["d7"] * c5 + t["e7"] * s5 - t["f7"]) / (t["d"] * s5 - t["e"] * c5)


def _eq35_dpsi5_dtheta6(t, c5, s5):
    """Eq (35), sign corrected: Gamma5/Theta6 = dpsi5/dtheta6, shape (...,).

    As printed: (-d' cos psi5 - e' sin psi5) / (d sin psi5 - e cos psi5).
    As implemented: (d' cos psi5 + e' sin psi5) / (d sin psi5 - e cos psi5), with the printed
    d' = 2 a2 l2' sin(theta6 + theta6'), e' = -2 a2 l2' cos(psi6) cos(theta6 + theta6').
    Why: the printed d, e of Eq 35 are those of Eq 31 written with l2' and theta6' (Eqs 33, 34)
    and d', e' are their theta6-derivatives, so the implicit derivative of
    d cos psi5 + e sin psi5 = f (f independent of theta6) has no leading minus. At home the RSSR
    turns rigidly with theta6: the corrected form gives exactly +1, the printed form -1, and the
    point model's dpsi5/dtheta6 is +1 in this sense (test). Kind: printed error: in the paper's
    own senses (readings A and B) the printed value is +1 at home and the rate -1; the printed
    form is minus the implicit derivative of Eq 31 at every pose, whatever the senses
    (``tests/test_errata.py::test_eq35_is_minus_the_derivative_of_eq31_in_every_reading``).
    """
    return (t["d6"] * c5 + t["e6"] * s5) / (t["d"] * s5 - t["e"] * c5)


def _eq39_dpsi5_dpsi6(t, sign: float, a2: float):
    """Eq (39), corrected: Gamma5/Gamma6 = dpsi5/dpsi6, shape (...,).

    As printed: d e'/(d^2 + e^2) - d' e' f / ((d^2 + e^2) sqrt(d^2 + e^2 - f^2)), with
    d = 2 Z_P6P8 a2, e = 2 a2 l2'' cos psi6, d' = 2 a2 l2'' cos psi6, e' = -2 a2 l2'' sin psi6,
    and Eqs 37, 38 both printed as l2'' = Z_P6P8 = c2 sin(theta6 + theta7) - l2 sin(theta6).
    As implemented: d e'/(d^2 + e^2) - sign e e' f / ((d^2 + e^2) sqrt(d^2 + e^2 - f^2)) (the
    printed d' is e, and the term's sign follows the root of Eq 31), with Eq 37 as printed and
    Eq 38 corrected to Z_P6P8 = c2 cos(theta6 + theta7) - l2 cos(theta6).
    Why: (39) is the derivative of psi5 = atan2(e, d) + sign acos(f / sqrt(d^2 + e^2)) with
    respect to psi6, in which only e depends on psi6; (37) and (38) are the two in-plane
    components of P6 -> P8 (Eq 38 as printed makes d = e at psi6 = 0 and does not reproduce
    Eq 31's d; test). Kind: Eq 38 a printed error (a copy of Eq 37); Eq 39 itself a convention
    difference: with the paper's psi6 (-180 deg at home) and Eq 38 corrected, the printed form,
    whose d' is its e, holds as printed.
    """
    d = 2 * t["z_p6p8"] * a2  # equal to Eq 31's d (test)
    e = 2 * a2 * t["l2pp"] * np.cos(t["psi6"])  # equal to Eq 31's e
    ep = t["e_psi6"]
    r2 = d * d + e * e
    root = np.sqrt(np.maximum(r2 - t["f"] ** 2, 0.0))
    return d * ep / r2 + sign * e * ep * t["f"] / (r2 * root)


# ------------------------------------------------------------------- five-bar (Eqs 40-51, Loop 3)
def eq43_psi4(psi5p, c1, l1p, p: SphericalFingerParams, sign: float) -> np.ndarray:
    """Eqs (43)/(47), root corrected: psi4 = atan2(B, A) + sign acos(C / sqrt(A^2 + B^2)), rad.

    A = 2 b1 c1 - 2 b1 l1' cos(psi5'), B = 2 b1 l1' sin(psi5'),
    C = a1^2 - b1^2 - c1^2 + 2 c1 l1' cos(psi5') - l1'^2 as printed (Eq 47: c1 -> c1',
    l1' -> z1, psi5' -> v1'). psi5' is the angle at the ground pivot from the ground line (towards
    the other pivot) to the input link; psi4 the angle at the input link's tip from the input
    link's extension to the coupler, in the same sense (that is the reading in which the printed
    A, B, C are the closure |P3 P2| = a1). Shape (...,).

    As printed: sign = -1. As implemented: sign = the root of the design's five-bar assembly
    mode (:func:`assembly_signs`): +1 for Table 1 with the open five-bar (the model's default
    ``five_bar_assembly``), -1 for the crossed one (and it flips with the RSSR's mode, which puts
    P4 on the other side of P2P5).
    Why: in-plane angles are measured here in the sense in which Eqs 42, 50 and loop 4's d0 hold
    as printed; in that sense the printed -acos root is the crossed five-bar (P3 and P4 on
    opposite sides of P2P5). Evidence (test): with -acos, Gamma2/Gamma5 at home is not the planar
    four-bar's 0.3208 and P3 lands on the other side of P2P5. Kind: convention difference: in the
    paper's reading B (P8 on the palmar side, the mirror image of this transmission) Eqs 42-44,
    47 and 50-51 hold as printed with the printed roots, which are then the open five-bar's
    (``tests/test_errata.py::test_eq40_41_hold_and_eq42_to_44_50_51_hold_in_reading_b_only``).
    """
    a = 2 * p.b1 * c1 - 2 * p.b1 * l1p * np.cos(psi5p)
    b = 2 * p.b1 * l1p * np.sin(psi5p)
    c = p.a1**2 - p.b1**2 - c1**2 + 2 * c1 * l1p * np.cos(psi5p) - l1p**2
    return _acos_root(a, b, c, sign)


def _eq44_ratio(psi4, psi5p, c1, l1p):
    """Eqs (44)/(48)-(49): h = -c1 sin(psi4) / sin(psi4 + psi5'), ratio h / (h + l1').

    The output/input angular-velocity ratio of a planar four-bar: h is the signed distance from
    the input pivot, along output pivot -> input pivot, to the instantaneous centre of the two
    cranks (the intersection of the coupler line with the ground line). Eq 44 as printed; Eq 48
    corrected (psi1' -> v1', the angle of Eq 46; psi1' is defined nowhere). The ratio is
    evaluated as c1 sin(psi4) / (c1 sin(psi4) - l1' sin(psi4 + psi5')), algebraically the same
    and still finite where the coupler is parallel to the ground (h infinite, ratio 1).
    Kind: none for Eq 44 (the four-bar's own ratio dpsi2'/dpsi5'; the chain multiplies it by
    dpsi5'/dpsi5 = -1 of Eq 42); OCR garble for Eq 48's psi1' (nu'1).
    Returns (h in mm, ratio), shapes (...,).
    """
    num = c1 * np.sin(psi4)
    den = np.sin(psi4 + psi5p)
    return -num / den, num / (num - l1p * den)


def eq51_psi2_prime(psi5p, l1p, p: SphericalFingerParams, sign: float) -> np.ndarray:
    """Eq (51), corrected: psi2' (rad), shape (...,); psi2 = psi2' - v1/2 (Eq 50, as printed).

    As printed: psi2' = atan(B/A) - acos(C / sqrt(A^2 + B^2)) with A = 2 a1 c1 cos(psi5') - 2 a1 l1,
    B = 2 a1 c1 sin(psi5'), C = a1^2 - b1^2 + c1^2 - 2 c1 l1 cos(psi5') + l1^2.
    As implemented: psi2' = atan2(-B, -A) + sign acos(C / sqrt(A^2 + B^2)) with l1 -> l1' in A
    and C; sign as in :func:`eq43_psi4` (+1 for Table 1's open five-bar; the printed -1 is the
    crossed one there).
    Why: psi2' is the angle at P2 from P2 -> P5 to P2 -> P3; |P3 P4| = b1 with P5 at distance l1'
    (Eq 41) gives (-A) cos(psi2') + (-B) sin(psi2') = C. atan(B/A) equals atan2(-B, -A) only
    while A < 0 (true here, l1' > c1), and atan2(B, A) is off by pi; the ground length is
    |P2 P5| = l1' (Eq 41), which equals l1 only at home (test). Kind: printed error for l1;
    none for atan (A < 0 at every pose of Table 1, so the printed atan(B/A) is right); the root
    as for :func:`eq43_psi4` (convention difference).
    """
    a = 2 * p.a1 * p.c1 * np.cos(psi5p) - 2 * p.a1 * l1p
    b = 2 * p.a1 * p.c1 * np.sin(psi5p)
    c = p.a1**2 - p.b1**2 + p.c1**2 - 2 * p.c1 * l1p * np.cos(psi5p) + l1p**2
    return _acos_root(-a, -b, c, sign)


# ---------------------------------------------------------------------- actuator (Loop 4, Eq 52)
def _loop4(theta1, psi1, psi2, p: SphericalFingerParams):
    """Loop 4: d0 and its partial derivatives F10/Theta1, F10/Gamma1, F10/Gamma2 (mm, mm/rad).

    As printed: d0 = sqrt(a0^2 + 2 a0 c0 (sin psi2 sin theta1 cos psi1 + cos psi2 cos theta1)
    + c0^2), F10/Gamma2 = a0 c0 (sin psi2 cos theta1 - sin theta1 cos psi1 cos psi2) / d0.
    As implemented: psi2 -> psi2 + lever_angle - pi (the printed form is lever_angle = pi, the
    default), and F10/Gamma2 = d(d0)/d(psi2) = -(printed), F10/Theta1 and F10/Gamma1 as printed.
    Why: the three ratios are the partial derivatives of d0; the printed F10/Gamma2 has the sign
    of -d(d0)/d(psi2), opposite to the other two (a finite difference of d0 shows it; test).
    Kind: printed error for F10/Gamma2; d0 itself is a convention difference: it holds as
    printed with the paper's psi1 (= psi1 + pi here) and psi2 measured the other way.
    """
    ps = psi2 + p.lever_angle - np.pi
    a0c0 = p.a0 * p.c0
    inner = np.sin(ps) * np.sin(theta1) * np.cos(psi1) + np.cos(ps) * np.cos(theta1)
    d0 = np.sqrt(p.a0**2 + 2 * a0c0 * inner + p.c0**2)
    f10_theta1 = a0c0 * (np.sin(ps) * np.cos(psi1) * np.cos(theta1) - np.sin(theta1) * np.cos(ps))
    f10_gamma1 = -a0c0 * np.sin(psi1) * np.sin(ps) * np.sin(theta1)
    f10_gamma2 = -a0c0 * (np.sin(ps) * np.cos(theta1) - np.sin(theta1) * np.cos(psi1) * np.cos(ps))
    return d0, f10_theta1 / d0, f10_gamma1 / d0, f10_gamma2 / d0


# ------------------------------------------------------------------- contacts and J (Eqs 6-19)
def _eq11_12_14_15_phalanges(kf, theta6, theta7, p: SphericalFingerParams):
    """Eqs (11), (12), (14), (15), theta7 offset corrected: S3, S4, n3, n4 in R2, (..., 3) each.

    kf: (..., 3, 3) the coupler frame Rz(theta2) Rx(alpha) Rz(theta3) Rx(eta/2).
    As printed: Eqs 12 and 15 turn the distal phalanx by Rot_y(theta7).
    As implemented: Rot_y(theta7 + delta7 - pi); Eqs 11 and 14 as printed.
    Why: theta7 is defined as the angle between O7->O6 and O7->P8, which is pi - delta7 (Eq 4)
    when the finger is straight; the relative turn of the distal phalanx is theta7 - (pi - delta7).
    With Rot_y(theta7) the distal phalanx is at 90 deg to the intermediate one at home, and
    Theta6/f4 would not be Eq 8's k4 - l2 cos(delta7 + theta7) (test). n3, n4 are the x axes
    (the [1 0 0 0] of Eqs 14-15). Kind: printed error (Eqs 12, 15; they fail in both readings);
    Eqs 11, 14 hold.
    """
    phi7 = theta7 + p.delta7 - np.pi
    k6 = kf @ _ry(theta6)
    k7 = k6 @ _ry(phi7)
    p6 = -(p.l1 * np.cos(p.eta / 2.0) / (2.0 * np.sin(p.alpha / 2.0))) * kf[..., :, 2]
    s3 = p6 + k6[..., :, 2] * p.k3 + k6[..., :, 1] * p.q3
    o7 = p6 + k6[..., :, 2] * p.l2
    s4 = o7 + k7[..., :, 2] * p.k4 + k7[..., :, 1] * p.q4
    return s3, s4, k6[..., :, 0], k7[..., :, 0]


def _eq19_crank_contacts(u2, u3, u4, u5, radius, p: SphericalFingerParams):
    """Eq (19), corrected: S1, S2 (..., 3) in R2 (mm), at k1, k2 along the chords O2O3, O5O4.

    As printed: S1x = -k1 sin(alpha/2) sin(theta2), S1z = k1 (-sin(alpha/2) sin(eta/2)
    cos(theta2) + cos(alpha/2) cos(eta/2)) (and S2 likewise with theta5): S1 at k1 from C along the
    crank's bisector, theta2 measured from the half-plane opposite to Eqs 2 and 13.
    As implemented: S1 = O2 + (k1/l1)(O3 - O2), S2 = O5 + (k2/l1)(O4 - O5).
    Why: k_i are distances from the joint (Table 1: l1/2, the chord midpoints); Eq 9's
    Theta2/f1 = k1 sin(m1) cos(alpha/2) holds only with S1 on the chord (on the bisector it would
    be sin(alpha/2), 9 % apart). Evidence in the tests: Eq 9 is reproduced by route (b) with the
    chord placement. Kind: printed error (no reading of theta2 or of R1 makes Eq 19's S1 fit).
    """
    o2, o3, o4, o5 = radius * u2, radius * u3, radius * u4, radius * u5
    return o2 + (p.k1 / p.l1) * (o3 - o2), o5 + (p.k2 / p.l1) * (o4 - o5)


def _eq6_crank_normals(theta2, u4, u4_home, u5, n3_home, theta2_home, alpha):
    """Eqs (6), (19), corrected: n1, n2 (..., 3), unit, body-fixed on the cranks.

    As printed (Eq 19): f1 = (sin m1 cos theta2 + sin theta2 cos(alpha/2) cos m1, ., (sin(alpha/2)
    cos(eta/2) + sin(eta/2) cos(alpha/2) cos theta2) cos m1 - sin(eta/2) sin m1 sin theta2) in R1,
    f2 likewise with theta5, m2.
    As implemented: the text's definition: n1, n2 fixed to cranks 1 and 2, at the angles m1, m2
    of Eq 6 to the crank planes and parallel to f3 at home: n1 = Rz(theta2 - theta2_home) n3_home
    (crank 1 turns about R2's z), n2 = F2(theta2) F2(home)^T n3_home with F2 = [u5, p, u5 x p]
    the crank-2 frame.
    Why: the printed f1 is not parallel to f3 at home, contrary to the text's definition of m1,
    m2: in R1 it is a unit vector with no y part at 175 deg from f3 (nearly opposite, 5 deg off;
    test). The reading notes attribute it to theta2 measured from the other half-plane. The
    body-fixed crank normals make exactly the angles +-m1 of Eq 6 with the crank planes (test).
    Kind: printed error (Eq 19's f1, f2; Eq 6 holds).
    """
    n1 = (_rz(theta2 - theta2_home) @ n3_home[:, None])[..., 0]

    def frame(u4_):
        pp = (u4_ - np.cos(alpha) * u5) / np.sin(alpha)
        return np.stack(np.broadcast_arrays(u5, pp, np.cross(u5, pp)), axis=-1)

    n2 = (frame(u4) @ (frame(u4_home).T @ n3_home)[:, None])[..., 0]
    return n1, n2


def _eq18_19_theta1_column(normals, points, a1, p1):
    """Eqs (18)-(19), sign corrected: J[:, 0] = Theta1/f_i = ((S_i - P1) x n_i) . a1, (..., 4) mm.

    As printed: Theta1/f_i = S_ix f_iz - S_iz f_ix (in R1: origin P1, y = P1 -> O5, z = P1 -> C).
    As implemented: S_iz f_ix - S_ix f_iz in R1 with x = y x z (right-handed), i.e. the moment of
    n_i about the O1 axis a1 (= R1's y), through P1.
    Why: theta1 turns the finger right-handedly about a1 and is positive closing; a contact force
    then opposes closing with a positive lever arm (J[0, 0] = k1 at home, as the planar
    finger's k1). The printed order is the moment about -a1 (it gives -k1 at home; test). R1's
    definition is garbled in the OCR, but its legible part, R1x = R2x, makes R1 right-handed (R2
    being the frame of Eqs 2, 11, 13). Kind: printed error.
    """
    return _dot(normals, np.cross(a1, points - p1))


def _eq9_crank_ratios(dtheta5, m1, m2, p: SphericalFingerParams):
    """Eq (9), as printed: Theta2/f1 = k1 sin(m1) cos(alpha/2), Theta2/f2 = (Theta2/Theta5) k2
    sin(m2) cos(alpha/2) (mm), with m1 = -m2 of Eq 6 and Theta2/Theta5 of :func:`_eq9_dtheta5`.

    Holds at every pose: S1 and n1 are fixed to crank 1, so n1 . (z2 x S1) is constant; with S1 on
    the chord, z2 x S1 = -k1 cos(alpha/2) x1 (x1 the crank-plane normal) and n1 . x1 = -sin(m1).
    Kind: none.
    """
    j11 = p.k1 * np.sin(m1) * np.cos(p.alpha / 2.0)
    j21 = dtheta5 * p.k2 * np.sin(m2) * np.cos(p.alpha / 2.0)
    return j11, j21


def _eq16_17_phalanx_theta2(w_c, s3, s4, n3, n4):
    """Eqs (16)-(17): Theta2/f3 = (dS3/dtheta2) . f3, Theta2/f4 = (dS4/dtheta2) . f4 (mm).

    dS/dtheta2 = w_c x S (S from C), w_c = z2 + (dtheta3/dtheta2) Rz(theta2) Rx(alpha) z2: the
    derivative of Eqs 11-12 in theta2 through theta3 (Eq 10). As printed (the printed R1 is
    immaterial: the scalar does not depend on the frame).
    """
    return _dot(n3, np.cross(w_c, s3)), _dot(n4, np.cross(w_c, s4))


def _eq8_phalanx_ratios(theta7, p: SphericalFingerParams):
    """Eq (8), as printed: Theta6/f3 = k3, Theta6/f4 = k4 - l2 cos(delta7 + theta7),
    Theta7/f4 = k4 (mm). (q3, q4 lie along the joint axes and add no moment.)"""
    return p.k3, p.k4 - p.l2 * np.cos(p.delta7 + theta7), p.k4


def _eq22_psi6(psi1):
    """Eq (22), sign corrected: psi6 = psi1 (rad).

    As printed: psi1 = -psi6. As implemented: psi6 = psi1, with psi1 measured about P1 -> C from
    the O1 axis and psi6 about P6 -> C from the coupler's O3 -> O4 direction.
    Why: on the parallelogram mode the half-turn about the axis through the midpoint of O3O5 maps
    O2 <-> O4, O3 <-> O5, so P1 <-> P6, P1 -> C <-> P6 -> C, O2 -> O5 <-> O4 -> O3 and the normal
    v = unit(P6 x P1) <-> -v; hence psi6(theta2) = psi1(theta2) identically. The printed Eq 22
    contradicts Eqs 24-25's Gamma1/Theta2 = Gamma6/Theta2 (both cannot hold unless the rate is
    0); with psi6 = psi1 Eqs 24-25's equality holds (test: route (b)'s psi6 equals psi1).
    Kind: convention difference: with the paper's psi1 (180 deg at home) and psi6 (-180 deg) Eq
    22 holds as printed; it is the equality in Eqs 24-25 that no convention reconciles with it.
    """
    return psi1


# -------------------------------------------------------------------------------- the chain
@dataclass(frozen=True)
class ClosedFormChain:
    """Every quantity of route (a) at a batch of poses (``...`` = batch shape of q).

    Attributes:
        jacobian: (..., 4, 4) J[i, j] = n_i . dS_i/dq_j, mm (Eq 7 corrected).
        transmission: (..., 4, 4) T (Eq 52 corrected), first row in 1/mm and dimensionless.
        dd0_dq: (..., 4) d(d0)/dq_j, mm/rad (F10/Theta1, F10/Theta2, ... of Eq 52).
        d0: (...,) actuator length |P9 P11|, mm.
        angles: dict of (...,) rad: theta3, v1, psi1, psi6, psi5 (Eq 31 sense), psi5p, psi4,
            v1p, psi4p, psi2p, psi2, theta6p.
        lengths: dict of (...,) mm: l1p (Eq 41), c1p (Eq 45), h2 (Eq 44), h1 (Eq 48), l2p (Eq 33).
        ratios: dict of (...,) dimensionless velocity ratios: dtheta3 (Eq 10), dtheta5 (Eq 9),
            dv1 (N1/Theta2, Eq 23), dpsi1 (Gamma1/Theta2, Eqs 24-25), dpsi6 (Gamma6/Theta2),
            g5_t7 (Gamma5/Theta7, Eq 30), g5_t6 (Gamma5/Theta6, Eq 35), g5_g6 (Gamma5/Gamma6,
            Eq 39), g2_g5 (Gamma2/Gamma5, Eq 44), g2_n1 (Gamma2/N1, Eq 49).
        assembles: (...,) bool, every loop closes (no NaN in the arrays above).
    """

    jacobian: np.ndarray
    transmission: np.ndarray
    dd0_dq: np.ndarray
    d0: np.ndarray
    angles: dict[str, np.ndarray]
    lengths: dict[str, np.ndarray]
    ratios: dict[str, np.ndarray]
    assembles: np.ndarray


def _as_q(q: object) -> np.ndarray:
    arr = np.asarray(q, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValueError(
            f"q must have shape (..., 4) (theta1, theta2, theta6, theta7); got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("q must be finite (rad); got a NaN or inf")
    return arr


def closed_form_chain(q: object, params: SphericalFingerParams | None = None) -> ClosedFormChain:
    """Evaluate route (a) at poses q (..., 4) = (theta1, theta2, theta6, theta7), rad.

    Returns a :class:`ClosedFormChain`; see the module docstring for frames and senses. The
    roots of Eqs 31, 43, 47 and 51 are those of the design's assembly modes
    (:func:`assembly_signs`), kept at every pose.
    """
    p = SphericalFingerParams() if params is None else params
    return _chain(_as_q(q), p, *assembly_signs(p))


@lru_cache(maxsize=64)
def assembly_signs(params: SphericalFingerParams) -> tuple[float, float]:
    """(sign of Eq 31's acos, sign of Eqs 43, 47, 51's acos) for the design's assembly modes.

    Chosen at home by the definitions of ``rssr_assembly`` and ``five_bar_assembly`` (the point
    model's): the RSSR is open when P7 and P8 lie on the same side of the intermediate phalanx
    O6O7, the five-bar when P3 and P4 lie on the same side of P2P5. At home the RSSR is planar,
    P8's side is that of -c2 sin(theta7) and P7's that of sin(psi5 - theta6); P3's side in the
    five-bar plane is that of sin(psi2') and P4's that of -sin(psi5'). The signs stay fixed
    along every branch-continuous motion (a loop changes mode only at a dead point). For Table 1
    both are +1 ("open", "open"); the printed equations use -1 (see :func:`eq31_psi5`,
    :func:`eq43_psi4`).
    """
    p = params
    h = home_angles(p)
    home = np.array([h["theta1"], h["theta2"], h["theta6"], h["theta7"]])
    signs = [1.0, 1.0]
    for loop in (0, 1):
        chain = _chain(home, p, *signs)
        a = chain.angles
        if loop == 0:
            same = np.sin(a["psi5"] - h["theta6"]) * (-p.c2 * np.sin(h["theta7"])) > 0
            want = p.rssr_assembly == "open"
        else:
            same = np.sin(a["psi2p"]) * (-np.sin(a["psi5p"])) > 0
            want = p.five_bar_assembly == "open"
        if bool(same) != want:
            signs[loop] = -1.0
    return signs[0], signs[1]


def _chain(q: np.ndarray, p: SphericalFingerParams, sig_rssr: float, sig_fb: float):
    """The chain of route (a) with given root signs (see :func:`assembly_signs`).

    Where a loop cannot close (or a ratio's denominator vanishes) the arrays hold NaN or inf
    silently; ``assembles`` flags those poses.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return _chain_body(q, p, sig_rssr, sig_fb)


def _chain_body(q: np.ndarray, p: SphericalFingerParams, sig_rssr: float, sig_fb: float):
    th1, th2, th6, th7 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    alpha, eta = p.alpha, p.eta
    radius = p.l1 / (2.0 * np.sin(alpha / 2.0))
    z1 = p.l1 * np.cos(eta / 2.0) / (2.0 * np.sin(alpha / 2.0))  # Eq (40)

    # Ground of the spherical 4R in R2, the O1 axis and P1.
    u2 = np.array([0.0, 0.0, -1.0])
    u5 = np.array([0.0, np.sin(eta), -np.cos(eta)])
    a1 = _unit(u5 - u2)  # O1 axis (O2 -> O5)
    p1 = radius * (u2 + u5) / 2.0
    ez = np.array([0.0, 0.0, 1.0])

    def spherical(theta2):
        """u3, u4, coupler frame K = Rz(th2) Rx(alpha) Rz(th3) Rx(eta/2), theta3 (Eq 11, 13)."""
        m = _rz(theta2) @ _rx(np.asarray(alpha))
        theta3 = eq13_theta3(theta2, alpha, eta)
        n = m @ _rz(theta3)
        u3 = -m[..., :, 2]
        u4 = -(n @ _rx(np.asarray(eta)))[..., :, 2]
        k = n @ _rx(np.asarray(eta / 2.0))
        return u3, u4, k, m, theta3

    u3, u4, kf, mf, theta3 = spherical(th2)

    s3, s4, n3, n4 = _eq11_12_14_15_phalanges(kf, th6, th7, p)
    s1, s2 = _eq19_crank_contacts(u2, u3, u4, u5, radius, p)
    h = home_angles(p)
    _, u4h, kh, _, _ = spherical(np.asarray(h["theta2"]))
    n3h = _eq11_12_14_15_phalanges(kh, np.asarray(h["theta6"]), np.asarray(h["theta7"]), p)[2]
    n1, n2 = _eq6_crank_normals(th2, u4, u4h, u5, n3h, h["theta2"], alpha)
    normals = np.stack(np.broadcast_arrays(n1, n2, n3, n4), axis=-2)
    points = np.stack(np.broadcast_arrays(s1, s2, s3, s4), axis=-2)

    # ---- J (Eq 7 corrected): columns theta1, theta2, theta6, theta7.
    j_th1 = _eq18_19_theta1_column(normals, points, a1, p1)
    dth5 = _eq9_dtheta5(u2, u3, u4, u5)
    j11, j21 = _eq9_crank_ratios(dth5, h["m1"], h["m2"], p)
    dth3 = _eq10_dtheta3(u2, u3, u4, u5)
    w_c = ez + dth3[..., None] * mf[..., :, 2]  # coupler angular velocity per unit theta2-rate
    j31, j41 = _eq16_17_phalanx_theta2(w_c, s3, s4, n3, n4)
    j33, j43, j44 = _eq8_phalanx_ratios(th7, p)
    zero = np.zeros_like(th2)
    j11 = j11 + zero
    jac = np.stack([
        np.stack([j_th1[..., 0], j11, zero, zero], -1),
        np.stack([j_th1[..., 1], j21, zero, zero], -1),
        np.stack([j_th1[..., 2], j31, j33 + zero, zero], -1),
        np.stack([j_th1[..., 3], j41, j43, j44 + zero], -1),
    ], -2)  # fmt: skip

    # ---- Loop 1 (Eqs 20-28): v1, psi1, psi6 and their theta2-rates.
    p6u = eq20_p6_unit(th2, theta3, alpha, eta)
    v1 = eq20_v1(p6u, eta)
    psi1 = eq21_psi1(p6u, eta)
    psi6 = _eq22_psi6(psi1)
    dp6u = _to_printed_frame(_eq26_28_dp6(th2, theta3, dth3, p)) / radius
    dv1 = _eq23_dv1(dp6u, v1, eta)
    dpsi1 = _eq24_25_dpsi1(p6u, dp6u, eta)
    dpsi6 = dpsi1  # Eqs 24-25: Gamma6/Theta2 = Gamma1/Theta2 (with Eq 22 corrected)

    # ---- Loop 2 (Eqs 29-39): RSSR.
    t = _rssr_terms(th6, th7, psi6, p)
    psi5 = eq31_psi5(t["d"], t["e"], t["f"], sig_rssr)
    c5, s5 = np.cos(psi5), np.sin(psi5)
    g5_t7 = _eq30_dpsi5_dtheta7(t, c5, s5)
    g5_t6 = _eq35_dpsi5_dtheta6(t, c5, s5)
    g5_g6 = _eq39_dpsi5_dpsi6(t, sig_rssr, p.a2)

    # ---- Loop 3 (Eqs 40-51): five-bar.
    l1p = 2.0 * z1 * np.cos(v1 / 2.0)  # Eq (41)
    psi5p = -v1 / 2.0 - psi5 + p.rocker_angle  # Eq (42), + the rocker's angle
    psi4 = eq43_psi4(psi5p, p.c1, l1p, p, sig_fb)
    h2, g2_g5 = _eq44_ratio(psi4, psi5p, p.c1, l1p)
    # Eq (45) corrected: cos(psi6) -> cos(psi5 - rocker_angle).
    gam = psi5 - p.rocker_angle
    c1p = np.sqrt(p.c1**2 - 2 * p.c1 * z1 * np.cos(gam) + z1**2)
    v1p = _eq46_v1_prime(v1, gam, c1p, z1, p)
    psi4p = eq43_psi4(v1p, c1p, z1, p, sig_fb)  # Eq (47)
    h1, ratio1 = _eq44_ratio(psi4p, v1p, c1p, z1)  # Eq (48) corrected
    g2_n1 = -ratio1  # Eq (49)
    psi2p = eq51_psi2_prime(psi5p, l1p, p, sig_fb)
    psi2 = psi2p - v1 / 2.0  # Eq (50)

    # ---- Loop 4 and Eq (52).
    d0, f10_t1, f10_g1, f10_g2 = _loop4(th1, psi1, psi2, p)
    dpsi2_dpsi5 = -g2_g5  # Eq (42): dpsi5'/dpsi5 = -1
    f10_t2 = f10_g1 * dpsi1 + f10_g2 * (g2_n1 * dv1 + dpsi2_dpsi5 * g5_g6 * dpsi6)
    f10_t6 = f10_g2 * dpsi2_dpsi5 * g5_t6
    f10_t7 = f10_g2 * dpsi2_dpsi5 * g5_t7
    dd0 = np.stack([f10_t1, f10_t2, f10_t6, f10_t7], axis=-1)
    trans = _eq52_transmission(dd0)

    angles = {
        "theta3": theta3, "v1": v1, "psi1": psi1, "psi6": psi6, "psi5": psi5, "psi5p": psi5p,
        "psi4": psi4, "v1p": v1p, "psi4p": psi4p, "psi2p": psi2p, "psi2": psi2,
        "theta6p": t["th6p"],
    }  # fmt: skip
    lengths = {"l1p": l1p, "c1p": c1p, "h2": h2, "h1": h1, "l2p": t["l2p"]}
    ratios = {
        "dtheta3": dth3, "dtheta5": dth5, "dv1": dv1, "dpsi1": dpsi1, "dpsi6": dpsi6,
        "g5_t7": g5_t7, "g5_t6": g5_t6, "g5_g6": g5_g6, "g2_g5": g2_g5, "g2_n1": g2_n1,
    }  # fmt: skip
    assembles = np.isfinite(trans).all(axis=(-1, -2)) & np.isfinite(jac).all(axis=(-1, -2))
    return ClosedFormChain(
        jacobian=jac,
        transmission=trans,
        dd0_dq=dd0,
        d0=d0,
        angles=angles,
        lengths=lengths,
        ratios=ratios,
        assembles=assembles,
    )


def _eq46_v1_prime(v1, gam, c1p, z1, p: SphericalFingerParams):
    """Eq (46), corrected: v1' = angle at C (= V1) from C -> P1 to C -> P4, rad, shape (...,).

    As printed: v1' = -v1 - acos((-c1^2 + c1'^2 + z1^2) / (2 c1' z1)) + pi, i.e. the angle
    P1 C P6 (= pi - v1) minus the angle P6 C P4 of the triangle (C, P6, P4).
    As implemented: the signed angle from the coordinates of P4 in the five-bar plane (C at the
    origin, C -> P1 along x, C -> P6 at pi - v1, P6 -> P4 at -v1 - gam with gam = psi5 -
    rocker_angle, the rocker's angle of Eq 45), with atan2.
    Why: the printed minus assumes P4 inside the angle P1 C P6; with the open RSSR the rocker
    points to the far side of C P6 (psi5 > 0 at home), so the angle P6 C P4 must be added: at home
    the printed form gives 78.3 deg instead of 105.5 deg, and Gamma2/N1 then disagrees with
    route (b) (test). The atan2 form needs no side rule. Kind: convention difference: with P8 on
    the palmar side (the paper's reading B) P4 lies inside the angle P1 C P6 and the printed
    form is exact. (Eq 45's cos(psi6), replaced in :func:`_chain_body` by the rocker angle, is a
    printed error.)
    """
    del c1p
    ang6 = np.pi - v1
    x = z1 * np.cos(ang6) + p.c1 * np.cos(-v1 - gam)
    y = z1 * np.sin(ang6) + p.c1 * np.sin(-v1 - gam)
    return np.arctan2(y, x)


def _eq52_transmission(dd0: np.ndarray) -> np.ndarray:
    """Eq (52), corrected: T (..., 4, 4) from g = d(d0)/dq (..., 4).

    As printed: first row [-F10/Theta1, -F10/Theta2, -(Gamma5/Theta6)(Gamma2/Gamma5) F10/Gamma2,
    -(Gamma5/Theta7)(Gamma2/Gamma5) F10/Gamma2] (garbled, five entries), rows 2-4 = identity.
    As implemented: first row [-1/g0, -g1/g0, -g2/g0, -g3/g0], rows 2-4 as printed, where
    g = (F10/Theta1, F10/Theta2, F10/Theta6, F10/Theta7) are the chained derivatives of d0.
    Why: Eq 5 needs T^{-T} t = tau with t = [f10, 0, 0, 0] and tau_j = -f10 g_j (virtual work);
    with rows 2-4 = identity that fixes the first row to the above. The printed layout gives the
    torques -f10 (1, g1, g2, g3)/g0, right only where g0 = +1 mm/rad (test). Kind: OCR garble
    for the row's layout (five entries for four columns), printed error for T[0, j] = -F10/Theta_j.
    """
    g0 = dd0[..., 0]
    t = np.zeros((*dd0.shape[:-1], 4, 4))
    t[..., 0, 0] = -1.0 / g0
    t[..., 0, 1:] = -dd0[..., 1:] / g0[..., None]
    t[..., 1, 1] = t[..., 2, 2] = t[..., 3, 3] = 1.0
    return t


# ------------------------------------------------------------------------------- public API
def closed_form_jacobian(q: object, params: SphericalFingerParams | None = None) -> np.ndarray:
    """J (..., 4, 4), mm, by Eqs (7)-(19) corrected: J[i, j] = n_i . dS_i/dq_j.

    q: (..., 4) rad. Eq (7) as printed has row 3 = [Theta1/f1, Theta2/f1, Theta6/f1, 0]; as
    implemented row 3 is [Theta1/f3, Theta2/f3, Theta6/f3, 0] (row i holds the torques per unit
    f_i, so J^T f = tau). Entries: column theta1 by Eqs 18-19 (moment about the O1 axis through
    P1), column theta2 by Eq 9 (S1, S2) and Eqs 10, 16-17 (S3, S4), columns theta6, theta7 by
    Eq 8.
    """
    return closed_form_chain(q, params).jacobian


def closed_form_transmission(q: object, params: SphericalFingerParams | None = None) -> np.ndarray:
    """T (..., 4, 4) by Eq (52) corrected (see ``_eq52_transmission``); q: (..., 4) rad.

    First row: T[0, 0] in rad/mm (1 / (d d0/d theta1)), T[0, 1:] dimensionless; T^{-T} t equals
    the actuator torques for t = [f10, 0, 0, 0].
    """
    return closed_form_chain(q, params).transmission


def closed_form_actuator_torques(
    q: object, params: SphericalFingerParams | None = None, f10: float = 1.0
) -> np.ndarray:
    """tau = T^{-T} t, t = [f10, 0, 0, 0]: joint torques (..., 4), N mm, from the actuator force.

    q: (..., 4) rad; f10 in N, positive pulling (shortening d0). Equals -f10 d(d0)/dq_j.
    """
    trans = closed_form_transmission(q, params)
    t = np.zeros(trans.shape[:-1])
    t[..., 0] = f10
    return np.linalg.solve(np.swapaxes(trans, -1, -2), t[..., None])[..., 0]


def closed_form_contact_forces(
    q: object, params: SphericalFingerParams | None = None, f10: float = 1.0
) -> np.ndarray:
    """f = J^{-T} T^{-T} t (Eq 5): contact forces (..., 4), N, f_i > 0 pushes on the object.

    q: (..., 4) rad; f10 in N. NaN where a loop cannot close; inf/huge where J is singular.
    """
    chain = closed_form_chain(q, params)
    t = np.zeros(chain.transmission.shape[:-1])
    t[..., 0] = f10
    tau = np.linalg.solve(np.swapaxes(chain.transmission, -1, -2), t[..., None])
    return np.linalg.solve(np.swapaxes(chain.jacobian, -1, -2), tau)[..., 0]
