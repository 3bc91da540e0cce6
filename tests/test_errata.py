"""Evidence for the errata tables of ``kinematics/README.md``: every printed equation, evaluated
literally (``kinematics/paper_equations.py``) in the paper's own senses, against this project's
model.

Each test decides one entry: it either shows that the printed form **holds** in one of the two
readings of the paper's senses (a *convention difference*: right as printed, re-expressed by the
project), or that it **fails in every convention considered** (a *printed error*), or that it
holds once a symbol lost in the OCR is restored (an *OCR garble*). The readings
(``paper_equations.paper_angles``):

* A: the text's senses (theta6, theta7 positive closing), the project's dorsal P8;
* B: P8 on the palmar side of the distal phalanx, theta6 and theta7 positive opening. For
  delta7 = pi/2 its transmission at q is the project's crossed-RSSR design at theta7 + pi
  (``palmar_transmission_pose``; checked below).

The model's side of every comparison is independent of the printed formula: angles and lengths
from the public geometry (``finger_geometry``), ratios by central differences through public
functions, J and the actuator gradient from ``contact_jacobian`` / ``actuator_torques`` (which
route (b) computes by complex step; the finite-difference tests of ``test_spherical_finger.py``
vouch for them). The actuator placement is pinned (``lever_angle = pi``, the placement for which
the printed loop-4 length holds), so no value here depends on the default design.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from kinematics import paper_equations as pe
from kinematics.spherical_finger import (
    SphericalFingerParams,
    actuator_length,
    actuator_torques,
    contact_forces,
    contact_jacobian,
    finger_geometry,
    home_angles,
    home_configuration,
    spherical_4r,
    transmission_matrix,
)

P = SphericalFingerParams(lever_angle=math.pi)
#: the palmar design's transmission, evaluated at palmar_transmission_pose(q) (reading B).
PX = SphericalFingerParams(lever_angle=math.pi, rssr_assembly="crossed")
HOME = home_configuration(P)
ALPHA, ETA = P.alpha, P.eta
RADIUS = P.l1 / (2 * math.sin(ALPHA / 2))
Z1 = pe.eq40_as_printed(P.l1, ALPHA, ETA)
M1, M2 = pe.eq06_as_printed(ALPHA, ETA)
#: central-difference step (rad); the differences reach ~1e-9 (measured ~5e-10).
STEP = 1e-6
#: tolerance of a comparison with a central difference (achieved <= 1e-8 over these poses).
FD_TOL = 1e-7
#: tolerance of a comparison of exact geometry (achieved <= 7e-14 mm or rad).
GEOM_TOL = 1e-12


def _close(actual, desired, atol: float = 0.0, rtol: float = 0.0) -> None:
    """assert_allclose with no relative slack unless asked (the tolerances here are absolute)."""
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=atol)


def _wrap(x: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(x)))


def _assembles(g) -> np.ndarray:
    """The loops close (ok, or near singular: regular, with unreliable forces)."""
    return g.ok | (g.status == "near_singular")


def _poses(n: int = 200, seed: int = 1, span: float = 0.4) -> np.ndarray:
    """Poses around home that assemble in both readings."""
    rng = np.random.default_rng(seed)
    q = HOME + rng.uniform(-span, span, (n, 4))
    ok = _assembles(finger_geometry(q, P)) & _assembles(
        finger_geometry(pe.palmar_transmission_pose(q), PX)
    )
    assert ok.mean() > 0.9
    return q[ok]


def _geometry(q: np.ndarray, reading: str):
    """The geometry whose transmission the reading describes."""
    if reading == "A":
        return finger_geometry(q, P)
    return finger_geometry(pe.palmar_transmission_pose(q), PX)


def _paper(q: np.ndarray, reading: str) -> dict[str, np.ndarray]:
    return pe.paper_angles(q, _geometry(q, reading).passive_angles, reading)


def _fd(function, q: np.ndarray, j: int, h: float = STEP) -> np.ndarray:
    dq = np.zeros(4)
    dq[j] = h
    return (function(q + dq) - function(q - dq)) / (2 * h)


def _paper_fd(name: str, q: np.ndarray, j: int, reading: str) -> np.ndarray:
    """d(paper angle `name`)/d q_j by central differences of the public geometry."""
    return _fd(lambda x: _paper(x, reading)[name], q, j)


def _signed(frm: np.ndarray, to: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Angle from `frm` to `to`, right-handed about `normal` (all (..., 3))."""
    return np.arctan2(np.sum(np.cross(frm, to) * normal, -1), np.sum(frm * to, -1))


def _r2(g) -> tuple[np.ndarray, np.ndarray]:
    """The paper's R2 from the public points: origin C, z = O2 -> C, O5 in (y, z) on +y."""
    c = g.point("C")
    z2 = c - g.point("O2")
    z2 = z2 / np.linalg.norm(z2, axis=-1, keepdims=True)
    u5 = (g.point("O5") - c) / RADIUS
    y2 = (u5 + math.cos(ETA) * z2) / math.sin(ETA)
    return c, np.stack([np.cross(y2, z2), y2, z2], -1)  # columns x2, y2, z2


def _in_r2(g, point: np.ndarray) -> np.ndarray:
    c, m = _r2(g)
    return np.einsum("...ij,...i->...j", m, point - c)


def _p6_printed_triad(q: np.ndarray) -> np.ndarray:
    """P6 / R on the triad of Eq 20's printed components: (R2 z, R2 y, R2 x)."""
    g = finger_geometry(q, P)
    v = _in_r2(g, g.point("P6")) / RADIUS
    return np.stack([v[..., 2], v[..., 1], v[..., 0]], -1)


def _fd_jacobian(q: np.ndarray) -> np.ndarray:
    """J[i, j] = n_i . dS_i/dq_j by central differences of the public contact points."""
    normals = finger_geometry(q, P).contact_directions
    columns = [
        np.sum(normals * _fd(lambda x: finger_geometry(x, P).contact_points, q, j), -1)
        for j in range(4)
    ]
    return np.stack(columns, -1)


# ---------------------------------------------------------------------------- the readings
def test_palmar_transmission_is_p8_reflected_through_the_distal_phalanx() -> None:
    """Reading B's construction: the crossed design at theta7 + pi puts P8 at
    O7 + c2 (cos delta7 e_d + sin delta7 n_d) of the dorsal design at theta7, with the same
    intermediate phalanx, and P7 on P8's side of O6O7 (the open RSSR of the palmar design)."""
    q = _poses(50, seed=2)
    g, gx = finger_geometry(q, P), _geometry(q, "B")
    distal = g.frame("distal")
    n_d, e_d, o7 = distal[..., :3, 0], distal[..., :3, 2], g.point("O7")
    d7 = P.delta7
    dorsal = o7 + P.c2 * (math.cos(d7) * e_d - math.sin(d7) * n_d)
    palmar = o7 + P.c2 * (math.cos(d7) * e_d + math.sin(d7) * n_d)
    _close(g.point("P8"), dorsal, atol=GEOM_TOL)
    _close(gx.point("P8"), palmar, atol=GEOM_TOL)
    for name in ("O6", "O7", "P1", "P6", "C"):
        _close(gx.point(name), g.point(name), atol=GEOM_TOL)
    y_c = g.frame("coupler")[..., :3, 1]
    axis = gx.point("O7") - gx.point("O6")

    def side(name: str) -> np.ndarray:
        return np.sum(np.cross(axis, gx.point(name) - gx.point("O6")) * y_c, -1)

    assert np.all(side("P7") * side("P8") > 0)  # open
    assert np.all(np.sum((palmar - o7) * g.contact_directions[:, 3], -1) > 0)  # palmar side


