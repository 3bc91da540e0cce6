"""Route (a) (the paper's corrected closed-form chain) against route (b) (the point model).

Route (a) is :mod:`kinematics.spherical_closed_form`: J and the actuator torques from the paper's
ratio structure (Eqs 7-52, corrected). Route (b) is the public API of
:mod:`kinematics.spherical_finger`: J and d0 differentiated (complex step) on the solved point
model. The two share only position-level geometric choices (placements, assembly modes).

Relative difference used throughout: for a pose, ``max|A - B| / max|B|`` over the entries of J
(4 x 4) or of tau (4,) — a per-entry ratio is meaningless for J's structural zeros.

The second half checks route (a)'s corrections of the printed equations against route (b). The
printed forms themselves are evaluated literally, in the paper's own senses, in
``tests/test_errata.py`` (which decides whether each is a printed error or a convention
difference).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from kinematics.spherical_closed_form import (
    _chain,
    _eq26_28_dp6,
    _loop4,
    _rssr_terms,
    _to_printed_frame,
    assembly_signs,
    closed_form_actuator_torques,
    closed_form_chain,
    closed_form_contact_forces,
    closed_form_jacobian,
    closed_form_transmission,
    eq13_theta3,
    eq20_p6_unit,
    eq20_v1,
    eq21_psi1,
    eq31_psi5,
    eq51_psi2_prime,
)
from kinematics.spherical_finger import (
    actuator_length,
    actuator_torques,
    contact_jacobian,
    finger_geometry,
    spherical_4r,
    transmission_matrix,
)
from kinematics.spherical_finger_params import (
    SphericalFingerParams,
    home_angles,
    home_configuration,
)

P = SphericalFingerParams()
HOME = home_configuration(P)
#: relative agreement of the routes around home (achieved <= 4e-13 on 2e4 poses of the box
#: below, for Table 1 and the other designs tested)
TOL = 1e-11
#: the same over the whole workspace and for hypothesis' choices (achieved 2.3e-11 worst over
#: 19 160 workspace poses, next to the 4R's change point theta2 = -pi)
TOL_WIDE = 1e-10
#: half-widths (rad) of the random pose box around home: theta1, theta2, theta6, theta7.
SPAN = np.array([0.6, 0.8, 0.9, 0.9])


def _poses(n: int, seed: int, params: SphericalFingerParams = P) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = home_configuration(params) + rng.uniform(-1.0, 1.0, (n, 4)) * SPAN
    q[:, 1] = np.clip(q[:, 1], -np.pi + 0.2, -0.2)  # theta2 inside the 4R's working mode
    return q


def _assembles(q: np.ndarray, params: SphericalFingerParams = P) -> np.ndarray:
    return finger_geometry(q, params).ok & closed_form_chain(q, params).assembles


def _rel(a: np.ndarray, b: np.ndarray, axes: tuple[int, ...]) -> np.ndarray:
    return np.max(np.abs(a - b), axis=axes) / np.max(np.abs(b), axis=axes)


def _fd(fun, q: np.ndarray, j: int, h: float = 1e-6) -> np.ndarray:
    dq = np.zeros(4)
    dq[j] = h
    return (fun(q + dq) - fun(q - dq)) / (2 * h)


def _angle(name: str):
    return lambda q: finger_geometry(q, P).passive_angles[name]


def _r2_in_base(g) -> np.ndarray:
    """(..., 3, 3) columns x2, y2, z2 of the paper's R2 from the public points (z2 = O2 -> C,
    O5 in the (y2, z2) plane on +y2)."""
    radius = P.l1 / (2 * np.sin(P.alpha / 2))
    z2 = g.point("C") - g.point("O2")
    z2 = z2 / np.linalg.norm(z2, axis=-1, keepdims=True)
    y2 = ((g.point("O5") - g.point("C")) / radius + np.cos(P.eta) * z2) / np.sin(P.eta)
    return np.stack([np.cross(y2, z2), y2, z2], -1)


# ------------------------------------------------------------------ the two routes agree
def test_routes_agree_on_300_seeded_poses() -> None:
    q = _poses(300, seed=3)
    ok = _assembles(q)
    assert ok.sum() >= 200, f"only {ok.sum()} of 300 poses assemble"
    q = q[ok]
    jac_a, jac_b = closed_form_jacobian(q, P), contact_jacobian(q, P)
    tau_a, tau_b = closed_form_actuator_torques(q, P), actuator_torques(q, P)
    err_j = _rel(jac_a, jac_b, (-1, -2))
    err_t = _rel(tau_a, tau_b, (-1,))
    assert err_j.max() < TOL, f"J: max relative difference {err_j.max():.3e}"
    assert err_t.max() < TOL, f"tau: max relative difference {err_t.max():.3e}"


def test_routes_agree_across_the_workspace() -> None:
    """Whole working range: theta2 in (-pi, 0), the other joints over a full turn."""
    rng = np.random.default_rng(21)
    n = 2000
    q = HOME + rng.uniform(-np.pi, np.pi, (n, 4))
    q[:, 1] = rng.uniform(-np.pi + 1e-3, -1e-3, n)
    g = finger_geometry(q, P)
    ok_b = g.ok | (g.status == "near_singular")  # the loops close (near singular included)
    chain = closed_form_chain(q, P)
    assert ok_b.sum() > 1500
    np.testing.assert_array_equal(chain.assembles, ok_b)  # same assembly domain
    q = q[ok_b]
    assert _rel(chain.jacobian[ok_b], contact_jacobian(q, P), (-1, -2)).max() < TOL_WIDE
    assert _rel(closed_form_actuator_torques(q, P), actuator_torques(q, P), (-1,)).max() < TOL_WIDE


def test_contact_forces_satisfy_virtual_work() -> None:
    q = _poses(300, seed=4)
    q = q[_assembles(q)]
    f = closed_form_contact_forces(q, P, f10=2.5)
    jac = contact_jacobian(q, P)
    tau = actuator_torques(q, P, f10=2.5)
    lhs = np.einsum("...ji,...j->...i", jac, f)
    assert _rel(lhs, tau, (-1,)).max() < 1e-12  # achieved 2.9e-14


@pytest.mark.parametrize(
    "changes",
    [
        {"rssr_assembly": "crossed"},
        {"five_bar_assembly": "crossed"},
        {"rssr_assembly": "crossed", "five_bar_assembly": "crossed"},
        {"lever_angle": 2.5, "rocker_angle": 0.3, "q3": 2.0, "q4": -1.5},
    ],
)
def test_routes_agree_for_other_designs(changes: dict) -> None:
    params = SphericalFingerParams(**changes)
    q = _poses(60, seed=5, params=params)
    q = q[_assembles(q, params)]
    assert len(q) >= 40
    assert _rel(closed_form_jacobian(q, params), contact_jacobian(q, params), (-1, -2)).max() < TOL
    tau_a = closed_form_actuator_torques(q, params)
    assert _rel(tau_a, actuator_torques(q, params), (-1,)).max() < TOL


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(*(st.floats(-1.0, 1.0, allow_nan=False) for _ in range(4))),
)
def test_routes_agree_property(offsets: tuple[float, float, float, float]) -> None:
    q = HOME + np.array(offsets) * SPAN
    assume(-np.pi + 0.05 < q[1] < -0.05)
    assume(bool(_assembles(q)))
    assert _rel(closed_form_jacobian(q, P), contact_jacobian(q, P), (-1, -2)) < TOL_WIDE
    assert _rel(closed_form_actuator_torques(q, P), actuator_torques(q, P), (-1,)) < TOL_WIDE


def test_zero_pattern_and_eq8() -> None:
    q = _poses(50, seed=6)
    jac = closed_form_jacobian(q, P)
    assert np.all(jac[:, 0:2, 2:4] == 0.0) and np.all(jac[:, 2, 3] == 0.0)
    np.testing.assert_allclose(jac[:, 2, 2], P.k3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(jac[:, 3, 3], P.k4, rtol=0, atol=1e-12)
    # Eq 9 for crank 1 is pose-independent, and so is route (b)'s entry.
    np.testing.assert_allclose(contact_jacobian(q, P)[:, 0, 1], jac[:, 0, 1], rtol=1e-12)


def test_transmission_matrices_of_the_two_routes_agree() -> None:
    """Route (a)'s T (chained closed-form ratios) against route (b)'s (complex step of d0)."""
    q = _poses(40, seed=7)
    q = q[_assembles(q)]
    trans_a, trans_b = closed_form_transmission(q, P), transmission_matrix(q, P)
    np.testing.assert_array_equal(trans_a[:, 1:], trans_b[:, 1:])
    assert _rel(trans_a[:, 0], trans_b[:, 0], (-1,)).max() < TOL


# --------------------------------------------------------------- home values and symmetry
def test_home_planar_four_bar_ratios() -> None:
    r = closed_form_chain(HOME, P)
    assert r.ratios["g2_g5"] == pytest.approx(0.3208, abs=5e-5)
    assert r.lengths["h2"] == pytest.approx(28.812, abs=5e-4)
    assert abs(r.ratios["g5_t7"]) == pytest.approx(0.5227, abs=5e-5)
    assert r.ratios["g5_t6"] == pytest.approx(1.0, abs=1e-12)
    assert r.lengths["l1p"] == pytest.approx(P.l1, abs=1e-9)  # |P1 P6| = l1 at home


def test_home_symmetry_facts() -> None:
    r = closed_form_chain(HOME, P)
    assert abs(r.ratios["dtheta3"]) == pytest.approx(1.0, abs=1e-12)  # rho' ratio (Eq 10)
    assert abs(r.ratios["dtheta5"]) == pytest.approx(1.0, abs=1e-12)  # rho ratio (Eq 9)
    assert r.ratios["dv1"] == pytest.approx(0.0, abs=1e-12)
    assert abs(r.ratios["dpsi1"]) == pytest.approx(np.cos(P.eta / 2), abs=1e-12)
    assert r.jacobian[0, 1] == pytest.approx(-r.jacobian[1, 1], abs=1e-12)


# ------------------------------------------- each sub-loop ratio against route (b) separately
def test_subloop_positions_match_route_b() -> None:
    q = _poses(40, seed=8)
    q = q[_assembles(q)]
    a = closed_form_chain(q, P).angles
    b = finger_geometry(q, P).passive_angles
    wrap = lambda x: np.angle(np.exp(1j * x))  # noqa: E731
    for name_a, name_b, sign in [
        ("theta3", "theta3", 1),
        ("v1", "v1", 1),
        ("psi1", "psi1", 1),
        ("psi6", "psi6", 1),
        ("psi2", "psi2", 1),
        ("psi5", "psi5", -1),
    ]:
        np.testing.assert_allclose(wrap(a[name_a] - sign * b[name_b]), 0.0, atol=1e-9)
    np.testing.assert_allclose(closed_form_chain(q, P).d0, actuator_length(q, P), rtol=1e-12)


def test_subloop_ratios_match_route_b() -> None:
    for q in _poses(12, seed=9)[_assembles(_poses(12, seed=9))]:
        r = closed_form_chain(q, P).ratios
        psi5 = _angle("psi5")
        assert r["dtheta3"] == pytest.approx(_fd(_angle("theta3"), q, 1), abs=1e-7)
        assert r["dtheta5"] == pytest.approx(-_fd(_angle("theta5"), q, 1), abs=1e-7)
        assert r["dv1"] == pytest.approx(_fd(_angle("v1"), q, 1), abs=1e-7)
        assert r["dpsi1"] == pytest.approx(_fd(_angle("psi1"), q, 1), abs=1e-7)
        assert r["dpsi6"] == pytest.approx(_fd(_angle("psi6"), q, 1), abs=1e-7)
        assert r["g5_t6"] == pytest.approx(-_fd(psi5, q, 2), abs=1e-7)
        assert r["g5_t7"] == pytest.approx(-_fd(psi5, q, 3), abs=1e-7)
        # the psi2 chain of Eq 52: psi2 = F(v1, psi5), psi5 = G(theta6, theta7, psi6)
        dpsi2 = [_fd(_angle("psi2"), q, j) for j in (1, 2, 3)]
        assert -r["g2_g5"] * r["g5_t6"] == pytest.approx(dpsi2[1], abs=1e-7)
        assert -r["g2_g5"] * r["g5_t7"] == pytest.approx(dpsi2[2], abs=1e-7)
        chained = r["g2_n1"] * r["dv1"] - r["g2_g5"] * r["g5_g6"] * r["dpsi6"]
        assert chained == pytest.approx(dpsi2[0], abs=1e-7)
        assert spherical_4r(q[1], P.alpha, P.eta).dtheta5_dtheta2 == pytest.approx(
            -r["dtheta5"], abs=1e-12
        )


def test_instant_centres_match_route_b_points() -> None:
    q = _poses(20, seed=10)
    q = q[_assembles(q)]
    g = finger_geometry(q, P)
    r = closed_form_chain(q, P).lengths
    p1, p3, p4, p6, c = (g.point(n) for n in ("P1", "P3", "P4", "P6", "C"))

    def pole(a, b):  # intersection of line P3P4 with line a-b, as a + s (b - a)
        d1, d2 = p4 - p3, b - a
        m = np.stack([d2, -d1], -1)  # (n, 3, 2): a + s d2 = p3 + t d1
        sol = np.array(
            [np.linalg.lstsq(mi, ri, rcond=None)[0] for mi, ri in zip(m, p3 - a, strict=True)]
        )
        return a + sol[:, :1] * d2

    # h2: from P5 (= P6) along P2 -> P5; h1: from V1 (= C) along P2 -> V1.
    u = (p6 - p1) / np.linalg.norm(p6 - p1, axis=-1, keepdims=True)
    np.testing.assert_allclose(np.sum((pole(p1, p6) - p6) * u, -1), r["h2"], atol=1e-8)
    u = (c - p1) / np.linalg.norm(c - p1, axis=-1, keepdims=True)
    np.testing.assert_allclose(np.sum((pole(p1, c) - c) * u, -1), r["h1"], atol=1e-8)
    np.testing.assert_allclose(np.linalg.norm(p4 - c, axis=-1), r["c1p"], atol=1e-9)


def test_crank_normals_make_the_eq6_angle() -> None:
    q = _poses(20, seed=11)
    g = finger_geometry(q, P)
    m1 = home_angles(P)["m1"]
    for i, (a, b) in enumerate([("O2", "O3"), ("O5", "O4")]):
        x = np.cross(g.point(a) - g.point("C"), g.point(b) - g.point("C"))
        x /= np.linalg.norm(x, axis=-1, keepdims=True)
        dots = np.abs(np.sum(g.contact_directions[:, i] * x, -1))
        np.testing.assert_allclose(dots, np.sin(m1), atol=1e-12)


# ------------------------------------------------- printed forms fail; corrections evidenced
def test_eq7_printed_row3_makes_j_singular() -> None:
    jac = closed_form_jacobian(HOME, P)
    printed = jac.copy()
    printed[2] = [jac[0, 0], jac[0, 1], 0.0, 0.0]  # [Theta1/f1, Theta2/f1, Theta6/f1, 0]
    assert abs(np.linalg.det(printed)) < 1e-9
    assert abs(np.linalg.det(jac)) > 1e3


def test_eq13_rewritten_roots_are_both_modes() -> None:
    """Route (a)'s rewritten A, B, C: the selected root is the working mode's theta3, the other
    the anti-parallelogram's (the printed other root is minus that: tests/test_errata.py)."""
    th2 = np.linspace(-3.0, -0.15, 200)
    s4r = spherical_4r(th2, P.alpha, P.eta)
    wrap = lambda x: np.abs(np.angle(np.exp(1j * x)))  # noqa: E731
    assert wrap(eq13_theta3(th2, P.alpha, P.eta) - s4r.theta3).max() < 1e-12
    assert wrap(eq13_theta3(th2, P.alpha, P.eta, other=True) - s4r.theta3_other).max() < 1e-12