def test_eq31_fixes_the_readings_senses_of_theta6_and_theta7() -> None:
    """Eq 31 (printed root) over sign and origin maps of theta6, theta7 and psi6: with the dorsal
    P8 the maps with theta6 positive closing are A's (theta7 as is; theta6 + pi would contradict
    Eq 3's magnitude); with the palmar P8 B's map (theta6, theta7 positive opening) fits, and
    theta6 positive closing fits only with theta7 + pi (270 deg at home, against Eq 4)."""
    q = _poses(80, seed=30)
    found = {"A": [], "B": []}
    for reading in "AB":
        g = _geometry(q, reading)
        psi5, psi6 = g.passive_angles["psi5"], g.passive_angles["psi6"]
        for s6, c6, s7, c7, sp, cp in itertools.product(
            (1.0, -1.0), (0.0, math.pi), (1.0, -1.0), (0.0, math.pi), (1.0, -1.0), (0.0, math.pi)
        ):
            out, _, _, _ = pe.eq31_as_printed(
                s6 * q[:, 2] + c6, s7 * q[:, 3] + c7, sp * psi6 + cp, P.a2, P.b2, P.c2, P.l2
            )
            for s5 in (1.0, -1.0):
                r = _wrap(out - s5 * psi5)
                if np.abs(_wrap(r - r[0])).max() < 1e-9:
                    home7 = _wrap(s7 * HOME[3] + c7)
                    found[reading].append((s6, c6, s7, float(home7)))
    eq4 = pe.eq04_as_printed(P.delta7)
    closing_a = {(c6, s7, round(h7, 9)) for s6, c6, s7, h7 in found["A"] if s6 > 0}
    assert closing_a == {(0.0, 1.0, round(eq4, 9)), (math.pi, 1.0, round(eq4, 9))}
    closing_b = {round(h7, 9) for s6, _, _, h7 in found["B"] if s6 > 0}
    assert closing_b == {round(_wrap(eq4 + math.pi), 9)}  # -90 deg = 270 deg
    opening_b = {(s7, round(h7, 9)) for s6, _, s7, h7 in found["B"] if s6 < 0}
    assert (-1.0, round(eq4, 9)) in opening_b  # reading B: theta7_p = pi - theta7


# ------------------------------------------------------------------- home pose, Eqs 1-4, 6
def test_eq01_02_04_06_hold_as_printed() -> None:
    g = finger_geometry(HOME, P)
    p = {n: g.point(n) for n in ("C", "P2", "P11", "O2", "O3", "O5", "O6", "O7", "P8", "P6")}

    def angle(a: str, b: str, c: str) -> float:
        u, v = p[b] - p[a], p[c] - p[a]
        return math.acos(float(u @ v / np.linalg.norm(u) / np.linalg.norm(v)))

    assert pe.eq01_as_printed(ALPHA, ETA) == pytest.approx(angle("P2", "C", "P11"), abs=1e-12)
    # theta2: the dihedral angle of the planes (C, O2, O3) and (C, O2, O5), negative (Eq 11's R2).
    n3 = np.cross(p["O2"] - p["C"], p["O3"] - p["C"])
    n5 = np.cross(p["O2"] - p["C"], p["O5"] - p["C"])
    dihedral = math.acos(float(n3 @ n5 / np.linalg.norm(n3) / np.linalg.norm(n5)))
    assert pe.eq02_as_printed(ALPHA, ETA) == pytest.approx(-dihedral, abs=1e-12)
    assert pe.eq02_as_printed(ALPHA, ETA) == pytest.approx(HOME[1], abs=1e-12)
    # theta7: the angle between O7 -> O6 and O7 -> P8 (text), straight finger at home.
    assert pe.eq04_as_printed(P.delta7) == pytest.approx(angle("O7", "O6", "P8"), abs=1e-12)
    # m1: the angle between n1 and the plane (O2, C, O3), n1 parallel to n3 at home.
    n1 = g.contact_directions[0]
    assert M1 == pytest.approx(math.asin(abs(n1 @ n3) / np.linalg.norm(n3)), abs=1e-12)
    assert M2 == -M1
    _close(n1, g.contact_directions[2], atol=1e-12)


def test_eq03_holds_in_reading_b_only_and_conflicts_with_eq08() -> None:
    """Eq 3's -135.968 deg is the straight finger's theta6 in reading B (theta6 opening-positive);
    the text ("positive in the closing direction") and Eq 8's Theta6/f3 = +k3 need reading A,
    where home is +135.968 deg. No reading satisfies both Eq 3 and Eq 8."""
    eq3 = pe.eq03_as_printed(ALPHA, ETA)
    g = finger_geometry(HOME, P)
    magnitude = math.acos(
        float((g.point("C") - g.point("P6")) @ (g.point("O7") - g.point("O6")) / (Z1 * P.l2))
    )
    assert abs(eq3) == pytest.approx(magnitude, abs=1e-12)  # the text's angle O6C, O6O7
    theta6 = {r: float(_paper(HOME[None], r)["theta6"][0]) for r in "AB"}
    assert theta6["B"] == pytest.approx(eq3, abs=1e-12)
    assert abs(_wrap(theta6["A"] - eq3)) > 1.0  # 271.9 deg apart, i.e. -88.1 deg
    # Eq 8: Theta6/f3 = n3 . dS3/dtheta6_p = +k3 needs theta6_p increasing as the finger closes.
    j = _fd_jacobian(HOME[None])[0]
    dtheta6_p = {r: float(_paper_fd("theta6", HOME[None], 2, r)[0]) for r in "AB"}
    assert j[2, 2] / dtheta6_p["A"] == pytest.approx(P.k3, abs=FD_TOL)
    assert j[2, 2] / dtheta6_p["B"] == pytest.approx(-P.k3, abs=FD_TOL)


# ------------------------------------------------------------------------------- J, Eqs 7-19
def test_eq07_printed_row3_repeats_row1_in_every_convention() -> None:
    """Row 3 of the printed J holds the f1 ratios (Theta6/f1 = 0): rows 1 and 3 are equal and J
    is singular at every pose, whatever the signs of the ratios."""
    q = _poses(20, seed=3)
    jac = _fd_jacobian(q)
    joints = (1, 2, 6, 7)
    ratio = {(i + 1, joints[j]): jac[:, i, j] for i in range(4) for j in range(4)}
    for signs in itertools.product((1.0, -1.0), repeat=4):  # a sign convention per joint
        signed = {key: value * signs[joints.index(key[1])] for key, value in ratio.items()}
        printed = pe.eq07_as_printed(signed)
        np.testing.assert_array_equal(printed[:, 0], printed[:, 2])
        assert np.all(np.abs(np.linalg.det(printed)) < 1e-9)
    assert np.all(np.abs(np.linalg.det(jac)) > 1e3)
    _close(contact_jacobian(q, P), jac, atol=FD_TOL)