def test_eq18_19_printed_order_is_the_moment_about_minus_o1() -> None:
    g = finger_geometry(HOME, P)
    p1, c, o5 = g.point("P1"), g.point("C"), g.point("O5")
    y = (o5 - p1) / np.linalg.norm(o5 - p1)
    z = (c - p1) / np.linalg.norm(c - p1)
    x = np.cross(y, z)
    s = (g.contact_points - p1) @ np.stack([x, y, z], -1)
    f = g.contact_directions @ np.stack([x, y, z], -1)
    printed = s[:, 0] * f[:, 2] - s[:, 2] * f[:, 0]
    jac_b = contact_jacobian(HOME, P)
    np.testing.assert_allclose(printed, -jac_b[:, 0], atol=1e-9)
    np.testing.assert_allclose(closed_form_jacobian(HOME, P)[:, 0], jac_b[:, 0], atol=1e-9)
    assert jac_b[0, 0] == pytest.approx(P.k1, abs=1e-9)


def test_eq19_printed_f1_and_s1_are_not_the_texts() -> None:
    a, e, m1, th2 = P.alpha, P.eta, home_angles(P)["m1"], HOME[1]
    f1x = np.sin(m1) * np.cos(th2) + np.sin(th2) * np.cos(a / 2) * np.cos(m1)
    f1z = (np.sin(a / 2) * np.cos(e / 2) + np.sin(e / 2) * np.cos(a / 2) * np.cos(th2)) * np.cos(
        m1
    ) - np.sin(e / 2) * np.sin(m1) * np.sin(th2)
    s1x = -P.k1 * np.sin(a / 2) * np.sin(th2)
    s1z = P.k1 * (-np.sin(a / 2) * np.sin(e / 2) * np.cos(th2) + np.cos(a / 2) * np.cos(e / 2))
    g = finger_geometry(HOME, P)
    p1, c, o5 = g.point("P1"), g.point("C"), g.point("O5")
    y = (o5 - p1) / np.linalg.norm(o5 - p1)
    z = (c - p1) / np.linalg.norm(c - p1)
    n3 = g.contact_directions[2] @ np.stack([np.cross(y, z), y, z], -1)
    # the text: f1 parallel to f3 at home. Printed f1 (x, z) is (nearly) unit: its y part ~0.
    assert np.hypot(f1x, f1z) == pytest.approx(1.0, abs=1e-5)
    cos_angle = (f1x * n3[0] + f1z * n3[2]) / np.hypot(f1x, f1z)
    assert cos_angle < -0.99  # about 175 deg from f3, not parallel
    np.testing.assert_allclose(g.contact_directions[0], g.contact_directions[2], atol=1e-12)
    # S1 on the bisector (printed) vs on the chord: Eq 18's lever arm differs from route (b)'s.
    assert abs(abs(s1x * f1z - s1z * f1x) - contact_jacobian(HOME, P)[0, 0]) > 0.02


def _p1_printed_unit() -> np.ndarray:
    u2 = np.array([0.0, 0.0, -1.0])
    u5 = np.array([0.0, np.sin(P.eta), -np.cos(P.eta)])
    return _to_printed_frame((u2 + u5) / 2.0)


def test_eq20_printed_cos2_eta_breaks_p1p6_equals_l1() -> None:
    radius = P.l1 / (2 * np.sin(P.alpha / 2))
    th3 = home_angles(P)["theta3"]
    p6 = eq20_p6_unit(HOME[1], th3, P.alpha, P.eta)
    assert radius * np.linalg.norm(p6 - _p1_printed_unit()) == pytest.approx(P.l1, abs=1e-9)
    sa, ca, se, ce = np.sin(P.alpha), np.cos(P.alpha), np.sin(P.eta), np.cos(P.eta)
    c2, s2 = np.cos(HOME[1]), np.sin(HOME[1])
    printed_y = ((ce**2 + 1) * sa + se * ca * np.cos(th3)) * c2 / 2 - se * s2 * np.sin(th3) / 2
    printed = np.array([p6[0], printed_y, p6[2]])
    assert abs(radius * np.linalg.norm(printed - _p1_printed_unit()) - P.l1) > 0.3  # 0.317 mm


def test_eq20_printed_frame_and_p6z_sign() -> None:
    q = _poses(10, seed=12)
    q[:, 0] = HOME[0]  # base frame = proximal frame F, whose R2 axes are known
    g = finger_geometry(q, P)
    radius = P.l1 / (2 * np.sin(P.alpha / 2))
    r2 = np.einsum("nij,ni->nj", _r2_in_base(g), g.point("P6") - g.point("C")) / radius
    th3 = closed_form_chain(q, P).angles["theta3"]
    ours = eq20_p6_unit(q[:, 1], th3, P.alpha, P.eta)
    sa, ca, se, ce = np.sin(P.alpha), np.cos(P.alpha), np.sin(P.eta), np.cos(P.eta)
    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    printed_z = -((ce + 1) * sa + se * ca * np.cos(th3)) * s2 / 2 - se * np.sin(th3) * c2 / 2
    np.testing.assert_allclose(ours[:, 0], r2[:, 2], atol=1e-12)  # printed x = R2 z
    np.testing.assert_allclose(ours[:, 1], r2[:, 1], atol=1e-12)  # printed y = R2 y
    np.testing.assert_allclose(printed_z, r2[:, 0], atol=1e-12)  # printed z = +R2 x: left-handed
    np.testing.assert_allclose(ours[:, 2], -r2[:, 0], atol=1e-12)
    # With the printed P6z, Eq 21's acos argument -P6z / (sin v1 cos(eta/2)) is -1 at home
    # (|psi1| = pi: the paper's origin of psi1, a convention), where route (a) and route (b)
    # measure psi1 from 0 (the five-bar normal is the O1 axis at home).
    home_p6 = eq20_p6_unit(HOME[1], home_angles(P)["theta3"], P.alpha, P.eta)
    v1 = eq20_v1(home_p6, P.eta)
    printed_home_z = -home_p6[2]
    assert -printed_home_z / (np.sin(v1) * np.cos(P.eta / 2)) == pytest.approx(-1.0, abs=1e-9)
    assert eq21_psi1(home_p6, P.eta) == pytest.approx(0.0, abs=1e-12)
    assert finger_geometry(HOME, P).passive_angles["psi1"] == pytest.approx(0.0, abs=1e-12)