def test_eq08_holds_in_reading_a() -> None:
    q = _poses(60, seed=4)
    jac = _fd_jacobian(q)
    a = _paper(q, "A")
    t74, t64, t63 = pe.eq08_as_printed(a["theta7"], P.k3, P.k4, P.l2, P.delta7)
    _close(jac[:, 3, 3], t74, atol=1e-7)
    _close(jac[:, 3, 2], t64, atol=1e-7)
    _close(jac[:, 2, 2], t63, atol=1e-7)
    # reading B: theta6_p = -theta6, theta7_p = pi - theta7 -> every ratio of theta6_p flips.
    b = _paper(q, "B")
    _, t64b, t63b = pe.eq08_as_printed(b["theta7"], P.k3, P.k4, P.l2, P.delta7)
    assert np.all(np.abs(-jac[:, 2, 2] - t63b) > 40.0)  # -k3 vs +k3
    assert np.all(np.abs(-jac[:, 3, 2] - t64b) > 1.0)


def _crank_geometry(q: np.ndarray):
    g = finger_geometry(q, P)
    c = g.point("C")
    u = {n: g.point(n) - c for n in ("O2", "O3", "O4", "O5")}
    return {k: v / np.linalg.norm(v, axis=-1, keepdims=True) for k, v in u.items()}


def test_eq09_holds_with_rho_from_o2_towards_o5() -> None:
    rng = np.random.default_rng(5)
    q = np.tile(HOME, (100, 1))
    q[:, 1] = rng.uniform(-math.pi + 0.2, -0.2, 100)
    u = _crank_geometry(q)
    jac = _fd_jacobian(q)
    n_g = np.cross(u["O2"], u["O5"])
    n_g /= np.linalg.norm(n_g, axis=-1, keepdims=True)
    line = np.cross(n_g, np.cross(u["O3"], u["O4"]))  # planes (O2CO5) and (O3CO4)
    rho = _signed(u["O2"], line, n_g)  # from C->O2 towards C->O5 (the sense of eta)
    j11, j21, _ = pe.eq09_as_printed(rho, ETA, ALPHA, P.k1, P.k2, M1, M2)
    _close(j11, jac[:, 0, 1], atol=1e-7)
    _close(j21, jac[:, 1, 1], atol=1e-7)
    rho_other = _signed(u["O2"], line, -n_g)  # the other sense of rho does not work
    assert (
        np.max(
            np.abs(pe.eq09_as_printed(rho_other, ETA, ALPHA, P.k1, P.k2, M1, M2)[1] - jac[:, 1, 1])
        )
        > 10.0
    )


def test_eq10_printed_sign_fails_in_both_senses_of_rho_prime() -> None:
    """Theta2/Theta3 = dtheta3/dtheta2 (Eq 10's own statement) with theta2, theta3 of Eqs 11 and
    13 (both hold): sin(rho')/sin(rho' - alpha) is its negative for rho' from C->O2 towards C->O3,
    and wrong in magnitude for the other sense."""
    rng = np.random.default_rng(6)
    q = np.tile(HOME, (100, 1))
    q[:, 1] = rng.uniform(-math.pi + 0.2, -0.2, 100)
    u = _crank_geometry(q)
    d3 = _fd(lambda x: finger_geometry(x, P).passive_angles["theta3"], q, 1)
    n_c = np.cross(u["O2"], u["O3"])
    n_c /= np.linalg.norm(n_c, axis=-1, keepdims=True)
    line = np.cross(n_c, np.cross(u["O4"], u["O5"]))
    forward = pe.eq10_as_printed(_signed(u["O2"], line, n_c), ALPHA)
    backward = pe.eq10_as_printed(_signed(u["O2"], line, -n_c), ALPHA)
    _close(-forward, d3, atol=FD_TOL)  # the printed sign is the error
    assert np.min(np.abs(forward - d3)) > 1.0  # ~2 everywhere
    assert np.max(np.abs(backward - d3)) > 0.5
    assert np.max(np.abs(backward + d3)) > 0.5


def test_eq11_14_16_hold_in_reading_a_eq12_15_fail_in_both() -> None:
    q = _poses(80, seed=7)
    g = finger_geometry(q, P)
    th3 = pe.eq13_as_printed(q[:, 1], ALPHA, ETA)[0]
    s_true = _in_r2(g, g.contact_points.transpose(1, 0, 2)).transpose(1, 0, 2)
    n_true = np.einsum("nij,nki->nkj", _r2(g)[1], g.contact_directions)
    for reading in "AB":
        a = _paper(q, reading)
        s3 = pe.eq11_as_printed(q[:, 1], th3, a["theta6"], ALPHA, ETA, Z1, P.k3, P.q3)
        f3 = pe.eq14_as_printed(q[:, 1], th3, a["theta6"], ALPHA, ETA)
        s4 = pe.eq12_as_printed(
            q[:, 1], th3, a["theta6"], a["theta7"], ALPHA, ETA, Z1, P.l2, P.k4, P.q4
        )
        f4 = pe.eq15_as_printed(q[:, 1], th3, a["theta6"], a["theta7"], ALPHA, ETA)
        err11, err14 = np.abs(s3 - s_true[:, 2]).max(), np.abs(f3 - n_true[:, 2]).max()
        if reading == "A":
            assert err11 < GEOM_TOL and err14 < GEOM_TOL
        else:  # with the standard (right-handed) Rot_y, reading B bends the finger
            assert err11 > 10.0 and err14 > 1.0
        assert np.abs(s4 - s_true[:, 3]).max() > 10.0  # Rot_y(theta7): bent 90 deg at home
        assert np.abs(f4 - n_true[:, 3]).max() > 1.0
    # The correction: the distal phalanx turns by theta7 + delta7 - pi (0 at Eq 4's home).
    a = _paper(q, "A")
    s4 = pe.eq12_as_printed(
        q[:, 1],
        th3,
        a["theta6"],
        a["theta7"] + P.delta7 - math.pi,
        ALPHA,
        ETA,
        Z1,
        P.l2,
        P.k4,
        P.q4,
    )
    _close(s4, s_true[:, 3], atol=GEOM_TOL)

    # Eq 16: Theta2/f3 = (dS3/dtheta2) . f3 with the printed chain of Eqs 11, 13, 14.
    def chain_s3(x: np.ndarray) -> np.ndarray:
        t3 = pe.eq13_as_printed(x[..., 1], ALPHA, ETA)[0]
        return pe.eq11_as_printed(x[..., 1], t3, x[..., 2], ALPHA, ETA, Z1, P.k3, P.q3)

    f3 = pe.eq14_as_printed(q[:, 1], th3, q[:, 2], ALPHA, ETA)
    theta2_over_f3 = np.sum(_fd(chain_s3, q, 1) * f3, -1)
    _close(theta2_over_f3, _fd_jacobian(q)[:, 2, 1], atol=FD_TOL)


def test_eq13_holds_as_printed_and_its_other_root_is_minus_the_anti_parallelogram() -> None:
    """The printed selected root is theta3 of the working mode on both sides of theta2 = 0; the
    other root (never used by the paper) is -theta3 of the anti-parallelogram mode, so its
    distance to it is 2 |theta3_anti| wrapped: 180 deg at theta3_anti = -90 deg (theta2 =
    -46.67 deg), above 80 deg for theta2 in (-99.70, -17.85) deg only (the notes' "up to 80")."""
    t2 = np.concatenate(
        [np.linspace(-math.pi + 1e-3, -1e-3, 4000), np.linspace(1e-3, math.pi - 1e-3, 4000)]
    )
    r = spherical_4r(t2, ALPHA, ETA)
    selected, other = pe.eq13_as_printed(t2, ALPHA, ETA)
    assert np.abs(_wrap(selected - r.theta3)).max() < 1e-12
    assert np.abs(_wrap(other + r.theta3_other)).max() < 1e-12
    gap = np.degrees(np.abs(_wrap(other - r.theta3_other)))
    working = t2 < 0
    assert gap[working].max() > 179.0
    outside = working & ((t2 < math.radians(-99.71)) | (t2 > math.radians(-17.84)))
    assert gap[outside].max() < 80.0
    assert gap[working & (t2 < math.radians(-99.6))].max() > 80.0


def test_eq18_printed_order_is_minus_j_in_the_r1_of_the_text() -> None:
    """Theta1/f = S_x f_z - S_z f_x in R1: with R1x = R2x (the legible part of the garbled
    definition; R2 is the frame in which Eqs 2, 11, 13 hold) R1 is right-handed and the printed
    order is the moment about -O1, -J[:, 0]. The left-handed R1 that would make it +J turns R2 by
    pi about z2 and puts the home theta2 at +70.5 deg, against Eq 2's -109.5 deg."""
    q = _poses(60, seed=8)
    g = finger_geometry(q, P)
    jac = _fd_jacobian(q)
    p1 = g.point("P1")
    y = g.point("O5") - p1
    y /= np.linalg.norm(y, axis=-1, keepdims=True)
    z = g.point("C") - p1
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    x2 = _r2(g)[1][..., :, 0]
    _close(np.cross(y, z), x2, atol=1e-12)  # R1x = R2x: right-handed R1
    r1 = np.stack([x2, y, z], -1)
    s = np.einsum("nij,nki->nkj", r1, g.contact_points - p1[:, None])
    f = np.einsum("nij,nki->nkj", r1, g.contact_directions)
    _close(pe.eq18_as_printed(s, f), -jac[:, :, 0], atol=1e-7)
    assert np.abs(jac[:, :, 0]).max() > 10.0
    # Left-handed R1 (x = -(y x z)) => R2x = -x2, R2y = -y2: theta2 from the other half-plane.
    gh = finger_geometry(HOME, P)
    u3 = _in_r2(gh, gh.point("O3"))
    assert math.degrees(math.atan2(-u3[0], u3[1])) == pytest.approx(-109.4824, abs=1e-4)
    assert math.degrees(math.atan2(u3[0], -u3[1])) == pytest.approx(70.5176, abs=1e-4)


def test_eq19_f1_s1_theta5_fail_in_every_convention() -> None:
    """Eq 19's f1, S1 (in R1, either handedness) and theta5 for theta2 read as +-theta2 (+pi):
    none matches the model's crank-1 contact (n1 parallel to n3 at home, S1 at k1 from O2 along
    the chord, Eq 9's Theta2/f1 holds with it) nor its theta5 (+-theta5 (+pi))."""
    rng = np.random.default_rng(9)
    q = np.tile(HOME, (100, 1))
    q[:, 1] = rng.uniform(-math.pi + 0.2, -0.2, 100)
    g = finger_geometry(q, P)
    jac = _fd_jacobian(q)
    p1 = g.point("P1")
    y = g.point("O5") - p1
    y /= np.linalg.norm(y, axis=-1, keepdims=True)
    z = g.point("C") - p1
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    theta5 = g.passive_angles["theta5"]
    for handed, sign, offset in itertools.product((1.0, -1.0), (1.0, -1.0), (0.0, math.pi)):
        r1 = np.stack([handed * np.cross(y, z), y, z], -1)
        s1 = np.einsum("nij,ni->nj", r1, g.contact_points[:, 0] - p1)[:, [0, 2]]
        n1 = np.einsum("nij,ni->nj", r1, g.contact_directions[:, 0])[:, [0, 2]]
        e = pe.eq19_as_printed(sign * q[:, 1] + offset, M1, M2, ALPHA, ETA, P.k1, P.k2)
        f1 = np.stack([e["f1x"], e["f1z"]], -1)
        assert np.abs(f1 - n1).max() > 1.0
        assert np.abs(np.stack([e["S1x"], e["S1z"]], -1) - s1).max() > 2.0
        lever = e["S1x"] * e["f1z"] - e["S1z"] * e["f1x"]
        assert min(np.abs(lever - jac[:, 0, 0]).max(), np.abs(lever + jac[:, 0, 0]).max()) > 1.0
        assert np.abs(_wrap(e["theta5"] - (sign * theta5 + offset))).max() > 1.0
    # at home: printed f1 at 175 deg to f3 (the text: parallel), printed theta5 146.1 deg
    e = pe.eq19_as_printed(HOME[1], M1, M2, ALPHA, ETA, P.k1, P.k2)
    assert math.degrees(e["theta5"]) == pytest.approx(146.08, abs=0.01)


# ------------------------------------------------------- loop 1, the virtual mechanism (20-28)
def test_eq20_p6y_cos_squared_is_wrong_and_the_frame_is_the_papers() -> None:
    """P6x, P6z hold as printed on the triad (R2 z, R2 y, R2 x) (the paper's frame for P6: with it
    Eq 21 gives psi1 = 180 deg at home); P6y holds only with (cos(eta) + 1); v1's arccos form is
    right, and wrong through the printed P6y."""
    rng = np.random.default_rng(10)
    q = np.tile(HOME, (200, 1))
    q[:, 1] = rng.uniform(-math.pi + 0.05, -0.05, 200)
    g = finger_geometry(q, P)
    e = pe.eq20_as_printed(q[:, 1], g.passive_angles["theta3"], ALPHA, ETA)
    p6 = _p6_printed_triad(q)
    _close(e["P6x"], p6[:, 0], atol=1e-14)
    _close(e["P6z"], p6[:, 2], atol=1e-14)
    assert np.abs(e["P6y"] - p6[:, 1]).max() > 0.08  # 0.089 on the unit sphere
    sa, ca, se, ce = math.sin(ALPHA), math.cos(ALPHA), math.sin(ETA), math.cos(ETA)
    t2, t3 = q[:, 1], g.passive_angles["theta3"]
    p6y = ((ce + 1) * sa + se * ca * np.cos(t3)) * np.cos(t2) / 2 - se * np.sin(t2) * np.sin(t3) / 2
    _close(p6y, p6[:, 1], atol=1e-14)
    v1 = np.arccos(
        (-p6[:, 1] * math.sin(ETA / 2) + p6[:, 0] * math.cos(ETA / 2)) / math.cos(ETA / 2)
    )
    _close(v1, g.passive_angles["v1"], atol=1e-13)
    assert np.nanmax(np.abs(e["v1"] - g.passive_angles["v1"])) > 0.03


def _eq21_on_true_p6(q: np.ndarray) -> np.ndarray:
    p6 = _p6_printed_triad(q)
    return pe.eq21_as_printed(
        p6[..., 1], p6[..., 2], finger_geometry(q, P).passive_angles["v1"], ETA
    )