def test_eq21_printed_branch_is_wrong_on_a_band_next_to_home() -> None:
    th2 = HOME[1] + np.linspace(-0.1, 0.1, 4001)
    p6 = eq20_p6_unit(th2, eq13_theta3(th2, P.alpha, P.eta), P.alpha, P.eta)
    psi1 = eq21_psi1(p6, P.eta)
    bad = np.sign(p6[:, 1]) != np.sign(psi1)  # printed branch test vs the true side
    width = np.degrees(th2[bad].max() - th2[bad].min())
    assert 0.5 < width < 1.0 and th2[bad].min() >= HOME[1]
    q = np.tile(HOME, (3, 1))
    q[:, 1] = th2[bad][[0, len(th2[bad]) // 2, -1]]
    picks = psi1[bad][[0, len(th2[bad]) // 2, -1]]
    np.testing.assert_allclose(finger_geometry(q, P).passive_angles["psi1"], picks, atol=1e-12)


def test_eq22_in_route_a_senses_psi6_equals_psi1() -> None:
    """psi1, psi6 from 0 at home (route (a), the model): psi6 = +psi1. (In the paper's senses,
    180 and -180 deg at home, Eq 22's psi1 = -psi6 holds as printed: tests/test_errata.py.)"""
    q = _poses(30, seed=13)
    b = finger_geometry(q, P).passive_angles
    big = np.abs(b["psi1"]) > 0.05
    assert big.sum() > 10
    np.testing.assert_allclose(b["psi6"][big], b["psi1"][big], atol=1e-12)
    assert np.all(np.abs(b["psi6"][big] + b["psi1"][big]) > 0.1)  # not -psi1


def test_eq26_28_as_printed_are_dp6_in_r2() -> None:
    q = _poses(10, seed=15)
    q[:, 0] = HOME[0]  # base frame = proximal frame F
    r = closed_form_chain(q, P)
    printed = _eq26_28_dp6(q[:, 1], r.angles["theta3"], r.ratios["dtheta3"], P)
    r2 = _r2_in_base(finger_geometry(q, P))  # fixed: theta1 at home, so R2 does not move

    def p6_in_r2(x: np.ndarray, m: np.ndarray) -> np.ndarray:
        return (finger_geometry(x, P).point("P6") - finger_geometry(x, P).point("C")) @ m

    fd = np.stack([_fd(lambda x, m=m: p6_in_r2(x, m), qi, 1) for qi, m in zip(q, r2, strict=True)])
    np.testing.assert_allclose(printed, fd, rtol=0, atol=1e-7)  # achieved 6.8e-9 mm/rad


def test_eq23_printed_asin_is_not_dv1() -> None:
    q = HOME + np.array([0.0, -0.6, 0.0, 0.0])
    r = closed_form_chain(q, P)
    radius = P.l1 / (2 * np.sin(P.alpha / 2))
    dp6 = _to_printed_frame(_eq26_28_dp6(q[1], r.angles["theta3"], r.ratios["dtheta3"], P))
    dp6 = dp6 / radius
    c, s = np.cos(P.eta / 2), np.sin(P.eta / 2)
    x_rate = (dp6[0] * c - dp6[1] * s) / c
    fd = _fd(_angle("v1"), q, 1)
    assert r.ratios["dv1"] == pytest.approx(fd, abs=1e-8)
    # v1 stays near 90 deg for Table 1, so asin(x) ~ x / sin(v1): the printed error is small
    # (5.6e-4 here, 0.4 %) but 1e5 times the finite-difference error.
    assert abs(-np.arcsin(x_rate) - fd) > 4e-4


def test_eq24_25_printed_are_0_over_0_at_home() -> None:
    r = closed_form_chain(HOME, P)
    th3 = r.angles["theta3"]
    p6 = eq20_p6_unit(HOME[1], th3, P.alpha, P.eta)
    dp6 = _fd(
        lambda q: eq20_p6_unit(q[1], eq13_theta3(q[1], P.alpha, P.eta), P.alpha, P.eta), HOME, 1
    )
    v1, ce2 = r.angles["v1"], np.cos(P.eta / 2)
    numerator = r.ratios["dv1"] * p6[2] * np.cos(v1) - dp6[2] * np.sin(v1)
    under_root = 1 - p6[2] ** 2 / (np.sin(v1) ** 2 * ce2**2)
    assert abs(numerator) < 1e-9 and abs(under_root) < 1e-12
    assert abs(r.ratios["dpsi1"]) == pytest.approx(ce2, abs=1e-12)


def test_eq35_corrected_sign_matches_route_b() -> None:
    """Route (a)'s Gamma5/Theta6 without the printed leading minus equals route (b)'s rate (+1 at
    home in route (a)'s sense of psi5); the printed form, evaluated literally, is the negative
    of the rate in every reading (tests/test_errata.py)."""
    q = np.vstack([HOME, _poses(10, seed=16)])
    q = q[_assembles(q)]
    for qi in q:
        fd = -_fd(_angle("psi5"), qi, 2)  # route (a)'s psi5 is -(route (b)'s)
        assert closed_form_chain(qi, P).ratios["g5_t6"] == pytest.approx(fd, abs=1e-8)
    assert closed_form_chain(HOME, P).ratios["g5_t6"] == pytest.approx(1.0, abs=1e-12)


def test_eq38_printed_breaks_eq39s_d() -> None:
    q = _poses(10, seed=14)
    t = _rssr_terms(q[:, 2], q[:, 3], closed_form_chain(q, P).angles["psi6"], P)
    np.testing.assert_allclose(2 * P.a2 * t["z_p6p8"], t["d"], atol=1e-9)  # corrected
    assert np.abs(2 * P.a2 * t["l2pp"] - t["d"]).max() > 1.0  # printed Z_P6P8 = l2''


def test_eq39_corrected_is_the_psi6_derivative_of_eq31() -> None:
    q = HOME + np.array([0.0, 0.3, 0.2, -0.3])
    r = closed_form_chain(q, P)
    sig = assembly_signs(P)[0]

    def psi5(psi6: float) -> float:
        t = _rssr_terms(q[2], q[3], psi6, P)
        return float(eq31_psi5(t["d"], t["e"], t["f"], sig))

    h, psi6 = 1e-6, float(r.angles["psi6"])
    fd = (psi5(psi6 + h) - psi5(psi6 - h)) / (2 * h)
    assert abs(psi6) > 0.05
    assert r.ratios["g5_g6"] == pytest.approx(fd, abs=1e-8)
    t = _rssr_terms(q[2], q[3], psi6, P)
    r2 = t["d"] ** 2 + t["e"] ** 2
    printed_sign = t["d"] * t["e_psi6"] / r2 - t["e"] * t["e_psi6"] * t["f"] / (
        r2 * np.sqrt(r2 - t["f"] ** 2)
    )
    assert abs(printed_sign - fd) > 1e-3


def test_eq45_printed_cos_psi6_is_not_c1_prime() -> None:
    g = finger_geometry(HOME, P)
    z1 = P.l1 * np.cos(P.eta / 2) / (2 * np.sin(P.alpha / 2))
    true = np.linalg.norm(g.point("P4") - g.point("C"))
    psi6 = g.passive_angles["psi6"]
    printed = np.sqrt(P.c1**2 - 2 * P.c1 * z1 * np.cos(psi6) + z1**2)
    assert closed_form_chain(HOME, P).lengths["c1p"] == pytest.approx(true, abs=1e-9)
    assert abs(printed - true) > 1.0
    arg = (-(P.c1**2) + printed**2 + z1**2) / (2 * printed * z1)  # Eq 46's acos: degenerate
    assert arg == pytest.approx(1.0, abs=1e-12)


def test_eq46_printed_sign_misses_the_angle_p1_c_p4() -> None:
    g = finger_geometry(HOME, P)
    r = closed_form_chain(HOME, P)
    c, p1, p4 = g.point("C"), g.point("P1"), g.point("P4")
    true = np.arccos((p1 - c) @ (p4 - c) / np.linalg.norm(p1 - c) / np.linalg.norm(p4 - c))
    z1, c1p = np.linalg.norm(p1 - c), r.lengths["c1p"]
    acos_term = np.arccos((-(P.c1**2) + c1p**2 + z1**2) / (2 * c1p * z1))
    printed = -r.angles["v1"] + np.pi - acos_term
    assert abs(r.angles["v1p"]) == pytest.approx(true, abs=1e-9)
    assert np.degrees(abs(printed - true)) > 20


def test_printed_roots_give_the_crossed_assemblies() -> None:
    """With psi6 from 0 at home and psi5 about +V (route (a)), the printed -acos roots are the
    crossed RSSR and five-bar. (With the paper's psi6 = -180 deg at home the printed Eq 31 root is
    the open RSSR; the five-bar's printed roots are the open ones for the palmar P8:
    tests/test_errata.py.)"""
    printed = _chain(HOME, P, -1.0, -1.0)  # Eq 31, 43, 47, 51 with the printed -acos
    assert abs(printed.ratios["g2_g5"] - 0.3208) > 0.05
    crossed = SphericalFingerParams(rssr_assembly="crossed")
    b = finger_geometry(HOME, crossed).passive_angles
    assert printed.angles["psi5"] == pytest.approx(-b["psi5"], abs=1e-9)
    assert assembly_signs(P) == (1.0, 1.0)


def test_eq51_printed_atan2_and_l1() -> None:
    q = HOME + np.array([0.0, 0.6, 0.0, 0.0])
    r = closed_form_chain(q, P)
    psi5p, v1, l1p = r.angles["psi5p"], r.angles["v1"], r.lengths["l1p"]
    sig = assembly_signs(P)[1]
    truth = finger_geometry(q, P).passive_angles["psi2"]
    assert eq51_psi2_prime(psi5p, l1p, P, sig) - v1 / 2 == pytest.approx(truth, abs=1e-9)
    assert abs(l1p - P.l1) > 0.1
    assert abs(eq51_psi2_prime(psi5p, P.l1, P, sig) - v1 / 2 - truth) > 1e-3  # l1 for l1'
    # the printed atan(B/A) is right here: A < 0, so atan(B/A) = atan2(-B, -A) (mod 2 pi)
    a = 2 * P.a1 * P.c1 * np.cos(psi5p) - 2 * P.a1 * l1p
    b = 2 * P.a1 * P.c1 * np.sin(psi5p)
    c = P.a1**2 - P.b1**2 + P.c1**2 - 2 * P.c1 * l1p * np.cos(psi5p) + l1p**2
    assert a < 0
    printed_atan = np.arctan(b / a) + sig * np.arccos(c / np.hypot(a, b)) - v1 / 2
    assert abs(np.angle(np.exp(1j * (printed_atan - truth)))) < 1e-12


def test_loop4_ratios_are_the_partials_of_d0() -> None:
    """Route (a)'s loop-4 ratios (F10/Gamma2 sign corrected) are the partial derivatives of its
    d0 (the printed F10/Gamma2 is minus that: tests/test_errata.py)."""
    th1, psi1, psi2, h = 0.9, 0.2, 0.7, 1e-6
    fd = (_loop4(th1, psi1, psi2 + h, P)[0] - _loop4(th1, psi1, psi2 - h, P)[0]) / (2 * h)
    assert _loop4(th1, psi1, psi2, P)[3] == pytest.approx(fd, abs=1e-8) and abs(fd) > 0.1
    for j, x in ((1, th1), (2, psi1)):
        args = [th1, psi1, psi2]
        args[j - 1] = x + h
        up = _loop4(*args, P)[0]
        args[j - 1] = x - h
        assert _loop4(th1, psi1, psi2, P)[j] == pytest.approx((up - _loop4(*args, P)[0]) / (2 * h))