def test_eq21_gives_psi1_plus_pi_except_on_a_band_where_its_branch_jumps() -> None:
    """With the true P6 (printed triad), Eq 21 is psi1 + pi (home 180 deg) except for theta2 in
    (home, home + 0.751 deg), where sign(P6y) picks the wrong root: there the printed psi1 jumps
    while the mechanism moves smoothly, which no choice of sense or origin can repair."""
    t2 = HOME[1] + np.linspace(-0.05, 0.05, 8001)
    q = np.tile(HOME, (t2.size, 1))
    q[:, 1] = t2
    printed = _eq21_on_true_p6(q)
    paper = _paper(q, "A")["psi1"]
    at_home = np.isnan(printed)  # the acos argument is -1 there, and rounds beyond it
    assert np.array_equal(np.flatnonzero(at_home), [t2.size // 2])
    printed, paper, t2 = printed[~at_home], paper[~at_home], t2[~at_home]
    bad = np.abs(_wrap(printed - paper)) > 1e-6
    width = math.degrees(t2[bad].max() - t2[bad].min())
    assert 0.74 < width < 0.76 and t2[bad].min() > HOME[1]
    assert np.abs(_wrap(printed - paper))[~bad].max() < 1e-9  # achieved 8.6e-11 (acos near -1)
    jumps = np.abs(_wrap(np.diff(printed)))
    assert jumps.max() > 0.01 > 100 * np.abs(np.diff(paper)).max()  # discontinuous vs smooth
    rng = np.random.default_rng(11)
    wide = np.tile(HOME, (200, 1))
    wide[:, 1] = rng.uniform(-math.pi + 0.05, -0.05, 200)
    wide = wide[(wide[:, 1] < HOME[1]) | (wide[:, 1] > HOME[1] + 0.02)]
    _close(_wrap(_eq21_on_true_p6(wide) - _paper(wide, "A")["psi1"]), 0, atol=1e-12)


def test_eq22_holds_in_the_papers_senses_and_contradicts_eqs_24_25() -> None:
    q = _poses(60, seed=12)
    for reading in "AB":
        a = _paper(q, reading)
        _close(_wrap(pe.eq22_as_printed(a["psi1"]) - a["psi6"]), 0, atol=1e-12)
    d1 = _paper_fd("psi1", q, 1, "A")
    d6 = _paper_fd("psi6", q, 1, "A")
    _close(d6, -d1, atol=FD_TOL)
    assert np.abs(d1).min() > 0.5  # so Gamma1/Theta2 = Gamma6/Theta2 (Eqs 24-25) cannot hold


def test_eq23_printed_asin_is_not_dv1_in_any_frame() -> None:
    rng = np.random.default_rng(13)
    q = np.tile(HOME, (200, 1))
    q[:, 1] = rng.uniform(-math.pi + 0.05, -0.05, 200)
    g = finger_geometry(q, P)
    dv1 = _fd(lambda x: finger_geometry(x, P).passive_angles["v1"], q, 1)
    dp6 = _fd(_p6_printed_triad, q, 1)  # the rate of Eq 20's P6 (unit sphere, its frame)
    printed = pe.eq23_as_printed(dp6[:, 0], dp6[:, 1], ETA)
    rate = (dp6[:, 0] * math.cos(ETA / 2) - dp6[:, 1] * math.sin(ETA / 2)) / math.cos(ETA / 2)
    _close(-rate / np.sin(g.passive_angles["v1"]), dv1, atol=FD_TOL)
    assert np.abs(printed - dv1).max() > 5e-4  # 6.3e-4 (v1 stays near 90 deg for Table 1)
    # literally with Eqs 26-28's P6' (R2, mm): mostly not even defined (asin of |x| > 1)
    d3 = _fd(lambda x: finger_geometry(x, P).passive_angles["theta3"], q, 1)
    dp_mm = pe.eq26_28_as_printed(q[:, 1], g.passive_angles["theta3"], d3, ALPHA, ETA, Z1)
    literal = pe.eq23_as_printed(dp_mm[:, 0], dp_mm[:, 1], ETA)
    assert np.isnan(literal).mean() > 0.9


def test_eq24_25_are_minus_dpsi1_and_0_over_0_at_home() -> None:
    """Eqs 24-25 (with the true P6, P6' and N1 = dv1/dtheta2) equal -d(psi1_p)/dtheta2, the
    negative of the derivative of Eq 21 itself, off the band of Eq 21; at home they are 0/0."""
    rng = np.random.default_rng(14)
    q = np.tile(HOME, (200, 1))
    q[:, 1] = rng.uniform(-math.pi + 0.05, -0.05, 200)
    q = q[(q[:, 1] < HOME[1] - 0.01) | (q[:, 1] > HOME[1] + 0.03)]
    g = finger_geometry(q, P)
    p6, dp6 = _p6_printed_triad(q), _fd(_p6_printed_triad, q, 1)
    dv1 = _fd(lambda x: finger_geometry(x, P).passive_angles["v1"], q, 1)
    printed = pe.eq24_25_as_printed(dv1, p6[:, 1], p6[:, 2], dp6[:, 2], g.passive_angles["v1"], ETA)
    dpsi1 = _paper_fd("psi1", q, 1, "A")
    _close(printed, -dpsi1, atol=FD_TOL)
    _close(printed, -_fd(_eq21_on_true_p6, q, 1), atol=FD_TOL)
    assert np.abs(dpsi1).min() > 0.5
    ph, dph = _p6_printed_triad(HOME[None]), _fd(_p6_printed_triad, HOME[None], 1)
    v1h = finger_geometry(HOME, P).passive_angles["v1"]
    at_home = pe.eq24_25_as_printed(0.0, ph[:, 1], ph[:, 2], dph[:, 2], v1h, ETA)
    assert not np.all(np.isfinite(at_home))
    assert abs(float(_paper_fd("psi1", HOME[None], 1, "A")[0])) == pytest.approx(
        math.cos(ETA / 2), abs=FD_TOL
    )


def test_eq26_28_hold_as_printed_in_r2_mm() -> None:
    rng = np.random.default_rng(15)
    q = np.tile(HOME, (100, 1))
    q[:, 1] = rng.uniform(-math.pi + 0.05, -0.05, 100)
    g = finger_geometry(q, P)
    d3 = _fd(lambda x: finger_geometry(x, P).passive_angles["theta3"], q, 1)
    printed = pe.eq26_28_as_printed(q[:, 1], g.passive_angles["theta3"], d3, ALPHA, ETA, Z1)
    true = _fd(lambda x: _in_r2(finger_geometry(x, P), finger_geometry(x, P).point("P6")), q, 1)
    _close(printed, true, atol=2e-7)  # mm/rad; achieved 1.7e-8


# -------------------------------------------------------------------- loop 2, RSSR (29-39)
@pytest.mark.parametrize("reading", ["A", "B"])
def test_eq31_30_33_34_hold_in_the_papers_senses(reading: str) -> None:
    """With psi6_p = -psi6 - pi (home -180 deg), the printed -acos root of Eq 31 is the open
    RSSR's rocker angle at every pose, and Eqs 30, 33, 34 hold."""
    q = _poses(150, seed=16)
    a, g = _paper(q, reading), _geometry(q, reading)
    psi5, _, _, _ = pe.eq31_as_printed(a["theta6"], a["theta7"], a["psi6"], P.a2, P.b2, P.c2, P.l2)
    _close(_wrap(psi5 - a["psi5"]), 0, atol=1e-12)
    g57 = pe.eq30_as_printed(a["theta6"], a["theta7"], a["psi6"], a["psi5"], P.a2, P.b2, P.c2, P.l2)
    d57 = _paper_fd("psi5", q, 3, reading) / _paper_fd("theta7", q, 3, reading)
    _close(g57, d57, atol=FD_TOL)
    l2p = pe.eq33_as_printed(a["theta7"], P.c2, P.l2)
    _close(l2p, np.linalg.norm(g.point("P8") - g.point("O6"), axis=-1), atol=GEOM_TOL)
    th6p = pe.eq34_as_printed(a["theta7"], l2p, P.c2, P.l2)
    y_c = g.frame("coupler")[..., :3, 1] * (1.0 if reading == "A" else -1.0)  # theta6_p's axis
    true = _signed(g.point("O7") - g.point("O6"), g.point("P8") - g.point("O6"), y_c)
    _close(_wrap(th6p - true), 0, atol=GEOM_TOL)


def test_eq31_printed_root_with_psi6_zero_at_home_is_the_crossed_rssr() -> None:
    """Where the project measured psi6 from 0 at home (route (a)), the printed root gave the
    crossed RSSR: that was the convention, not the equation."""
    q = _poses(60, seed=17)
    a = _paper(q, "A")
    psi6_zero = -a["psi6"] - math.pi  # the project's psi6
    psi5, _, _, _ = pe.eq31_as_printed(a["theta6"], a["theta7"], psi6_zero, P.a2, P.b2, P.c2, P.l2)
    crossed = finger_geometry(
        q, SphericalFingerParams(lever_angle=math.pi, rssr_assembly="crossed")
    )
    _close(_wrap(psi5 + crossed.passive_angles["psi5"]), 0, atol=1e-12)
    assert np.abs(_wrap(psi5 - a["psi5"])).min() > 0.1


@pytest.mark.parametrize("reading", ["A", "B"])
def test_eq35_is_minus_the_derivative_of_eq31_in_every_reading(reading: str) -> None:
    """Eq 35's d, e are Eq 31's and d', e' their theta6-derivatives, so the implicit derivative of
    Eq 31's closure has no leading minus (Eqs 30 and 39 have none): the printed value is the
    negative of dpsi5_p/dtheta6_p at every pose, whatever the senses (+1 at home, true -1)."""
    q = _poses(150, seed=18)
    a = _paper(q, reading)
    _, d, e, _ = pe.eq31_as_printed(a["theta6"], a["theta7"], a["psi6"], P.a2, P.b2, P.c2, P.l2)
    l2p = pe.eq33_as_printed(a["theta7"], P.c2, P.l2)
    th6p = pe.eq34_as_printed(a["theta7"], l2p, P.c2, P.l2)
    t = a["theta6"] + th6p
    _close(-2 * P.a2 * l2p * np.cos(t), d, atol=1e-9)
    _close(-2 * P.a2 * l2p * np.cos(a["psi6"]) * np.sin(t), e, atol=1e-9)
    printed = pe.eq35_as_printed(a["theta6"], th6p, l2p, a["psi6"], a["psi5"], P.a2)
    d56 = _paper_fd("psi5", q, 2, reading) / _paper_fd("theta6", q, 2, reading)
    _close(printed, -d56, atol=FD_TOL)
    assert np.abs(printed - d56).min() > 0.5
    home = _paper(HOME[None], reading)
    l2h = pe.eq33_as_printed(home["theta7"], P.c2, P.l2)
    t6h = pe.eq34_as_printed(home["theta7"], l2h, P.c2, P.l2)
    value = pe.eq35_as_printed(home["theta6"], t6h, l2h, home["psi6"], home["psi5"], P.a2)
    assert float(value[0]) == pytest.approx(1.0, abs=1e-12)
    true = _paper_fd("psi5", HOME[None], 2, reading) / _paper_fd("theta6", HOME[None], 2, reading)
    assert float(true[0]) == pytest.approx(-1.0, abs=FD_TOL)


@pytest.mark.parametrize("reading", ["A", "B"])
def test_eq37_holds_eq38_is_a_copy_of_it_and_eq39_holds_with_eq38_corrected(reading: str) -> None:
    q = _poses(150, seed=19)
    a = _paper(q, reading)
    _, d, e, _ = pe.eq31_as_printed(a["theta6"], a["theta7"], a["psi6"], P.a2, P.b2, P.c2, P.l2)
    l2pp = pe.eq37_as_printed(a["theta6"], a["theta7"], P.c2, P.l2)
    z = pe.eq38_as_printed(a["theta6"], a["theta7"], P.c2, P.l2)
    np.testing.assert_array_equal(l2pp, z)
    _close(2 * P.a2 * l2pp * np.cos(a["psi6"]), e, atol=1e-9)  # Eq 39's e
    assert np.abs(2 * P.a2 * z - d).max() > 1000.0  # Eq 39's d = 2 Z a2 needs the other component
    z_other = P.c2 * np.cos(a["theta6"] + a["theta7"]) - P.l2 * np.cos(a["theta6"])
    _close(2 * P.a2 * z_other, d, atol=1e-9)
    # Gamma5/Gamma6 = dpsi5_p/dpsi6_p = (dpsi5_p/dtheta2) / (dpsi6_p/dtheta2) (theta6, theta7 fixed)
    d5_6 = _paper_fd("psi5", q, 1, reading) / _paper_fd("psi6", q, 1, reading)
    _close(pe.eq39_as_printed(l2pp, z_other, a["psi6"], P.a2, P.b2), d5_6, atol=FD_TOL)
    assert np.nanmax(np.abs(pe.eq39_as_printed(l2pp, z, a["psi6"], P.a2, P.b2) - d5_6)) > 0.1


# ------------------------------------------------------------------ loop 3, five-bar (40-51)
def _instant_centre_h2(g) -> np.ndarray:
    """Signed distance from P5 along P2 -> P5 to where the coupler line P3P4 meets P2P5."""
    p2, p3, p4, p5 = (g.point(n) for n in ("P2", "P3", "P4", "P5"))
    d1, d2 = p4 - p3, p5 - p2
    m = np.stack([d2, -d1], -1)
    s = np.array(
        [np.linalg.lstsq(mi, ri, rcond=None)[0][0] for mi, ri in zip(m, p3 - p2, strict=True)]
    )
    u = d2 / np.linalg.norm(d2, axis=-1, keepdims=True)
    return np.sum((p2 + s[:, None] * d2 - p5) * u, -1)


def test_eq40_41_hold_and_eq42_to_44_50_51_hold_in_reading_b_only() -> None:
    q = _poses(150, seed=20)
    out = {}
    for reading in "AB":
        a, g = _paper(q, reading), _geometry(q, reading)
        l1p = pe.eq41_as_printed(Z1, a["v1"])
        _close(l1p, np.linalg.norm(g.point("P6") - g.point("P1"), axis=-1), atol=GEOM_TOL)
        v = g.frame("lever")[..., :3, 1]  # the five-bar normal
        psi5p = pe.eq42_as_printed(a["v1"], a["psi5"])
        true = _signed(g.point("P7") - g.point("P5"), g.point("P2") - g.point("P5"), v)
        psi4 = pe.eq43_as_printed(psi5p, l1p, P.a1, P.b1, P.c1)
        g25, h2 = pe.eq44_as_printed(psi4, psi5p, l1p, P.c1)
        psi2 = pe.eq50_as_printed(pe.eq51_as_printed(psi5p, l1p, P.a1, P.b1, P.c1), a["v1"])
        psi2_l1 = pe.eq50_as_printed(pe.eq51_as_printed(psi5p, P.l1, P.a1, P.b1, P.c1), a["v1"])
        d25 = _paper_fd("psi2", q, 2, reading) / _paper_fd("psi5", q, 2, reading)
        out[reading] = {
            "eq42": np.abs(_wrap(psi5p - true)).max(),
            "eq42_any_sense": min(
                np.abs(_wrap(psi5p - s * true - c)).max() for s in (1, -1) for c in (0.0, math.pi)
            ),
            "h2": np.nanmax(np.abs(h2 - _instant_centre_h2(g))),
            "g25": np.nanmax(np.abs(g25 + d25)),
            "psi2": np.nanmax(np.abs(_wrap(psi2 - a["psi2"]))),
            "psi2_l1": np.nanmax(np.abs(_wrap(psi2_l1 - a["psi2"]))),
            "A_of_51": (2 * P.a1 * P.c1 * np.cos(psi5p) - 2 * P.a1 * l1p).max(),
        }
    b, a = out["B"], out["A"]
    assert b["eq42"] < 1e-12 and b["h2"] < 1e-9 and b["psi2"] < 1e-12
    assert b["g25"] < FD_TOL  # Eq 44 = dpsi2'/dpsi5' = -dpsi2_p/dpsi5_p (Eq 42: dpsi5' = -dpsi5)
    assert b["psi2_l1"] > 0.01  # Eq 51's printed l1 for l1' (0.016 rad here)
    assert b["A_of_51"] < 0  # so atan(B/A) = atan2(-B, -A): the printed atan is right here
    assert a["eq42_any_sense"] > 1.0  # A: psi5 of Eq 31 does not give Eq 42's psi5'
    assert a["h2"] > 10.0 and a["psi2"] > 1.0


def test_eq42_needs_the_rocker_angle_opposite_to_eq31s_root_in_reading_a() -> None:
    """Reading A: Eq 42 holds for psi5 measured about +V (route (a)'s sense), but with that sense
    the printed root of Eq 31 is the crossed RSSR for either origin of psi6: Eqs 31 and 42 cannot
    both hold with the dorsal P8."""
    q = _poses(60, seed=21)
    a, g = _paper(q, "A"), finger_geometry(q, P)
    v = g.frame("lever")[..., :3, 1]
    true = _signed(g.point("P7") - g.point("P5"), g.point("P2") - g.point("P5"), v)
    _close(_wrap(pe.eq42_as_printed(a["v1"], -a["psi5"]) - true), 0, atol=1e-12)
    for psi6 in (a["psi6"], -a["psi6"] - math.pi, a["psi6"] + math.pi, -a["psi6"]):
        psi5, _, _, _ = pe.eq31_as_printed(a["theta6"], a["theta7"], psi6, P.a2, P.b2, P.c2, P.l2)
        assert np.abs(_wrap(psi5 + a["psi5"])).max() > 0.5


@pytest.mark.parametrize("reading", ["A", "B"])
def test_eq45_cos_psi6_fails_for_every_origin_and_sense(reading: str) -> None:
    q = _poses(100, seed=22)
    a, g = _paper(q, reading), _geometry(q, reading)
    true = np.linalg.norm(g.point("P4") - g.point("C"), axis=-1)
    for psi6 in (a["psi6"], -a["psi6"], a["psi6"] + math.pi):
        assert np.abs(pe.eq45_as_printed(psi6, P.c1, Z1) - true).max() > 5.0
    # the triangle (C, P6, P4) has the rocker angle psi5 at P6, not psi6:
    _close(pe.eq45_as_printed(a["psi5"], P.c1, Z1), true, atol=GEOM_TOL)


def test_eq46_to_49_hold_in_reading_b_with_psi1_prime_read_as_v1_prime() -> None:
    """With the true c1' (Eq 45 is wrong), Eq 46's v1' is the angle from V1->P1 to V1->P4 (about
    -V) in reading B; Eqs 47-49 then give Gamma2/N1 = dpsi2_p/dv1 (psi5 fixed), once Eq 48's
    undefined psi1' is read as v1' (OCR: nu'1); with psi1' = psi1 they fail. Reading A: fails."""
    rng = np.random.default_rng(23)
    q = _poses(200, seed=23)
    q[:, 1] = HOME[1] + rng.choice([-1, 1], len(q)) * rng.uniform(0.3, 0.8, len(q))
    for reading in "AB":
        a, g = _paper(q, reading), _geometry(q, reading)
        v = g.frame("lever")[..., :3, 1]
        c1p = np.linalg.norm(g.point("P4") - g.point("C"), axis=-1)
        v1p = pe.eq46_as_printed(a["v1"], c1p, P.c1, Z1)
        true = _signed(g.point("P1") - g.point("C"), g.point("P4") - g.point("C"), -v)
        psi4p = pe.eq47_as_printed(v1p, c1p, Z1, P.a1, P.b1)
        ratio = pe.eq49_as_printed(pe.eq48_as_printed(psi4p, v1p, c1p), Z1)
        with_psi1 = pe.eq49_as_printed(pe.eq48_as_printed(psi4p, a["psi1"], c1p), Z1)
        # Gamma2/N1 = d psi2_p / d v1 at fixed psi5: from the theta2- and theta6-rates.
        d2 = [_paper_fd("psi2", q, j, reading) for j in (1, 2)]
        d5 = [_paper_fd("psi5", q, j, reading) for j in (1, 2)]
        fd = (d2[0] - d2[1] / d5[1] * d5[0]) / _paper_fd("v1", q, 1, reading)
        if reading == "B":
            _close(_wrap(v1p - true), 0, atol=1e-12)
            _close(ratio, fd, atol=FD_TOL)
            assert np.nanmax(np.abs(with_psi1 - fd)) > 0.5
        else:
            assert min(np.abs(_wrap(v1p - s * true)).max() for s in (1, -1)) > 0.5
            assert np.nanmax(np.abs(ratio - fd)) > 0.5


# ------------------------------------------------------------------------- loop 4, Eqs 52, 5
def _best_lever(q: np.ndarray, params: SphericalFingerParams, target: np.ndarray) -> float:
    """min over lever_angle of max |d0(lever) - target| (grid of 1 deg, then golden section)."""

    def worst(lever: float) -> float:
        return float(np.max(np.abs(actuator_length(q, params.replace(lever_angle=lever)) - target)))

    grid = np.linspace(-math.pi, math.pi, 361)
    values = [worst(x) for x in grid]
    i = int(np.argmin(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    for _ in range(40):
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        if worst(m1) < worst(m2):
            hi = m2
        else:
            lo = m1
    return min(worst(lo), min(values))


def test_loop4_d0_holds_with_psi2_opposite_to_eq50_and_f10_gamma2_has_the_wrong_sign() -> None:
    """The printed d0 holds at every pose with psi1_p = psi1 + pi and psi2 measured about +V
    (-psi2 of the project; lever_angle = pi) in both readings. Reading B's Eq 50 measures psi2
    the other way, and with that sense no lever placement fits (>= 6.9 mm off). F10/Theta1 and
    F10/Gamma1 are the partial derivatives of the printed d0; F10/Gamma2 is minus its own."""
    q = _poses(120, seed=24, span=0.3)
    for reading in "AB":
        geometry_q = q if reading == "A" else pe.palmar_transmission_pose(q)
        params = P if reading == "A" else PX
        a = _paper(q, reading)
        plus_v = a["psi2"] if reading == "A" else -a["psi2"]  # psi2 about +V
        d0 = pe.loop4_as_printed(a["theta1"], a["psi1"], plus_v, P.a0, P.c0)
        _close(d0["d0"], actuator_length(geometry_q, params), atol=1e-9)
        _close(d0["F10/Theta1"], -actuator_torques(geometry_q, params)[:, 0], atol=1e-9)
        if reading == "B":  # Eq 50's sense
            eq50 = pe.loop4_as_printed(a["theta1"], a["psi1"], a["psi2"], P.a0, P.c0)["d0"]
            assert _best_lever(geometry_q, params, eq50) > 6.5
    th1, psi1, psi2 = np.random.default_rng(25).uniform(-1.5, 1.5, (3, 200))

    def d0(t1: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
        return pe.loop4_as_printed(t1, p1, p2, P.a0, P.c0)["d0"]

    h = STEP
    r = pe.loop4_as_printed(th1, psi1, psi2, P.a0, P.c0)
    _close(
        r["F10/Theta1"], (d0(th1 + h, psi1, psi2) - d0(th1 - h, psi1, psi2)) / (2 * h), atol=FD_TOL
    )
    _close(
        r["F10/Gamma1"], (d0(th1, psi1 + h, psi2) - d0(th1, psi1 - h, psi2)) / (2 * h), atol=FD_TOL
    )
    _close(
        -r["F10/Gamma2"], (d0(th1, psi1, psi2 + h) - d0(th1, psi1, psi2 - h)) / (2 * h), atol=FD_TOL
    )


def test_eq52_printed_layout_gives_the_torques_only_where_dd0_dtheta1_is_one() -> None:
    """T^-T [f10, 0, 0, 0] with the printed layout (first row -F10/Theta_j, F10/Theta_j = g_j =
    d d0/d theta_j as loop 4 defines them) is -f10 (1, g1, g2, g3) / g0, whereas virtual work
    gives -f10 (g0, g1, g2, g3): right only where d d0/dtheta1 = +1 mm/rad.
    The corrected T of the model inverts to the torques; Eq 5 then gives the contact forces."""
    q = _poses(40, seed=26)
    g = -actuator_torques(q, P)  # d d0/dq (public; lever_angle = pi)
    printed = pe.eq52_as_printed(g[:, 0], g[:, 1], g[:, 2], 1.0, 1.0, 1.0)
    printed[:, 0, 2:] = -g[:, 2:]  # the garbled columns 3-4 read as -F10/Theta6, -F10/Theta7
    t = np.array([1.0, 0.0, 0.0, 0.0])
    tau_printed = np.linalg.solve(np.swapaxes(printed, -1, -2), t)
    tau = -g
    expected = -np.concatenate([np.ones((len(q), 1)), g[:, 1:]], axis=1) / g[:, :1]
    _close(tau_printed, expected, rtol=1e-12)
    assert np.abs(tau_printed - tau).max() > 0.5
    assert np.abs(g[:, 0] - 1).min() > 0.05
    corrected = transmission_matrix(q, P)
    _close(np.linalg.solve(np.swapaxes(corrected, -1, -2), t), tau, rtol=1e-12)
    # Eq 5, literally with the corrected matrices: f = J^-T T^-T t.
    jac = _fd_jacobian(q)
    tau_t = np.linalg.solve(np.swapaxes(corrected, -1, -2), t)
    f = np.linalg.solve(np.swapaxes(jac, -1, -2), tau_t[..., None])[..., 0]
    forces = contact_forces(q, P)  # poses near the actuator's dead centre withhold f
    assert forces.ok.sum() >= 10
    _close(forces.f[forces.ok], f[forces.ok], rtol=1e-6, atol=1e-9)


# ------------------------------------------------------------------ the printed chain at home
def test_printed_chain_at_home_in_both_readings() -> None:
    """Eqs 1-4 literally (theta6 = -135.968 deg), psi1 = 180 deg, psi6 = -180 deg and the printed
    roots (reading B) give psi2 = -130.99 deg, d0 = 106.16 mm, F10/Theta1 = +26.28 mm/rad and the
    notes' planar values; reading A's theta6 (+135.968 deg) through the same printed chain gives
    psi2 = -124.06 deg and d0 = 109.27 mm (Eq 42 does not hold there)."""
    th1, th7 = pe.eq01_as_printed(ALPHA, ETA), pe.eq04_as_printed(P.delta7)
    v1 = math.pi - 2 * th1
    values = {}
    for reading, th6 in (
        ("B", pe.eq03_as_printed(ALPHA, ETA)),
        ("A", -pe.eq03_as_printed(ALPHA, ETA)),
    ):
        psi5, _, _, _ = pe.eq31_as_printed(th6, th7, -math.pi, P.a2, P.b2, P.c2, P.l2)
        g57 = pe.eq30_as_printed(th6, th7, -math.pi, psi5, P.a2, P.b2, P.c2, P.l2)
        psi5p = pe.eq42_as_printed(v1, psi5)
        l1p = pe.eq41_as_printed(Z1, v1)
        g25, h2 = pe.eq44_as_printed(
            pe.eq43_as_printed(psi5p, l1p, P.a1, P.b1, P.c1), psi5p, l1p, P.c1
        )
        psi2 = pe.eq50_as_printed(pe.eq51_as_printed(psi5p, P.l1, P.a1, P.b1, P.c1), v1)
        loop4 = pe.loop4_as_printed(th1, math.pi, psi2, P.a0, P.c0)
        values[reading] = (
            float(g57),
            float(g25),
            float(h2),
            math.degrees(float(psi2)),
            float(loop4["d0"]),
            float(loop4["F10/Theta1"]),
        )
    g57, g25, h2, psi2, d0, f10_t1 = values["B"]
    assert g57 == pytest.approx(-0.5227, abs=5e-5) and g25 == pytest.approx(0.3208, abs=5e-5)
    assert h2 == pytest.approx(28.812, abs=5e-4)
    assert psi2 == pytest.approx(-130.99, abs=5e-3) and d0 == pytest.approx(106.16, abs=5e-3)
    assert f10_t1 == pytest.approx(26.28, abs=5e-3)
    # the model's palmar design at home has exactly that psi2 (-130.986 deg)
    b = _paper(HOME[None], "B")
    assert math.degrees(float(b["psi2"][0])) == pytest.approx(psi2, abs=1e-9)
    _, _, _, psi2_a, d0_a, _ = values["A"]
    assert psi2_a == pytest.approx(-124.06, abs=5e-3) and d0_a == pytest.approx(109.27, abs=5e-3)


def test_home_angles_used_by_the_model_are_eqs_1_2_4_and_minus_3() -> None:
    """Regression of the documented choice: the model's home is (Eq 1, Eq 2, -Eq 3, Eq 4)."""
    h = home_angles(P)
    _close(
        HOME,
        [
            pe.eq01_as_printed(ALPHA, ETA),
            pe.eq02_as_printed(ALPHA, ETA),
            -pe.eq03_as_printed(ALPHA, ETA),
            pe.eq04_as_printed(P.delta7),
        ],
        atol=1e-12,
    )
    assert h["m1"] == pytest.approx(M1, abs=1e-12)
